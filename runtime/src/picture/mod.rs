//! A small drawing layer for the pictures the commands write (`validate --diff`'s contact
//! sheet, `build --emit memmap`): an RGB canvas with filled and outlined rectangles, lines,
//! images pasted in and text in a bitmap font (`canvas.rs`, `font.rs`), and colour ramps with
//! a labelled, ticked legend (`legend.rs`). Everything is integer and deterministic, so a
//! picture's bytes are a product of its inputs that tests can snapshot.

pub mod canvas;
pub mod font;
pub mod legend;

pub use canvas::{Canvas, Rect};

use std::path::Path;

use image::ImageEncoder;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};

/// Writes `img` as a PNG with the best compression: pictures are small and written once, and
/// flat-coloured panels compress several times over.
pub fn save_png(img: &image::RgbImage, path: &Path) -> Result<(), image::ImageError> {
    let file = std::fs::File::create(path).map_err(image::ImageError::IoError)?;
    let encoder = PngEncoder::new_with_quality(
        std::io::BufWriter::new(file),
        CompressionType::Best,
        FilterType::Adaptive,
    );
    encoder.write_image(
        img.as_raw(),
        img.width(),
        img.height(),
        image::ExtendedColorType::Rgb8,
    )
}
pub use legend::Ramp;
