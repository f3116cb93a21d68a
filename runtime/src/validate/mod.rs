//! Validation (docs/design.md "Validation", `ppsl validate`): one surface on the same inputs
//! through every oracle. Inputs are the range corners then N random pixels
//! ([`InputSampler`]), laid out region by region across the screen (each pixel's `screen` is
//! its pixel center there, so the machine, which knows `screen` from its position, sees what
//! the other oracles see). The JIT runs in f32 against the f64 interpreter within its own
//! rounding bound; the machine program runs on the simulator, must equal the exact
//! fixed-point evaluator bit for bit, and must meet the compiler's stated bound against the
//! interpreter ([`machine::MachineJudge`]). A surface the machine backend rejects is still
//! validated on the JIT; the report says why the machine was skipped.

pub mod diff;
pub mod machine;
pub mod picture;
pub mod scene;
pub mod scene_diff;

use ppsl_compiler::analysis::{Accuracy, RealInputs};
use ppsl_compiler::arch::Machine;
use ppsl_compiler::back::jit::{JitFunction, f32_error_bound};
use ppsl_compiler::back::pxpl::{MachineProgram, compile_machine_textured};
use ppsl_compiler::diag::Diagnostics;
use ppsl_compiler::interp::{InputSampler, Interpreter, PixelSample, Rng, TextureTable};
use ppsl_compiler::ir::binding::Binding;
use ppsl_compiler::ir::{ParamKind, Surface, View};
use serde_json::json;

use self::machine::{MachineJudge, PixelVerdict};
use crate::machine::Simulator;
use crate::machine::pass::shade_region;

/// How many random pixels, from which seed, and which range corners come first.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Options {
    pub random: usize,
    pub seed: u64,
    pub corners: Corners,
}

/// The range corners validation puts before its random pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Corners {
    /// Every combination of the varyings' extremes ([`InputSampler::corners`], at most
    /// [`ppsl_compiler::interp::random::MAX_CORNERS`]): what `ppsl validate` draws.
    #[default]
    All,
    /// Each varying at each extreme with the others random
    /// ([`InputSampler::corners_one_at_a_time`]): linear in the varyings, for campaigns that
    /// validate many programs on few pixels each.
    OneAtATime,
}

impl Default for Options {
    /// One region's worth (16,384) from seed 1, after every corner.
    fn default() -> Self {
        Options {
            random: 16_384,
            seed: 1,
            corners: Corners::All,
        }
    }
}

/// One output channel's figures on the machine.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputReport {
    pub name: String,
    pub max_error_lsb: f64,
    pub bound_lsb: f64,
    /// Judged (neither marginal-failing nor out-of-domain) pixels over the bound.
    pub violations: usize,
    pub marginal: usize,
    pub out_of_domain: usize,
    /// Against the full code range; infinite when every code was exact.
    pub psnr_db: f64,
}

impl OutputReport {
    /// [`bound_over_observed`] of this output.
    pub fn bound_over_observed(&self) -> Option<f64> {
        bound_over_observed(self.bound_lsb, self.max_error_lsb)
    }
}

/// A stated bound over the largest error observed: how much width the bound pays for that
/// no pixel needed (`None` when no pixel erred).
pub fn bound_over_observed(bound: f64, observed: f64) -> Option<f64> {
    (observed > 0.0).then(|| bound / observed)
}

/// The pixel that failed worst, so that a failure shows the input that breaks the shader.
#[derive(Debug, Clone, PartialEq)]
pub struct WorstPixel {
    /// `jit` or `machine`.
    pub oracle: &'static str,
    /// Its place in the input order (corners first).
    pub index: usize,
    /// Its inputs as text: each varying, then `screen`.
    pub inputs: String,
    /// Its error and the bound it broke (absolute for the JIT, in LSBs for the machine; a
    /// machine pixel that differs from the exact evaluator but is within the bound shows
    /// its error against that bound).
    pub error: f64,
    pub bound: f64,
}

/// Why the machine oracle did not run.
#[derive(Debug, Clone)]
pub struct Skipped {
    /// The diagnostics of the machine compile (or a message), for the caller to render.
    pub diagnostics: Diagnostics,
    pub reason: String,
}

/// Everything validation found.
#[derive(Debug, Clone)]
pub struct Report {
    pub surface: String,
    pub pixels: usize,
    pub passed: bool,
    /// Pixels where the simulator's codes differ from the exact evaluator's.
    pub exact_mismatches: usize,
    /// The largest `|jit − interpreter|` over bounded pixels, any component.
    pub jit_max_abs_error: f64,
    /// Bounded pixels where the JIT exceeded its f32 bound.
    pub jit_violations: usize,
    /// Pixels the f32 bound does not cover (a decision within rounding error).
    pub jit_marginal: usize,
    /// The machine program's clocks per region, when it ran.
    pub clocks: Option<u64>,
    pub outputs: Vec<OutputReport>,
    pub machine_skipped: Option<Skipped>,
    /// The worst failing pixel, when some pixel failed.
    pub worst: Option<WorstPixel>,
    /// Per pixel (in input order) the machine's verdict, when it ran.
    pub verdicts: Vec<PixelVerdict>,
    /// Per channel, the stated bound in LSBs (for the difference image).
    pub bounds: Vec<f64>,
    /// The region's width and height (for the difference image).
    pub region: (u32, u32),
    /// Per output channel, the machine's stored codes for every pixel in input order, when
    /// it ran (for the difference picture's machine image).
    pub machine_codes: Vec<Vec<u32>>,
    /// Bits per stored output channel.
    pub output_bits: u8,
    /// Per output channel, the JIT's value for every pixel in input order, when it ran.
    pub jit_outputs: Vec<Vec<f32>>,
}

/// The stages of a validation, for a progress bar.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// The JIT against the interpreter, pixel by pixel.
    Jit,
    /// The machine program on the simulator, region by region.
    Machine,
    /// The machine's codes against the exact evaluator and the interpreter.
    Judge,
}

impl Stage {
    /// Every stage in the order validation runs them.
    pub const ALL: [Stage; 3] = [Stage::Jit, Stage::Machine, Stage::Judge];

    pub fn name(self) -> &'static str {
        match self {
            Stage::Jit => "JIT vs interpreter",
            Stage::Machine => "simulator",
            Stage::Judge => "machine vs exact evaluator and interpreter",
        }
    }
}

/// Told `(stage, pixels done, pixels in the stage)` as validation proceeds (every
/// [`PROGRESS_STEP`] pixels or region).
pub type Progress<'a> = &'a dyn Fn(Stage, usize, usize);

/// How many pixels pass between progress reports.
pub const PROGRESS_STEP: usize = 1024;

impl Report {
    /// `ppsl validate`'s exit status: 0 passed, 3 a violation or mismatch.
    pub fn exit_code(&self) -> u8 {
        if self.passed { 0 } else { 3 }
    }

    /// docs/cli.md's JSON (plus `surface`, `clocks`, the JIT's counts and `machine_skipped`).
    pub fn to_json(&self) -> serde_json::Value {
        let outputs: Vec<_> = self
            .outputs
            .iter()
            .map(|o| {
                json!({
                    "name": o.name, "max_error_lsb": o.max_error_lsb, "bound_lsb": o.bound_lsb,
                    "violations": o.violations, "marginal": o.marginal,
                    "out_of_domain": o.out_of_domain,
                    "bound_over_observed": o.bound_over_observed(),
                    "psnr_db": if o.psnr_db.is_finite() { json!(o.psnr_db) } else { json!(null) },
                })
            })
            .collect();
        json!({
            "surface": self.surface,
            "pixels": self.pixels,
            "passed": self.passed,
            "exact_mismatches": self.exact_mismatches,
            "jit_max_abs_error": self.jit_max_abs_error,
            "jit_violations": self.jit_violations,
            "jit_marginal": self.jit_marginal,
            "clocks": self.clocks,
            "machine_skipped": self.machine_skipped.as_ref().map(|s| s.reason.clone()),
            "machine": if self.machine_skipped.is_some() { "refused" } else { "ran" },
            "code": self.machine_skipped.as_ref().and_then(|s| s.diagnostics.iter().next()).map(|d| d.code.as_str()),
            "worst": self.worst.as_ref().map(|w| json!({
                "oracle": w.oracle, "index": w.index, "inputs": w.inputs,
                "error": w.error, "bound": w.bound,
            })),
            "outputs": outputs,
        })
    }

    /// A readable summary.
    pub fn to_text(&self) -> String {
        use std::fmt::Write as _;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "validate `{}`: {} pixels (range corners + random)",
            self.surface, self.pixels
        );
        let _ = writeln!(
            s,
            "  jit (f32) vs interpreter (f64): max |error| {:.3e}, {} over the f32 bound, {} marginal",
            self.jit_max_abs_error, self.jit_violations, self.jit_marginal
        );
        match &self.machine_skipped {
            Some(skip) => {
                let _ = writeln!(s, "  machine: skipped ({})", skip.reason);
            }
            None => {
                let _ = writeln!(
                    s,
                    "  machine: {} clocks per region; simulator vs exact evaluator: {} mismatching pixels",
                    self.clocks.unwrap_or(0),
                    self.exact_mismatches
                );
                let _ = writeln!(
                    s,
                    "  {:<12} {:>9} {:>9} {:>9} {:>10} {:>8} {:>13} {:>9}",
                    "output",
                    "max LSB",
                    "bound",
                    "bound/max",
                    "violations",
                    "marginal",
                    "out of domain",
                    "PSNR dB"
                );
                for o in &self.outputs {
                    let psnr = if o.psnr_db.is_finite() {
                        format!("{:.1}", o.psnr_db)
                    } else {
                        "inf".to_string()
                    };
                    let ratio = o
                        .bound_over_observed()
                        .map_or("-".to_string(), |r| format!("{r:.2}"));
                    let _ = writeln!(
                        s,
                        "  {:<12} {:>9.3} {:>9.3} {ratio:>9} {:>10} {:>8} {:>13} {:>9}",
                        o.name,
                        o.max_error_lsb,
                        o.bound_lsb,
                        o.violations,
                        o.marginal,
                        o.out_of_domain,
                        psnr
                    );
                }
            }
        }
        if let Some(w) = &self.worst {
            let _ = writeln!(
                s,
                "  worst pixel ({}, #{}): error {:.3e} against the bound {:.3e} at {}",
                w.oracle, w.index, w.error, w.bound, w.inputs
            );
        }
        let verdict = match (self.passed, &self.machine_skipped) {
            (true, None) => "passed",
            (true, Some(_)) => "passed on the JIT only (the machine refused the surface)",
            (false, _) => "FAILED",
        };
        let _ = writeln!(s, "{verdict}");
        s
    }
}

/// The validation inputs: corners, then `options.random` random pixels, with `screen` set to
/// the pixel center each takes in the region-by-region layout.
pub fn samples(
    surface: &Surface,
    view: View,
    machine: &Machine,
    options: Options,
) -> Vec<PixelSample> {
    let sampler = InputSampler::new(surface, view);
    let mut all = match options.corners {
        Corners::All => sampler.corners(),
        // Another stream than the random pixels', so that the corners' other inputs differ.
        Corners::OneAtATime => sampler.corners_one_at_a_time(&mut Rng::new(!options.seed)),
    };
    all.extend(sampler.random_many(options.seed, options.random));
    for (i, px) in all.iter_mut().enumerate() {
        px.screen = screen_of(i, view, machine);
    }
    all
}

/// Region `k` of the layout (pixels `k·n ..`): its origin, regions tiled over the screen
/// row by row (wrapping around when there are more than fit).
pub fn region_origin(k: usize, view: View, machine: &Machine) -> (i64, i64) {
    let (w, h) = (machine.array_width.max(1), machine.array_height.max(1));
    let cols = (view.width / w).max(1) as usize;
    let rows = (view.height / h).max(1) as usize;
    let k = k % (cols * rows);
    (
        (k % cols) as i64 * i64::from(w),
        (k / cols) as i64 * i64::from(h),
    )
}

fn screen_of(i: usize, view: View, machine: &Machine) -> [f64; 2] {
    let n = machine.pixels().max(1);
    let (ox, oy) = region_origin(i / n, view, machine);
    let p = i % n;
    let w = machine.array_width.max(1) as usize;
    [
        (ox + (p % w) as i64) as f64 + 0.5,
        (oy + (p / w) as i64) as f64 + 0.5,
    ]
}

/// Validates `surface` at `binding` (its textures from `textures`, by the binding's ids) on
/// `machine` at `target`.
pub fn validate(
    surface: &Surface,
    binding: &Binding,
    textures: &TextureTable,
    machine: &Machine,
    target: Accuracy,
    options: Options,
) -> Report {
    validate_with(
        surface,
        binding,
        textures,
        machine,
        target,
        options,
        &|_, _, _| {},
    )
}

/// [`validate`], telling `progress` how far it is.
pub fn validate_with(
    surface: &Surface,
    binding: &Binding,
    textures: &TextureTable,
    machine: &Machine,
    target: Accuracy,
    options: Options,
    progress: Progress,
) -> Report {
    let view = View::default();
    let samples = samples(surface, view, machine, options);
    validate_samples(
        surface, binding, textures, machine, target, &samples, progress,
    )
}

/// Validates `surface` on the given `samples` (their `screen` already at their place in the
/// region-by-region layout, as [`samples`] sets it): what [`validate`] does after drawing its
/// inputs, and what the difference picture runs on the pixels it lays out itself.
pub fn validate_samples(
    surface: &Surface,
    binding: &Binding,
    textures: &TextureTable,
    machine: &Machine,
    target: Accuracy,
    samples: &[PixelSample],
    progress: Progress,
) -> Report {
    let view = View::default();
    let mut report = Report {
        surface: surface.name.clone(),
        pixels: samples.len(),
        passed: true,
        exact_mismatches: 0,
        jit_max_abs_error: 0.0,
        jit_violations: 0,
        jit_marginal: 0,
        clocks: None,
        outputs: Vec::new(),
        machine_skipped: None,
        worst: None,
        verdicts: Vec::new(),
        bounds: Vec::new(),
        region: (machine.array_width, machine.array_height),
        machine_codes: Vec::new(),
        output_bits: target.output_bits,
        jit_outputs: Vec::new(),
    };
    check_jit(
        surface,
        binding,
        textures,
        samples,
        view,
        &mut report,
        progress,
    );
    match compile_machine_textured(surface, binding, textures, machine, &view, target) {
        Ok(mp) => match machine_codes_with(&mp, machine, samples, view, progress) {
            Ok((pixels, codes, clocks)) => {
                report.clocks = Some(clocks);
                report.output_bits = mp.plan.target.output_bits;
                judge_machine_with(&mp, &pixels, &codes, &mut report, progress);
                report.machine_codes = codes;
            }
            Err(e) => {
                report.machine_skipped = Some(Skipped {
                    diagnostics: Diagnostics::default(),
                    reason: e.to_string(),
                })
            }
        },
        Err(diagnostics) => {
            let reason = diagnostics
                .iter()
                .next()
                .map(|d| format!("{}: {}", d.code.as_str(), d.message))
                .unwrap_or_else(|| "the machine backend rejected the surface".into());
            report.machine_skipped = Some(Skipped {
                diagnostics,
                reason,
            });
        }
    }
    report.passed = report.jit_violations == 0
        && report.exact_mismatches == 0
        && report.outputs.iter().all(|o| o.violations == 0);
    if report.worst.is_none() {
        report.worst = worst_machine_pixel(&report);
    }
    if let Some(w) = &mut report.worst {
        w.inputs = inputs_text(surface, &samples[w.index]);
    }
    report
}

/// The machine pixel furthest over its bound (or, failing none, the first that differs from
/// the exact evaluator).
fn worst_machine_pixel(report: &Report) -> Option<WorstPixel> {
    // Ranked by (over the bound, how far over); a pixel only unequal to the exact evaluator
    // ranks below every violation.
    let mut worst: Option<(bool, f64, WorstPixel)> = None;
    for (index, v) in report.verdicts.iter().enumerate() {
        for (&e, &b) in v.error_lsb.iter().zip(&report.bounds) {
            let over = e > b + 1e-9;
            if !over && v.exact {
                continue;
            }
            let key = (over, e - b);
            if worst.as_ref().is_none_or(|(o, d, _)| key > (*o, *d)) {
                let pixel = WorstPixel {
                    oracle: "machine",
                    index,
                    inputs: String::new(),
                    error: e,
                    bound: b,
                };
                worst = Some((over, e - b, pixel));
            }
        }
    }
    worst.map(|(_, _, w)| w)
}

/// A pixel's inputs as `name = value` text: each varying parameter, then `screen`.
pub fn inputs_text(surface: &Surface, px: &PixelSample) -> String {
    let mut parts = Vec::new();
    let mut at = 0;
    for p in surface
        .params
        .iter()
        .filter(|p| p.kind == ParamKind::Varying)
    {
        let n = p.ty.components();
        let values: Vec<String> = px
            .varyings
            .get(at..at + n)
            .unwrap_or_default()
            .iter()
            .map(|v| format!("{v}"))
            .collect();
        at += n;
        parts.push(if n == 1 {
            format!("{} = {}", p.name, values.join(""))
        } else {
            format!("{} = ({})", p.name, values.join(", "))
        });
    }
    parts.push(format!("screen = ({}, {})", px.screen[0], px.screen[1]));
    parts.join(", ")
}

/// What [`machine_codes`] gives: the machine's inputs by parameter, the stored codes
/// (outer: channel; inner: pixel in input order) and the clocks of one region.
pub type MachineRun = (Vec<RealInputs>, Vec<Vec<u32>>, u64);

/// The machine's view of the samples (parameters by id) and its codes for all of them, run
/// region by region on one simulator. `Err` says why the machine could not run them.
pub fn machine_codes(
    mp: &MachineProgram,
    machine: &Machine,
    samples: &[PixelSample],
    view: View,
) -> Result<MachineRun, crate::Error> {
    machine_codes_with(mp, machine, samples, view, &|_, _, _| {})
}

/// [`machine_codes`], telling `progress` after each region.
pub fn machine_codes_with(
    mp: &MachineProgram,
    machine: &Machine,
    samples: &[PixelSample],
    view: View,
    progress: Progress,
) -> Result<MachineRun, crate::Error> {
    let plan = &mp.plan;
    // The samples were drawn for the surface before its perspective varyings were expanded.
    let pixels: Vec<RealInputs> = samples
        .iter()
        .map(|s| RealInputs {
            params: mp.perspective.params_of(&plan.surface, s),
            screen: s.screen,
            depth: s.depth,
            samples: Vec::new(),
        })
        .collect();
    let judge = MachineJudge::new(mp).ok_or(crate::Error::Unbound)?;
    let n = machine.pixels().max(1);
    let mut sim = Simulator::new(machine);
    let mut codes = vec![Vec::with_capacity(pixels.len()); mp.outputs.len()];
    let mut clocks = 0;
    for (k, chunk) in pixels.chunks(n).enumerate() {
        let (ox, oy) = region_origin(k, view, machine);
        sim.set_origin(ox, oy);
        let raws = judge.quantize(chunk);
        let (region, c) = shade_region(&mut sim, mp, &raws)?;
        clocks = c;
        for (all, part) in codes.iter_mut().zip(region) {
            all.extend_from_slice(&part[..chunk.len()]);
        }
        progress(
            Stage::Machine,
            (k * n + chunk.len()).min(pixels.len()),
            pixels.len(),
        );
    }
    Ok((pixels, codes, clocks))
}

/// Judges the machine's `codes` for `pixels` and fills the report's machine figures.
pub fn judge_machine(
    mp: &MachineProgram,
    pixels: &[RealInputs],
    codes: &[Vec<u32>],
    report: &mut Report,
) {
    judge_machine_with(mp, pixels, codes, report, &|_, _, _| {})
}

/// [`judge_machine`], telling `progress` every [`PROGRESS_STEP`] pixels.
pub fn judge_machine_with(
    mp: &MachineProgram,
    pixels: &[RealInputs],
    codes: &[Vec<u32>],
    report: &mut Report,
    progress: Progress,
) {
    let Some(judge) = MachineJudge::new(mp) else {
        return;
    };
    let plan = judge.plan();
    let raws = judge.quantize(pixels);
    let bits = u32::from(plan.target.output_bits);
    let peak = f64::from((1u32 << bits) - 1);
    let mut outputs: Vec<OutputReport> = mp
        .outputs
        .iter()
        .enumerate()
        .map(|(c, o)| OutputReport {
            name: o.name.clone(),
            max_error_lsb: 0.0,
            bound_lsb: plan.output.lsb.get(c).copied().unwrap_or(0.0),
            violations: 0,
            marginal: 0,
            out_of_domain: 0,
            psnr_db: f64::INFINITY,
        })
        .collect();
    let mut squares = vec![0.0; outputs.len()];
    let mut judged = 0usize;
    report.verdicts.clear();
    report.exact_mismatches = 0;
    for (p, (px, raw)) in pixels.iter().zip(&raws).enumerate() {
        if p % PROGRESS_STEP == 0 {
            progress(Stage::Judge, p, pixels.len());
        }
        let v = judge.judge(px, raw, codes, p);
        if !v.exact {
            report.exact_mismatches += 1;
        }
        if !v.error_lsb.is_empty() {
            judged += 1;
        }
        for (c, o) in outputs.iter_mut().enumerate() {
            if v.out_of_domain {
                o.out_of_domain += 1;
                continue;
            }
            if v.marginal {
                o.marginal += 1;
            }
            let e = v.error_lsb.get(c).copied().unwrap_or(0.0);
            o.max_error_lsb = o.max_error_lsb.max(e);
            squares[c] += e * e;
            if e > o.bound_lsb + 1e-9 {
                o.violations += 1;
            }
        }
        report.verdicts.push(v);
    }
    for (o, sq) in outputs.iter_mut().zip(&squares) {
        if judged > 0 && *sq > 0.0 {
            o.psnr_db = 10.0 * (peak * peak / (sq / judged as f64)).log10();
        }
    }
    report.bounds = outputs.iter().map(|o| o.bound_lsb).collect();
    report.outputs = outputs;
    report.passed = report.jit_violations == 0
        && report.exact_mismatches == 0
        && report.outputs.iter().all(|o| o.violations == 0);
}

/// The JIT against the interpreter on the samples rounded to f32 (as its planes hold them),
/// within its f32 bound (twice the first-order bound, as the JIT's tests allow).
fn check_jit(
    surface: &Surface,
    binding: &Binding,
    textures: &TextureTable,
    samples: &[PixelSample],
    view: View,
    report: &mut Report,
    progress: Progress,
) {
    let Ok(f) = JitFunction::compile(surface) else {
        report.jit_violations = samples.len();
        return;
    };
    let Ok(uniforms) = f.uniforms(binding) else {
        report.jit_violations = samples.len();
        return;
    };
    let rounded: Vec<PixelSample> = samples.iter().map(PixelSample::rounded_to_f32).collect();
    let planes = f
        .layout()
        .planes(surface, rounded.iter().map(|px| px.inputs(view)));
    let inputs: Vec<&[f32]> = planes.iter().map(Vec::as_slice).collect();
    let mut outs = vec![vec![f32::NAN; rounded.len()]; f.layout().outputs];
    let mut out_refs: Vec<&mut [f32]> = outs.iter_mut().map(Vec::as_mut_slice).collect();
    if f.run(&uniforms, &inputs, &mut out_refs, textures).is_err() {
        report.jit_violations = samples.len();
        return;
    }
    let interp = Interpreter::new(surface);
    for (i, px) in rounded.iter().enumerate() {
        if i % PROGRESS_STEP == 0 {
            progress(Stage::Jit, i, rounded.len());
        }
        let trace = interp.trace(binding, &px.inputs(view), textures);
        let bound = f32_error_bound(surface, &trace);
        if bound.marginal || bound.output.iter().any(|b| !b.is_finite()) {
            report.jit_marginal += 1;
            continue;
        }
        for (c, (&want, &b)) in trace.output().iter().zip(&bound.output).enumerate() {
            let got = f64::from(outs[c][i]);
            // Equal values (infinities of one sign included) and NaN for NaN agree: their
            // difference is no error, though `inf − inf` is NaN.
            if got == want || (want.is_nan() && got.is_nan()) {
                continue;
            }
            let err = (got - want).abs();
            let allowed = 2.0 * b + 2f64.powi(-100);
            if err.is_nan() || err > allowed {
                report.jit_violations += 1;
                let excess = if err.is_nan() {
                    f64::INFINITY
                } else {
                    err - allowed
                };
                let worse = report
                    .worst
                    .as_ref()
                    .is_none_or(|w| excess > w.error - w.bound || w.error.is_nan());
                if worse {
                    report.worst = Some(WorstPixel {
                        oracle: "jit",
                        index: i,
                        inputs: String::new(),
                        error: err,
                        bound: allowed,
                    });
                }
            }
            if err.is_finite() {
                report.jit_max_abs_error = report.jit_max_abs_error.max(err);
            }
        }
    }
    report.jit_outputs = outs;
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::RefCell;

    #[test]
    fn progress_runs_through_every_stage_to_its_end() {
        let c = ppsl_compiler::driver::compile_source(
            "t.ppsl",
            "surface s(varying q: float in [0, 1]) -> float {\n return q * 0.5;\n}",
        );
        let surface = c.module.expect("compiles").surfaces.remove(0);
        let binding = Binding::new(&surface, &[]).expect("defaults");
        let machine = Machine {
            array_width: 16,
            array_height: 16,
            ..Machine::default()
        };
        let options = Options {
            random: 3000,
            ..Options::default()
        };
        let seen = RefCell::new(Vec::new());
        let report = validate_with(
            &surface,
            &binding,
            &TextureTable::default(),
            &machine,
            Accuracy::default(),
            options,
            &|stage, done, total| seen.borrow_mut().push((stage, done, total)),
        );
        let seen = seen.into_inner();
        let n = report.pixels;
        // The JIT and the judge report every PROGRESS_STEP pixels from 0; the simulator after
        // each of its 12 regions of 256 (3,004 pixels), the last at the end.
        let jit: Vec<usize> = seen
            .iter()
            .filter(|s| s.0 == Stage::Jit)
            .map(|s| s.1)
            .collect();
        assert_eq!(jit, vec![0, 1024, 2048]);
        let sim: Vec<usize> = seen
            .iter()
            .filter(|s| s.0 == Stage::Machine)
            .map(|s| s.1)
            .collect();
        assert_eq!(sim.len(), n.div_ceil(256));
        assert_eq!(sim.last(), Some(&n));
        assert!(sim.windows(2).all(|w| w[0] < w[1]));
        assert!(seen.iter().all(|s| s.2 == n && s.1 <= n));
        let order: Vec<Stage> = seen.iter().map(|s| s.0).collect();
        assert!(order.is_sorted_by_key(|s| Stage::ALL.iter().position(|a| a == s)));
        // The report keeps every pixel's codes and JIT value for the picture.
        assert_eq!(report.machine_codes.len(), 1);
        assert_eq!(report.machine_codes[0].len(), n);
        assert_eq!(report.jit_outputs[0].len(), n);
    }
}
