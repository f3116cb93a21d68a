//! Writing a frame as a PNG: 8-bit RGB with fast compression (default compression costs
//! about eight times as long on a 1280 × 1024 frame).

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use image::ImageEncoder;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};

use super::Frame;

/// Writes `frame` to `path` as a PNG.
pub fn write_png(frame: &Frame, path: &Path) -> Result<(), String> {
    let file = File::create(path).map_err(|e| format!("cannot write `{}`: {e}", path.display()))?;
    let encoder =
        PngEncoder::new_with_quality(BufWriter::new(file), CompressionType::Fast, FilterType::Sub);
    encoder
        .write_image(
            &frame.rgb,
            frame.width,
            frame.height,
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|e| format!("cannot write `{}`: {e}", path.display()))
}
