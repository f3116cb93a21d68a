//! The RGB canvas: rectangles, lines, pasted images and text, every drawing clipped to the
//! canvas (a label that runs off the edge is cut, never a panic).

use image::{Rgb, RgbImage};

use super::font::{GLYPH, ascii, glyph, text_width};

/// A rectangle in canvas pixels: top-left corner and size.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
pub struct Rect {
    pub x: i64,
    pub y: i64,
    pub w: u32,
    pub h: u32,
}

impl Rect {
    pub fn new(x: i64, y: i64, w: u32, h: u32) -> Rect {
        Rect { x, y, w, h }
    }

    /// The first column and row past the rectangle.
    pub fn right(&self) -> i64 {
        self.x + i64::from(self.w)
    }

    pub fn bottom(&self) -> i64 {
        self.y + i64::from(self.h)
    }

    /// Whether `(x, y)` lies inside.
    pub fn contains(&self, x: i64, y: i64) -> bool {
        x >= self.x && x < self.right() && y >= self.y && y < self.bottom()
    }
}

/// An RGB picture being drawn.
pub struct Canvas {
    img: RgbImage,
}

impl Canvas {
    /// A `w × h` canvas filled with `background` (at least 1 × 1).
    pub fn new(w: u32, h: u32, background: Rgb<u8>) -> Canvas {
        Canvas {
            img: RgbImage::from_pixel(w.max(1), h.max(1), background),
        }
    }

    pub fn width(&self) -> u32 {
        self.img.width()
    }

    pub fn height(&self) -> u32 {
        self.img.height()
    }

    /// Sets one pixel when it lies on the canvas.
    pub fn put(&mut self, x: i64, y: i64, color: Rgb<u8>) {
        if x >= 0 && y >= 0 && x < i64::from(self.width()) && y < i64::from(self.height()) {
            self.img.put_pixel(x as u32, y as u32, color);
        }
    }

    /// The pixel at `(x, y)`, `None` off the canvas.
    pub fn get(&self, x: i64, y: i64) -> Option<Rgb<u8>> {
        (x >= 0 && y >= 0 && x < i64::from(self.width()) && y < i64::from(self.height()))
            .then(|| *self.img.get_pixel(x as u32, y as u32))
    }

    /// Fills `r`.
    pub fn fill(&mut self, r: Rect, color: Rgb<u8>) {
        let x0 = r.x.max(0);
        let y0 = r.y.max(0);
        let x1 = r.right().min(i64::from(self.width()));
        let y1 = r.bottom().min(i64::from(self.height()));
        for y in y0..y1 {
            for x in x0..x1 {
                self.img.put_pixel(x as u32, y as u32, color);
            }
        }
    }

    /// A one-pixel frame just inside `r`.
    pub fn outline(&mut self, r: Rect, color: Rgb<u8>) {
        if r.w == 0 || r.h == 0 {
            return;
        }
        self.fill(Rect::new(r.x, r.y, r.w, 1), color);
        self.fill(Rect::new(r.x, r.bottom() - 1, r.w, 1), color);
        self.fill(Rect::new(r.x, r.y, 1, r.h), color);
        self.fill(Rect::new(r.right() - 1, r.y, 1, r.h), color);
    }

    /// A straight line from `a` to `b`, both ends included (Bresenham).
    pub fn line(&mut self, a: (i64, i64), b: (i64, i64), color: Rgb<u8>) {
        let (mut x, mut y) = a;
        let dx = (b.0 - x).abs();
        let dy = -(b.1 - y).abs();
        let sx = if x < b.0 { 1 } else { -1 };
        let sy = if y < b.1 { 1 } else { -1 };
        let mut err = dx + dy;
        loop {
            self.put(x, y, color);
            if (x, y) == b {
                break;
            }
            let e2 = 2 * err;
            if e2 >= dy {
                err += dy;
                x += sx;
            }
            if e2 <= dx {
                err += dx;
                y += sy;
            }
        }
    }

    /// Pastes `src` with its top-left corner at `(x, y)`, each source pixel drawn as a
    /// `scale × scale` block.
    pub fn paste(&mut self, src: &RgbImage, x: i64, y: i64, scale: u32) {
        let s = i64::from(scale.max(1));
        for (sx, sy, px) in src.enumerate_pixels() {
            let (bx, by) = (x + i64::from(sx) * s, y + i64::from(sy) * s);
            for dy in 0..s {
                for dx in 0..s {
                    self.put(bx + dx, by + dy, *px);
                }
            }
        }
    }

    /// Draws `text` with its top-left corner at `(x, y)` at `scale`; returns its width.
    pub fn text(&mut self, x: i64, y: i64, text: &str, scale: u32, color: Rgb<u8>) -> u32 {
        let s = i64::from(scale.max(1));
        for (i, c) in ascii(text).chars().enumerate() {
            let gx = x + i as i64 * i64::from(GLYPH) * s;
            for (row, bits) in glyph(c).iter().enumerate() {
                for col in 0..GLYPH {
                    if bits & (1 << col) == 0 {
                        continue;
                    }
                    let (px, py) = (gx + i64::from(col) * s, y + row as i64 * s);
                    for dy in 0..s {
                        for dx in 0..s {
                            self.put(px + dx, py + dy, color);
                        }
                    }
                }
            }
        }
        text_width(text, scale)
    }

    /// `text` cut with `…`-like `..` so that it fits `max_width` pixels at `scale`.
    pub fn fit(text: &str, max_width: u32, scale: u32) -> String {
        let text = ascii(text);
        let fits = (max_width / (GLYPH * scale.max(1))) as usize;
        if text.chars().count() <= fits {
            return text;
        }
        let keep = fits.saturating_sub(2);
        let mut s: String = text.chars().take(keep).collect();
        if fits >= 2 {
            s.push_str("..");
        }
        s
    }

    pub fn into_image(self) -> RgbImage {
        self.img
    }

    pub fn image(&self) -> &RgbImage {
        &self.img
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BLACK: Rgb<u8> = Rgb([0, 0, 0]);
    const WHITE: Rgb<u8> = Rgb([255, 255, 255]);

    #[test]
    fn drawing_is_clipped_to_the_canvas() {
        let mut c = Canvas::new(10, 6, BLACK);
        c.fill(Rect::new(-3, 4, 100, 100), WHITE);
        assert_eq!(c.get(0, 4), Some(WHITE));
        assert_eq!(c.get(9, 5), Some(WHITE));
        assert_eq!(c.get(0, 3), Some(BLACK));
        c.text(8, 0, "WWW", 2, WHITE);
        c.line((-5, -5), (20, 20), WHITE);
        assert_eq!(c.get(2, 2), Some(WHITE));
        assert_eq!(c.get(10, 0), None);
    }

    #[test]
    fn outlines_frame_the_rectangle_and_leave_its_inside() {
        let mut c = Canvas::new(8, 8, BLACK);
        c.outline(Rect::new(1, 1, 5, 4), WHITE);
        assert_eq!(c.get(1, 1), Some(WHITE));
        assert_eq!(c.get(5, 4), Some(WHITE));
        assert_eq!(c.get(3, 2), Some(BLACK));
        assert_eq!(c.get(6, 1), Some(BLACK));
    }

    #[test]
    fn text_inks_its_glyphs_and_reports_its_width() {
        let mut c = Canvas::new(40, 10, BLACK);
        assert_eq!(c.text(0, 0, "I", 1, WHITE), 8);
        let inked = (0..8).flat_map(|y| (0..8).map(move |x| (x, y)));
        assert!(inked.clone().any(|(x, y)| c.get(x, y) == Some(WHITE)));
        assert!((8..40).all(|x| (0..10).all(|y| c.get(x, y) == Some(BLACK))));
        assert_eq!(Canvas::fit("abcdefgh", 40, 1), "abc..");
        assert_eq!(Canvas::fit("abc", 40, 1), "abc");
    }

    #[test]
    fn pasted_images_are_scaled_in_blocks() {
        let mut src = RgbImage::new(2, 1);
        src.put_pixel(1, 0, WHITE);
        let mut c = Canvas::new(6, 4, Rgb([9, 9, 9]));
        c.paste(&src, 1, 1, 2);
        assert_eq!(c.get(1, 1), Some(BLACK));
        assert_eq!(c.get(3, 2), Some(WHITE));
        assert_eq!(c.get(4, 2), Some(WHITE));
        assert_eq!(c.get(5, 1), Some(Rgb([9, 9, 9])));
    }
}
