//! Precision analysis: the bit-width search that chooses every value's fraction bits so that
//! the output meets its target, over the per-operation error rules of [`super::op_error`]
//! (each value's bound against the exact f64 result).
//!
//! **What must meet the target.** The output's error, and — so that marginal pixels stay
//! rare — the operand-difference error of every varying discontinuity, both held to the
//! output's computational budget `(max_error_lsb − ½)/(2^bits − 1)` ([`sinks`]).
//!
//! **Heuristic that minimizes bits.** (1) One common fraction count `F` for every free value,
//! the smallest meeting the target, by binary search (with a linear scan as a fallback when
//! the search's monotonicity assumption fails). (2) Greedy lowering in rounds: each round
//! predicts, per value, the change of every sink's error if its fraction bits dropped by
//! the round's step (first-order: gains from one backward pass per sink over the op rules'
//! partial derivatives, times the change of its own and its readers' op errors), and visits
//! the values in decreasing order of *cost saved per share of the remaining budget spent*
//! (the cost: pixel-memory bits plus the clocks per operand bit of the operations that read
//! it: 1 for adds and compares, the other operand's width for multiplies, twice the result
//! width for divides and square roots, …, and for a divide or a square root twice its
//! divisor's or radicand's width per result bit; the share: the largest over the sinks of the
//! predicted increase over what is left of the budget). So a value the output barely
//! depends on (a phase wobble weighted by 0.08) gives up bits before an equally costly one it
//! depends on strongly, rather than in the order of cost alone. A value is lowered when the
//! prediction stays within the target; after each round a full forward pass verifies, and
//! bisection keeps the longest prefix of the round's changes that meets the target. Rounds
//! lower by a first step (4 bits; [`super::analyze_variants`] also starts at 8 and at 2,
//! since which lands on the cheapest program varies and the backend keeps the cheapest), and
//! halve it when a round changes nothing; it stops when a 1-bit round changes nothing. Every
//! pass is linear in the number of values (times the sinks, up to `MAX_SEPARATE_SINKS`).
//!
//! **Speed** (a scene compiles one program per material binding). Step (1) is the same for
//! every first step, so the searches share it ([`common_start`], [`lower_greedily`]); a
//! round's finite-difference partials are computed once for all its sinks' backward passes
//! ([`Partials`]); a round that changes nothing leaves its forward pass and gains to the
//! next, and the verified prefix's forward pass is the next round's. None of this changes a
//! value the search computes. Its work is counted ([`counted`]: op-rule evaluations) and
//! snapshotted per library shader, so more work shows in review.

use super::fixed::Internal;
use super::format::{Format, exp2};
use super::op_error::{self, Ctx, OpError, error_operands, ulp};
use super::range::{self, Iv, RangeInfo};
use crate::ir::{BinaryOp, Builtin, Expr, Handle, Input, Surface, Type, Value, View};

/// The widest exact intermediate the evaluator (i128) and the contract allow.
pub const MAX_INTERMEDIATE_BITS: u32 = 124;
/// The largest fraction count the search tries.
pub const MAX_FRAC: u8 = 40;
/// Absolute slack added to output bounds for the f64 oracle's own rounding.
pub const ORACLE_SLACK: f64 = 1e-9;

/// What the output must meet and what the machine can hold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Accuracy {
    /// Bits per stored output channel (`--output-bits`, default 8).
    pub output_bits: u8,
    /// The largest error allowed per channel, in output LSBs, rounding included (default 1).
    pub max_error_lsb: f64,
    /// The widest value the compiler may make, in bits (default 48).
    pub max_width: u8,
    /// The widest input the geometry pass can deliver (the QEE word, default 32).
    pub input_width: u8,
    /// Accuracy limits of `normalize` and `inversesqrt`.
    pub domain: range::DomainLimits,
}

impl Default for Accuracy {
    fn default() -> Self {
        Accuracy {
            output_bits: 8,
            max_error_lsb: 1.0,
            max_width: 48,
            input_width: 32,
            domain: range::DomainLimits::default(),
        }
    }
}

impl Accuracy {
    /// The largest code of an output channel, `2^bits − 1`.
    pub fn max_code(&self) -> f64 {
        exp2(self.output_bits as i32) - 1.0
    }

    /// The computational error the output may have (rounding takes ½ LSB).
    pub fn budget(&self) -> f64 {
        (self.max_error_lsb - 0.5).max(0.0) / self.max_code()
    }
}

/// Fraction bits that a value's op fixes regardless of the target (`None`: free).
pub fn fixed_frac(surface: &Surface, h: Handle<Value>) -> Option<u8> {
    let v = &surface.values[h];
    if !v.ty.is_float_like() {
        return Some(0);
    }
    match &v.expr {
        Expr::Input(Input::Screen) => Some(1),
        Expr::Call {
            fun: Builtin::Step | Builtin::Floor,
            ..
        } => Some(0),
        _ => None,
    }
}

thread_local! {
    /// Evaluations of the op rules on this thread ([`rule`]), the search's unit of work.
    static EVALUATIONS: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

/// [`op_error::op_error`], counted: every evaluation of an op rule in this module goes
/// through here, so [`counted`] can report the search's work.
fn rule(ctx: &Ctx, h: Handle<Value>, fracs: &[u8], err: &dyn Fn(Handle<Value>) -> f64) -> OpError {
    EVALUATIONS.with(|c| c.set(c.get() + 1));
    op_error::op_error(ctx, h, fracs, err)
}

/// `f`'s result and the op-rule evaluations it made (on this thread, where it runs): a
/// deterministic measure of the search's work, which `Plan::search_evaluations` records so
/// a change that makes the search do more shows in review, where a timer could not.
pub fn counted<T>(f: impl FnOnce() -> T) -> (T, u64) {
    let before = EVALUATIONS.with(|c| c.get());
    let out = f();
    (out, EVALUATIONS.with(|c| c.get()) - before)
}

/// Errors of every value under `fracs`.
pub struct Forward {
    pub errs: Vec<f64>,
    pub ops: Vec<OpError>,
}

pub fn forward(ctx: &Ctx, fracs: &[u8]) -> Forward {
    let n = ctx.surface.values.len();
    let mut errs = vec![0.0; n];
    let mut ops = Vec::with_capacity(n);
    for h in ctx.surface.values.handles() {
        let mut oe = rule(ctx, h, fracs, &|o| errs[o.index()]);
        if oe.internal_bits > MAX_INTERMEDIATE_BITS {
            oe.local = f64::INFINITY;
        }
        // A NaN bound (an `∞ − ∞` or `0 · ∞` in a rule) is no bound: never read it as 0.
        if oe.prop.is_nan() {
            oe.prop = f64::INFINITY;
        }
        if oe.local.is_nan() {
            oe.local = f64::INFINITY;
        }
        errs[h.index()] = oe.total();
        ops.push(oe);
    }
    Forward { errs, ops }
}

/// `∂(sink error)/∂(error of v)` for every value (a sink's error is the sum of its values'
/// errors), by one backward pass over finite-difference partials of the op rules.
pub fn gains(ctx: &Ctx, fracs: &[u8], fw: &Forward, sink: &[Handle<Value>]) -> Vec<f64> {
    gains_with(&mut Partials::new(ctx, fracs, fw), sink)
}

/// Per value, the finite-difference partials of its rule's `prop` in the errors of its error
/// operands, computed when a backward pass first visits it. They depend on the fractions and
/// the forward pass, not on the sink: the greedy's rounds run one backward pass per sink (up
/// to [`MAX_SEPARATE_SINKS`]) over the same partials, which each pass had recomputed.
pub struct Partials<'c, 'a> {
    ctx: &'c Ctx<'a>,
    fracs: &'c [u8],
    fw: &'c Forward,
    /// Per value: `(operand, ∂prop/∂error)` for the finite partials, in operand order.
    of: Vec<Option<Vec<Partial>>>,
}

/// An operand and the partial of a rule's `prop` in its error.
type Partial = (Handle<Value>, f64);

/// A round's per-group `(gains, worst error)` and, per value, `(group, gain)` for the groups
/// whose gain in it is positive.
type RoundGains = (Vec<(Vec<f64>, f64)>, Vec<Vec<(usize, f64)>>);

impl<'c, 'a> Partials<'c, 'a> {
    pub fn new(ctx: &'c Ctx<'a>, fracs: &'c [u8], fw: &'c Forward) -> Self {
        Partials {
            ctx,
            fracs,
            fw,
            of: vec![None; ctx.surface.values.len()],
        }
    }

    fn of(&mut self, h: Handle<Value>) -> &[Partial] {
        let (ctx, fracs, fw) = (self.ctx, self.fracs, self.fw);
        self.of[h.index()].get_or_insert_with(|| {
            let base = fw.ops[h.index()].prop;
            error_operands(ctx, h)
                .into_iter()
                .filter_map(|o| {
                    let e0 = fw.errs[o.index()];
                    let delta = e0 * 1e-3 + 1e-12;
                    let bumped = rule(ctx, h, fracs, &|x| {
                        if x == o {
                            e0 + delta
                        } else {
                            fw.errs[x.index()]
                        }
                    })
                    .prop;
                    let d = ((bumped - base) / delta).max(0.0);
                    d.is_finite().then_some((o, d))
                })
                .collect()
        })
    }
}

/// [`gains`] over partials shared between sinks.
pub fn gains_with(partials: &mut Partials, sink: &[Handle<Value>]) -> Vec<f64> {
    let n = partials.ctx.surface.values.len();
    let mut g = vec![0.0; n];
    for h in sink {
        g[h.index()] += 1.0;
    }
    for h in partials.ctx.surface.values.handles().rev() {
        let gh = g[h.index()];
        if gh == 0.0 {
            continue;
        }
        for &(o, d) in partials.of(h) {
            g[o.index()] += gh * d;
        }
    }
    g
}

/// Clocks per bit of `operand` spent by the op of `user` (the cost model of the heuristic).
fn clocks_per_bit(
    surface: &Surface,
    user: Handle<Value>,
    operand: Handle<Value>,
    widths: &[u32],
) -> f64 {
    let v = &surface.values[user];
    let k = v.ty.components() as f64;
    let wd = widths[user.index()] as f64;
    let other = |args: &[Handle<Value>]| {
        args.iter()
            .filter(|&&a| a != operand)
            .map(|a| widths[a.index()] as f64)
            .fold(1.0, f64::max)
    };
    match &v.expr {
        Expr::Binary {
            op: BinaryOp::Mul,
            lhs,
            rhs,
        } => k * other(&[*lhs, *rhs]),
        Expr::Binary {
            op: BinaryOp::Div, ..
        } => k * 2.0 * wd,
        Expr::Call { fun, args } => match fun {
            Builtin::Dot | Builtin::Cross | Builtin::Mix | Builtin::Reflect => 3.0 * other(args),
            Builtin::Normalize => 6.0 * wd,
            Builtin::Sqrt | Builtin::Length | Builtin::InverseSqrt => 2.0 * wd,
            Builtin::Pow | Builtin::Sin | Builtin::Cos | Builtin::Smoothstep => 4.0 * wd,
            _ => k,
        },
        _ => k,
    }
}

/// The outcome of the search: fraction bits per value, or the value that keeps the target
/// out of reach.
pub enum Choice {
    Met(Vec<u8>),
    Unreachable { culprit: Handle<Value>, error: f64 },
}

/// What must meet the budget: the output, and the operand difference of every varying
/// discontinuity (held to the same absolute budget, so that marginal pixels stay as rare as
/// an output LSB's worth of input movement). A sink's error is the sum of its values' errors.
pub fn sinks(surface: &Surface) -> Vec<Vec<Handle<Value>>> {
    let mut out = vec![vec![surface.output]];
    for (_, v) in surface.values.iter() {
        if v.uniformity != crate::ir::Uniformity::Varying {
            continue;
        }
        match &v.expr {
            Expr::Binary { op, lhs, rhs } if op.is_comparison() => out.push(vec![*lhs, *rhs]),
            Expr::Call { fun, args } => match fun {
                Builtin::Step => out.push(vec![args[0], args[1]]),
                Builtin::Floor | Builtin::Fract => out.push(vec![args[0]]),
                Builtin::Smoothstep => out.push(vec![args[0], args[2]]),
                _ => {}
            },
            _ => {}
        }
    }
    out
}

fn sink_err(sink: &[Handle<Value>], fw: &Forward) -> f64 {
    sink.iter().map(|h| fw.errs[h.index()]).sum::<f64>() + ORACLE_SLACK
}

/// The error of the output (with the oracle slack).
pub fn output_err(ctx: &Ctx, fw: &Forward) -> f64 {
    fw.errs[ctx.surface.output.index()] + ORACLE_SLACK
}

/// More sinks than this are merged into one (summed gains: conservative, so the greedy
/// accepts far fewer changes per round) to keep rounds linear in the surface's size. A
/// sink's backward pass only visits the values it depends on, so even a hundred sinks (a
/// comparison or `fract` per term of a procedural texture) stay fast.
const MAX_SEPARATE_SINKS: usize = 128;

/// Chooses fraction bits (see the module doc).
pub fn choose(
    ctx: &Ctx,
    target: &Accuracy,
    widths_of: &dyn Fn(&[u8], &Forward) -> Vec<u32>,
    first_step: u8,
) -> Choice {
    match common_start(ctx, target) {
        Choice::Met(start) => {
            Choice::Met(lower_greedily(ctx, target, widths_of, start, first_step))
        }
        unreachable => unreachable,
    }
}

/// Step (1) of the search: every free value at the smallest common fraction count that meets
/// the target (leaves capped at what their words hold), or the value that keeps the target
/// out of reach. It does not depend on the first step of (2), so the searches from several
/// first steps share it.
pub fn common_start(ctx: &Ctx, target: &Accuracy) -> Choice {
    let s = ctx.surface;
    let budget = target.budget();
    let all_sinks = sinks(s);
    let fixed: Vec<Option<u8>> = s.values.handles().map(|h| fixed_frac(s, h)).collect();
    let caps = leaf_caps(ctx, target, &fixed);
    let common = |f: u8| -> Vec<u8> {
        fixed
            .iter()
            .zip(&caps)
            .map(|(x, cap)| x.unwrap_or_else(|| cap.map_or(f, |c| f.min(c))))
            .collect()
    };
    let meets = |fw: &Forward| all_sinks.iter().all(|k| sink_err(k, fw) <= budget);
    let ok = |fr: &[u8]| meets(&forward(ctx, fr));
    let mut lo = 0u8;
    let mut hi = MAX_FRAC;
    if !ok(&common(hi)) {
        match (0..MAX_FRAC).find(|&f| ok(&common(f))) {
            Some(f) => hi = f,
            None => {
                let fr = common(MAX_FRAC);
                let fw = forward(ctx, &fr);
                let worst = all_sinks
                    .iter()
                    .max_by(|a, b| sink_err(a, &fw).total_cmp(&sink_err(b, &fw)))
                    .cloned()
                    .unwrap_or_else(|| vec![s.output]);
                return Choice::Unreachable {
                    culprit: culprit(ctx, &fr, &fw, &worst),
                    error: output_err(ctx, &fw),
                };
            }
        }
    }
    while lo < hi {
        let mid = (lo + hi) / 2;
        if ok(&common(mid)) {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    Choice::Met(common(hi))
}

/// Step (2) of the search from `start` (which meets the target): the greedy rounds.
pub fn lower_greedily(
    ctx: &Ctx,
    target: &Accuracy,
    widths_of: &dyn Fn(&[u8], &Forward) -> Vec<u32>,
    start: Vec<u8>,
    first_step: u8,
) -> Vec<u8> {
    let s = ctx.surface;
    let n = s.values.len();
    let budget = target.budget();
    let all_sinks = sinks(s);
    let fixed: Vec<Option<u8>> = s.values.handles().map(|h| fixed_frac(s, h)).collect();
    let meets = |fw: &Forward| all_sinks.iter().all(|k| sink_err(k, fw) <= budget);
    // The forward pass of fractions that meet the target, for the round that starts there.
    let verified = |fr: &[u8]| {
        let fw = forward(ctx, fr);
        meets(&fw).then_some(fw)
    };
    let mut fracs = start;
    let mut consumers: Vec<Vec<Handle<Value>>> = vec![Vec::new(); n];
    for h in s.values.handles() {
        for o in error_operands(ctx, h) {
            consumers[o.index()].push(h);
        }
    }
    let grouped: Vec<Vec<Vec<Handle<Value>>>> = if all_sinks.len() <= MAX_SEPARATE_SINKS {
        all_sinks.iter().map(|k| vec![k.clone()]).collect()
    } else {
        vec![all_sinks.clone()]
    };
    let first_fw = forward(ctx, &fracs);
    let widths = widths_of(&fracs, &first_fw);
    let mut step = first_step.max(1);
    // A round's forward pass and gains depend on the fractions only: a round that changes
    // nothing (its step then halves) leaves them to the next, and a verified prefix leaves
    // its forward pass.
    let mut fw = first_fw;
    let mut cached_groups: Option<RoundGains> = None;
    for _round in 0..64 {
        // Per group: its gains and its current (worst) error; and per value, the groups
        // whose gain in it is positive, with that gain (in group order).
        let (groups, positive) = &*cached_groups.get_or_insert_with(|| {
            let mut partials = Partials::new(ctx, &fracs, &fw);
            let groups: Vec<(Vec<f64>, f64)> = grouped
                .iter()
                .map(|group| {
                    let seeds: Vec<Handle<Value>> = group.iter().flatten().copied().collect();
                    let worst = group.iter().map(|k| sink_err(k, &fw)).fold(0.0, f64::max);
                    (gains_with(&mut partials, &seeds), worst)
                })
                .collect();
            let mut positive = vec![Vec::new(); n];
            for (k, (g, _)) in groups.iter().enumerate() {
                for (u, &x) in g.iter().enumerate() {
                    if x > 0.0 {
                        positive[u].push((k, x));
                    }
                }
            }
            (groups, positive)
        });
        let order: Vec<(f64, Handle<Value>)> = s
            .values
            .handles()
            .filter(|h| fixed[h.index()].is_none() && fracs[h.index()] >= step)
            .map(|h| {
                let k = s.values[h].ty.components() as f64;
                let memory = if matches!(s.values[h].expr, Expr::Literal(_)) {
                    0.0
                } else {
                    k
                };
                let clocks: f64 = consumers[h.index()]
                    .iter()
                    .map(|&c| clocks_per_bit(s, c, h, &widths))
                    .sum();
                // A digit recurrence spends a subtract and a select of the divisor's (the
                // radicand's) width on every result bit: its own bits cost that too.
                let own = match &s.values[h].expr {
                    Expr::Binary {
                        op: BinaryOp::Div,
                        rhs,
                        ..
                    } => 2.0 * k * widths[rhs.index()] as f64,
                    Expr::Call {
                        fun: Builtin::Sqrt | Builtin::Length,
                        args,
                    } => 2.0 * k * widths[args[0].index()] as f64,
                    _ => 0.0,
                };
                (memory + clocks + own, h)
            })
            .collect();
        // The predicted change of every group's error when `h` is lowered in `trial`: the
        // change of every affected op's error with its operands' errors held (this value's
        // own and its readers', whose rounding and limits depend on its bits), times gains.
        let deltas_of = |trial: &[u8], h: Handle<Value>| -> Vec<f64> {
            let changes: Vec<(usize, f64)> = std::iter::once(&h)
                .chain(consumers[h.index()].iter())
                .map(|&u| {
                    let mut oe = rule(ctx, u, trial, &|o| fw.errs[o.index()]);
                    if oe.internal_bits > MAX_INTERMEDIATE_BITS {
                        oe.local = f64::INFINITY;
                    }
                    (u.index(), oe.total() - fw.ops[u.index()].total())
                })
                .collect();
            // Per group, the sum over the changes of gain × change where the gain is
            // positive, in the changes' order: only the groups that gain from a value are
            // visited (of up to `MAX_SEPARATE_SINKS`, most depend on few values). The terms
            // the full sum added as 0 change a sum only in the sign of a zero, which no use
            // of the deltas below can see (they are added to positive predictions, or taken
            // at least 0 and then at least 1e-9).
            let mut deltas = vec![0.0; groups.len()];
            for &(u, d) in &changes {
                for &(k, g) in &positive[u] {
                    deltas[k] += g * d;
                }
            }
            deltas
        };
        // Sensitivity: the cost a lowering saves per share of the remaining budget it
        // spends (the largest share over the groups). Values the output barely depends on
        // (a phase wobble scaled by 0.08) are lowered before equally costly ones it depends
        // on strongly; values whose lowering costs nothing go first.
        // Shares below 1e-9 count alike (as free), and ties go to the costlier value.
        let ratio: Vec<f64> = {
            let mut trial = fracs.clone();
            order
                .iter()
                .map(|&(cost, h)| {
                    trial[h.index()] -= step;
                    let d = deltas_of(&trial, h);
                    trial[h.index()] += step;
                    let share = d
                        .iter()
                        .zip(groups)
                        .map(|(d, g)| d.max(0.0) / (budget - g.1).max(f64::MIN_POSITIVE))
                        .fold(0.0, f64::max);
                    if share.is_finite() {
                        cost / share.max(1e-9)
                    } else {
                        0.0
                    }
                })
                .collect()
        };
        let mut order: Vec<(f64, f64, Handle<Value>)> = order
            .iter()
            .zip(&ratio)
            .map(|(&(cost, h), &q)| (q, cost, h))
            .collect();
        order.sort_by(|a, b| b.0.total_cmp(&a.0).then(b.1.total_cmp(&a.1)));
        let mut predicted: Vec<f64> = groups.iter().map(|g| g.1).collect();
        let mut accepted: Vec<Handle<Value>> = Vec::new();
        let mut trial = fracs.clone();
        for &(_, _, h) in &order {
            let i = h.index();
            trial[i] -= step;
            let deltas = deltas_of(&trial, h);
            let fits = deltas
                .iter()
                .zip(&predicted)
                .all(|(d, p)| d.is_finite() && p + d <= budget);
            if fits {
                for (p, d) in predicted.iter_mut().zip(&deltas) {
                    *p += d.max(0.0);
                }
                accepted.push(h);
            } else {
                trial[i] += step;
            }
        }
        // Verify: keep the longest prefix of this round's changes that meets the target
        // (fewer changes never raise the error), found by bisection.
        let with_prefix = |k: usize| {
            let mut fr = fracs.clone();
            for h in &accepted[..k] {
                fr[h.index()] -= step;
            }
            fr
        };
        let (kept, kept_fw) = if accepted.is_empty() {
            (0, None)
        } else if let Some(all) = verified(&trial) {
            (accepted.len(), Some(all))
        } else {
            let (mut lo, mut hi) = (0usize, accepted.len() - 1);
            let mut lo_fw = None;
            while lo < hi {
                let mid = (lo + hi).div_ceil(2);
                if let Some(w) = verified(&with_prefix(mid)) {
                    lo = mid;
                    lo_fw = Some(w);
                } else {
                    hi = mid - 1;
                }
            }
            (lo, lo_fw)
        };
        let Some(next_fw) = kept_fw.filter(|_| kept > 0) else {
            if step == 1 {
                break;
            }
            step /= 2;
            continue;
        };
        fracs = with_prefix(kept);
        fw = next_fw;
        cached_groups = None;
    }
    fracs
}

/// Per value: the most fraction bits the geometry pass can deliver for a leaf (a G-buffer
/// input or a QEE-delivered one), so that the common fraction count of step (1) never asks an
/// input for more bits than its word holds — the other values then take up the precision
/// the capped inputs cannot give. `None` for computed values and literals.
fn leaf_caps(ctx: &Ctx, target: &Accuracy, fixed: &[Option<u8>]) -> Vec<Option<u8>> {
    let s = ctx.surface;
    let wide: Vec<u8> = fixed.iter().map(|x| x.unwrap_or(MAX_FRAC)).collect();
    let (formats, _) = formats(ctx, &wide, &forward(ctx, &wide));
    s.values
        .iter()
        .map(|(h, v)| {
            let limit = leaf_width_limit(&v.expr, target, &ctx.view)?;
            let f = formats[h.index()];
            let whole = f.width() - u32::from(f.frac_bits);
            Some(
                u32::from(limit)
                    .saturating_sub(whole)
                    .min(u32::from(MAX_FRAC)) as u8,
            )
        })
        .collect()
}

/// The widest a leaf value may be, in bits: the QEE word for G-buffer inputs (the geometry
/// pass loads them through it), and for the QEE-delivered slopes what two loads give;
/// `None` for values the shading pass computes.
pub fn leaf_width_limit(expr: &Expr, target: &Accuracy, view: &View) -> Option<u8> {
    match expr {
        Expr::Input(Input::EyeSlope) => {
            Some(super::qee::eye_slope_width_limit(view, target.input_width))
        }
        Expr::Param(_) | Expr::Input(_) => Some(target.input_width),
        _ => None,
    }
}

/// The value most responsible for a sink's error: the first with an infinite error, else the
/// one whose own error, times its gain, is largest.
pub fn culprit(ctx: &Ctx, fracs: &[u8], fw: &Forward, sink: &[Handle<Value>]) -> Handle<Value> {
    let s = ctx.surface;
    if let Some(h) = s.values.handles().find(|h| !fw.errs[h.index()].is_finite()) {
        return h;
    }
    let g = gains(ctx, fracs, fw, sink);
    s.values
        .handles()
        .max_by(|a, b| {
            let ca = g[a.index()] * fw.ops[a.index()].local;
            let cb = g[b.index()] * fw.ops[b.index()].local;
            ca.total_cmp(&cb)
        })
        .unwrap_or(s.output)
}

/// Whether a value can take a value outside "exact range ± error" on marginal pixels (it is
/// a discontinuity, or computed from one other than through a `select`'s condition).
pub fn tainted(surface: &Surface) -> Vec<bool> {
    let mut t = vec![false; surface.values.len()];
    for (h, v) in surface.values.iter() {
        let own = match &v.expr {
            Expr::Binary { op, .. } if op.is_comparison() => true,
            Expr::Call {
                fun: Builtin::Step | Builtin::Floor | Builtin::Fract | Builtin::Smoothstep,
                ..
            } => true,
            _ => false,
        };
        let from_operands = match &v.expr {
            Expr::Select { accept, reject, .. } => t[accept.index()] || t[reject.index()],
            e => e.operands().iter().any(|o| t[o.index()]),
        };
        t[h.index()] = own || from_operands;
    }
    t
}

/// The formats: integer bits and sign from the bounds the machine's values can take — the
/// exact range widened by the error, intersected with the range rule applied to the
/// operands' machine bounds widened by the op's local error (the only bound for values
/// downstream of a discontinuity).
pub fn formats(ctx: &Ctx, fracs: &[u8], fw: &Forward) -> (Vec<Format>, Vec<RangeInfo>) {
    let s = ctx.surface;
    let taint = tainted(s);
    let mut machine: Vec<RangeInfo> = Vec::with_capacity(s.values.len());
    let mut out = Vec::with_capacity(s.values.len());
    for (h, v) in s.values.iter() {
        let i = h.index();
        let exact = &ctx.ranges.ranges[i];
        let fd = fracs[i];
        let e = fw.errs[i];
        let local = fw.ops[i].local;
        let bounds = match &v.expr {
            _ if v.ty == Type::Bool => RangeInfo::scalar(0.0, 1.0),
            _ if v.ty == Type::Texture => RangeInfo::scalar(0.0, 0.0),
            Expr::Literal(c) => {
                let q: Vec<f64> = c
                    .components()
                    .iter()
                    .map(|&x| (x * exp2(fd as i32) + 0.5).floor() * ulp(fd))
                    .collect();
                RangeInfo::boxed(q.clone(), q)
            }
            // The QEE's slopes are within one unit of the exact ones (`super::qee`).
            Expr::Input(Input::EyeSlope) => snapped(exact, fd).widened(ulp(fd)),
            // Quantization is monotone: the ends of the range, quantized, bound the inputs.
            Expr::Param(_) | Expr::Input(_) | Expr::Derivative { .. } => snapped(exact, fd),
            Expr::Call {
                fun: Builtin::Fract,
                ..
            } => RangeInfo::boxed(
                vec![0.0; exact.components()],
                vec![1.0 - ulp(fd); exact.components()],
            ),
            expr => {
                let ops: Vec<RangeInfo> = expr
                    .operands()
                    .iter()
                    .map(|o| machine[o.index()].box_only())
                    .collect();
                let refs: Vec<&RangeInfo> = ops.iter().collect();
                // The machine clamps `inversesqrt`'s operand at the quantized limit, which
                // can lie a little below the exact one.
                let (limit, rule_only) = match (&fw.ops[i].internal, expr.operands().first()) {
                    (Internal::InverseSqrt { limit }, Some(a)) => {
                        (Some(*limit as f64 * ulp(fracs[a.index()])), true)
                    }
                    _ => (ctx.ranges.limits[i], taint[i]),
                };
                let rule = range::apply(expr, v.ty, &refs, limit).ok().map(|r| {
                    if single_rounding(expr) {
                        snapped(&r, fd)
                    } else if nonnegative_result(expr, &r, &machine) {
                        let mut w = r.widened(local);
                        w.lo.iter_mut().for_each(|x| *x = x.max(0.0));
                        w
                    } else {
                        r.widened(local)
                    }
                });
                let wide = exact.widened(e);
                match rule {
                    Some(b) if rule_only => b,
                    Some(b) => intersect(&wide, &b),
                    None => wide,
                }
            }
        };
        let lo = bounds.lo.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = bounds.hi.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let format = if v.ty == Type::Bool {
            Format::BOOL
        } else {
            Format::for_bounds(lo.min(hi), hi, fd)
        };
        out.push(format);
        machine.push(bounds);
    }
    (out, machine)
}

/// Ops whose machine result is one monotone rounding (floor or half-up) of the exact op on
/// the machine's operands: their result lies between the ends of the rule's range rounded
/// outward to the destination grid.
fn single_rounding(expr: &Expr) -> bool {
    match expr {
        Expr::Call { fun, .. } => !matches!(
            fun,
            Builtin::Normalize
                | Builtin::Reflect
                | Builtin::Pow
                | Builtin::Sin
                | Builtin::Cos
                | Builtin::Smoothstep
                | Builtin::Sample
        ),
        _ => true,
    }
}

/// Compound ops whose every rounding keeps a non-negative result non-negative: `pow` of a
/// non-negative operand (or to an even power: squares are non-negative) and `smoothstep`.
fn nonnegative_result(expr: &Expr, rule: &RangeInfo, machine: &[RangeInfo]) -> bool {
    match expr {
        Expr::Call {
            fun: Builtin::Pow,
            args,
        } => {
            let n = machine[args[1].index()].lo[0];
            rule.lo.iter().all(|&x| x >= 0.0)
                && (n % 2.0 == 0.0 || machine[args[0].index()].lo.iter().all(|&x| x >= 0.0))
        }
        Expr::Call {
            fun: Builtin::Smoothstep,
            ..
        } => true,
        // A lookup is a convex combination of non-negative texels, every rounding half-up.
        Expr::Call {
            fun: Builtin::Sample,
            ..
        } => true,
        _ => false,
    }
}

/// A range rounded outward to the grid of `frac` fraction bits.
fn snapped(r: &RangeInfo, frac: u8) -> RangeInfo {
    let scale = exp2(frac as i32);
    RangeInfo::boxed(
        r.lo.iter().map(|x| (x * scale).floor() / scale).collect(),
        r.hi.iter().map(|x| (x * scale).ceil() / scale).collect(),
    )
}

fn intersect(a: &RangeInfo, b: &RangeInfo) -> RangeInfo {
    let ivs: Vec<Iv> = (0..a.components())
        .map(|i| a.iv(i).intersect(b.iv(i)))
        .collect();
    RangeInfo::boxed(
        ivs.iter().map(|x| x.lo).collect(),
        ivs.iter().map(|x| x.hi).collect(),
    )
}
