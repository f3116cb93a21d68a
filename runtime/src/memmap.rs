//! The memory map picture (`ppsl build --emit memmap`): pixel memory of a compiled shading
//! pass, bits down, time (instructions) across, each value's bits in its own color while the
//! value is live — where memory goes, and where it peaks, at a glance.

use image::{Rgb, RgbImage};
use ppsl_compiler::back::pxpl::emit::MemMap;

/// The widest picture: longer programs put several instructions in one column.
pub const MAX_COLUMNS: usize = 1600;
/// Rows of pixels per memory bit.
pub const ROWS_PER_BIT: u32 = 3;

const BACKGROUND: Rgb<u8> = Rgb([24, 24, 28]);

/// Draws the map. Column `c` covers instructions `[c·k, (c+1)·k)` with `k` the instructions
/// per column; a bit's pixel is colored when its value is live anywhere in that range.
pub fn render(map: &MemMap) -> RgbImage {
    let per_column = map.instructions.div_ceil(MAX_COLUMNS).max(1);
    let columns = map.instructions.div_ceil(per_column).max(1) as u32;
    let height = map.memory_bits.max(1) * ROWS_PER_BIT;
    let mut img = RgbImage::from_pixel(columns, height, BACKGROUND);
    for (index, (_, bits, birth, deaths)) in map.fields.iter().enumerate() {
        let color = color_of(index);
        for (&bit, &death) in bits.iter().zip(deaths) {
            if u32::from(bit) >= map.memory_bits {
                continue;
            }
            let first = (*birth / per_column) as u32;
            let last = ((death / per_column) as u32).min(columns - 1);
            for x in first..=last.max(first).min(columns - 1) {
                for dy in 0..ROWS_PER_BIT {
                    img.put_pixel(x, u32::from(bit) * ROWS_PER_BIT + dy, color);
                }
            }
        }
    }
    img
}

/// Distinct, bright colors for successive values: hues spaced by the golden angle.
fn color_of(index: usize) -> Rgb<u8> {
    let hue = (index as f64 * 0.618_033_988_75).fract() * 6.0;
    let (s, v) = (0.6, 0.95);
    let c = v * s;
    let x = c * (1.0 - (hue % 2.0 - 1.0).abs());
    let (r, g, b) = match hue as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    let byte = |f: f64| ((f + m) * 255.0).round() as u8;
    Rgb([byte(r), byte(g), byte(b)])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn live_bits_are_colored_and_dead_ones_are_not() {
        let map = MemMap {
            instructions: 10,
            memory_bits: 4,
            fields: vec![
                ("a".into(), vec![0, 1], 0, vec![4, 9]),
                ("b".into(), vec![2], 5, vec![9]),
            ],
        };
        let img = render(&map);
        assert_eq!((img.width(), img.height()), (10, 4 * ROWS_PER_BIT));
        let at = |x: u32, bit: u32| *img.get_pixel(x, bit * ROWS_PER_BIT);
        assert_ne!(at(0, 0), BACKGROUND);
        assert_eq!(at(5, 0), BACKGROUND, "bit 0 dies at instruction 4");
        assert_ne!(at(9, 1), BACKGROUND);
        assert_eq!(at(4, 2), BACKGROUND, "b is born at 5");
        assert_ne!(at(5, 2), BACKGROUND);
        assert_ne!(at(5, 2), at(5, 1), "two values, two colors");
        assert_eq!(at(3, 3), BACKGROUND, "bit 3 is never used");
    }

    #[test]
    fn long_programs_are_binned_into_at_most_max_columns() {
        let map = MemMap {
            instructions: 10_000,
            memory_bits: 8,
            fields: vec![("a".into(), vec![7], 9_000, vec![9_999])],
        };
        let img = render(&map);
        assert!(img.width() as usize <= MAX_COLUMNS);
        assert_ne!(
            *img.get_pixel(img.width() - 1, 7 * ROWS_PER_BIT),
            BACKGROUND
        );
        assert_eq!(*img.get_pixel(0, 7 * ROWS_PER_BIT), BACKGROUND);
    }
}
