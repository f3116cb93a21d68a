//! Range and precision analysis of a specialized surface (uniforms bound to literals): per
//! value an interval range with unit/length facts ([`range`]), a fixed-point [`Format`]
//! ([`format`]) and an absolute error bound ([`precision`]); the exact fixed-point semantics
//! the microcode lowering must match bit for bit ([`fixed`]); and what validation needs —
//! the output's bound in LSBs, the operand-difference bound of every discontinuity (for
//! marginal pixels) and the accuracy limits of ill-conditioned built-ins (for out-of-domain
//! pixels). Entry point: [`analyze`].
//!
//! Accuracy limits (see [`range::DomainLimits`]): where a vector's range does not bound its
//! length away from 0, `normalize` is held to the output's bound only for lengths of at least
//! 2^-2 (interpolated unit normals rarely get shorter than about half), and `inversesqrt` for
//! operands of at least 2^-12; a declared `length in [a, b]` sets the limit instead. Shorter
//! inputs draw W0800 and are counted out of domain by validation.

pub mod fixed;
pub mod format;
pub mod op_error;
pub mod precision;
pub mod qee;
pub mod range;
pub mod round;
pub mod sample;
pub mod sample_error;

#[cfg(test)]
mod tests;

pub use fixed::{Internal, RawInputs, RealInputs, eval_pixel, output_code, quantize_inputs};
pub use format::Format;
pub use precision::Accuracy;
pub use range::{DomainLimits, Fact, RangeInfo};

use std::fmt::Write as _;

use crate::diag::{Code, Diagnostic, Diagnostics};
use crate::ir::validate::validate;
use crate::ir::{BinaryOp, Builtin, Expr, Handle, Surface, Type, UnaryOp, Value, View};

/// A discontinuity whose outcome can differ between the machine and the oracle when the
/// oracle's operand difference is within `error` (the pixel is then *marginal*).
#[derive(Debug, Clone, PartialEq)]
pub struct ComparisonCheck {
    /// The comparison, `step`, `floor`, `fract` or `smoothstep` (with coinciding edges).
    pub value: Handle<Value>,
    pub kind: CheckKind,
    /// Bound of the machine's error in the operand difference.
    pub error: f64,
}

/// What difference a [`ComparisonCheck`] looks at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CheckKind {
    /// `lhs − rhs` (comparisons; `step(edge, x)` and a degenerate `smoothstep` as
    /// `x − edge`), per component.
    Difference {
        lhs: Handle<Value>,
        rhs: Handle<Value>,
    },
    /// The distance of `x` to the nearest integer (`floor`, `fract`), per component.
    Integer { x: Handle<Value> },
}

/// An ill-conditioned built-in's accuracy limit: pixels whose oracle operand is below
/// `threshold` are *out of domain*.
#[derive(Debug, Clone, PartialEq)]
pub struct DomainCheck {
    pub value: Handle<Value>,
    pub operand: Handle<Value>,
    /// `Length`: `|operand| < threshold` (normalize); `Scalar`: some component `< threshold`
    /// (inversesqrt).
    pub kind: DomainKind,
    pub threshold: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DomainKind {
    Length,
    Scalar,
}

/// The output's stated bound.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputBound {
    /// Bits per stored channel.
    pub bits: u8,
    /// Absolute computational error bound of the output value (before the 8-bit rounding).
    pub error: f64,
    /// Per component: `0.5 + (2^bits − 1)·error`, in output LSBs.
    pub lsb: Vec<f64>,
}

/// Everything the backends and validation need from the analysis of one surface.
#[derive(Debug, Clone)]
pub struct Plan {
    pub surface: Surface,
    pub view: View,
    pub target: Accuracy,
    /// Per value (by handle index): the exact range on in-domain pixels.
    pub ranges: Vec<RangeInfo>,
    /// Per value: bounds of the machine's value (what the format holds).
    pub machine_bounds: Vec<RangeInfo>,
    /// Per value: the accuracy limit of `normalize` (a length) or `inversesqrt`.
    pub limits: Vec<Option<f64>>,
    pub formats: Vec<Format>,
    /// Per value: constants of the exact semantics of its op.
    pub internals: Vec<Internal>,
    /// Per value: the widest internal register its op needs, in bits (0 for simple ops).
    pub internal_bits: Vec<u32>,
    /// Per value: absolute error bound against the oracle (max over components), on
    /// in-domain pixels that are not marginal.
    pub errors: Vec<f64>,
    /// Per value: where its components start in [`eval_pixel`]'s flat result.
    pub slots: Vec<usize>,
    pub slot_count: usize,
    pub output: OutputBound,
    pub comparisons: Vec<ComparisonCheck>,
    pub domain_checks: Vec<DomainCheck>,
    pub warnings: Diagnostics,
    /// Op-rule evaluations of the fraction-bit search that chose the formats, its share of
    /// step (1) counted in full ([`precision::counted`]): the search's work, deterministic.
    pub search_evaluations: u64,
}

/// Analyzes a specialized surface: ranges, formats, error bounds. Errors: E1300 (IR that
/// breaks an invariant, [`validate`]), E0800 (a range that cannot be bounded), E0801 (a
/// target that cannot be met, naming the value that prevents it). Warnings (W0800) are in the plan.
pub fn analyze(surface: &Surface, view: &View, target: Accuracy) -> Result<Plan, Diagnostics> {
    analyze_with(surface, view, target, &[], &[])
}

/// The textures bound to a surface's texture parameters, by parameter index: a `sample` of a
/// bound texture gets its exact semantics ([`sample`]) and bound; one without stays an input
/// of the exact evaluator (the interpreter's value, quantized).
pub type BoundTextureParams = [Option<std::sync::Arc<crate::interp::MipTexture>>];

/// [`analyze`] with range [`Fact`]s that the rewrites before analysis prove (the perspective
/// expansion's texture coordinates and derivatives) and the bound textures.
pub fn analyze_with(
    surface: &Surface,
    view: &View,
    target: Accuracy,
    facts: &[Fact],
    textures: &BoundTextureParams,
) -> Result<Plan, Diagnostics> {
    validate(surface).map_err(Diagnostic::from)?;
    let ranges = range::analyze_ranges_with(surface, view, &target.domain, facts)?;
    let mut ctx = op_error::Ctx::new(surface, &ranges, *view);
    ctx.textures = sample_error::bind_textures(textures, target.budget());
    let starts = Starts::new(surface, &ranges, &target, &ctx);
    plan_for(
        surface,
        view,
        target,
        &ranges,
        &ctx,
        &starts,
        SEARCH_STEPS[0],
    )
}

/// The first lowering steps of the fraction-bit search ([`precision::choose`]) that
/// [`analyze_variants`] tries: the greedy search is a heuristic, and which coarse step lands
/// on the cheapest program differs from shader to shader (4 bits for most).
pub const SEARCH_STEPS: [u8; 3] = [4, 8, 2];

/// Plans for the same surface from searches that start with each of [`SEARCH_STEPS`]
/// (distinct ones only; the first is [`analyze_with`]'s): every one meets the target and
/// states its bounds; a backend can keep the one whose program is cheapest. Errors as
/// [`analyze`]'s (those of the first search).
pub fn analyze_variants(
    surface: &Surface,
    view: &View,
    target: Accuracy,
    facts: &[Fact],
    textures: &BoundTextureParams,
) -> Result<Vec<Plan>, Diagnostics> {
    validate(surface).map_err(Diagnostic::from)?;
    let ranges = range::analyze_ranges_with(surface, view, &target.domain, facts)?;
    let mut ctx = op_error::Ctx::new(surface, &ranges, *view);
    ctx.textures = sample_error::bind_textures(textures, target.budget());
    // The searches are independent and each is most of the analysis' time: one thread each
    // (2 cores here), the results taken in `SEARCH_STEPS` order so the plans do not depend on
    // which finishes first.
    let ctx = &ctx;
    let ranges = &ranges;
    let starts = &Starts::new(surface, ranges, &target, ctx);
    let mut results = std::thread::scope(|s| {
        let handles: Vec<_> = SEARCH_STEPS
            .iter()
            .map(|&step| {
                s.spawn(move || plan_for(surface, view, target, ranges, ctx, starts, step))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
            .collect::<Vec<_>>()
            .into_iter()
    });
    let mut plans: Vec<Plan> = vec![results.next().expect("one search per step")?];
    for p in results.flatten() {
        if !plans.iter().any(|q| q.formats == p.formats) {
            plans.push(p);
        }
    }
    Ok(plans)
}

/// Step (1) of the fraction-bit search ([`precision::common_start`]) under both error models
/// (with the exact roundings of [`op_error::exact_fracs`] and, when that knows any, without
/// them: [`cheaper_without_grains`]): it does not depend on the first step of the greedy, so
/// the searches of [`SEARCH_STEPS`] share it. Without-grains is computed only when the first
/// meets the target (no search runs it otherwise).
struct Starts<'a> {
    grains: precision::Choice,
    plain: Option<(op_error::Ctx<'a>, precision::Choice)>,
    /// The op-rule evaluations of both.
    evaluations: u64,
}

impl<'a> Starts<'a> {
    fn new(
        surface: &'a Surface,
        ranges: &'a range::Ranges,
        target: &Accuracy,
        ctx: &op_error::Ctx,
    ) -> Self {
        let (grains, mut evaluations) = precision::counted(|| precision::common_start(ctx, target));
        let plain = match grains {
            precision::Choice::Met(_) if ctx.grains.iter().any(Option::is_some) => {
                let plain = op_error::Ctx {
                    surface,
                    ranges,
                    view: ctx.view,
                    grains: vec![None; surface.values.len()],
                    textures: ctx.textures.clone(),
                };
                let (start, n) = precision::counted(|| precision::common_start(&plain, target));
                evaluations += n;
                Some((plain, start))
            }
            _ => None,
        };
        Starts {
            grains,
            plain,
            evaluations,
        }
    }
}

/// Formats and bounds after the ranges: the search starting with `first_step`.
fn plan_for(
    surface: &Surface,
    view: &View,
    target: Accuracy,
    ranges: &range::Ranges,
    ctx: &op_error::Ctx,
    starts: &Starts,
    first_step: u8,
) -> Result<Plan, Diagnostics> {
    let widths_of = |fracs: &[u8], fw: &precision::Forward| -> Vec<u32> {
        precision::formats(ctx, fracs, fw)
            .0
            .iter()
            .map(|f| f.width())
            .collect()
    };
    let mut evaluations = starts.evaluations;
    let fracs = match &starts.grains {
        precision::Choice::Met(start) => {
            let (fracs, n) = precision::counted(|| {
                precision::lower_greedily(ctx, &target, &widths_of, start.clone(), first_step)
            });
            evaluations += n;
            fracs
        }
        &precision::Choice::Unreachable { culprit, error } => {
            let lsb = 0.5 + target.max_code() * error;
            let most =
                match precision::leaf_width_limit(&surface.values[culprit].expr, &target, view) {
                    Some(bits) => format!("all the {bits} bits its input word holds"),
                    None => format!("{} fraction bits", precision::MAX_FRAC),
                };
            let d = Diagnostic::new(
                Code::PrecisionUnreachable,
                surface.values.span(culprit),
                format!(
                    "the output cannot be computed within {} LSB of its {}-bit result: {} loses too much precision even with {most}",
                    target.max_error_lsb,
                    target.output_bits,
                    value_name(surface, culprit),
                ),
            )
            .with_label(if lsb.is_finite() {
                format!("the bound reaches {} LSB", short(lsb))
            } else {
                "its error cannot be bounded".to_string()
            })
            .with_note("narrow the ranges of the values it reads (a `clamp` or a declared range), or ask for fewer output bits");
            return Err(d.into());
        }
    };
    let (fracs, n) = precision::counted(|| {
        cheaper_without_grains(surface, &target, ctx, starts, fracs, first_step)
    });
    evaluations += n;
    let fw = precision::forward(ctx, &fracs);
    let (formats, machine_bounds) = precision::formats(ctx, &fracs, &fw);
    let mut errors = Diagnostics::new();
    for (h, v) in surface.values.iter() {
        let f = formats[h.index()];
        let literal = matches!(v.expr, Expr::Literal(_));
        let limit = precision::leaf_width_limit(&v.expr, &target, view).unwrap_or(target.max_width);
        if !literal && f.width() > limit as u32 {
            errors.push(
                Diagnostic::new(
                    Code::PrecisionUnreachable,
                    surface.values.span(h),
                    format!(
                        "{} needs {} bits ({} integer, {} fraction) to meet the output's target, more than the {} the machine allows",
                        value_name(surface, h),
                        f.width(),
                        f.int_bits,
                        f.frac_bits,
                        limit
                    ),
                )
                .with_label("too wide")
                .with_note("narrow its range (a `clamp` or a declared range), or ask for fewer output bits"),
            );
        }
    }
    if errors.has_errors() {
        return Err(errors);
    }
    let mut slots = Vec::with_capacity(surface.values.len());
    let mut slot_count = 0;
    for (_, v) in surface.values.iter() {
        slots.push(slot_count);
        slot_count += v.ty.components();
    }
    let out = surface.output;
    let out_err = fw.errs[out.index()] + precision::ORACLE_SLACK;
    let output = OutputBound {
        bits: target.output_bits,
        error: out_err,
        lsb: vec![0.5 + target.max_code() * out_err; surface.values[out].ty.components()],
    };
    let comparisons = comparison_checks(surface, &fw.errs);
    let domain_checks = surface
        .values
        .iter()
        .filter_map(|(h, v)| {
            let lim = ranges.limits[h.index()]?;
            let Expr::Call { fun, args } = &v.expr else {
                return None;
            };
            let kind = match fun {
                Builtin::Normalize => DomainKind::Length,
                _ => DomainKind::Scalar,
            };
            Some(DomainCheck {
                value: h,
                operand: args[0],
                kind,
                threshold: lim,
            })
        })
        .collect();
    Ok(Plan {
        surface: surface.clone(),
        view: *view,
        target,
        ranges: ranges.ranges.clone(),
        machine_bounds,
        limits: ranges.limits.clone(),
        formats,
        internals: fw.ops.iter().map(|o| o.internal.clone()).collect(),
        internal_bits: fw.ops.iter().map(|o| o.internal_bits).collect(),
        errors: fw.errs,
        slots,
        slot_count,
        output,
        comparisons,
        domain_checks,
        warnings: ranges.warnings.clone(),
        search_evaluations: evaluations,
    })
}

/// The greedy search is not monotone in the error model: knowing that some roundings are
/// exact ([`op_error::exact_fracs`]) can steer it to a costlier choice. It is also run
/// without that knowledge, and the choice with fewer pixel bits (each value's width times its
/// components) is kept. Either meets the target under the exact-rounding model, whose errors
/// are never larger, and that model states the bounds.
fn cheaper_without_grains(
    surface: &Surface,
    target: &Accuracy,
    ctx: &op_error::Ctx,
    starts: &Starts,
    fracs: Vec<u8>,
    first_step: u8,
) -> Vec<u8> {
    let Some((plain, plain_start)) = &starts.plain else {
        return fracs;
    };
    let cost = |fr: &[u8]| -> u64 {
        let fw = precision::forward(ctx, fr);
        precision::formats(ctx, fr, &fw)
            .0
            .iter()
            .zip(surface.values.iter())
            .filter(|(_, (_, v))| !matches!(v.expr, Expr::Literal(_)))
            .map(|(f, (_, v))| u64::from(f.width()) * v.ty.components() as u64)
            .sum()
    };
    let widths_of = |fr: &[u8], fw: &precision::Forward| -> Vec<u32> {
        precision::formats(plain, fr, fw)
            .0
            .iter()
            .map(|f| f.width())
            .collect()
    };
    match plain_start {
        precision::Choice::Met(start) => {
            let other =
                precision::lower_greedily(plain, target, &widths_of, start.clone(), first_step);
            if cost(&other) < cost(&fracs) {
                other
            } else {
                fracs
            }
        }
        precision::Choice::Unreachable { .. } => fracs,
    }
}

fn comparison_checks(surface: &Surface, errs: &[f64]) -> Vec<ComparisonCheck> {
    let e = |h: Handle<Value>| errs[h.index()];
    let mut out = Vec::new();
    for (h, v) in surface.values.iter() {
        if v.uniformity != crate::ir::Uniformity::Varying {
            continue;
        }
        let check = match &v.expr {
            Expr::Binary { op, lhs, rhs } if op.is_comparison() => Some((
                CheckKind::Difference {
                    lhs: *lhs,
                    rhs: *rhs,
                },
                e(*lhs) + e(*rhs),
            )),
            Expr::Call { fun, args } => match fun {
                Builtin::Step => Some((
                    CheckKind::Difference {
                        lhs: args[1],
                        rhs: args[0],
                    },
                    e(args[0]) + e(args[1]),
                )),
                Builtin::Floor | Builtin::Fract => {
                    Some((CheckKind::Integer { x: args[0] }, e(args[0])))
                }
                Builtin::Smoothstep => Some((
                    CheckKind::Difference {
                        lhs: args[2],
                        rhs: args[0],
                    },
                    e(args[2]) + e(args[0]),
                )),
                _ => None,
            },
            _ => None,
        };
        if let Some((kind, error)) = check {
            out.push(ComparisonCheck {
                value: h,
                kind,
                error,
            });
        }
    }
    out
}

impl Plan {
    /// The output value.
    pub fn output_value(&self) -> Handle<Value> {
        self.surface.output
    }

    /// Whether a pixel is out of domain: given the oracle's components of every value (by
    /// handle index), some ill-conditioned built-in's operand is below its accuracy limit.
    pub fn out_of_domain(&self, oracle: &[Vec<f64>]) -> bool {
        self.domain_checks.iter().any(|c| {
            let x = &oracle[c.operand.index()];
            match c.kind {
                DomainKind::Length => x.iter().map(|a| a * a).sum::<f64>().sqrt() < c.threshold,
                DomainKind::Scalar => x.iter().any(|&a| a < c.threshold || a.is_nan()),
            }
        })
    }

    /// The discontinuities whose oracle operand difference lies within the machine's error
    /// bound for it (the pixel is marginal if any): validation re-evaluates the oracle with
    /// those outcomes forced to the machine's.
    pub fn marginal(&self, oracle: &[Vec<f64>]) -> Vec<Handle<Value>> {
        self.comparisons
            .iter()
            .filter(|c| match c.kind {
                // With no error the machine's operands are the oracle's exactly, so even an
                // operand on the threshold (`fract` of an integer) decides alike.
                _ if c.error <= 0.0 => false,
                CheckKind::Difference { lhs, rhs } => {
                    let (a, b) = (&oracle[lhs.index()], &oracle[rhs.index()]);
                    a.iter().zip(b).any(|(x, y)| (x - y).abs() <= c.error)
                }
                CheckKind::Integer { x } => oracle[x.index()]
                    .iter()
                    .any(|v| (v - v.round()).abs() <= c.error),
            })
            .map(|c| c.value)
            .collect()
    }

    /// The stored output codes of one pixel from [`eval_pixel`]'s result.
    pub fn output_codes(&self, raws: &[i64]) -> Vec<u32> {
        let out = self.surface.output;
        let f = self.formats[out.index()];
        fixed::components(self, raws, out)
            .iter()
            .map(|&r| output_code(r, f, self.target.output_bits))
            .collect()
    }

    /// Total bits of the formats of every per-pixel value (literals excluded), each component
    /// counted: an upper bound of pixel memory before allocation reuses any.
    pub fn total_bits(&self) -> u32 {
        self.surface
            .values
            .iter()
            .filter(|(_, v)| !matches!(v.expr, Expr::Literal(_)) && v.ty != Type::Texture)
            .map(|(h, v)| self.formats[h.index()].width() * v.ty.components() as u32)
            .sum()
    }

    /// A readable dump: per value its op, range, format and error bound; then the output's
    /// bound, the checks and the warnings.
    pub fn describe(&self) -> String {
        let s = &self.surface;
        let mut out = String::new();
        let _ = writeln!(
            out,
            "surface {}: output {} bound {} LSB ({} bits), {} bits of values",
            s.name,
            s.output,
            self.output
                .lsb
                .iter()
                .map(|x| short(*x))
                .collect::<Vec<_>>()
                .join(", "),
            self.output.bits,
            self.total_bits()
        );
        for (h, v) in s.values.iter() {
            let i = h.index();
            let r = &self.ranges[i];
            let comps: Vec<String> = (0..r.components())
                .map(|j| format!("[{}, {}]", short(r.lo[j]), short(r.hi[j])))
                .collect();
            let len = r
                .length
                .map(|(a, b)| format!(" len [{}, {}]", short(a), short(b)))
                .unwrap_or_default();
            let _ = writeln!(
                out,
                "  {h:<4} {:<28} {:<5} {}{len}  {} ({} bits)  err {}",
                op_text(s, v),
                v.ty.as_str(),
                comps.join(" "),
                self.formats[i],
                self.formats[i].width(),
                short(self.errors[i])
            );
        }
        for c in &self.comparisons {
            let _ = writeln!(
                out,
                "  marginal if within {} at {}",
                short(c.error),
                c.value
            );
        }
        for c in &self.domain_checks {
            let what = match c.kind {
                DomainKind::Length => "|",
                DomainKind::Scalar => "",
            };
            let _ = writeln!(
                out,
                "  out of domain if {what}{}{what} < {} at {}",
                c.operand,
                short(c.threshold),
                c.value
            );
        }
        for w in self.warnings.iter() {
            let _ = writeln!(out, "  warning {}: {}", w.code.as_str(), w.message);
        }
        out
    }
}

/// Four significant digits, for dumps and messages.
pub fn short(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    if x.abs() >= 1e-3 && x.abs() < 1e6 {
        let s = format!("{x:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    } else {
        format!("{x:.3e}")
    }
}

/// How a message names a value: its parameter's name, or what it computes.
pub fn value_name(surface: &Surface, h: Handle<Value>) -> String {
    match &surface.values[h].expr {
        Expr::Param(p) => format!("`{}`", surface.params[*p].name),
        Expr::Input(i) => format!("`{}`", i.name()),
        Expr::Call { fun, .. } => format!("this `{}`", fun.name()),
        Expr::Binary { op, .. } => match op {
            BinaryOp::Add => "this addition".into(),
            BinaryOp::Sub => "this subtraction".into(),
            BinaryOp::Mul => "this multiplication".into(),
            BinaryOp::Div => "this division".into(),
            _ => "this comparison".into(),
        },
        Expr::Literal(_) => "this constant".into(),
        _ => "this expression".into(),
    }
}

fn op_text(s: &Surface, v: &Value) -> String {
    let list = |hs: &[Handle<Value>]| {
        hs.iter()
            .map(|h| h.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    match &v.expr {
        Expr::Literal(c) => format!(
            "const {}",
            c.components()
                .iter()
                .map(|x| short(*x))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        Expr::Param(p) => format!("param {}", s.params[*p].name),
        Expr::Input(i) => format!("input {}", i.name()),
        Expr::Derivative { param, axis } => format!("d{}/d{:?}", s.params[*param].name, axis),
        Expr::Compose(parts) => format!("compose {}", list(parts)),
        Expr::Splat { value, size } => format!("splat{size} {value}"),
        Expr::Extract { vector, index } => format!("extract {vector}.{index}"),
        Expr::Unary { op, arg } => format!(
            "{} {arg}",
            match op {
                UnaryOp::Neg => "neg",
                UnaryOp::Not => "not",
                UnaryOp::IntToFloat => "float",
            }
        ),
        Expr::Binary { op, lhs, rhs } => format!("{} {lhs}, {rhs}", op.as_str()),
        Expr::Select {
            cond,
            accept,
            reject,
        } => format!("select {cond} ? {accept} : {reject}"),
        Expr::Call { fun, args } => format!("{} {}", fun.name(), list(args)),
    }
}
