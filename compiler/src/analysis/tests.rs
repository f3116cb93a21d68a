//! Tests of the analysis: interval rules at their edges, unit/length facts, diagnostics, and
//! the exact evaluator against an f64 evaluation on random inputs (every value within its
//! stated bound, no format overflowing, the output within its bound in LSBs).

use super::fixed::{self, RealInputs};
use super::*;
use crate::diag::Code;
use crate::interp::Rng;
use crate::ir::builder::Builder;
use crate::ir::{
    BinaryOp, Builtin, ConstValue, Expr, Handle, Input, Param, ParamKind, ParamRange, Surface,
    Type, Value, View, builtins,
};
use crate::span::{FileId, Span};
use proptest::prelude::*;

fn sp(i: usize) -> Span {
    Span::new(FileId(0), i, i + 1)
}

fn varying(name: &str, ty: Type, range: Option<ParamRange>) -> Param {
    Param {
        name: name.into(),
        span: sp(0),
        kind: ParamKind::Varying,
        ty,
        range,
        perspective: false,
        default: None,
    }
}

fn iv(lo: f64, hi: f64) -> Option<ParamRange> {
    Some(ParamRange::Interval { lo, hi })
}

/// A small front end for hand-built surfaces.
struct B {
    b: Builder,
    n: usize,
}

impl B {
    fn new(params: Vec<Param>) -> Self {
        B {
            b: Builder::new(params),
            n: 1,
        }
    }
    fn e(&mut self, expr: Expr) -> Handle<Value> {
        self.n += 1;
        self.b.emit(expr, sp(self.n))
    }
    fn param(&mut self, p: usize) -> Handle<Value> {
        self.e(Expr::Param(p))
    }
    fn lit(&mut self, x: f64) -> Handle<Value> {
        self.e(Expr::Literal(ConstValue::Float(x)))
    }
    fn int(&mut self, n: i64) -> Handle<Value> {
        self.e(Expr::Literal(ConstValue::Int(n)))
    }
    fn v3(&mut self, x: [f64; 3]) -> Handle<Value> {
        self.e(Expr::Literal(ConstValue::Vec3(x)))
    }
    fn bin(&mut self, op: BinaryOp, lhs: Handle<Value>, rhs: Handle<Value>) -> Handle<Value> {
        self.e(Expr::Binary { op, lhs, rhs })
    }
    fn call(&mut self, fun: Builtin, args: &[Handle<Value>]) -> Handle<Value> {
        self.e(Expr::Call {
            fun,
            args: args.to_vec(),
        })
    }
    fn splat(&mut self, value: Handle<Value>, size: u8) -> Handle<Value> {
        self.e(Expr::Splat { value, size })
    }
    fn ext(&mut self, vector: Handle<Value>, index: u8) -> Handle<Value> {
        self.e(Expr::Extract { vector, index })
    }
    /// `Σ wᵢ·xᵢ` of scalars, the output of a test surface that uses every value.
    fn weighted_sum(&mut self, terms: &[(f64, Handle<Value>)]) -> Handle<Value> {
        let mut acc: Option<Handle<Value>> = None;
        for &(w, x) in terms {
            let c = self.lit(w);
            let t = self.bin(BinaryOp::Mul, c, x);
            acc = Some(match acc {
                None => t,
                Some(a) => self.bin(BinaryOp::Add, a, t),
            });
        }
        acc.expect("terms")
    }
    fn finish(self, output: Handle<Value>) -> Surface {
        let ty = self.b.ty(output);
        self.b.finish("test".into(), sp(0), ty, output)
    }
}

/// The exact f64 value of every value of a surface for one pixel (by handle index).
fn oracle(plan: &Plan, inputs: &RealInputs) -> Vec<Vec<f64>> {
    let s = &plan.surface;
    let mut out: Vec<Vec<f64>> = Vec::with_capacity(s.values.len());
    for (h, v) in s.values.iter() {
        let get = |o: Handle<Value>| out[o.index()].clone();
        let r = match &v.expr {
            Expr::Literal(c) => c.components(),
            Expr::Param(_) | Expr::Input(_) => fixed::leaf_value(plan, h, inputs).unwrap(),
            Expr::Derivative { .. } => unreachable!(),
            Expr::Compose(parts) => parts.iter().map(|&p| get(p)[0]).collect(),
            Expr::Splat { value, size } => vec![get(*value)[0]; *size as usize],
            Expr::Extract { vector, index } => vec![get(*vector)[*index as usize]],
            Expr::Unary { op, arg } => {
                let a = get(*arg);
                match op {
                    crate::ir::UnaryOp::Neg => a.iter().map(|x| -x).collect(),
                    crate::ir::UnaryOp::Not => vec![(a[0] == 0.0) as u8 as f64],
                    crate::ir::UnaryOp::IntToFloat => a,
                }
            }
            Expr::Binary { op, lhs, rhs } => {
                let (a, b) = (get(*lhs), get(*rhs));
                let z = |f: fn(f64, f64) -> f64| a.iter().zip(&b).map(|(x, y)| f(*x, *y)).collect();
                let bl = |c: bool| vec![c as u8 as f64];
                match op {
                    BinaryOp::Add => z(|x, y| x + y),
                    BinaryOp::Sub => z(|x, y| x - y),
                    BinaryOp::Mul => z(|x, y| x * y),
                    BinaryOp::Div => z(|x, y| x / y),
                    BinaryOp::Lt => bl(a[0] < b[0]),
                    BinaryOp::Le => bl(a[0] <= b[0]),
                    BinaryOp::Gt => bl(a[0] > b[0]),
                    BinaryOp::Ge => bl(a[0] >= b[0]),
                    BinaryOp::Eq => bl(a[0] == b[0]),
                    BinaryOp::Ne => bl(a[0] != b[0]),
                    BinaryOp::And => bl(a[0] != 0.0 && b[0] != 0.0),
                    BinaryOp::Or => bl(a[0] != 0.0 || b[0] != 0.0),
                }
            }
            Expr::Select {
                cond,
                accept,
                reject,
            } => {
                if get(*cond)[0] != 0.0 {
                    get(*accept)
                } else {
                    get(*reject)
                }
            }
            Expr::Call { fun, args } => {
                let a: Vec<Vec<f64>> = args.iter().map(|&o| get(o)).collect();
                let refs: Vec<&[f64]> = a.iter().map(|x| x.as_slice()).collect();
                builtins::eval(*fun, &refs)
            }
        };
        out.push(r);
    }
    out
}

/// Random inputs within the declared ranges; `corner` draws from the ends of the intervals.
fn random_inputs(s: &Surface, view: &View, rng: &mut Rng, corner: bool) -> RealInputs {
    let pick = |rng: &mut Rng, lo: f64, hi: f64| {
        if corner {
            if rng.unit() < 0.5 { lo } else { hi }
        } else {
            rng.range(lo, hi)
        }
    };
    let params = s
        .params
        .iter()
        .map(|p| {
            let k = p.ty.components();
            match p.range {
                Some(ParamRange::Interval { lo, hi }) => {
                    (0..k).map(|_| pick(rng, lo, hi)).collect()
                }
                Some(ParamRange::Unit) => rng.direction(k),
                Some(ParamRange::Length { lo, hi }) => {
                    let l = pick(rng, lo, hi);
                    rng.direction(k).iter().map(|x| x * l).collect()
                }
                None => vec![0.0; k],
            }
        })
        .collect();
    let col = (rng.unit() * view.width as f64)
        .floor()
        .min(view.width as f64 - 1.0);
    let row = (rng.unit() * view.height as f64)
        .floor()
        .min(view.height as f64 - 1.0);
    RealInputs {
        params,
        screen: [col + 0.5, row + 0.5],
        depth: pick(rng, 0.0, 1.0),
        samples: Vec::new(),
    }
}

#[derive(Debug, Default)]
struct Tally {
    checked: usize,
    marginal: usize,
    out_of_domain: usize,
    max_lsb: f64,
}

/// Runs `pixels` random pixels through the exact evaluator and the f64 oracle and asserts
/// the analysis's promises. Returns the tally.
fn check_pixels(plan: &Plan, seed: u64, pixels: usize) -> Tally {
    check_pixels_with(plan, seed, pixels, &|rng, p| {
        random_inputs(&plan.surface, &plan.view, rng, p % 8 == 7)
    })
}

/// [`check_pixels`] on the inputs `draw` makes (from the generator and the pixel's number).
fn check_pixels_with(
    plan: &Plan,
    seed: u64,
    pixels: usize,
    draw: &dyn Fn(&mut Rng, usize) -> RealInputs,
) -> Tally {
    let mut rng = Rng::new(seed);
    let mut tally = Tally::default();
    for p in 0..pixels {
        let inputs = draw(&mut rng, p);
        let exact = oracle(plan, &inputs);
        let raw = fixed::quantize_inputs(plan, &inputs);
        let (values, overflowed) = fixed::eval_pixel_checked(plan, &raw);
        assert!(
            overflowed.is_empty(),
            "values overflow their formats: {overflowed:?}\n{}",
            plan.describe()
        );
        if plan.out_of_domain(&exact) {
            tally.out_of_domain += 1;
            continue;
        }
        if !plan.marginal(&exact).is_empty() {
            tally.marginal += 1;
            continue;
        }
        tally.checked += 1;
        for (h, v) in plan.surface.values.iter() {
            let f = plan.formats[h.index()];
            let got = fixed::components(plan, &values, h);
            for (j, &r) in got.iter().enumerate() {
                let want = exact[h.index()][j];
                if v.ty == Type::Bool {
                    assert_eq!(r as f64, want, "bool {h} differs");
                    continue;
                }
                if !v.ty.is_float_like() {
                    continue;
                }
                let diff = (f.value(r) - want).abs();
                let bound = plan.errors[h.index()] * (1.0 + 1e-9) + 1e-12;
                assert!(
                    diff <= bound,
                    "{h} component {j}: machine {} vs exact {want}: error {diff:e} > bound {bound:e}\ninputs {inputs:?}\n{}",
                    f.value(r),
                    plan.describe()
                );
            }
        }
        let out = plan.surface.output;
        let codes = plan.output_codes(&values);
        let max_code = plan.target.max_code();
        for (j, &q) in codes.iter().enumerate() {
            let v = exact[out.index()][j].clamp(0.0, 1.0);
            let lsb = (q as f64 - max_code * v).abs();
            tally.max_lsb = tally.max_lsb.max(lsb);
            assert!(
                lsb <= plan.output.lsb[j] + 1e-9,
                "output error {lsb} LSB > bound {}",
                plan.output.lsb[j]
            );
        }
    }
    tally
}

fn analyze_default(s: &Surface) -> Plan {
    match analyze(s, &View::default(), Accuracy::default()) {
        Ok(p) => p,
        Err(d) => panic!(
            "analysis failed: {:?}",
            d.iter().map(|d| &d.message).collect::<Vec<_>>()
        ),
    }
}

// ---------------------------------------------------------------- hand-built surfaces

/// docs/language.md's Phong with its uniforms bound to their defaults (as literals).
pub(super) fn phong() -> Surface {
    let mut b = B::new(vec![
        varying("N", Type::Vec3, iv(-1.0, 1.0)),
        varying("kd", Type::Float, iv(0.0, 1.0)),
        varying("ks", Type::Float, iv(0.0, 1.0)),
    ]);
    let n_in = b.param(0);
    let kd = b.param(1);
    let ks = b.param(2);
    let l = b.v3([0.0, 0.0, 1.0]);
    let e = b.v3([0.0, 0.0, -1.0]);
    let light = b.lit(0.9);
    let amb = b.lit(0.1);
    let spec = b.int(128);
    let n = b.call(Builtin::Normalize, &[n_in]);
    let r = b.call(Builtin::Reflect, &[e, n]);
    let ln = b.call(Builtin::Dot, &[l, n]);
    let zero = b.lit(0.0);
    let diffuse = b.call(Builtin::Max, &[ln, zero]);
    let lr = b.call(Builtin::Dot, &[l, r]);
    let zero2 = b.lit(0.0);
    let lr0 = b.call(Builtin::Max, &[lr, zero2]);
    let highlight = b.call(Builtin::Pow, &[lr0, spec]);
    let dl = b.bin(BinaryOp::Mul, diffuse, light);
    let a = b.bin(BinaryOp::Add, amb, dl);
    let akd = b.bin(BinaryOp::Mul, a, kd);
    let hl = b.bin(BinaryOp::Mul, highlight, light);
    let hks = b.bin(BinaryOp::Mul, hl, ks);
    let out = b.bin(BinaryOp::Add, akd, hks);
    b.finish(out)
}

/// Every scalar op and built-in.
fn scalar_ops() -> Surface {
    let mut b = B::new(vec![
        varying("a", Type::Float, iv(-2.0, 3.0)),
        varying("b", Type::Float, iv(0.5, 4.0)),
        varying("t", Type::Float, iv(0.0, 1.0)),
    ]);
    let a = b.param(0);
    let bb = b.param(1);
    let t = b.param(2);
    let add = b.bin(BinaryOp::Add, a, bb);
    let sub = b.bin(BinaryOp::Sub, a, bb);
    let mul = b.bin(BinaryOp::Mul, a, bb);
    let div = b.bin(BinaryOp::Div, a, bb);
    let neg = b.e(Expr::Unary {
        op: crate::ir::UnaryOp::Neg,
        arg: a,
    });
    let abs = b.call(Builtin::Abs, &[a]);
    let min = b.call(Builtin::Min, &[a, bb]);
    let max = b.call(Builtin::Max, &[a, t]);
    let lo = b.lit(-0.5);
    let hi = b.lit(0.75);
    let clamp = b.call(Builtin::Clamp, &[a, lo, hi]);
    let mix = b.call(Builtin::Mix, &[a, bb, t]);
    let sqrt = b.call(Builtin::Sqrt, &[bb]);
    let isq = b.call(Builtin::InverseSqrt, &[bb]);
    let floor = b.call(Builtin::Floor, &[a]);
    let fract = b.call(Builtin::Fract, &[a]);
    let edge = b.lit(0.25);
    let step = b.call(Builtin::Step, &[edge, a]);
    let e0 = b.lit(-1.0);
    let e1 = b.lit(2.0);
    let ss = b.call(Builtin::Smoothstep, &[e0, e1, a]);
    let five = b.int(5);
    let pow5 = b.call(Builtin::Pow, &[t, five]);
    let three = b.int(3);
    let pow3 = b.call(Builtin::Pow, &[a, three]);
    let sin = b.call(Builtin::Sin, &[a]);
    let k3 = b.lit(3.0);
    let a3 = b.bin(BinaryOp::Mul, a, k3);
    let cos = b.call(Builtin::Cos, &[a3]);
    let sqrt_t = b.call(Builtin::Sqrt, &[t]);
    let lt = b.bin(BinaryOp::Lt, a, t);
    let sel = b.e(Expr::Select {
        cond: lt,
        accept: sin,
        reject: cos,
    });
    let ge = b.bin(BinaryOp::Ge, bb, a);
    let both = b.bin(BinaryOp::And, lt, ge);
    let sel2 = b.e(Expr::Select {
        cond: both,
        accept: t,
        reject: mix,
    });
    let out = b.weighted_sum(&[
        (0.05, add),
        (0.05, sub),
        (0.02, mul),
        (0.05, div),
        (0.03, neg),
        (0.03, abs),
        (0.03, min),
        (0.03, max),
        (0.05, clamp),
        (0.03, sqrt),
        (0.03, isq),
        (0.01, floor),
        (0.05, fract),
        (0.05, step),
        (0.05, ss),
        (0.05, pow5),
        (0.005, pow3),
        (0.05, sel),
        (0.05, sel2),
        (0.05, sqrt_t),
    ]);
    b.finish(out)
}

/// Every vector op and built-in, and the built-in inputs.
fn vector_ops() -> Surface {
    let mut b = B::new(vec![
        varying("N", Type::Vec3, iv(-1.0, 1.0)),
        varying("U", Type::Vec3, Some(ParamRange::Unit)),
        varying(
            "M",
            Type::Vec3,
            Some(ParamRange::Length { lo: 0.5, hi: 1.5 }),
        ),
        varying("s", Type::Float, iv(0.0, 1.0)),
    ]);
    let n = b.param(0);
    let u = b.param(1);
    let m = b.param(2);
    let s = b.param(3);
    let nn = b.call(Builtin::Normalize, &[n]);
    let nm = b.call(Builtin::Normalize, &[m]);
    let d_un = b.call(Builtin::Dot, &[u, nm]);
    let cr = b.call(Builtin::Cross, &[u, nn]);
    let len = b.call(Builtin::Length, &[m]);
    let refl = b.call(Builtin::Reflect, &[u, nm]);
    let rx = b.ext(refl, 0);
    let ss = b.splat(s, 3);
    let scaled = b.bin(BinaryOp::Mul, ss, n);
    let sum = b.bin(BinaryOp::Add, scaled, u);
    let sy = b.ext(sum, 1);
    let cx = b.ext(cr, 2);
    let comp = b.e(Expr::Compose(vec![rx, sy, cx]));
    let d2 = b.call(Builtin::Dot, &[comp, nn]);
    let screen = b.e(Expr::Input(Input::Screen));
    let sx = b.ext(screen, 0);
    let depth = b.e(Expr::Input(Input::Depth));
    let pos = b.e(Expr::Input(Input::Position));
    let inc = b.e(Expr::Input(Input::Incident));
    let lp = b.call(Builtin::Length, &[pos]);
    let di = b.call(Builtin::Dot, &[inc, u]);
    let out = b.weighted_sum(&[
        (0.1, d_un),
        (0.1, len),
        (0.1, rx),
        (0.1, sy),
        (0.1, cx),
        (0.05, d2),
        (0.0002, sx),
        (0.1, depth),
        (0.001, lp),
        (0.1, di),
    ]);
    b.finish(out)
}

// ---------------------------------------------------------------- interval rules

fn ranges_of(s: &Surface) -> range::Ranges {
    range::analyze_ranges(s, &View::default(), &DomainLimits::default()).expect("bounded")
}

#[test]
fn interval_rules_at_edges() {
    use range::Iv;
    assert_eq!(
        Iv::new(-2.0, 3.0).times(Iv::new(-1.0, 4.0)),
        Iv::new(-8.0, 12.0)
    );
    assert_eq!(
        Iv::new(1.0, 2.0).over(Iv::new(0.5, 4.0)),
        Some(Iv::new(0.25, 4.0))
    );
    assert_eq!(Iv::new(1.0, 2.0).over(Iv::new(0.0, 4.0)), None);
    assert_eq!(
        Iv::new(1.0, 2.0).over(Iv::new(-1.0, -0.5)),
        Some(Iv::new(-4.0, -1.0))
    );
    assert_eq!(Iv::new(-3.0, 2.0).abs(), Iv::new(0.0, 3.0));
    assert_eq!(Iv::new(-3.0, -2.0).abs(), Iv::new(2.0, 3.0));
    assert_eq!(Iv::new(-3.0, 2.0).powi(2), Iv::new(0.0, 9.0));
    assert_eq!(Iv::new(-3.0, -2.0).powi(2), Iv::new(4.0, 9.0));
    assert_eq!(Iv::new(-3.0, 2.0).powi(3), Iv::new(-27.0, 8.0));
    assert_eq!(Iv::new(-3.0, 2.0).powi(0), Iv::point(1.0));
    let s = range::sin_range(Iv::new(0.0, 1.0));
    assert!((s.lo - 0.0).abs() < 1e-15 && (s.hi - 1f64.sin()).abs() < 1e-15);
    assert_eq!(range::sin_range(Iv::new(1.0, 2.0)).hi, 1.0);
    assert_eq!(range::sin_range(Iv::new(-10.0, 10.0)), Iv::new(-1.0, 1.0));
    let c = range::sin_range(Iv::new(3.0, 3.5));
    assert!(c.lo > -1.0 && c.hi < 0.2);

    // Built-in rules on a surface.
    let plan_ranges = ranges_of(&scalar_ops());
    let s = scalar_ops();
    let find = |fun: Builtin| {
        s.values
            .iter()
            .find(|(_, v)| matches!(&v.expr, Expr::Call { fun: f, .. } if *f == fun))
            .map(|(h, _)| plan_ranges.ranges[h.index()].clone())
            .unwrap()
    };
    let sqrt = find(Builtin::Sqrt);
    assert_eq!((sqrt.lo[0], sqrt.hi[0]), (0.5f64.sqrt(), 2.0));
    let isq = find(Builtin::InverseSqrt);
    assert_eq!((isq.lo[0], isq.hi[0]), (0.5, 0.5f64.sqrt().recip()));
    let clamp = find(Builtin::Clamp);
    assert_eq!((clamp.lo[0], clamp.hi[0]), (-0.5, 0.75));
    // The operand's range ends at -2: a rounding below it floors to -3 (the rule widens the
    // ends by a relative 1e-9 before locating the jumps).
    let floor = find(Builtin::Floor);
    assert_eq!((floor.lo[0], floor.hi[0]), (-3.0, 3.0));
    let fract = find(Builtin::Fract);
    assert_eq!((fract.lo[0], fract.hi[0]), (0.0, 1.0));
    let step = find(Builtin::Step);
    assert_eq!((step.lo[0], step.hi[0]), (0.0, 1.0));
    let ss = find(Builtin::Smoothstep);
    assert_eq!((ss.lo[0], ss.hi[0]), (0.0, 1.0));
    let max = find(Builtin::Max);
    assert_eq!((max.lo[0], max.hi[0]), (0.0, 3.0));
    let mix = find(Builtin::Mix);
    assert_eq!((mix.lo[0], mix.hi[0]), (-2.0, 4.0));
    let pow = find(Builtin::Pow);
    assert_eq!((pow.lo[0], pow.hi[0]), (0.0, 1.0));
    let sin = find(Builtin::Sin);
    assert_eq!((sin.lo[0], sin.hi[0]), (-1.0, 1.0));
}

#[test]
fn comparisons_know_their_outcome_when_intervals_are_apart() {
    let mut b = B::new(vec![varying("a", Type::Float, iv(0.0, 1.0))]);
    let a = b.param(0);
    let two = b.lit(2.0);
    let half = b.lit(0.5);
    let known = b.bin(BinaryOp::Lt, a, two);
    let unknown = b.bin(BinaryOp::Lt, a, half);
    let never = b.bin(BinaryOp::Gt, a, two);
    let both = b.bin(BinaryOp::And, known, unknown);
    let sel = b.e(Expr::Select {
        cond: both,
        accept: a,
        reject: half,
    });
    let s = b.finish(sel);
    let r = ranges_of(&s);
    assert_eq!(r.ranges[known.index()].known_bool(), Some(true));
    assert_eq!(r.ranges[unknown.index()].known_bool(), None);
    assert_eq!(r.ranges[never.index()].known_bool(), Some(false));
    assert_eq!(r.ranges[both.index()].known_bool(), None);
    assert_eq!(
        (r.ranges[sel.index()].lo[0], r.ranges[sel.index()].hi[0]),
        (0.0, 1.0)
    );
}

#[test]
fn unit_and_length_facts() {
    let s = vector_ops();
    let r = ranges_of(&s);
    let call = |fun: Builtin, nth: usize| {
        s.values
            .iter()
            .filter(|(_, v)| matches!(&v.expr, Expr::Call { fun: f, .. } if *f == fun))
            .nth(nth)
            .map(|(h, _)| h)
            .unwrap()
    };
    // normalize of a `length in [0.5, 1.5]` vector: unit, accurate from 0.5, no warning.
    let nm = call(Builtin::Normalize, 1);
    assert_eq!(r.ranges[nm.index()].length, Some((1.0, 1.0)));
    assert_eq!(r.limits[nm.index()], Some(0.5));
    for j in 0..3 {
        assert_eq!(
            (r.ranges[nm.index()].lo[j], r.ranges[nm.index()].hi[j]),
            (-1.0, 1.0)
        );
    }
    // normalize of N in [-1, 1]³ reaches length 0: the default limit 2^-2 and one warning.
    let nn = call(Builtin::Normalize, 0);
    assert_eq!(r.limits[nn.index()], Some(0.25));
    assert_eq!(r.warnings.iter().count(), 1);
    let w = r.warnings.iter().next().unwrap();
    assert_eq!(w.code, Code::IllConditioned);
    assert_eq!(w.span(), s.values.span(nn));
    assert!(
        w.message.contains("0.25 (2^-2, the documented default"),
        "{}",
        w.message
    );
    // dot of two unit vectors is in [-1, 1] (the box alone would give [-3, 3]).
    let d = call(Builtin::Dot, 0);
    assert_eq!(
        (r.ranges[d.index()].lo[0], r.ranges[d.index()].hi[0]),
        (-1.0, 1.0)
    );
    // reflect of a unit vector in a unit normal is unit.
    let refl = call(Builtin::Reflect, 0);
    assert_eq!(r.ranges[refl.index()].length, Some((1.0, 1.0)));
    assert!(r.ranges[refl.index()].hi.iter().all(|&x| x <= 1.0));
    // |u × n| ≤ |u||n| = 1.
    let cr = call(Builtin::Cross, 0);
    assert!(r.ranges[cr.index()].len_hi() <= 1.0);
    assert!(r.ranges[cr.index()].hi.iter().all(|&x| x <= 1.0));
    // length of M is its declared length.
    let len = call(Builtin::Length, 0);
    assert_eq!(
        (r.ranges[len.index()].lo[0], r.ranges[len.index()].hi[0]),
        (0.5, 1.5)
    );
    // I is unit with z < 0; P lies between near and far.
    let inc = s
        .values
        .iter()
        .find(|(_, v)| v.expr == Expr::Input(Input::Incident))
        .unwrap()
        .0;
    assert_eq!(r.ranges[inc.index()].length, Some((1.0, 1.0)));
    assert!(r.ranges[inc.index()].hi[2] < -0.8);
    let lp = call(Builtin::Length, 1);
    assert!(r.ranges[lp.index()].lo[0] >= 0.1 - 1e-12 && r.ranges[lp.index()].hi[0] < 130.0);
}

#[test]
fn unbounded_division_names_the_expression() {
    let mut b = B::new(vec![
        varying("x", Type::Float, iv(-1.0, 1.0)),
        varying("y", Type::Float, None),
    ]);
    let x = b.param(0);
    let one = b.lit(1.0);
    let q = b.bin(BinaryOp::Div, one, x);
    let y = b.param(1);
    let sum = b.bin(BinaryOp::Add, q, y);
    let s = b.finish(sum);
    let err = analyze(&s, &View::default(), Accuracy::default()).unwrap_err();
    let d: Vec<_> = err.iter().collect();
    assert_eq!(d.len(), 2, "{d:?}");
    assert_eq!(d[0].code, Code::UnboundedRange);
    assert_eq!(d[0].span(), s.values.span(q));
    assert!(d[0].message.contains("denominator") && d[0].message.contains("[-1.0, 1.0]"));
    assert!(d[0].notes[0].contains("clamp"));
    assert_eq!(d[1].span(), s.values.span(y));
    assert!(d[1].message.contains("`y`"), "{}", d[1].message);
}

#[test]
fn unreachable_precision_names_the_value() {
    // x^200 over [0, 100] needs ~1330 integer bits.
    let mut b = B::new(vec![varying("x", Type::Float, iv(0.0, 100.0))]);
    let x = b.param(0);
    let n = b.int(200);
    let p = b.call(Builtin::Pow, &[x, n]);
    let s = b.finish(p);
    let err = analyze(&s, &View::default(), Accuracy::default()).unwrap_err();
    let d = err.iter().next().unwrap();
    assert_eq!(d.code, Code::PrecisionUnreachable);
    assert_eq!(d.span(), s.values.span(p), "{}", d.message);
    assert!(d.message.contains("`pow`"), "{}", d.message);
}

#[test]
fn too_wide_value_is_an_error() {
    // A width limit of 12 bits cannot hold a normalized normal to 8-bit accuracy.
    let s = phong();
    let target = Accuracy {
        max_width: 12,
        ..Accuracy::default()
    };
    let err = analyze(&s, &View::default(), target).unwrap_err();
    let d = err.iter().next().unwrap();
    assert_eq!(d.code, Code::PrecisionUnreachable);
    assert!(d.message.contains("more than the 12"), "{}", d.message);
}

// ---------------------------------------------------------------- exact semantics

#[test]
fn exact_rules_are_floors_and_half_ups() {
    use fixed::*;
    assert_eq!(floor_to(-3, 1, 0), -2); // -1.5 → -2
    assert_eq!(half_up_to(-3, 1, 0), -1); // -1.5 → -1 (ties up)
    assert_eq!(half_up_to(5, 2, 0), 1); // 1.25 → 1
    assert_eq!(div(1, 0, 3, 0, 4), 5); // 1/3 = 0.0101.. → 5/16
    assert_eq!(div(-1, 0, 3, 0, 4), -6); // floor(-5.33)
    assert_eq!(sqrt(2, 0, 8), 362); // √2·256 = 362.03
    assert_eq!(inversesqrt(4, 0, 1, 8), 128); // 1/2
    assert_eq!(inversesqrt(0, 0, 1, 8), 256); // clamped at the limit 1
    assert_eq!(isqrt(1 << 100), 1 << 50);
    assert_eq!(isqrt((1 << 100) - 1), (1 << 50) - 1);
    assert_eq!(normalize(&[0, 0, 0], 8, 16, 10, 8), vec![0, 0, 0]);
    assert_eq!(normalize(&[0, 0, 256], 8, 16, 10, 8), vec![0, 0, 256]);
    // (2, −1, 2)/3 at 3 bits: 5.33 → 5, −2.67 → −3 (to nearest; truncated it was −2).
    assert_eq!(normalize(&[2, -1, 2], 0, 1, 0, 3), vec![5, -3, 5]);
    // Below the limit (8) the limit is added, not taken: s' = 4 + 8, ℓ = 3, 2/3 → 0.75.
    assert_eq!(normalize(&[2, 0, 0], 0, 8, 0, 2), vec![3, 0, 0]);
    assert_eq!(
        pow_steps(5),
        vec![
            PowStep::Copy,
            PowStep::Square,
            PowStep::Square,
            PowStep::Accumulate
        ]
    );
    assert_eq!(pow(3, 0, 5, &[0; 4], 0), 243);
    assert_eq!(pow(128, 8, 128, &[16; 14], 8), 0); // 0.5^128
    assert_eq!(pow(256, 8, 128, &[16; 14], 8), 256); // 1^128
    // Each step at its own bits: 0.75 at 2 bits, squared to 4 bits (0.5625), then to 1 bit
    // (0.5, half up), then (the last product) to 3 bits: 0.25.
    assert_eq!(pow(3, 2, 8, &[4, 1, 9], 3), 2);
    assert_eq!(
        wrap(
            8,
            Format {
                signed: true,
                int_bits: 1,
                frac_bits: 2
            }
        ),
        -8
    );
    assert_eq!(
        output_code(
            256,
            Format {
                signed: false,
                int_bits: 1,
                frac_bits: 8
            },
            8
        ),
        255
    );
    assert_eq!(
        output_code(
            128,
            Format {
                signed: false,
                int_bits: 1,
                frac_bits: 8
            },
            8
        ),
        128
    ); // 127.5 → 128
    assert_eq!(
        output_code(
            -5,
            Format {
                signed: true,
                int_bits: 1,
                frac_bits: 8
            },
            8
        ),
        0
    );
    assert_eq!(
        output_code(
            900,
            Format {
                signed: true,
                int_bits: 2,
                frac_bits: 8
            },
            8
        ),
        255
    );
}

#[test]
fn sin_cos_polynomial_meets_its_bound_everywhere() {
    // Dense sweep of the exact rule for one format: within the stated local error.
    let fx = 16u8;
    let fd = 12u8;
    let oe = op_error::trig_error(4.0, 0.0, fx, fd);
    let Internal::Trig(trig) = &oe.internal else {
        panic!()
    };
    let mut worst: f64 = 0.0;
    for raw in (-4i128 << fx..4i128 << fx).step_by(37) {
        let x = raw as f64 / (1u64 << fx) as f64;
        for cos in [false, true] {
            let got = fixed::sin_cos(raw, fx, trig, cos, fd) as f64 / (1u64 << fd) as f64;
            let want = if cos { x.cos() } else { x.sin() };
            worst = worst.max((got - want).abs());
        }
    }
    assert!(worst <= oe.local, "worst {worst} > bound {}", oe.local);
    assert!(
        worst > oe.local / 20.0,
        "bound {} far above observed {worst}",
        oe.local
    );
}

// ---------------------------------------------------------------- end to end

#[test]
fn phong_plan_meets_one_lsb() {
    let s = phong();
    let plan = analyze_default(&s);
    assert!(plan.output.lsb[0] <= 1.0, "{}", plan.describe());
    // normalize(N) with N in [-1, 1]³ draws the W0800 warning and a domain check.
    assert_eq!(plan.warnings.iter().count(), 1);
    assert_eq!(plan.domain_checks.len(), 1);
    assert_eq!(plan.domain_checks[0].threshold, 0.25);
    let tally = check_pixels(&plan, 0x9e3779b97f4a7c15, 3000);
    assert!(tally.checked > 2500, "{tally:?}");
    eprintln!(
        "phong: {} bits of values, bound {} LSB, observed {} LSB\n{}",
        plan.total_bits(),
        plan.output.lsb[0],
        tally.max_lsb,
        plan.describe()
    );
}

#[test]
fn pow_rounds_each_product_at_its_own_bits() {
    // x^128 at 14 bits: the rounding of the k-th square is multiplied by about 2^(6−k) on its
    // way to the result, so the early products keep more bits than the late ones. The chain's
    // own rounding stays within ¾ ulp, and the squares are narrower in sum than at the one
    // count that meets it (22: 21 does not).
    let fr = op_error::pow_fracs(1.0, 128, 20, 14);
    assert_eq!(fr, vec![24, 23, 22, 21, 20, 18, 14, 14]);
    let chain = |fr: &[u8]| op_error::pow_chain(1.0, 0.0, 128, 20, fr, 14);
    let limit = 0.75 * op_error::ulp(14);
    assert!(chain(&fr) <= limit);
    assert!(chain(&[22; 8]) <= limit && chain(&[21; 8]) > limit);
    let squares = |fr: &[u8]| fr[..6].iter().map(|&x| u32::from(x).pow(2)).sum::<u32>();
    assert!(squares(&fr) < squares(&[22; 8]));
}

#[test]
fn a_highlight_is_bounded_through_the_angle_and_meets_it_at_its_peak() {
    // pow(max(dot(L, r), 0), 128) of unit vectors: near the peak (r ≈ L) only the radial
    // parts of their errors move the dot to first order, so the bound is below the
    // mean-value bound 128·e of the dot's plain error e (about half of it here: the
    // roundings of `normalize` and `reflect`, which are radial, are what is left).
    let plan = analyze_default(&phong());
    let s = &plan.surface;
    let (pow, x) = s
        .values
        .iter()
        .find_map(|(h, v)| match &v.expr {
            Expr::Call {
                fun: Builtin::Pow,
                args,
            } => Some((h, args[0])),
            _ => None,
        })
        .expect("phong has a pow");
    assert!(
        plan.errors[pow.index()] < 0.75 * 128.0 * plan.errors[x.index()],
        "pow {} vs operand {}\n{}",
        plan.errors[pow.index()],
        plan.errors[x.index()],
        plan.describe()
    );
    // Every value within its bound on normals near the peak's, n ≈ (0, 0, 1) (L = −E =
    // (0, 0, 1)), where uniform random normals rarely go.
    let peak = |rng: &mut Rng, p: usize| {
        let mut inputs = random_inputs(s, &plan.view, rng, false);
        let spread = [0.02, 0.05, 0.15][p % 3];
        let d = rng.direction(3);
        let v = [spread * d[0], spread * d[1], 1.0 + spread * d[2]];
        let len = v.iter().map(|a| a * a).sum::<f64>().sqrt();
        let scale = rng.range(0.3, 1.0) / len;
        inputs.params[0] = v.iter().map(|a| a * scale).collect();
        inputs
    };
    let t = check_pixels_with(&plan, 0x5eed, 3000, &peak);
    assert!(t.checked > 2500, "{t:?}");
    assert!(t.max_lsb > 0.5, "{t:?}");
}

#[test]
fn output_bits_are_a_parameter() {
    let s = phong();
    let p8 = analyze_default(&s);
    let p10 = analyze(
        &s,
        &View::default(),
        Accuracy {
            output_bits: 10,
            ..Accuracy::default()
        },
    )
    .unwrap();
    assert!(p10.output.lsb[0] <= 1.0);
    assert!(p10.total_bits() > p8.total_bits());
    let tally = check_pixels(&p10, 7, 500);
    assert!(tally.max_lsb <= p10.output.lsb[0]);
}

#[test]
fn marginal_and_out_of_domain_bookkeeping() {
    // select(0.2, 0.8, a < 0.5): a pixel with a within the comparison's error of 0.5 is
    // marginal; one with |N| below the default 2^-2 is out of domain.
    let mut b = B::new(vec![
        varying("a", Type::Float, iv(0.0, 1.0)),
        varying("N", Type::Vec3, iv(-1.0, 1.0)),
    ]);
    let a = b.param(0);
    let n = b.param(1);
    let half = b.lit(0.5);
    let lt = b.bin(BinaryOp::Lt, a, half);
    let lo = b.lit(0.2);
    let hi = b.lit(0.8);
    let sel = b.e(Expr::Select {
        cond: lt,
        accept: lo,
        reject: hi,
    });
    let nn = b.call(Builtin::Normalize, &[n]);
    let z = b.ext(nn, 2);
    let zz = b.bin(BinaryOp::Mul, z, z);
    let out = b.weighted_sum(&[(0.5, sel), (0.5, zz)]);
    let s = b.finish(out);
    let plan = analyze_default(&s);
    assert_eq!(plan.comparisons.len(), 1);
    let c = &plan.comparisons[0];
    assert_eq!(c.value, lt);
    assert!(c.error > 0.0 && c.error < 0.01, "{}", c.error);
    let pixel = |av: f64, nv: [f64; 3]| RealInputs {
        params: vec![vec![av], nv.to_vec()],
        screen: [0.5, 0.5],
        depth: 0.5,
        samples: Vec::new(),
    };
    let near = pixel(0.5 - c.error / 2.0, [0.0, 0.0, 1.0]);
    let far = pixel(0.5 - 2.0 * c.error, [0.0, 0.0, 1.0]);
    let tiny = pixel(0.1, [0.0, 0.0, 0.01]);
    assert_eq!(plan.marginal(&oracle(&plan, &near)), vec![lt]);
    assert!(plan.marginal(&oracle(&plan, &far)).is_empty());
    assert!(!plan.out_of_domain(&oracle(&plan, &near)));
    assert!(plan.out_of_domain(&oracle(&plan, &tiny)));
    // Out of domain, the machine's result stays finite and in format.
    let (raw, overflow) = fixed::eval_pixel_checked(&plan, &fixed::quantize_inputs(&plan, &tiny));
    assert!(overflow.is_empty());
    let zf = plan.formats[z.index()].value(fixed::components(&plan, &raw, z)[0]);
    assert!(zf.abs() <= 1.0 + 1e-3, "{zf}");
    // Away from the threshold the machine and the oracle agree on the outcome.
    let (raw, _) = fixed::eval_pixel_checked(&plan, &fixed::quantize_inputs(&plan, &far));
    assert_eq!(fixed::components(&plan, &raw, lt)[0], 1);
}

#[test]
fn describe_lists_every_value() {
    let plan = analyze_default(&phong());
    let text = plan.describe();
    assert!(text.starts_with("surface test: output"));
    assert_eq!(
        text.lines().filter(|l| l.starts_with("  %")).count(),
        plan.surface.values.len()
    );
    assert!(text.contains("normalize %"), "{text}");
    assert!(text.contains("out of domain if |%0| < 0.25"), "{text}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 8, ..ProptestConfig::default() })]

    #[test]
    fn scalar_ops_within_bounds(seed in any::<u64>()) {
        let plan = analyze_default(&scalar_ops());
        let t = check_pixels(&plan, seed, 300);
        prop_assert!(t.checked > 150, "{:?}", t);
    }

    #[test]
    fn vector_ops_within_bounds(seed in any::<u64>()) {
        let plan = analyze_default(&vector_ops());
        let t = check_pixels(&plan, seed, 300);
        prop_assert!(t.checked > 150, "{:?}", t);
    }

    #[test]
    fn phong_within_bounds(seed in any::<u64>()) {
        let plan = analyze_default(&phong());
        let t = check_pixels(&plan, seed, 300);
        prop_assert!(t.checked > 250, "{:?}", t);
    }
}

/// A surface of about `blocks × 8` values mixing every kind of op (for the speed check).
fn big_surface(blocks: usize) -> Surface {
    let mut b = B::new(vec![
        varying("N", Type::Vec3, iv(-1.0, 1.0)),
        varying("a", Type::Float, iv(0.0, 1.0)),
        varying("t", Type::Float, iv(0.0, 1.0)),
    ]);
    let n = b.param(0);
    let a = b.param(1);
    let t = b.param(2);
    let nn = b.call(Builtin::Normalize, &[n]);
    let mut acc = a;
    for i in 0..blocks {
        let c = b.lit(0.3 + (i % 7) as f64 * 0.1);
        let x = b.bin(BinaryOp::Mul, acc, c);
        let comp = b.ext(nn, (i % 3) as u8);
        let d = b.bin(BinaryOp::Add, x, comp);
        let s = b.call(Builtin::Sin, &[d]);
        let m = b.call(Builtin::Mix, &[acc, s, t]);
        let z = b.lit(0.0);
        let one = b.lit(1.0);
        acc = b.call(Builtin::Clamp, &[m, z, one]);
    }
    b.finish(acc)
}

/// Run with `cargo test --release -p ppsl-compiler analysis_speed -- --ignored --nocapture`.
#[test]
#[ignore]
fn analysis_speed() {
    for blocks in [50, 400] {
        let s = big_surface(blocks);
        let t0 = std::time::Instant::now();
        let plan = analyze_default(&s);
        let dt = t0.elapsed();
        eprintln!(
            "{} values: {:?}, bound {} LSB, {} bits",
            s.values.len(),
            dt,
            plan.output.lsb[0],
            plan.total_bits()
        );
    }
}

#[test]
fn big_surface_within_bounds() {
    let plan = analyze_default(&big_surface(12));
    let t = check_pixels(&plan, 42, 200);
    assert!(t.checked > 150, "{t:?}");
}

/// A library shader's surface at its defaults, specialized.
fn library_plan(file: &str) -> Plan {
    let path = format!("{}/../shaders/{file}", env!("CARGO_MANIFEST_DIR"));
    let c = crate::driver::compile_path(&path);
    assert!(!c.has_errors(), "{:?}", c.diagnostics);
    let s = c.module.unwrap().surfaces.remove(0);
    let binding = crate::ir::binding::Binding::new(&s, &[]).expect("defaults bind");
    analyze_default(&crate::ir::specialize::specialize(&s, &binding))
}

#[test]
fn squares_and_self_scaled_vectors_have_tight_ranges() {
    // brushed: `N * inversesqrt(dot(N, N))` and `t0 / max(length(t0), 0.1)` are at most unit
    // long, `dot(N, N)` lies in [0.25, 2.25] and `th * th` is never negative, so `aniso`
    // stays in [0, 1] and `pow(aniso, 16)` gets a finite format.
    let plan = library_plan("brushed.ppsl");
    let s = &plan.surface;
    let find = |pred: &dyn Fn(&Expr) -> bool| {
        s.values
            .iter()
            .filter(|(_, v)| pred(&v.expr))
            .map(|(h, _)| plan.ranges[h.index()].clone())
            .collect::<Vec<_>>()
    };
    let dots = find(&|e| matches!(e, Expr::Call { fun: Builtin::Dot, args } if args[0] == args[1]));
    assert_eq!((dots[0].lo[0], dots[0].hi[0]), (0.25, 2.25));
    let squares =
        find(&|e| matches!(e, Expr::Binary { op: BinaryOp::Mul, lhs, rhs } if lhs == rhs));
    assert!(squares[0].lo[0] >= 0.0, "{:?}", squares[0]);
    let div = find(&|e| {
        matches!(
            e,
            Expr::Binary {
                op: BinaryOp::Div,
                ..
            }
        )
    });
    assert!(
        div[0].len_hi() <= 1.0 && div[0].hi.iter().all(|&x| x <= 1.0),
        "{:?}",
        div[0]
    );
    let pow = find(&|e| {
        matches!(
            e,
            Expr::Call {
                fun: Builtin::Pow,
                ..
            }
        )
    });
    assert_eq!((pow[0].lo[0], pow[0].hi[0]), (0.0, 1.0));
}

#[test]
fn brushed_and_checker_plans_meet_their_bounds() {
    // Every value within its stated bound against the f64 oracle, including `pow(sqrt(y),
    // 16)`, whose error goes through `y` (the square root is not Lipschitz at 0).
    for file in ["brushed.ppsl", "checker.ppsl"] {
        let plan = library_plan(file);
        let t = check_pixels(&plan, 0xb0b, 3000);
        assert!(t.checked > 1000, "{file}: {t:?}");
    }
}

#[test]
fn fract_of_an_exactly_computed_value_is_not_marginal_but_of_a_rounded_one_is() {
    // checker's parity: fract((floor(8x) + floor(8y)) * 0.5) is 0 or ½ and computed without
    // error (sums and halves of integers round nothing), so the machine's outcome is the
    // oracle's even on the integer itself; fract(0.75·a) carries a's quantization, so near an
    // integer it may wrap on the machine and not in the oracle.
    let mut b = B::new(vec![
        varying("x", Type::Float, iv(0.0, 1.0)),
        varying("y", Type::Float, iv(0.0, 1.0)),
        varying("a", Type::Float, iv(0.0, 4.0)),
    ]);
    let (x, y, a) = (b.param(0), b.param(1), b.param(2));
    let eight = b.lit(8.0);
    let x8 = b.bin(BinaryOp::Mul, x, eight);
    let y8 = b.bin(BinaryOp::Mul, y, eight);
    let cx = b.call(Builtin::Floor, &[x8]);
    let cy = b.call(Builtin::Floor, &[y8]);
    let sum = b.bin(BinaryOp::Add, cx, cy);
    let half = b.lit(0.5);
    let s = b.bin(BinaryOp::Mul, sum, half);
    let parity = b.call(Builtin::Fract, &[s]);
    let k = b.lit(0.75);
    let t = b.bin(BinaryOp::Mul, a, k);
    let wave = b.call(Builtin::Fract, &[t]);
    let out = b.weighted_sum(&[(0.5, parity), (0.5, wave)]);
    let plan = analyze_default(&b.finish(out));
    let check = |h| plan.comparisons.iter().find(|c| c.value == h).unwrap();
    assert_eq!(plan.errors[s.index()], 0.0, "{}", plan.describe());
    assert_eq!(check(parity).error, 0.0);
    assert!(check(wave).error > 0.0);
    let pixel = |xv: f64, yv: f64, av: f64| RealInputs {
        params: vec![vec![xv], vec![yv], vec![av]],
        screen: [0.5, 0.5],
        depth: 0.5,
        samples: Vec::new(),
    };
    // Cells (2, 2): s = 2 exactly, on fract's discontinuity; a = 0.4 keeps 0.75·a away.
    let on_integer = pixel(0.3, 0.3, 0.4);
    let o = oracle(&plan, &on_integer);
    assert_eq!(o[s.index()], vec![2.0]);
    assert!(plan.marginal(&o).is_empty(), "{:?}", plan.marginal(&o));
    // The machine agrees: its parity is the oracle's 0.
    let (raw, _) = fixed::eval_pixel_checked(&plan, &fixed::quantize_inputs(&plan, &on_integer));
    assert_eq!(fixed::components(&plan, &raw, parity), vec![0]);
    // 0.75·a within its error of the integer 1: marginal.
    let near = pixel(0.3, 0.3, 4.0 / 3.0);
    assert_eq!(plan.marginal(&oracle(&plan, &near)), vec![wave]);
}
