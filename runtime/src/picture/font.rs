//! Text in the `font8x8` bitmap font: 8 × 8 glyphs of basic ASCII, drawn at an integer
//! scale (×1 for labels, ×2 for titles). Characters outside ASCII draw as `?`.

use font8x8::legacy::BASIC_LEGACY;

/// A glyph's width and height at scale 1, in pixels (the advance too: the font is
/// monospaced and its glyphs carry their own spacing).
pub const GLYPH: u32 = 8;

/// The glyph rows of `c`: bit `x` of row `y` set where the glyph has ink at `(x, y)`.
pub fn glyph(c: char) -> [u8; 8] {
    let i = if c.is_ascii() { c as usize } else { '?' as usize };
    BASIC_LEGACY[i]
}

/// The width of `text` at `scale`, in pixels.
pub fn text_width(text: &str, scale: u32) -> u32 {
    text.chars().count() as u32 * GLYPH * scale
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
    }
}
