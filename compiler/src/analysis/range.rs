//! Range analysis: for every value of a specialized surface, an interval per component and,
//! for vectors, an interval for its length (so that `unit` and `length in [a, b]` facts
//! survive `normalize`, `dot`, `reflect` and `cross`). Ranges are those of the exact (f64)
//! values on pixels that are *in domain*: where `normalize` or `inversesqrt` would be
//! ill-conditioned, the analysis sets an accuracy limit (see [`DomainLimits`]), the machine
//! clamps the operand to it, and pixels below it are counted apart by validation.
//!
//! A value that cannot be bounded (a division whose denominator interval reaches 0, a varying
//! without a declared range, a derivative) is an E0800 error naming the expression.

use crate::diag::{Code, Diagnostic, Diagnostics};
use crate::ir::{
    BinaryOp, Builtin, ConstValue, Expr, Handle, Input, ParamKind, ParamRange, Surface, Type,
    UnaryOp, Value, View,
};

/// The range of one value: an interval per component (bools: 0 and 1; a known outcome has
/// `lo == hi`), and for vectors an interval of the length.
#[derive(Debug, Clone, PartialEq)]
pub struct RangeInfo {
    pub lo: Vec<f64>,
    pub hi: Vec<f64>,
    /// `Some((lo, hi))` for vectors: `lo ≤ |v| ≤ hi` (intersected with what the component
    /// box implies); `None` for scalars.
    pub length: Option<(f64, f64)>,
}

impl RangeInfo {
    pub fn scalar(lo: f64, hi: f64) -> Self {
        RangeInfo {
            lo: vec![lo],
            hi: vec![hi],
            length: None,
        }
    }

    /// A box; vectors get the length interval the box implies.
    pub fn boxed(lo: Vec<f64>, hi: Vec<f64>) -> Self {
        let mut r = RangeInfo {
            lo,
            hi,
            length: None,
        };
        if r.lo.len() > 1 {
            r.length = Some(r.box_length());
        }
        r
    }

    /// A box with a known length interval (intersected with the box's).
    pub fn with_length(lo: Vec<f64>, hi: Vec<f64>, length: (f64, f64)) -> Self {
        let mut r = RangeInfo::boxed(lo, hi);
        if let Some((a, b)) = r.length {
            r.length = Some((a.max(length.0), b.min(length.1).max(a.max(length.0))));
        }
        r
    }

    pub fn components(&self) -> usize {
        self.lo.len()
    }

    pub fn iv(&self, i: usize) -> Iv {
        Iv::new(self.lo[i], self.hi[i])
    }

    /// The largest magnitude of component `i`.
    pub fn mag_i(&self, i: usize) -> f64 {
        self.lo[i].abs().max(self.hi[i].abs())
    }

    /// The largest magnitude of any component.
    pub fn mag(&self) -> f64 {
        (0..self.components())
            .map(|i| self.mag_i(i))
            .fold(0.0, f64::max)
    }

    /// An upper bound of the Euclidean length (the magnitude for scalars).
    pub fn len_hi(&self) -> f64 {
        match self.length {
            Some((_, hi)) => hi,
            None => self.box_length().1,
        }
    }

    /// A lower bound of the Euclidean length.
    pub fn len_lo(&self) -> f64 {
        match self.length {
            Some((lo, _)) => lo,
            None => self.box_length().0,
        }
    }

    /// A bool whose outcome is known.
    pub fn known_bool(&self) -> Option<bool> {
        (self.lo[0] == self.hi[0]).then_some(self.lo[0] != 0.0)
    }

    fn box_length(&self) -> (f64, f64) {
        let mut lo2 = 0.0;
        let mut hi2 = 0.0;
        for i in 0..self.components() {
            lo2 += self.iv(i).dist0().powi(2);
            hi2 += self.mag_i(i).powi(2);
        }
        (lo2.sqrt(), hi2.sqrt())
    }

    /// The hull of two ranges of one type.
    pub fn union(&self, other: &RangeInfo) -> RangeInfo {
        let lo = self
            .lo
            .iter()
            .zip(&other.lo)
            .map(|(a, b)| a.min(*b))
            .collect();
        let hi = self
            .hi
            .iter()
            .zip(&other.hi)
            .map(|(a, b)| a.max(*b))
            .collect();
        match (self.length, other.length) {
            (Some(a), Some(b)) => RangeInfo::with_length(lo, hi, (a.0.min(b.0), a.1.max(b.1))),
            _ => RangeInfo::boxed(lo, hi),
        }
    }

    /// The same box without length facts (what a fixed-point approximation keeps).
    pub fn box_only(&self) -> RangeInfo {
        RangeInfo::boxed(self.lo.clone(), self.hi.clone())
    }

    /// Every component widened by `e` on both sides.
    pub fn widened(&self, e: f64) -> RangeInfo {
        RangeInfo::boxed(
            self.lo.iter().map(|x| x - e).collect(),
            self.hi.iter().map(|x| x + e).collect(),
        )
    }

    fn bool_known(b: Option<bool>) -> RangeInfo {
        match b {
            Some(true) => RangeInfo::scalar(1.0, 1.0),
            Some(false) => RangeInfo::scalar(0.0, 0.0),
            None => RangeInfo::scalar(0.0, 1.0),
        }
    }
}

/// A closed interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Iv {
    pub lo: f64,
    pub hi: f64,
}

impl Iv {
    pub fn new(lo: f64, hi: f64) -> Self {
        Iv { lo, hi }
    }
    pub fn point(x: f64) -> Self {
        Iv { lo: x, hi: x }
    }
    pub fn plus(self, o: Iv) -> Iv {
        Iv::new(self.lo + o.lo, self.hi + o.hi)
    }
    pub fn minus(self, o: Iv) -> Iv {
        Iv::new(self.lo - o.hi, self.hi - o.lo)
    }
    pub fn negated(self) -> Iv {
        Iv::new(-self.hi, -self.lo)
    }
    pub fn times(self, o: Iv) -> Iv {
        let p = [
            self.lo * o.lo,
            self.lo * o.hi,
            self.hi * o.lo,
            self.hi * o.hi,
        ];
        Iv::new(
            p.iter().copied().fold(f64::INFINITY, f64::min),
            p.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        )
    }
    pub fn scale(self, k: f64) -> Iv {
        self.times(Iv::point(k))
    }
    /// `self / o`; `None` when `o` reaches 0.
    pub fn over(self, o: Iv) -> Option<Iv> {
        if o.lo <= 0.0 && o.hi >= 0.0 {
            return None;
        }
        Some(self.times(Iv::new(1.0 / o.hi, 1.0 / o.lo)))
    }
    pub fn abs(self) -> Iv {
        if self.lo >= 0.0 {
            self
        } else if self.hi <= 0.0 {
            self.negated()
        } else {
            Iv::new(0.0, self.mag())
        }
    }
    pub fn min(self, o: Iv) -> Iv {
        Iv::new(self.lo.min(o.lo), self.hi.min(o.hi))
    }
    pub fn max(self, o: Iv) -> Iv {
        Iv::new(self.lo.max(o.lo), self.hi.max(o.hi))
    }
    pub fn mag(self) -> f64 {
        self.lo.abs().max(self.hi.abs())
    }
    /// The distance of the interval from 0.
    pub fn dist0(self) -> f64 {
        if self.lo > 0.0 {
            self.lo
        } else if self.hi < 0.0 {
            -self.hi
        } else {
            0.0
        }
    }
    pub fn hull(self, o: Iv) -> Iv {
        Iv::new(self.lo.min(o.lo), self.hi.max(o.hi))
    }
    pub fn intersect(self, o: Iv) -> Iv {
        let lo = self.lo.max(o.lo);
        let hi = self.hi.min(o.hi);
        if lo <= hi { Iv::new(lo, hi) } else { self }
    }
    /// `x^n` over the interval.
    pub fn powi(self, n: u64) -> Iv {
        let p = |x: f64| crate::ir::builtins::powi(x, n);
        if n == 0 {
            Iv::point(1.0)
        } else if n % 2 == 1 || self.lo >= 0.0 {
            Iv::new(p(self.lo), p(self.hi)).hull(Iv::new(p(self.hi), p(self.lo)))
        } else if self.hi <= 0.0 {
            Iv::new(p(self.hi), p(self.lo))
        } else {
            Iv::new(0.0, p(self.mag()))
        }
    }
}

/// The documented accuracy limits of the ill-conditioned built-ins, used when the operand's
/// range does not bound it away from 0 (the warning W0800 names them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DomainLimits {
    /// `normalize(v)` is accurate for `|v| ≥` this (default 2^-2: interpolated unit normals
    /// rarely get shorter than about half — the midpoint of two unit normals 120° apart has
    /// length 0.5 — and each halving of the limit costs about one more fraction bit in the
    /// vector and everything computed from it).
    pub normalize_min_length: f64,
    /// `inversesqrt(x)` is accurate for `x ≥` this (default 2^-12).
    pub inversesqrt_min: f64,
}

impl Default for DomainLimits {
    fn default() -> Self {
        DomainLimits {
            normalize_min_length: 0.25,
            inversesqrt_min: 1.0 / 4096.0,
        }
    }
}

/// The result of range analysis.
#[derive(Debug, Clone)]
pub struct Ranges {
    /// Per value, indexed by the value's handle index.
    pub ranges: Vec<RangeInfo>,
    /// Per value: for `normalize`, the length it is accurate from; for `inversesqrt`, the
    /// smallest operand it is accurate for. `None` elsewhere.
    pub limits: Vec<Option<f64>>,
    /// The W0800 warnings.
    pub warnings: Diagnostics,
}

/// Ranges of the built-in inputs under a view.
pub fn input_range(input: Input, view: &View) -> RangeInfo {
    let w = view.width as f64;
    let h = view.height as f64;
    // Pixel centers: the first is at 0.5, the last at size − 0.5.
    let (x0, x1) = (0.5, (w - 0.5).max(0.5));
    let (y0, y1) = (0.5, (h - 0.5).max(0.5));
    match input {
        Input::Screen => RangeInfo::boxed(vec![x0, y0], vec![x1, y1]),
        Input::Depth => RangeInfo::scalar(0.0, 1.0),
        Input::EyeSlope => {
            // Affine in the position: its ends are at the first and last pixel centers.
            let (a, b) = (view.eye_slope([x0, y0]), view.eye_slope([x1, y1]));
            RangeInfo::boxed(
                vec![a[0].min(b[0]), a[1].min(b[1])],
                vec![a[0].max(b[0]), a[1].max(b[1])],
            )
        }
        Input::Position | Input::Incident => {
            let a = view.eye_slope([x0, y0]);
            let b = view.eye_slope([x1, y1]);
            let sx = Iv::new(a[0].min(b[0]), a[0].max(b[0]));
            let sy = Iv::new(a[1].min(b[1]), a[1].max(b[1]));
            let smax2 = sx.mag().powi(2) + sy.mag().powi(2);
            let smin2 = sx.dist0().powi(2) + sy.dist0().powi(2);
            if input == Input::Position {
                let d = Iv::new(view.near, view.far);
                let x = sx.times(d);
                let y = sy.times(d);
                let len = (
                    view.near * (1.0 + smin2).sqrt(),
                    view.far * (1.0 + smax2).sqrt(),
                );
                RangeInfo::with_length(
                    vec![x.lo, y.lo, -view.far],
                    vec![x.hi, y.hi, -view.near],
                    len,
                )
            } else {
                // I = (sx, sy, −1)/√(1 + sx² + sy²): each of x and y is largest where the
                // other slope is 0.
                let f = |s: f64| s / (1.0 + s * s).sqrt();
                let z = Iv::new(-1.0 / (1.0 + smin2).sqrt(), -1.0 / (1.0 + smax2).sqrt());
                RangeInfo::with_length(
                    vec![f(sx.lo), f(sy.lo), z.lo],
                    vec![f(sx.hi), f(sy.hi), z.hi],
                    (1.0, 1.0),
                )
            }
        }
    }
}

/// Why a value has no bound (the message of an E0800).
#[derive(Debug, Clone, PartialEq)]
pub struct Unbounded {
    pub message: String,
    pub note: String,
}

fn unbounded(message: impl Into<String>, note: impl Into<String>) -> Unbounded {
    Unbounded {
        message: message.into(),
        note: note.into(),
    }
}

const CLAMP_NOTE: &str = "bound it with a `clamp`, e.g. `clamp(x, 0.01, 1.0)`, or declare the range of the parameters it comes from with `in [lo, hi]`";

/// Propagates ranges through every value of `surface`.
pub fn analyze_ranges(
    surface: &Surface,
    view: &View,
    limits: &DomainLimits,
) -> Result<Ranges, Diagnostics> {
    analyze_ranges_with(surface, view, limits, &[])
}

/// A range that the rewrite which made a value proves for its exact value on in-domain
/// pixels, beyond what intervals can find: `num·(1/q)` of a perspective varying is the
/// varying itself, within its declared range, although `num` and `q` are bounded apart
/// (their correlation, `num = u·q`, is not an interval fact). Every component lies in `[lo,
/// hi]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fact {
    pub value: Handle<Value>,
    pub lo: f64,
    pub hi: f64,
}

/// [`analyze_ranges`] with [`Fact`]s: each fact's value gets its interval range intersected
/// with the fact (widened by a relative 1e-12 for the oracle's own f64 rounding of the
/// identity).
pub fn analyze_ranges_with(
    surface: &Surface,
    view: &View,
    limits: &DomainLimits,
    facts: &[Fact],
) -> Result<Ranges, Diagnostics> {
    let (ranges, _, errors) = walk(surface, view, limits, facts);
    if errors.has_errors() {
        return Err(errors);
    }
    Ok(ranges)
}

/// The ranges of the values whose range is bounded (`None` for the others and what they
/// feed): for rewrites that use what is known even where the analysis will refuse the
/// surface.
pub fn bounded_ranges(
    surface: &Surface,
    view: &View,
    limits: &DomainLimits,
) -> Vec<Option<RangeInfo>> {
    let (ranges, poisoned, _) = walk(surface, view, limits, &[]);
    ranges
        .ranges
        .into_iter()
        .zip(poisoned)
        .map(|(r, p)| (!p).then_some(r))
        .collect()
}

/// Every value's range (a placeholder where poisoned), which values are poisoned (unbounded,
/// or fed by one), and the errors.
fn walk(
    surface: &Surface,
    view: &View,
    limits: &DomainLimits,
    facts: &[Fact],
) -> (Ranges, Vec<bool>, Diagnostics) {
    let n = surface.values.len();
    let mut ranges: Vec<RangeInfo> = Vec::with_capacity(n);
    let mut limit_of = vec![None; n];
    let mut poisoned = vec![false; n];
    let mut errors = Diagnostics::new();
    let mut warnings = Diagnostics::new();
    for (h, value) in surface.values.iter() {
        let operands = value.expr.operands();
        if operands.iter().any(|o| poisoned[o.index()]) {
            poisoned[h.index()] = true;
            ranges.push(placeholder(value.ty));
            continue;
        }
        let ops: Vec<&RangeInfo> = operands.iter().map(|o| &ranges[o.index()]).collect();
        let limit = domain_limit(surface, value, &ops, limits);
        if let Some((lim, warn)) = limit {
            limit_of[h.index()] = Some(lim);
            if let Some(message) = warn {
                let note = match value.expr {
                    Expr::Call {
                        fun: Builtin::Normalize,
                        ..
                    } => {
                        "declare the vector's length with `length in [a, b]` (a > 0) to set the limit"
                    }
                    _ => "bound the operand away from 0 with a `clamp` or a declared range",
                };
                warnings.push(
                    Diagnostic::new(Code::IllConditioned, surface.values.span(h), message)
                        .with_label("ill-conditioned near 0")
                        .with_note(note),
                );
            }
        }
        let result = match &value.expr {
            Expr::Literal(c) => Ok(literal_range(c)),
            Expr::Param(p) => param_range(surface, *p),
            Expr::Input(input) => Ok(input_range(*input, view)),
            Expr::Derivative { param, .. } => Err(unbounded(
                format!(
                    "the range of the derivative of `{}` cannot be bounded",
                    surface.params[*param].name
                ),
                "clamp the `fwidth` result, e.g. `clamp(fwidth(uv), vec2(0.0), vec2(1.0))`",
            )),
            expr => apply(expr, value.ty, &ops, limit_of[h.index()]).map(|r| {
                match self_scaled(surface, h) {
                    Some(len) => scaled_to(r, len),
                    None => r,
                }
            }),
        };
        let result = result.map(|mut r| {
            for f in facts.iter().filter(|f| f.value == h) {
                let slack = |x: f64| 1e-12 * x.abs().max(1.0);
                for i in 0..r.components() {
                    let (lo, hi) = (
                        r.lo[i].max(f.lo - slack(f.lo)),
                        r.hi[i].min(f.hi + slack(f.hi)),
                    );
                    if lo <= hi {
                        (r.lo[i], r.hi[i]) = (lo, hi);
                    }
                }
                if let Some(len) = r.length {
                    r = RangeInfo::with_length(r.lo.clone(), r.hi.clone(), len);
                }
            }
            r
        });
        match result {
            Ok(r) => ranges.push(r),
            Err(u) => {
                errors.push(
                    Diagnostic::new(Code::UnboundedRange, surface.values.span(h), u.message)
                        .with_label("unbounded")
                        .with_note(u.note),
                );
                poisoned[h.index()] = true;
                ranges.push(placeholder(value.ty));
            }
        }
    }
    let ranges = Ranges {
        ranges,
        limits: limit_of,
        warnings,
    };
    (ranges, poisoned, errors)
}

fn placeholder(ty: Type) -> RangeInfo {
    let k = ty.components();
    RangeInfo::boxed(vec![0.0; k], vec![0.0; k])
}

fn literal_range(c: &ConstValue) -> RangeInfo {
    let v = c.components();
    RangeInfo::boxed(v.clone(), v)
}

fn param_range(surface: &Surface, p: usize) -> Result<RangeInfo, Unbounded> {
    let param = &surface.params[p];
    let k = param.ty.components();
    if param.ty == Type::Texture {
        return Ok(RangeInfo::scalar(0.0, 0.0));
    }
    match param.range {
        Some(ParamRange::Interval { lo, hi }) => Ok(RangeInfo::boxed(vec![lo; k], vec![hi; k])),
        Some(ParamRange::Unit) => Ok(RangeInfo::with_length(
            vec![-1.0; k],
            vec![1.0; k],
            (1.0, 1.0),
        )),
        Some(ParamRange::Length { lo, hi }) => {
            Ok(RangeInfo::with_length(vec![-hi; k], vec![hi; k], (lo, hi)))
        }
        None => match (param.kind, param.default) {
            // A uniform left symbolic still has its default as its only value.
            (ParamKind::Uniform, Some(d)) => Ok(literal_range(&d)),
            _ => Err(unbounded(
                format!("the range of `{}` is not declared", param.name),
                format!(
                    "declare it, e.g. `varying {}: {} in [0, 1]`",
                    param.name, param.ty
                ),
            )),
        },
    }
}

/// For `normalize` and `inversesqrt`: the accuracy limit, and a warning message when the
/// operand's range reaches below it.
fn domain_limit(
    surface: &Surface,
    value: &Value,
    ops: &[&RangeInfo],
    limits: &DomainLimits,
) -> Option<(f64, Option<String>)> {
    let Expr::Call { fun, args } = &value.expr else {
        return None;
    };
    match fun {
        Builtin::Normalize => {
            let len_lo = ops[0].len_lo();
            let declared = matches!(
                surface.values[args[0]].expr,
                Expr::Param(p) if matches!(surface.params[p].range, Some(ParamRange::Length { lo, .. }) if lo > 0.0)
            );
            let default = limits.normalize_min_length;
            if len_lo >= default || (declared && len_lo > 0.0) {
                Some((len_lo, None))
            } else {
                Some((
                    default,
                    Some(format!(
                        "`normalize` is accurate only for vectors of length at least {} (2^{}, the documented default, chosen for interpolated unit normals); this vector's length can be smaller, and shorter ones are out of its domain",
                        default,
                        default.log2().round()
                    )),
                ))
            }
        }
        Builtin::InverseSqrt => {
            let lo = (0..ops[0].components())
                .map(|i| ops[0].lo[i])
                .fold(f64::INFINITY, f64::min);
            let default = limits.inversesqrt_min;
            if lo >= default {
                Some((lo, None))
            } else {
                Some((
                    default,
                    Some(format!(
                        "`inversesqrt` is accurate only for operands of at least {} (2^{}); this operand can be smaller, and smaller ones are out of its domain",
                        default,
                        default.log2().round()
                    )),
                ))
            }
        }
        _ => None,
    }
}

/// The range rule of one non-leaf expression, given its operands' ranges and (for
/// `normalize` and `inversesqrt`) its accuracy limit. A leaf, or operand ranges that do not
/// match the expression's operands, is an error, not a panic. Also used by the precision analysis on
/// the bounds of the fixed-point operands.
pub fn apply(
    expr: &Expr,
    ty: Type,
    ops: &[&RangeInfo],
    limit: Option<f64>,
) -> Result<RangeInfo, Unbounded> {
    let k = ty.components();
    let each = |f: &dyn Fn(usize) -> Iv| {
        let ivs: Vec<Iv> = (0..k).map(f).collect();
        RangeInfo::boxed(
            ivs.iter().map(|i| i.lo).collect(),
            ivs.iter().map(|i| i.hi).collect(),
        )
    };
    let arity_ok = match expr {
        Expr::Call { fun, args } => fun.arity().contains(&args.len()),
        _ => true,
    };
    if ops.len() != expr.operands().len() || !arity_ok {
        return Err(unbounded(
            format!(
                "a rule given {} operand ranges for an operation of {}",
                ops.len(),
                expr.operands().len()
            ),
            "a bug of the caller: pass one range per operand",
        ));
    }
    Ok(match expr {
        // A leaf's range is its declaration's or its input's ([`analyze_ranges`]), not a rule's.
        Expr::Literal(_) | Expr::Param(_) | Expr::Input(_) | Expr::Derivative { .. } => {
            return Err(unbounded(
                "a leaf value has no range rule",
                "leaves take their ranges from their declarations (analyze_ranges)",
            ));
        }
        Expr::Compose(_) => RangeInfo::boxed(
            ops.iter().map(|r| r.lo[0]).collect(),
            ops.iter().map(|r| r.hi[0]).collect(),
        ),
        Expr::Splat { size, .. } => {
            let s = ops[0].iv(0);
            let n = *size as usize;
            let root = (n as f64).sqrt();
            RangeInfo::with_length(
                vec![s.lo; n],
                vec![s.hi; n],
                (root * s.dist0(), root * s.mag()),
            )
        }
        Expr::Extract { index, .. } => {
            let i = *index as usize;
            RangeInfo::scalar(ops[0].lo[i], ops[0].hi[i])
        }
        Expr::Unary { op, .. } => match op {
            UnaryOp::Neg => {
                let r = each(&|i| ops[0].iv(i).negated());
                keep_length(r, ops[0].length)
            }
            UnaryOp::Not => RangeInfo::bool_known(ops[0].known_bool().map(|b| !b)),
            UnaryOp::IntToFloat => ops[0].clone(),
        },
        // A value times itself is a square: never negative (`th * th`), so `1 − th²` is at
        // most 1 and a later `max(…, 0)` bounds it on both sides.
        Expr::Binary {
            op: BinaryOp::Mul,
            lhs,
            rhs,
        } if lhs == rhs => each(&|i| ops[0].iv(i).powi(2)),
        Expr::Binary { op, .. } => binary(*op, ty, ops)?,
        Expr::Select { .. } => ops[1].union(ops[2]),
        // `dot(v, v)` is `|v|²`: the length facts bound it, and it is never negative.
        Expr::Call {
            fun: Builtin::Dot,
            args,
        } if args.len() == 2 && args[0] == args[1] => {
            let v = ops[0];
            let sum = (0..v.components())
                .map(|i| v.iv(i).powi(2))
                .fold(Iv::point(0.0), |a, b| a.plus(b));
            let len = Iv::new(v.len_lo() * v.len_lo(), v.len_hi() * v.len_hi());
            let d = sum.intersect(len);
            RangeInfo::scalar(d.lo, d.hi)
        }
        Expr::Call { fun, .. } => call(*fun, ty, ops, limit)?,
    })
}

/// A vector divided by at least its own length, or times `inversesqrt` of its own squared
/// length: `v / max(length(v), k)`, `v / length(v)`, `v * inversesqrt(dot(v, v))` (the
/// scalar splat or not). Returns the length bound of the result: at most 1 (the machine's
/// `inversesqrt` clamps its operand from below, which only shortens the result).
fn self_scaled(surface: &Surface, h: Handle<Value>) -> Option<f64> {
    let vals = &surface.values;
    let unsplat = |x: Handle<Value>| match vals[x].expr {
        Expr::Splat { value, .. } => value,
        _ => x,
    };
    let is_length_of = |x: Handle<Value>, v: Handle<Value>| match &vals[x].expr {
        Expr::Call {
            fun: Builtin::Length,
            args,
        } => args[0] == v,
        Expr::Call {
            fun: Builtin::Max,
            args,
        } => args.iter().any(
            |&a| matches!(&vals[a].expr, Expr::Call { fun: Builtin::Length, args: l } if l[0] == v),
        ),
        _ => false,
    };
    let is_rsqrt_of = |x: Handle<Value>, v: Handle<Value>| match &vals[x].expr {
        Expr::Call {
            fun: Builtin::InverseSqrt,
            args,
        } => {
            matches!(&vals[args[0]].expr, Expr::Call { fun: Builtin::Dot, args: d } if d[0] == v && d[1] == v)
        }
        _ => false,
    };
    if vals[h].ty.components() < 2 {
        return None;
    }
    match vals[h].expr {
        Expr::Binary {
            op: BinaryOp::Div,
            lhs,
            rhs,
        } if is_length_of(unsplat(rhs), lhs) => Some(1.0),
        Expr::Binary {
            op: BinaryOp::Mul,
            lhs,
            rhs,
        } if is_rsqrt_of(unsplat(rhs), lhs) || is_rsqrt_of(unsplat(lhs), rhs) => Some(1.0),
        _ => None,
    }
}

/// `r` with its length at most `len` (components within `[−len, len]`).
fn scaled_to(r: RangeInfo, len: f64) -> RangeInfo {
    let lo: Vec<f64> = r.lo.iter().map(|&x| x.max(-len)).collect();
    let hi: Vec<f64> = r.hi.iter().map(|&x| x.min(len)).collect();
    let (l0, _) = r.length.unwrap_or((0.0, len));
    RangeInfo::with_length(lo, hi, (l0.min(len), len))
}

/// An interval widened by a relative 1e-9 (more than any f64 rounding of its ends, far less
/// than any machine LSB).
fn jitter(lo: f64, hi: f64) -> (f64, f64) {
    (lo - 1e-9 * (1.0 + lo.abs()), hi + 1e-9 * (1.0 + hi.abs()))
}

fn keep_length(mut r: RangeInfo, length: Option<(f64, f64)>) -> RangeInfo {
    if let (Some(l), Some(b)) = (length, r.length) {
        r.length = Some((b.0.max(l.0), b.1.min(l.1)));
    }
    r
}

fn binary(op: BinaryOp, ty: Type, ops: &[&RangeInfo]) -> Result<RangeInfo, Unbounded> {
    let (a, b) = (ops[0], ops[1]);
    let k = ty.components();
    let each = |f: &dyn Fn(Iv, Iv) -> Iv| {
        let ivs: Vec<Iv> = (0..k).map(|i| f(a.iv(i), b.iv(i))).collect();
        RangeInfo::boxed(
            ivs.iter().map(|i| i.lo).collect(),
            ivs.iter().map(|i| i.hi).collect(),
        )
    };
    let (x, y) = (a.iv(0), b.iv(0));
    Ok(match op {
        BinaryOp::Add | BinaryOp::Sub => {
            let r = each(&|p, q| {
                if op == BinaryOp::Add {
                    p.plus(q)
                } else {
                    p.minus(q)
                }
            });
            if k > 1 {
                // |a ± b| ≤ |a| + |b| and ≥ ||a| − |b||.
                let lo = (a.len_lo() - b.len_hi())
                    .max(b.len_lo() - a.len_hi())
                    .max(0.0);
                keep_length(r, Some((lo, a.len_hi() + b.len_hi())))
            } else {
                r
            }
        }
        BinaryOp::Mul => each(&|p, q| p.times(q)),
        BinaryOp::Div => {
            let mut lo = Vec::with_capacity(k);
            let mut hi = Vec::with_capacity(k);
            for i in 0..k {
                let q = a.iv(i).over(b.iv(i)).ok_or_else(|| {
                    unbounded(
                        format!(
                            "the range of this division cannot be bounded: its denominator lies in [{}, {}], which includes 0",
                            fmt_num(b.lo[i]),
                            fmt_num(b.hi[i])
                        ),
                        CLAMP_NOTE,
                    )
                })?;
                lo.push(q.lo);
                hi.push(q.hi);
            }
            RangeInfo::boxed(lo, hi)
        }
        BinaryOp::Lt => RangeInfo::bool_known(lt(x, y)),
        BinaryOp::Le => RangeInfo::bool_known(le(x, y)),
        BinaryOp::Gt => RangeInfo::bool_known(lt(y, x)),
        BinaryOp::Ge => RangeInfo::bool_known(le(y, x)),
        BinaryOp::Eq => RangeInfo::bool_known(eq(x, y)),
        BinaryOp::Ne => RangeInfo::bool_known(eq(x, y).map(|e| !e)),
        BinaryOp::And => RangeInfo::bool_known(match (a.known_bool(), b.known_bool()) {
            (Some(false), _) | (_, Some(false)) => Some(false),
            (Some(true), Some(true)) => Some(true),
            _ => None,
        }),
        BinaryOp::Or => RangeInfo::bool_known(match (a.known_bool(), b.known_bool()) {
            (Some(true), _) | (_, Some(true)) => Some(true),
            (Some(false), Some(false)) => Some(false),
            _ => None,
        }),
    })
}

fn lt(x: Iv, y: Iv) -> Option<bool> {
    if x.hi < y.lo {
        Some(true)
    } else if x.lo >= y.hi {
        Some(false)
    } else {
        None
    }
}

fn le(x: Iv, y: Iv) -> Option<bool> {
    if x.hi <= y.lo {
        Some(true)
    } else if x.lo > y.hi {
        Some(false)
    } else {
        None
    }
}

fn eq(x: Iv, y: Iv) -> Option<bool> {
    if x.hi < y.lo || y.hi < x.lo {
        Some(false)
    } else if x.lo == x.hi && y.lo == y.hi {
        Some(x.lo == y.lo)
    } else {
        None
    }
}

/// A number as users read it in messages.
pub fn fmt_num(x: f64) -> String {
    if x == x.trunc() && x.abs() < 1e15 {
        format!("{x:.1}")
    } else {
        format!("{x}")
    }
}

/// The range of `sin` over an interval (tight when the interval is shorter than a period).
pub fn sin_range(x: Iv) -> Iv {
    use std::f64::consts::{FRAC_PI_2, TAU};
    if x.hi - x.lo >= TAU || x.lo.is_nan() || x.hi.is_nan() {
        return Iv::new(-1.0, 1.0);
    }
    let mut r = Iv::new(x.lo.sin(), x.lo.sin()).hull(Iv::point(x.hi.sin()));
    // A crest at π/2 + 2πk or a trough at −π/2 + 2πk inside the interval.
    let contains = |c: f64| {
        let k = ((x.lo - c) / TAU).ceil();
        c + k * TAU <= x.hi
    };
    if contains(FRAC_PI_2) {
        r.hi = 1.0;
    }
    if contains(-FRAC_PI_2) {
        r.lo = -1.0;
    }
    Iv::new(r.lo.max(-1.0), r.hi.min(1.0))
}

fn call(
    fun: Builtin,
    ty: Type,
    ops: &[&RangeInfo],
    limit: Option<f64>,
) -> Result<RangeInfo, Unbounded> {
    let k = ty.components();
    let each = |f: &dyn Fn(usize) -> Iv| {
        let ivs: Vec<Iv> = (0..k).map(f).collect();
        RangeInfo::boxed(
            ivs.iter().map(|i| i.lo).collect(),
            ivs.iter().map(|i| i.hi).collect(),
        )
    };
    let dot_iv = |a: &RangeInfo, b: &RangeInfo| {
        let mut s = Iv::point(0.0);
        for i in 0..a.components() {
            s = s.plus(a.iv(i).times(b.iv(i)));
        }
        let cap = a.len_hi() * b.len_hi();
        s.intersect(Iv::new(-cap, cap))
    };
    Ok(match fun {
        Builtin::Abs => each(&|i| ops[0].iv(i).abs()),
        Builtin::Min => each(&|i| ops[0].iv(i).min(ops[1].iv(i))),
        Builtin::Max => each(&|i| ops[0].iv(i).max(ops[1].iv(i))),
        Builtin::Clamp => each(&|i| ops[0].iv(i).max(ops[1].iv(i)).min(ops[2].iv(i))),
        Builtin::Mix => each(&|i| {
            let (a, b, t) = (ops[0].iv(i), ops[1].iv(i), ops[2].iv(i));
            let r = a.plus(t.times(b.minus(a)));
            if t.lo >= 0.0 && t.hi <= 1.0 {
                r.intersect(a.hull(b))
            } else {
                r
            }
        }),
        Builtin::Step => each(&|i| {
            let (edge, x) = (ops[0].iv(i), ops[1].iv(i));
            match lt(x, edge) {
                Some(true) => Iv::point(0.0),
                Some(false) => Iv::point(1.0),
                None => Iv::new(0.0, 1.0),
            }
        }),
        Builtin::Smoothstep => each(&|i| {
            let (e0, e1, x) = (ops[0].iv(i), ops[1].iv(i), ops[2].iv(i));
            if e0.lo == e0.hi && e1.lo == e1.hi && e1.lo > e0.lo {
                let s = |v: f64| {
                    crate::ir::builtins::eval(Builtin::Smoothstep, &[&[e0.lo], &[e1.lo], &[v]])[0]
                };
                Iv::new(s(x.lo), s(x.hi))
            } else {
                Iv::new(0.0, 1.0)
            }
        }),
        // Both jump at the integers: an operand whose range touches one (`fract(length(I))`,
        // exactly 1 in reals) can land on either side in the oracle's f64 and on the machine,
        // so the ends are taken a relative 1e-9 wider before the jump is located.
        Builtin::Floor => each(&|i| {
            let (lo, hi) = jitter(ops[0].lo[i], ops[0].hi[i]);
            Iv::new(lo.floor(), hi.floor())
        }),
        Builtin::Fract => each(&|i| {
            let (lo, hi) = jitter(ops[0].lo[i], ops[0].hi[i]);
            if lo.floor() == hi.floor() {
                Iv::new(lo - lo.floor(), hi - hi.floor())
            } else {
                Iv::new(0.0, 1.0)
            }
        }),
        Builtin::Sqrt => {
            each(&|i| Iv::new(ops[0].lo[i].max(0.0).sqrt(), ops[0].hi[i].max(0.0).sqrt()))
        }
        Builtin::InverseSqrt => {
            let lim = limit.unwrap_or(0.0);
            let mut lo = Vec::with_capacity(k);
            let mut hi = Vec::with_capacity(k);
            for i in 0..k {
                let a = ops[0].lo[i].max(lim);
                let b = ops[0].hi[i].max(lim);
                if a <= 0.0 {
                    return Err(unbounded(
                        "the range of this `inversesqrt` cannot be bounded: its operand can be 0",
                        CLAMP_NOTE,
                    ));
                }
                lo.push(1.0 / b.sqrt());
                hi.push(1.0 / a.sqrt());
            }
            RangeInfo::boxed(lo, hi)
        }
        Builtin::Pow => {
            let n = exponent(ops[1])?;
            each(&|i| ops[0].iv(i).powi(n))
        }
        Builtin::Sin => each(&|i| sin_range(ops[0].iv(i))),
        Builtin::Cos => {
            each(&|i| sin_range(ops[0].iv(i).plus(Iv::point(std::f64::consts::FRAC_PI_2))))
        }
        Builtin::Dot => {
            let d = dot_iv(ops[0], ops[1]);
            RangeInfo::scalar(d.lo, d.hi)
        }
        Builtin::Cross => {
            let (a, b) = (ops[0], ops[1]);
            let c = |i: usize, j: usize| a.iv(i).times(b.iv(j)).minus(a.iv(j).times(b.iv(i)));
            let cap = a.len_hi() * b.len_hi();
            let cs = [c(1, 2), c(2, 0), c(0, 1)].map(|x| x.intersect(Iv::new(-cap, cap)));
            RangeInfo::with_length(
                cs.iter().map(|x| x.lo).collect(),
                cs.iter().map(|x| x.hi).collect(),
                (0.0, cap),
            )
        }
        Builtin::Length => RangeInfo::scalar(ops[0].len_lo(), ops[0].len_hi()),
        Builtin::Normalize => {
            let v = ops[0];
            let lim = limit.unwrap_or(0.0);
            let len = Iv::new(v.len_lo().max(lim), v.len_hi().max(lim));
            if len.lo <= 0.0 {
                return Err(unbounded(
                    "the range of this `normalize` cannot be bounded",
                    CLAMP_NOTE,
                ));
            }
            let unit = Iv::new(-1.0, 1.0);
            let ivs: Vec<Iv> = (0..k)
                .map(|i| v.iv(i).over(len).map_or(unit, |q| q.intersect(unit)))
                .collect();
            RangeInfo::with_length(
                ivs.iter().map(|x| x.lo).collect(),
                ivs.iter().map(|x| x.hi).collect(),
                (1.0, 1.0),
            )
        }
        Builtin::Reflect => {
            let (i, n) = (ops[0], ops[1]);
            let d = dot_iv(n, i).scale(2.0);
            let ivs: Vec<Iv> = (0..k).map(|j| i.iv(j).minus(d.times(n.iv(j)))).collect();
            let lo = ivs.iter().map(|x| x.lo).collect();
            let hi = ivs.iter().map(|x| x.hi).collect();
            if n.length == Some((1.0, 1.0)) {
                // A reflection in a unit normal keeps the length.
                let (a, b) = (i.len_lo(), i.len_hi());
                let mut r = RangeInfo::with_length(lo, hi, (a, b));
                for j in 0..k {
                    r.lo[j] = r.lo[j].max(-b);
                    r.hi[j] = r.hi[j].min(b);
                }
                r
            } else {
                RangeInfo::boxed(lo, hi)
            }
        }
        Builtin::Sample => RangeInfo::boxed(vec![0.0; 3], vec![1.0; 3]),
    })
}

/// The exponent of a `pow`: a known non-negative integer after binding.
pub fn exponent(r: &RangeInfo) -> Result<u64, Unbounded> {
    let (lo, hi) = (r.lo[0], r.hi[0]);
    if lo == hi && lo >= 0.0 && lo == lo.trunc() {
        Ok(lo as u64)
    } else {
        Err(unbounded(
            "the exponent of this `pow` is not a known non-negative integer",
            "make the exponent a uniform or constant `int`",
        ))
    }
}
