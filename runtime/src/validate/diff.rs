//! The difference image of `ppsl validate --diff`: the first region's pixels in the machine
//! array's order (row-major), each pixel's worst channel error over its bound as a gray
//! level (black: exact, white: at the bound), red where the bound is exceeded, dark blue
//! where the pixel was out of domain, black where there was no pixel.

use std::path::Path;

use super::Report;

/// The picture, or `None` when the machine did not run.
pub fn image(report: &Report) -> Option<image::RgbImage> {
    if report.machine_skipped.is_some() || report.verdicts.is_empty() {
        return None;
    }
    let (w, h) = report.region;
    let mut img = image::RgbImage::new(w.max(1), h.max(1));
    for (p, v) in report.verdicts.iter().take((w * h) as usize).enumerate() {
        let (x, y) = (p as u32 % w, p as u32 / w);
        let color = if v.out_of_domain {
            [0, 0, 128]
        } else {
            let ratio = v
                .error_lsb
                .iter()
                .zip(&report.bounds)
                .map(|(e, b)| if *b > 0.0 { e / b } else { *e })
                .fold(0.0, f64::max);
            if ratio > 1.0 + 1e-9 {
                [255, 0, 0]
            } else {
                let g = (ratio.clamp(0.0, 1.0) * 255.0).round() as u8;
                [g, g, g]
            }
        };
        img.put_pixel(x, y, image::Rgb(color));
    }
    Some(img)
}

/// Writes the picture as a PNG.
pub fn write(report: &Report, path: &Path) -> Result<(), crate::Error> {
    let img = image(report).ok_or(crate::Error::NoMachineRun)?;
    img.save_with_format(path, image::ImageFormat::Png)
        .map_err(|source| crate::Error::WriteImage {
            path: path.to_path_buf(),
            source,
        })
}
