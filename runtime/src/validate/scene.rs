//! Validating a scene (`ppsl validate SCENE.toml`): the machine frame (machine geometry and
//! shading) against the CPU frame (CPU geometry and the JIT) — PSNR, pixels per difference,
//! every pixel whose coverage or material differs a failure of its own with its position —
//! and, on the machine's decoded G-buffer, every shaded pixel's oracles (simulator vs exact
//! evaluator bit for bit, vs the f64 interpreter within the stated bound: the frame's
//! [`PixelCheck`]s). A pixel more than 1 LSB from the JIT's is explained when the machine's
//! judge found it marginal or out of domain (its inputs decide a comparison within its error,
//! or lie below a built-in's accuracy limit), and a failure otherwise.

use serde_json::json;

use crate::frame::Frame;
use crate::frame::machine::{MachineFrame, PixelCheck};
use crate::raster::NONE;

/// The most positions a report lists per kind (the counts are complete).
pub const LISTED: usize = 20;

/// A pixel whose material (or coverage: `None` is the background) differs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Differs {
    pub x: u32,
    pub y: u32,
    pub cpu: Option<u32>,
    pub machine: Option<u32>,
}

/// What validating a scene found.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SceneReport {
    pub width: u32,
    pub height: u32,
    pub covered: usize,
    /// Pixels covered in one frame and not the other; covered in both by other materials.
    pub coverage_differs: Vec<Differs>,
    pub material_differs: Vec<Differs>,
    /// PSNR of the machine's RGB bytes against the JIT's (∞ when equal).
    pub psnr_db: f64,
    /// Pixels equal, within 1 LSB (some channel off by 1), and beyond (by what the judge saw).
    pub equal: usize,
    pub within_1_lsb: usize,
    pub beyond_1_lsb_marginal: usize,
    pub beyond_1_lsb_out_of_domain: usize,
    /// Beyond 1 LSB by no more than the oracle itself moves between the CPU's inputs and the
    /// machine's decoded G-buffer (plus 1 LSB for each side's rounding): a field within its
    /// bound where the shader is steep or discontinuous ([`PixelCheck::input_shift_lsb`]).
    pub beyond_1_lsb_input_shift: usize,
    pub beyond_1_lsb_unexplained: usize,
    /// The first unexplained pixels beyond 1 LSB: (x, y, largest channel difference).
    pub unexplained: Vec<(u32, u32, u8)>,
    pub max_diff: u8,
    /// The oracles on the machine's decoded G-buffer: pixels judged, the simulator's codes
    /// unequal to the exact evaluator's, beyond the interpreter's bound, marginal, out of
    /// domain, the largest error against the interpreter.
    pub judged: usize,
    pub inexact: usize,
    pub violations: usize,
    pub marginal: usize,
    pub out_of_domain: usize,
    pub max_error_lsb: f64,
    /// The first pixels failing an oracle: (x, y, pass).
    pub failing: Vec<(u32, u32, usize)>,
    /// Shaded pixels whose decoded G-buffer differs from the CPU reference's quantized inputs,
    /// and the largest difference in raw LSBs (0 with the reference geometry).
    pub gbuffer_differs: usize,
    pub max_field_diff: u64,
}

impl SceneReport {
    /// No coverage or material differs, no unexplained pixel beyond 1 LSB, no oracle failed.
    pub fn passed(&self) -> bool {
        self.coverage_differs.is_empty()
            && self.material_differs.is_empty()
            && self.beyond_1_lsb_unexplained == 0
            && self.inexact == 0
            && self.violations == 0
    }

    /// One line: PSNR and pixel counts.
    pub fn summary(&self) -> String {
        format!(
            "PSNR {:.1} dB; {} pixels equal, {} within 1 LSB, beyond: {} marginal, {} out of domain, {} input shift, {} unexplained; {} coverage and {} material differences; {} judged: {} inexact, {} beyond the bound (max {:.3} LSB)",
            self.psnr_db,
            self.equal,
            self.within_1_lsb,
            self.beyond_1_lsb_marginal,
            self.beyond_1_lsb_out_of_domain,
            self.beyond_1_lsb_input_shift,
            self.beyond_1_lsb_unexplained,
            self.coverage_differs.len(),
            self.material_differs.len(),
            self.judged,
            self.inexact,
            self.violations,
            self.max_error_lsb
        )
    }

    pub fn to_json(&self) -> serde_json::Value {
        let differs = |v: &[Differs]| {
            v.iter()
                .take(LISTED)
                .map(|d| json!({"x": d.x, "y": d.y, "cpu": d.cpu, "machine": d.machine}))
                .collect::<Vec<_>>()
        };
        json!({
            "width": self.width,
            "height": self.height,
            "covered_pixels": self.covered,
            "psnr_db": if self.psnr_db.is_finite() { json!(self.psnr_db) } else { json!(null) },
            "pixels": {
                "equal": self.equal,
                "within_1_lsb": self.within_1_lsb,
                "beyond_1_lsb_marginal": self.beyond_1_lsb_marginal,
                "beyond_1_lsb_out_of_domain": self.beyond_1_lsb_out_of_domain,
                "beyond_1_lsb_input_shift": self.beyond_1_lsb_input_shift,
                "beyond_1_lsb_unexplained": self.beyond_1_lsb_unexplained,
                "max_diff": self.max_diff,
            },
            "coverage_differs": self.coverage_differs.len(),
            "material_differs": self.material_differs.len(),
            "coverage_positions": differs(&self.coverage_differs),
            "material_positions": differs(&self.material_differs),
            "unexplained": self.unexplained.iter().map(|(x, y, d)| json!({"x": x, "y": y, "diff": d})).collect::<Vec<_>>(),
            "oracles": {
                "judged": self.judged,
                "inexact": self.inexact,
                "violations": self.violations,
                "marginal": self.marginal,
                "out_of_domain": self.out_of_domain,
                "max_error_lsb": self.max_error_lsb,
                "failing": self.failing.iter().map(|(x, y, p)| json!({"x": x, "y": y, "pass": p})).collect::<Vec<_>>(),
            },
            "gbuffer_differs": self.gbuffer_differs,
            "max_field_diff": self.max_field_diff,
            "passed": self.passed(),
        })
    }

    /// The text report: the summary, then each failure's positions.
    pub fn to_text(&self) -> String {
        let mut out = format!(
            "machine frame vs JIT frame ({}×{}, {} pixels covered)\n",
            self.width, self.height, self.covered
        );
        out.push_str(&format!(
            "  PSNR {:.2} dB, largest difference {} LSB\n",
            self.psnr_db, self.max_diff
        ));
        out.push_str(&format!(
            "  pixels: {} equal, {} within 1 LSB, beyond 1 LSB: {} marginal, {} out of domain, {} by the input shift, {} unexplained\n",
            self.equal,
            self.within_1_lsb,
            self.beyond_1_lsb_marginal,
            self.beyond_1_lsb_out_of_domain,
            self.beyond_1_lsb_input_shift,
            self.beyond_1_lsb_unexplained
        ));
        out.push_str(&format!(
            "  oracles on the machine's G-buffer: {} pixels judged; {} unequal to the exact evaluator, {} beyond the interpreter's bound (largest {:.3} LSB), {} marginal, {} out of domain\n",
            self.judged, self.inexact, self.violations, self.max_error_lsb, self.marginal, self.out_of_domain
        ));
        out.push_str(&format!(
            "  G-buffer: {} shaded pixels differ from the CPU reference's inputs (largest {} raw LSB)\n",
            self.gbuffer_differs, self.max_field_diff
        ));
        let name = |m: Option<u32>| m.map_or("background".to_string(), |m| format!("material {m}"));
        for (what, list) in [
            ("coverage differs", &self.coverage_differs),
            ("material differs", &self.material_differs),
        ] {
            for d in list.iter().take(LISTED) {
                out.push_str(&format!(
                    "  FAIL {what} at ({}, {}): CPU {}, machine {}\n",
                    d.x,
                    d.y,
                    name(d.cpu),
                    name(d.machine)
                ));
            }
            if list.len() > LISTED {
                out.push_str(&format!("  … and {} more\n", list.len() - LISTED));
            }
        }
        for (x, y, d) in &self.unexplained {
            out.push_str(&format!(
                "  FAIL pixel ({x}, {y}) is {d} LSB from the JIT's, neither marginal, out of domain nor within the input shift\n"
            ));
        }
        for (x, y, p) in &self.failing {
            out.push_str(&format!(
                "  FAIL pixel ({x}, {y}), pass {p}: an oracle failed\n"
            ));
        }
        out.push_str(if self.passed() {
            "passed\n"
        } else {
            "FAILED\n"
        });
        out
    }
}

/// Compares the machine frame with the JIT frame of the same scene.
pub fn compare_frames(jit: &Frame, machine: &MachineFrame) -> SceneReport {
    let m = &machine.frame;
    let (w, h) = (jit.width, jit.height);
    let n = w as usize * h as usize;
    let mut check_of: Vec<Option<&PixelCheck>> = vec![None; n];
    for c in &machine.checks {
        if let Some(slot) = check_of.get_mut(c.pixel) {
            *slot = Some(c);
        }
    }
    let mut r = SceneReport {
        width: w,
        height: h,
        covered: m.material.iter().filter(|&&x| x != NONE).count(),
        ..SceneReport::default()
    };
    let mut squared = 0f64;
    let at = |p: usize| ((p % w as usize) as u32, (p / w as usize) as u32);
    let some = |x: u32| (x != NONE).then_some(x);
    #[allow(clippy::needless_range_loop)] // p indexes four per-pixel arrays at once
    for p in 0..n.min(m.material.len()) {
        let (cpu, mach) = (jit.material[p], m.material[p]);
        if cpu != mach {
            let (x, y) = at(p);
            let d = Differs {
                x,
                y,
                cpu: some(cpu),
                machine: some(mach),
            };
            if (cpu == NONE) != (mach == NONE) {
                r.coverage_differs.push(d);
            } else {
                r.material_differs.push(d);
            }
        }
        let diff = (0..3)
            .map(|c| jit.rgb[p * 3 + c].abs_diff(m.rgb[p * 3 + c]))
            .max()
            .unwrap_or(0);
        for c in 0..3 {
            let d = f64::from(jit.rgb[p * 3 + c]) - f64::from(m.rgb[p * 3 + c]);
            squared += d * d;
        }
        r.max_diff = r.max_diff.max(diff);
        match diff {
            0 => r.equal += 1,
            1 => r.within_1_lsb += 1,
            _ => match check_of[p] {
                Some(c) if c.out_of_domain => r.beyond_1_lsb_out_of_domain += 1,
                Some(c) if c.marginal => r.beyond_1_lsb_marginal += 1,
                Some(c)
                    if c.input_shift_lsb >= 0.5 && f64::from(diff) <= c.input_shift_lsb + 2.0 =>
                {
                    r.beyond_1_lsb_input_shift += 1
                }
                _ => {
                    r.beyond_1_lsb_unexplained += 1;
                    if r.unexplained.len() < LISTED {
                        let (x, y) = at(p);
                        r.unexplained.push((x, y, diff));
                    }
                }
            },
        }
    }
    let mse = squared / (3 * n.max(1)) as f64;
    r.psnr_db = if mse == 0.0 {
        f64::INFINITY
    } else {
        10.0 * (255.0f64 * 255.0 / mse).log10()
    };
    for c in &machine.checks {
        r.judged += 1;
        r.inexact += usize::from(!c.exact);
        r.violations += usize::from(c.violates);
        r.marginal += usize::from(c.marginal);
        r.out_of_domain += usize::from(c.out_of_domain);
        r.max_error_lsb = r.max_error_lsb.max(c.error_lsb);
        r.gbuffer_differs += usize::from(c.fields_differing > 0);
        r.max_field_diff = r.max_field_diff.max(c.max_field_diff);
        if (!c.exact || c.violates) && r.failing.len() < LISTED {
            let (x, y) = at(c.pixel);
            r.failing.push((x, y, c.pass));
        }
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::FrameStats;

    fn frame(rgb: Vec<u8>) -> Frame {
        Frame {
            width: 3,
            height: 1,
            rgb,
            material: vec![0; 3],
            depth: vec![0; 3],
            stats: FrameStats::default(),
        }
    }

    fn check(pixel: usize, input_shift_lsb: f64) -> PixelCheck {
        PixelCheck {
            pixel,
            pass: 0,
            exact: true,
            marginal: false,
            out_of_domain: false,
            violates: false,
            error_lsb: 0.3,
            fields_differing: 1,
            max_field_diff: 1,
            input_shift_lsb,
        }
    }

    #[test]
    fn a_difference_within_the_oracles_input_shift_is_explained() {
        let jit = frame(vec![100; 9]);
        // Every pixel 3 LSB from the JIT's: the oracle moves by 1.5 LSB between the CPU's
        // inputs and the machine's at pixel 0 (3 ≤ 1.5 + 2), by 0.4 at pixel 1 (too little to
        // count), by 0.75 at pixel 2 (3 > 0.75 + 2).
        let machine = MachineFrame {
            frame: frame(vec![103; 9]),
            checks: vec![check(0, 1.5), check(1, 0.4), check(2, 0.75)],
        };
        let r = compare_frames(&jit, &machine);
        assert_eq!(r.beyond_1_lsb_input_shift, 1);
        assert_eq!(r.beyond_1_lsb_unexplained, 2);
        assert_eq!(r.unexplained, vec![(1, 0, 3), (2, 0, 3)]);
        assert!(!r.passed());
        assert_eq!(r.to_json()["pixels"]["beyond_1_lsb_input_shift"], 1);
    }
}
