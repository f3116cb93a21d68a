//! The difference picture of a scene's validation (`ppsl validate SCENE.toml --diff OUT.png`):
//! the JIT frame, the machine frame and their per-pixel difference side by side. Kept apart
//! from the shader contact sheet ([`super::diff`]) so that it can be switched to that writer;
//! minimal on purpose. Difference: black where equal, gray rising with the largest channel
//! difference (×32), red where coverage or material differs.

use image::{Rgb, RgbImage};

use crate::frame::Frame;

/// The three panels, `jit | machine | difference`, 4 pixels apart.
pub fn side_by_side(jit: &Frame, machine: &Frame) -> RgbImage {
    let (w, h) = (jit.width, jit.height);
    let gap = 4;
    let mut img = RgbImage::from_pixel(3 * w + 2 * gap, h, Rgb([255, 255, 255]));
    for y in 0..h {
        for x in 0..w {
            let p = (y * w + x) as usize;
            let a = [jit.rgb[p * 3], jit.rgb[p * 3 + 1], jit.rgb[p * 3 + 2]];
            let b = machine
                .rgb
                .get(p * 3..p * 3 + 3)
                .map_or([0; 3], |s| [s[0], s[1], s[2]]);
            img.put_pixel(x, y, Rgb(a));
            img.put_pixel(w + gap + x, y, Rgb(b));
            let differs = machine
                .material
                .get(p)
                .is_none_or(|&m| m != jit.material[p]);
            let d = if differs {
                Rgb([255, 0, 0])
            } else {
                let diff = (0..3).map(|c| a[c].abs_diff(b[c])).max().unwrap_or(0);
                let v = (u32::from(diff) * 32).min(255) as u8;
                Rgb([v, v, v])
            };
            img.put_pixel(2 * (w + gap) + x, y, d);
        }
    }
    img
}
