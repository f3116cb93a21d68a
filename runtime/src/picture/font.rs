//! Text in the `font8x8` bitmap font: 8 × 8 glyphs of basic ASCII, drawn at an integer
//! scale (×1 for labels, ×2 for titles). The few other characters the compiler's names use
//! are spelled in ASCII first (`²` as `^2`, `·` as `*`, `×` as `x`, `…` as `..`); anything
//! else draws as `?`.

use font8x8::legacy::BASIC_LEGACY;

/// A glyph's width and height at scale 1, in pixels (the advance too: the font is
/// monospaced and its glyphs carry their own spacing).
pub const GLYPH: u32 = 8;

/// The glyph rows of `c`: bit `x` of row `y` set where the glyph has ink at `(x, y)`.
pub fn glyph(c: char) -> [u8; 8] {
    let i = if c.is_ascii() {
        c as usize
    } else {
        '?' as usize
    };
    BASIC_LEGACY[i]
}

/// `text` in the characters the font has.
pub fn ascii(text: &str) -> String {
    let mut s = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '²' => s.push_str("^2"),
            '³' => s.push_str("^3"),
            '·' | '×' => s.push(if c == '·' { '*' } else { 'x' }),
            '…' => s.push_str(".."),
            '−' | '–' | '—' => s.push('-'),
            '√' => s.push_str("sqrt"),
            '‘' | '’' => s.push('\''),
            c => s.push(c),
        }
    }
    s
}

/// The width of `text` at `scale`, in pixels (as drawn: spelled in ASCII).
pub fn text_width(text: &str, scale: u32) -> u32 {
    ascii(text).chars().count() as u32 * GLYPH * scale
}

/// The height of a line of text at `scale`, in pixels.
pub fn text_height(scale: u32) -> u32 {
    GLYPH * scale
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn glyphs_have_ink_where_letters_do() {
        assert_eq!(glyph(' '), [0; 8]);
        assert_ne!(glyph('A'), [0; 8]);
        assert_eq!(glyph('é'), glyph('?'));
        assert_eq!(text_width("abc", 2), 48);
        assert_eq!(ascii("length² · x…"), "length^2 * x..");
        assert_eq!(text_width("x²", 1), 24);
    }
}
