//! The contact sheet of `ppsl validate --diff`: a picture a person reads at a glance. A title,
//! then side by side the panels the caller gives (each an RGB image under its title: the
//! machine's image, the JIT's), then the error heatmap under its title with a legend in
//! output LSBs (the heat ramp from 0 at the bottom to max(observed, bound) at the top, the
//! bound drawn across it; pixels over the bound magenta, out-of-domain pixels gray, places
//! with no pixel dark), a key to those colours, and caption lines (shader, output, bound,
//! max error, pixels, how the pixels are laid out).
//!
//! The writer knows nothing of validation, so that any pair of images with an error map can
//! use it (a scene's machine frame, JIT frame and their error, for `validate SCENE.toml
//! --diff`):
//!
//! ```no_run
//! use ppsl_runtime::validate::diff::{Cell, ErrorMap, Panel, Sheet};
//! # let (machine_frame, jit_frame) = (image::RgbImage::new(4, 4), image::RgbImage::new(4, 4));
//! let errors = ErrorMap::new(4, 4, vec![Cell::Error { lsb: 0.25, over: false }; 16]);
//! let sheet = Sheet {
//!     title: "validate `scene.toml`: frame 0".into(),
//!     panels: vec![
//!         Panel { title: "machine".into(), image: machine_frame },
//!         Panel { title: "JIT (f32)".into(), image: jit_frame },
//!     ],
//!     error_title: "error, output LSBs".into(),
//!     errors,
//!     bound: 1.0,
//!     caption: vec!["16 pixels".into()],
//! };
//! let layout = sheet.layout(); // where everything goes: a function of the inputs' sizes
//! let png = sheet.render();    // the RGB picture; `write` saves it as a PNG
//! ```
//!
//! Panels and the map are drawn at one integer scale (×1 … ×4, so that a 128 × 128 region
//! is shown at 256 × 256 and a 640 × 512 frame at its own size); every position is integer
//! arithmetic on the inputs' sizes, and the bytes are deterministic.

use std::path::Path;

use image::{Rgb, RgbImage};
use serde::Serialize;

use crate::picture::legend::{INK, OVER, Scale};
use crate::picture::{Canvas, Rect};

/// The sheet's background.
pub const BACKGROUND: Rgb<u8> = Rgb([24, 24, 28]);
/// Where a panel or the map has no pixel (outside the sphere, past the last pixel).
pub const EMPTY: Rgb<u8> = Rgb([44, 44, 52]);
/// Pixels the stated bound does not cover (an operand below an accuracy limit).
pub const OUT_OF_DOMAIN: Rgb<u8> = Rgb([120, 120, 120]);
/// Frames around panels.
const FRAME: Rgb<u8> = Rgb([90, 90, 90]);

const MARGIN: u32 = 16;
const GAP: u32 = 16;
/// Title (×2 text) plus the space under it.
const HEADER: u32 = 16 + 12;
/// A panel's title (×1 text) plus the space under it.
const PANEL_TITLE: u32 = 8 + 6;
/// The legend column: "bound" label, bar, ticks and their numbers.
const LEGEND_LEFT: u32 = 48;
const LEGEND_BAR: u32 = 14;
const LEGEND_RIGHT: u32 = 62;
/// The shortest legend bar, so that its ticks read however small the map.
const MIN_BAR: u32 = 120;
const LINE: u32 = 12;

/// The colour key under the panels: swatch and label.
const KEY: [(Rgb<u8>, &str); 3] = [
    (OVER, "over the bound"),
    (OUT_OF_DOMAIN, "out of domain"),
    (EMPTY, "no pixel"),
];

/// One RGB panel under its title.
#[derive(Debug, Clone)]
pub struct Panel {
    pub title: String,
    pub image: RgbImage,
}

/// One place of the error map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Cell {
    /// No pixel here.
    Empty,
    /// A pixel the bound does not cover.
    OutOfDomain,
    /// A judged pixel: its worst channel's error in output LSBs, and whether some channel
    /// is over its bound.
    Error { lsb: f64, over: bool },
}

/// The error per place, row by row.
#[derive(Debug, Clone, PartialEq)]
pub struct ErrorMap {
    pub width: u32,
    pub height: u32,
    pub cells: Vec<Cell>,
}

impl ErrorMap {
    /// A map of `width × height` places; missing cells are [`Cell::Empty`], extra ones
    /// dropped.
    pub fn new(width: u32, height: u32, mut cells: Vec<Cell>) -> ErrorMap {
        cells.resize((width * height) as usize, Cell::Empty);
        ErrorMap {
            width,
            height,
            cells,
        }
    }

    /// The largest judged error.
    pub fn max_lsb(&self) -> f64 {
        self.cells
            .iter()
            .filter_map(|c| match c {
                Cell::Error { lsb, .. } if lsb.is_finite() => Some(*lsb),
                _ => None,
            })
            .fold(0.0, f64::max)
    }

    /// The map as an image, coloured on `scale`.
    pub fn image(&self, scale: &Scale) -> RgbImage {
        let mut img = RgbImage::from_pixel(self.width.max(1), self.height.max(1), EMPTY);
        for (i, cell) in self.cells.iter().enumerate() {
            let (x, y) = (i as u32 % self.width.max(1), i as u32 / self.width.max(1));
            let color = match *cell {
                Cell::Empty => EMPTY,
                Cell::OutOfDomain => OUT_OF_DOMAIN,
                Cell::Error { over: true, .. } => OVER,
                // Infinite or NaN errors are over any bound; a judged pixel that is not over
                // is coloured by its value, the ramp's top at most.
                Cell::Error { lsb, .. } if !lsb.is_finite() => OVER,
                Cell::Error { lsb, .. } => scale.ramp.at(lsb / scale.top),
            };
            img.put_pixel(x, y, color);
        }
        img
    }
}

/// A contact sheet to draw.
#[derive(Debug, Clone)]
pub struct Sheet {
    pub title: String,
    /// The images compared, left to right.
    pub panels: Vec<Panel>,
    pub error_title: String,
    pub errors: ErrorMap,
    /// The stated bound, output LSBs.
    pub bound: f64,
    pub caption: Vec<String>,
}

/// Where the sheet's parts go (canvas pixels).
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct SheetLayout {
    pub width: u32,
    pub height: u32,
    /// Each panel's and the map's pixels are drawn as `scale × scale` blocks.
    pub scale: u32,
    /// The top-left of the title.
    pub title: (i64, i64),
    /// The image areas of the panels, then the error map's last.
    pub panels: Vec<Rect>,
    /// The legend's bar.
    pub legend: Rect,
    /// The top-left of the colour key.
    pub key: (i64, i64),
    /// The top-left of each caption line.
    pub caption: Vec<(i64, i64)>,
}

/// The integer scale of images whose largest side is `side`: ×2 for a 128-pixel region,
/// ×1 for frames of 256 pixels or more, at most ×4.
pub fn scale_for(side: u32) -> u32 {
    (256 / side.max(1)).clamp(1, 4)
}

impl Sheet {
    /// The layout: a function of the panels' and the map's sizes and the caption's length.
    pub fn layout(&self) -> SheetLayout {
        let mut sizes: Vec<(u32, u32)> = self
            .panels
            .iter()
            .map(|p| (p.image.width(), p.image.height()))
            .collect();
        sizes.push((self.errors.width.max(1), self.errors.height.max(1)));
        let side = sizes.iter().map(|&(w, h)| w.max(h)).max().unwrap_or(1);
        let scale = scale_for(side);
        let top = i64::from(MARGIN + HEADER + PANEL_TITLE);
        let titles = self
            .panels
            .iter()
            .map(|p| p.title.as_str())
            .chain([self.error_title.as_str()]);
        let mut x = i64::from(MARGIN);
        let mut panels = Vec::new();
        for (&(w, h), title) in sizes.iter().zip(titles) {
            panels.push(Rect::new(x, top, w * scale, h * scale));
            // A panel narrower than its title takes the title's width, so titles never meet.
            let slot = (w * scale).max(crate::picture::font::text_width(title, 1).min(400));
            x += i64::from(slot + GAP);
        }
        let row = sizes.iter().map(|&(_, h)| h * scale).max().unwrap_or(1);
        let bar_h = row.max(MIN_BAR);
        let legend = Rect::new(x + i64::from(LEGEND_LEFT), top, LEGEND_BAR, bar_h);
        let row_w = legend.right() + i64::from(LEGEND_RIGHT + MARGIN);
        let key = (i64::from(MARGIN), top + i64::from(bar_h) + 14);
        let first = key.1 + i64::from(LINE) + 10;
        let caption: Vec<(i64, i64)> = (0..self.caption.len())
            .map(|i| (i64::from(MARGIN), first + i as i64 * i64::from(LINE)))
            .collect();
        let text_w = self
            .caption
            .iter()
            .map(|c| crate::picture::font::text_width(c, 1))
            .chain([crate::picture::font::text_width(&self.title, 2)])
            .chain([KEY
                .iter()
                .map(|(_, l)| 32 + crate::picture::font::text_width(l, 1))
                .sum()])
            .max()
            .unwrap_or(0)
            .min(2400);
        let width = (row_w as u32).max(text_w + 2 * MARGIN);
        let height = (first + self.caption.len() as i64 * i64::from(LINE)) as u32 + MARGIN;
        SheetLayout {
            width,
            height,
            scale,
            title: (i64::from(MARGIN), i64::from(MARGIN)),
            panels,
            legend,
            key,
            caption,
        }
    }

    /// The colour scale of the map: the heat ramp over 0 … max(observed, bound).
    pub fn scale(&self) -> Scale {
        Scale::errors(self.errors.max_lsb(), self.bound)
    }

    /// Draws the sheet.
    pub fn render(&self) -> RgbImage {
        let l = self.layout();
        let mut c = Canvas::new(l.width, l.height, BACKGROUND);
        let room = l.width - 2 * MARGIN;
        c.text(
            l.title.0,
            l.title.1,
            &Canvas::fit(&self.title, room, 2),
            2,
            INK,
        );
        let scale = self.scale();
        let map = self.errors.image(&scale);
        let images = self
            .panels
            .iter()
            .map(|p| (p.title.as_str(), &p.image))
            .chain([(self.error_title.as_str(), &map)]);
        for ((title, img), r) in images.zip(&l.panels) {
            let name = Canvas::fit(title, r.w.max(400), 1);
            c.text(r.x, r.y - i64::from(PANEL_TITLE), &name, 1, INK);
            c.outline(Rect::new(r.x - 1, r.y - 1, r.w + 2, r.h + 2), FRAME);
            c.paste(img, r.x, r.y, l.scale);
        }
        scale.draw(&mut c, l.legend, "LSB");
        let mut x = l.key.0;
        for (color, label) in KEY {
            c.fill(Rect::new(x, l.key.1, 10, 10), color);
            c.outline(Rect::new(x, l.key.1, 10, 10), FRAME);
            x += 16 + i64::from(c.text(x + 16, l.key.1 + 1, label, 1, INK)) + 16;
        }
        for (line, &(x, y)) in self.caption.iter().zip(&l.caption) {
            c.text(x, y, &Canvas::fit(line, room, 1), 1, INK);
        }
        c.into_image()
    }

    /// Draws the sheet and writes it as a PNG.
    pub fn write(&self, path: &Path) -> Result<(), crate::Error> {
        crate::picture::save_png(&self.render(), path).map_err(|source| crate::Error::WriteImage {
            path: path.to_path_buf(),
            source,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::picture::legend::Ramp;

    fn sheet(panel: (u32, u32), map: (u32, u32), cells: Vec<Cell>, bound: f64) -> Sheet {
        let p = |t: &str, v: u8| Panel {
            title: t.into(),
            image: RgbImage::from_pixel(panel.0, panel.1, Rgb([v, v, v])),
        };
        Sheet {
            title: "validate `t`".into(),
            panels: vec![p("machine", 200), p("JIT", 100)],
            error_title: "error".into(),
            errors: ErrorMap::new(map.0, map.1, cells),
            bound,
            caption: vec!["one".into(), "two".into()],
        }
    }

    #[test]
    fn the_layout_is_a_function_of_the_sizes() {
        let s = sheet((128, 128), (128, 128), vec![], 1.0);
        let l = s.layout();
        assert_eq!(l.scale, 2);
        assert_eq!(
            l.panels,
            vec![
                Rect::new(16, 58, 256, 256),
                Rect::new(288, 58, 256, 256),
                Rect::new(560, 58, 256, 256),
            ]
        );
        assert_eq!(l.legend, Rect::new(880, 58, 14, 256));
        assert_eq!((l.width, l.height), (972, 390));
        assert_eq!(l.key, (16, 328));
        assert_eq!(l.caption, vec![(16, 350), (16, 362)]);
        // A frame-sized sheet is drawn at ×1; a tiny one at ×4 with the legend's least bar.
        let big = sheet((640, 512), (640, 512), vec![], 1.0).layout();
        assert_eq!(big.scale, 1);
        assert_eq!(big.panels[2], Rect::new(1328, 58, 640, 512));
        let tiny = sheet((4, 3), (4, 3), vec![], 1.0).layout();
        assert_eq!(tiny.scale, 4);
        assert_eq!(
            tiny.panels[1],
            Rect::new(88, 58, 16, 12),
            "the title `machine` is wider"
        );
        assert_eq!(tiny.legend.h, MIN_BAR);
    }

    #[test]
    fn the_map_shows_violations_magenta_and_the_legend_its_ends() {
        let cells = vec![
            Cell::Error {
                lsb: 0.0,
                over: false,
            },
            Cell::Error {
                lsb: 4.0,
                over: true,
            },
            Cell::OutOfDomain,
            Cell::Empty,
        ];
        let s = sheet((2, 2), (2, 2), cells, 1.0);
        let l = s.layout();
        let img = s.render();
        let map = l.panels[2];
        let at = |x: i64, y: i64| *img.get_pixel(x as u32, y as u32);
        let k = i64::from(l.scale);
        assert_eq!(at(map.x, map.y), Rgb([0, 0, 0]), "exact: the ramp's bottom");
        assert_eq!(at(map.x + k, map.y), OVER, "the violation");
        assert_eq!(at(map.x, map.y + k), OUT_OF_DOMAIN);
        assert_eq!(at(map.x + k, map.y + k), EMPTY);
        assert_eq!(at(l.panels[0].x, l.panels[0].y), Rgb([200, 200, 200]));
        assert_eq!(at(l.panels[1].x, l.panels[1].y), Rgb([100, 100, 100]));
        // The legend: 0 at the bottom (the ramp's first colour), the top (4 LSB, the
        // observed maximum over a bound of 1) magenta, the bound line at a quarter.
        let bar = l.legend;
        assert_eq!(at(bar.x + 3, bar.bottom() - 1), Ramp::heat().at(0.0));
        assert_eq!(at(bar.x + 3, bar.y), OVER);
        let line = s.scale().row_of(bar, 1.0);
        assert_eq!(at(bar.x + 3, line), INK);
        let value =
            |row: i64| f64::from((bar.bottom() - 1 - row) as u32) / f64::from(bar.h - 1) * 4.0;
        assert_eq!(
            at(bar.x + 3, line + 1),
            Ramp::heat().at(value(line + 1) / 4.0)
        );
        assert_eq!(at(bar.x + 3, line - 1), OVER, "just over the bound");
    }

    #[test]
    fn a_small_sheet_has_these_exact_bytes() {
        let cells = (0..16)
            .map(|i| Cell::Error {
                lsb: f64::from(i) / 8.0,
                over: i == 15,
            })
            .collect();
        let img = sheet((4, 4), (4, 4), cells, 1.5).render();
        // FNV-1a over the pixels: any change to the layout, the font, the ramp or the legend
        // moves it; re-derive it only for a change meant to move the picture.
        let hash = img
            .as_raw()
            .iter()
            .fold(0xcbf2_9ce4_8422_2325_u64, |h, &b| {
                (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
            });
        assert_eq!((img.width(), img.height()), (408, 254));
        if let Ok(path) = std::env::var("PPSL_SHEET_PNG") {
            img.save(path).unwrap();
        }
        assert_eq!(hash, 4145391093311981148);
    }
}
