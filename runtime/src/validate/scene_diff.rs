//! The contact sheet of a scene's validation (`ppsl validate SCENE.toml --diff OUT.png`): the
//! JIT frame and the machine frame side by side, and the machine frame's error per pixel
//! against the f64 interpreter on the machine's own G-buffer, in output LSBs on the sheet's
//! heat ramp with the bound marked ([`super::diff::Sheet`], the writer of a shader's sheet
//! too). A pixel over its pass's bound, or whose coverage or material differs from the JIT
//! frame's, is drawn in the "over the bound" colour; a pixel the bound does not cover
//! (out of domain) in its own; the background and pixels nobody judged as "no pixel".

use super::diff::{Cell, ErrorMap, Panel, Sheet};
use super::scene::SceneReport;
use crate::frame::Frame;
use crate::frame::machine::MachineFrame;

/// A frame as an RGB image.
fn image_of(f: &Frame) -> image::RgbImage {
    let mut rgb = f.rgb.clone();
    rgb.resize(f.width as usize * f.height as usize * 3, 0);
    image::RgbImage::from_raw(f.width, f.height, rgb).unwrap_or_default()
}

/// The error map of the machine frame: per pixel, its judged error (or a difference of
/// coverage or material, over any bound).
pub fn error_map(jit: &Frame, machine: &MachineFrame) -> ErrorMap {
    let n = jit.width as usize * jit.height as usize;
    let mut cells = vec![Cell::Empty; n];
    for c in &machine.checks {
        if let Some(cell) = cells.get_mut(c.pixel) {
            *cell = if c.out_of_domain {
                Cell::OutOfDomain
            } else {
                Cell::Error {
                    lsb: c.error_lsb,
                    over: c.violates || !c.exact,
                }
            };
        }
    }
    for (p, cell) in cells.iter_mut().enumerate() {
        if machine.frame.material.get(p) != jit.material.get(p) {
            *cell = Cell::Error {
                lsb: f64::INFINITY,
                over: true,
            };
        }
    }
    ErrorMap::new(jit.width, jit.height, cells)
}

/// The sheet of `name`'s frames; `bound` is the output target in LSBs (every pass's stated
/// bound lies within it; a pixel over its own pass's bound is marked over whatever its
/// value).
pub fn sheet(
    name: &str,
    jit: &Frame,
    machine: &MachineFrame,
    report: &SceneReport,
    bound: f64,
) -> Sheet {
    let verdict = if report.passed() { "passed" } else { "FAILED" };
    Sheet {
        title: format!("{name}: machine frame against the JIT frame ({verdict})"),
        panels: vec![
            Panel {
                title: "JIT (f32)".into(),
                image: image_of(jit),
            },
            Panel {
                title: "machine (simulator)".into(),
                image: image_of(&machine.frame),
            },
        ],
        error_title: "machine vs f64 oracle".into(),
        errors: error_map(jit, machine),
        bound,
        caption: vec![
            format!(
                "{}×{} pixels, {} covered; per pixel the worst channel's error of the machine's codes against the f64 interpreter on the machine's G-buffer, in output LSBs",
                jit.width, jit.height, report.covered
            ),
            report.summary(),
        ],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::FrameStats;
    use crate::frame::machine::PixelCheck;
    use crate::raster::NONE;

    fn frame(material: Vec<u32>) -> Frame {
        Frame {
            width: 3,
            height: 2,
            rgb: vec![100; 18],
            material,
            depth: vec![0; 6],
            stats: FrameStats::default(),
        }
    }

    fn check(pixel: usize, error_lsb: f64, violates: bool, out_of_domain: bool) -> PixelCheck {
        PixelCheck {
            pixel,
            pass: 0,
            exact: true,
            marginal: false,
            out_of_domain,
            violates,
            error_lsb,
            fields_differing: 0,
            max_field_diff: 0,
            input_shift_lsb: 0.0,
        }
    }

    #[test]
    fn each_pixel_gets_its_verdict() {
        let jit = frame(vec![0, 0, 0, 0, 1, NONE]);
        let machine = MachineFrame {
            // Pixel 4 shows another material than the JIT frame's.
            frame: frame(vec![0, 0, 0, 0, 0, NONE]),
            checks: vec![
                check(0, 0.4, false, false),
                check(1, 1.7, true, false),
                check(2, 0.0, false, true),
            ],
        };
        let map = error_map(&jit, &machine);
        assert_eq!(
            map.cells,
            vec![
                Cell::Error {
                    lsb: 0.4,
                    over: false
                },
                Cell::Error {
                    lsb: 1.7,
                    over: true
                },
                Cell::OutOfDomain,
                Cell::Empty,
                Cell::Error {
                    lsb: f64::INFINITY,
                    over: true
                },
                Cell::Empty,
            ]
        );
        let report = SceneReport {
            width: 3,
            height: 2,
            covered: 5,
            ..SceneReport::default()
        };
        let s = sheet("t.toml", &jit, &machine, &report, 1.0);
        assert_eq!(s.panels.len(), 2);
        assert!(s.caption[0].contains("3×2 pixels, 5 covered"));
        let img = s.render();
        assert_eq!(
            (img.width(), img.height()),
            (s.layout().width, s.layout().height)
        );
    }
}
