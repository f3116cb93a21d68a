//! Lowering: a specialized surface with its analysis [`Plan`] → a [`VProgram`] over virtual
//! fields that computes, for every value, exactly the raw integers of
//! [`crate::analysis::fixed`] (the contract; a disagreement with the exact evaluator is a bug
//! here).
//!
//! Each IR value becomes, per component, an operand ([`Src`]): a constant (literals; uniform
//! work was folded by specialization and costs no clocks), a view of another value's bits
//! (compose, splat, extract, `float(i)`, floors to fewer fraction bits, `floor` at 0
//! fraction bits — no clocks), or a field the value's code writes. Products and sums of
//! products (`*`, `dot`, `cross`, `reflect`, `normalize`, `pow`, `mix`) run in one exact
//! accumulator per result whose half-up rounding constant is preset, and whose upper bits
//! *are* the result (its low bits give their memory back after their last use); a factor
//! known to the controller becomes canonical-signed-digit shifted adds. Varying selects use
//! the carry as a per-pixel condition (`C ? a : b`, one clock per bit), which costs less than
//! two enable-masked writes. A division (by a divisor whose range is positive; one whose
//! range is negative divides the negated operands) is the restoring digit recurrence over
//! the numerator's magnitude, its sign folded in by xor.
//!
//! Inputs: varyings, `depth` and a loaded `P` are G-buffer fields (role [`Role::Input`]; `I`,
//! and `P` where it can be, were derived before analysis, [`crate::back::pxpl::eye`]); `screen` comes
//! from the QEE as the exact integer `X·2^F + 2^(F−1)` (the pixel center at `F` fraction
//! bits), and the eye-ray slopes as `analysis::qee` defines them, loaded where first read. The stored result is the 8-bit (or `output_bits`)
//! code `round(maxcode · clamp(v, 0, 1))` per channel, in output fields.

mod call;
mod transcendental;

use crate::analysis::fixed::{PowStep, pow_steps};
use crate::analysis::qee::{self, SlopeDelivery};
use crate::analysis::{Format, Plan};
use crate::arch::isa::{Addr, QeeLoad};
use crate::back::pxpl::serial::{Bit, Serial, Src, Term};
use crate::back::pxpl::vprog::{Role, VProgram};
use crate::diag::{Code, Diagnostic};
use crate::ir::{BinaryOp, Builtin, ConstValue, Expr, Handle, Input, ParamKind, UnaryOp, Value};

/// A G-buffer input the lowering reads.
#[derive(Debug, Clone, PartialEq)]
pub struct InputField {
    /// The varying parameter's name, or `depth`.
    pub name: String,
    /// Which value of the plan's surface it is, and its component.
    pub value: Handle<Value>,
    pub component: usize,
    /// Index into the virtual program's fields.
    pub field: usize,
    pub format: Format,
}

/// A stored output channel.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputField {
    pub name: String,
    pub component: usize,
    pub field: usize,
    pub bits: u8,
}

/// The lowering's result.
#[derive(Debug, Clone)]
pub struct Lowered {
    pub vprog: VProgram,
    pub inputs: Vec<InputField>,
    pub outputs: Vec<OutputField>,
    /// The operations emitted, for the cost floor.
    pub floors: Vec<crate::back::pxpl::floor::FloorOp>,
}

/// Lowers `plan`'s surface.
pub fn lower(plan: &Plan) -> Result<Lowered, Diagnostic> {
    let mut l = Lowerer {
        plan,
        s: Serial::new(),
        vals: Vec::with_capacity(plan.surface.values.len()),
        inputs: Vec::new(),
        qee: Vec::new(),
        demand: demand(&plan.surface),
        dm: 0,
    };
    // G-buffer inputs first, in parameter order, then depth.
    for (h, v) in plan.surface.values.iter() {
        if let Expr::Param(p) = v.expr
            && plan.surface.params[p].kind == ParamKind::Varying
        {
            l.input(h, &plan.surface.params[p].name.clone());
        }
    }
    for (h, v) in plan.surface.values.iter() {
        if v.expr == Expr::Input(Input::Depth) {
            l.input(h, "depth");
        }
    }
    // `I` never reaches here (`eye::derive` rewrote it into arithmetic on the QEE's slopes);
    // `P` does when deriving it from `depth` misses the target: the geometry pass loads it.
    for (h, v) in plan.surface.values.iter() {
        if v.expr == Expr::Input(Input::Position) {
            l.input(h, Input::Position.name());
        }
    }
    for (h, v) in plan.surface.values.iter() {
        l.s.at(plan.surface.values.span(h));
        l.dm = l.demand[h.index()];
        let k = v.ty.components();
        let computed = !matches!(v.expr, Expr::Literal(_) | Expr::Param(_) | Expr::Input(_));
        let srcs = if computed && l.dm == 0 {
            vec![Src::Const(0); k]
        } else {
            let r = l.value(h, v)?;
            l.spread(k, r)
        };
        if l.s.exhausted() {
            return Err(Diagnostic::new(
                Code::OutOfMemory,
                plan.surface.values.span(h),
                "the shader is too large for the microcode backend (more than 65,000 bits of values)",
            ));
        }
        l.vals.push(srcs);
    }
    let outputs = l.outputs()?;
    l.s.finish();
    Ok(Lowered {
        vprog: l.s.v,
        inputs: l.inputs,
        outputs,
        floors: l.s.floors,
    })
}

struct Lowerer<'p> {
    plan: &'p Plan,
    s: Serial,
    /// Per lowered value: one operand per component.
    vals: Vec<Vec<Src>>,
    inputs: Vec<InputField>,
    /// Screen components loaded from the QEE so far.
    qee: Vec<(usize, Src)>,
    /// Per value: the components something reads (bit `c` for component `c`).
    demand: Vec<u8>,
    /// The demand of the value being lowered.
    dm: u8,
}

/// Which components of every value the output depends on (bit `c` for component `c`): a
/// backward pass over the surface. After specialization uniforms are literals, so a
/// component that only meets a zero constant (`dot(vec3(0, 0, 1), n)` reads `n.z` only) is
/// never computed: its operand is `0` and nothing reads it.
pub fn demand(surface: &crate::ir::Surface) -> Vec<u8> {
    let vals = &surface.values;
    let mut d = vec![0u8; vals.len()];
    let all = |h: Handle<Value>| ((1u16 << vals[h].ty.components()) - 1) as u8;
    let zero_at = |h: Handle<Value>, c: usize| match &vals[h].expr {
        Expr::Literal(k) => k.components().get(c).is_some_and(|&x| x == 0.0),
        _ => false,
    };
    d[surface.output.index()] = all(surface.output);
    for (h, v) in vals.iter().rev() {
        let m = d[h.index()];
        if m == 0 {
            continue;
        }
        let mut want = |o: Handle<Value>, bits: u8| d[o.index()] |= bits & all(o);
        match &v.expr {
            Expr::Compose(parts) => {
                for (c, &p) in parts.iter().enumerate() {
                    if m >> c & 1 == 1 {
                        want(p, 1);
                    }
                }
            }
            Expr::Extract { vector, index } => want(*vector, 1 << index),
            Expr::Call {
                fun: Builtin::Dot,
                args,
            } => {
                let k = vals[args[0]].ty.components();
                let live: u8 = (0..k)
                    .filter(|&c| !zero_at(args[0], c) && !zero_at(args[1], c))
                    .fold(0, |b, c| b | 1 << c);
                want(args[0], live);
                want(args[1], live);
            }
            Expr::Call {
                fun: Builtin::Reflect,
                args,
            } => {
                // r = i − 2·dot(n, i)·n: the dot reads the components where `i` is not 0.
                let k = vals[args[0]].ty.components();
                let live: u8 = (0..k)
                    .filter(|&c| !zero_at(args[0], c))
                    .fold(0, |b, c| b | 1 << c);
                want(args[0], live | m);
                want(args[1], live | m);
            }
            Expr::Call {
                fun: Builtin::Cross | Builtin::Length | Builtin::Normalize,
                args,
            } => {
                for &o in args {
                    want(o, 0xff);
                }
            }
            e => {
                // Componentwise (scalar operands, like conditions and exponents, whole).
                for o in e.operands() {
                    want(o, if vals[o].ty.components() == 1 { 1 } else { m });
                }
            }
        }
    }
    d
}

pub(super) fn unsupported(plan: &Plan, h: Handle<Value>, what: &str) -> Diagnostic {
    Diagnostic::new(
        Code::NotOnMachine,
        plan.surface.values.span(h),
        format!("{what} cannot run on the machine yet: the microcode backend does not lower it"),
    )
    .with_note(
        "the interpreter and the JIT run this shader; `ppsl build --emit microcode` does not",
    )
}

impl Lowerer<'_> {
    /// The components of the current value to compute.
    fn comps(&self, k: usize) -> Vec<usize> {
        (0..k).filter(|&c| self.dm >> c & 1 == 1).collect()
    }

    /// Puts the computed components (one per demanded component, or all `k`) in place; the
    /// others are `0`, which nothing reads.
    fn spread(&self, k: usize, r: Vec<Src>) -> Vec<Src> {
        if r.len() == k {
            return r;
        }
        let mut it = r.into_iter();
        (0..k)
            .map(|c| {
                if self.dm >> c & 1 == 1 {
                    it.next().unwrap_or(Src::Const(0))
                } else {
                    Src::Const(0)
                }
            })
            .collect()
    }

    fn fmt(&self, h: Handle<Value>) -> Format {
        self.plan.formats[h.index()]
    }

    fn frac(&self, h: Handle<Value>) -> i32 {
        i32::from(self.fmt(h).frac_bits)
    }

    fn src(&self, h: Handle<Value>) -> &[Src] {
        &self.vals[h.index()]
    }

    fn width(&self, h: Handle<Value>) -> u16 {
        self.fmt(h).width().max(1) as u16
    }

    fn name(&self, h: Handle<Value>) -> String {
        let base = crate::analysis::value_name(&self.plan.surface, h);
        base.trim_start_matches("this ").replace('`', "")
    }

    fn input(&mut self, h: Handle<Value>, name: &str) {
        let f = self.fmt(h);
        let k = self.plan.surface.values[h].ty.components();
        for c in 0..k {
            let label = if k == 1 {
                name.to_string()
            } else {
                format!("{name}.{}", ["x", "y", "z"][c])
            };
            self.s
                .field(label.clone(), f.width() as u16, f.signed, Role::Input);
            self.inputs.push(InputField {
                name: label,
                value: h,
                component: c,
                field: self.s.v.fields.len() - 1,
                format: f,
            });
        }
    }

    fn input_src(&self, h: Handle<Value>) -> Vec<Src> {
        self.inputs
            .iter()
            .filter(|i| i.value == h)
            .map(|i| {
                let f = &self.s.v.fields[i.field];
                Src::field(f.start, f.width, f.signed)
            })
            .collect()
    }

    /// A new value field in `h`'s format.
    fn out_field(&mut self, h: Handle<Value>, label: &str) -> (Addr, u16, bool) {
        let f = self.fmt(h);
        let w = self.width(h);
        let name = format!("{} {label}", self.name(h)).trim().to_string();
        (self.s.field(name, w, f.signed, Role::Value), w, f.signed)
    }

    fn value(&mut self, h: Handle<Value>, v: &Value) -> Result<Vec<Src>, Diagnostic> {
        let plan = self.plan;
        let fd = self.frac(h);
        let k = v.ty.components();
        Ok(match &v.expr {
            Expr::Literal(c) => {
                let f = self.fmt(h);
                match c {
                    ConstValue::Bool(b) => vec![Src::Const(*b as i128)],
                    _ => c
                        .components()
                        .iter()
                        .map(|&x| Src::Const(f.quantize(x) as i128))
                        .collect(),
                }
            }
            // A texture is the controller's: its texels are constants of the `sample` code.
            Expr::Param(_) if v.ty == crate::ir::Type::Texture => vec![Src::Const(0)],
            Expr::Param(p) => {
                if plan.surface.params[*p].kind != ParamKind::Varying {
                    return Err(unsupported(plan, h, "a texture or unbound uniform"));
                }
                self.input_src(h)
            }
            Expr::Input(Input::Screen) => self.screen(h),
            Expr::Input(Input::Depth) => self.input_src(h),
            Expr::Input(Input::EyeSlope) => self.eye_slope(h),
            Expr::Input(Input::Position) => self.input_src(h),
            Expr::Input(Input::Incident) => return Err(unsupported(plan, h, "an underived `I`")),
            Expr::Derivative { .. } => return Err(unsupported(plan, h, "a derivative")),
            Expr::Compose(parts) => parts
                .iter()
                .map(|&p| self.src(p)[0].shifted(fd - self.frac(p)))
                .collect(),
            Expr::Splat { value, size } => {
                vec![self.src(*value)[0].shifted(fd - self.frac(*value)); *size as usize]
            }
            Expr::Extract { vector, index } => {
                vec![self.src(*vector)[*index as usize].shifted(fd - self.frac(*vector))]
            }
            Expr::Unary { op, arg } => {
                let a = self.src(*arg).to_vec();
                let fa = self.frac(*arg);
                match op {
                    UnaryOp::IntToFloat => a.iter().map(|x| x.shifted(fd - fa)).collect(),
                    UnaryOp::Not => vec![self.bitwise1(h, a[0], Src::Const(0), |x, _| !x)],
                    UnaryOp::Neg => self
                        .comps(k)
                        .into_iter()
                        .map(|c| self.add(h, Src::Const(0), 0, a[c], fa, true))
                        .collect(),
                }
            }
            Expr::Binary { op, lhs, rhs } => {
                let (a, b) = (self.src(*lhs).to_vec(), self.src(*rhs).to_vec());
                let (fa, fb) = (self.frac(*lhs), self.frac(*rhs));
                match op {
                    BinaryOp::Add | BinaryOp::Sub => self
                        .comps(k)
                        .into_iter()
                        .map(|c| self.add(h, a[c], fa, b[c], fb, *op == BinaryOp::Sub))
                        .collect(),
                    BinaryOp::Mul => self
                        .comps(k)
                        .into_iter()
                        .map(|c| self.acc(h, &[Term::prod(a[c], b[c], 0)], fa + fb))
                        .collect(),
                    BinaryOp::Div => {
                        let bounds = &plan.machine_bounds[rhs.index()];
                        let positive = bounds.lo.iter().all(|&x| x > 0.0);
                        // A divisor below zero everywhere divides as `(−x) / (−y)`: the same
                        // floor of the exact quotient, by a positive divisor.
                        let negative = bounds.hi.iter().all(|&x| x < 0.0);
                        if !positive && !negative {
                            return Err(unsupported(
                                plan,
                                h,
                                "a division by a value that may be zero",
                            ));
                        }
                        self.comps(k)
                            .into_iter()
                            .map(|c| {
                                let (x, y) = (a[c.min(a.len() - 1)], b[c.min(b.len() - 1)]);
                                let (x, y) = if negative {
                                    (
                                        self.negated(h, x, "numerator"),
                                        self.negated(h, y, "divisor"),
                                    )
                                } else {
                                    (x, y)
                                };
                                self.div(h, x, fa, y, fb)
                            })
                            .collect()
                    }
                    BinaryOp::And => vec![self.bitwise1(h, a[0], b[0], |x, y| x & y)],
                    BinaryOp::Or => vec![self.bitwise1(h, a[0], b[0], |x, y| x | y)],
                    cmp => vec![self.compare(*cmp, a[0], fa, b[0], fb)],
                }
            }
            Expr::Select {
                cond,
                accept,
                reject,
            } => {
                let c = self.src(*cond)[0];
                let (a, b) = (self.src(*accept).to_vec(), self.src(*reject).to_vec());
                let (fa, fb) = (self.frac(*accept), self.frac(*reject));
                self.comps(k)
                    .into_iter()
                    .map(|i| {
                        self.s.load_carry(c.bit(0));
                        let (dst, w, signed) = self.out_field(h, "");
                        self.s.select_by_carry(
                            dst,
                            w,
                            a[i].shifted(fd - fa),
                            b[i].shifted(fd - fb),
                        );
                        Src::field(dst, w, signed)
                    })
                    .collect()
            }
            Expr::Call { fun, args } => self.call(h, *fun, args, k)?,
        })
    }

    fn screen(&mut self, h: Handle<Value>) -> Vec<Src> {
        let f = self.fmt(h);
        let w = self.width(h);
        let fr = u32::from(f.frac_bits);
        let scale = 1i64 << fr;
        let half = if fr >= 1 { 1i64 << (fr - 1) } else { 1 };
        (0..2)
            .map(|c| {
                if let Some((_, s)) = self.qee.iter().find(|(i, _)| *i == c) {
                    return *s;
                }
                let name = ["screen.x", "screen.y"][c];
                let dst = self.s.field(name, w, f.signed, Role::Value);
                let load = if c == 0 {
                    QeeLoad::linear(scale, 0, half, w as u8)
                } else {
                    QeeLoad::linear(0, scale, half, w as u8)
                };
                self.s.from_qee(dst, w, 0, load);
                let s = Src::field(dst, w, f.signed);
                self.qee.push((c, s));
                s
            })
            .collect()
    }

    /// The eye-ray slopes from the QEE (`analysis::qee`), each component where something
    /// reads it.
    fn eye_slope(&mut self, h: Handle<Value>) -> Vec<Src> {
        let f = self.fmt(h);
        let w = self.width(h);
        (0..2)
            .map(|c| {
                if self.dm & (1 << c) == 0 {
                    return Src::Const(0);
                }
                let name = ["eye_slope.x", "eye_slope.y"][c];
                let word = self.plan.target.input_width;
                match qee::eye_slope_delivery(&self.plan.view, c, f, word) {
                    SlopeDelivery::One { load, skip } => {
                        let dst = self.s.field(name, w, f.signed, Role::Value);
                        self.s.from_qee(dst, w, skip, load);
                        Src::field(dst, w, f.signed)
                    }
                    SlopeDelivery::Two {
                        low,
                        high,
                        skip,
                        shift,
                    } => {
                        let hw = w.saturating_sub(u16::from(shift));
                        let lw = u16::from(low.bits - skip);
                        let hi = self.s.field(format!("{name}.high"), hw, true, Role::Value);
                        self.s.from_qee(hi, hw, 0, high);
                        let lo = self.s.field(format!("{name}.low"), lw, false, Role::Value);
                        self.s.from_qee(lo, lw, skip, low);
                        let dst = self.s.field(name, w, f.signed, Role::Value);
                        let high = Src::field(hi, hw, true).shifted(i32::from(shift));
                        self.s
                            .add(dst, w, high, Src::field(lo, lw, false), false, 0);
                        Src::field(dst, w, f.signed)
                    }
                }
            })
            .collect()
    }

    /// `⌊x·2^(fd+fy−fx) / y⌋` at `h`'s format for a divisor known positive (fixed.rs's `div`):
    /// the numerator's sign `s` folds in as `s ⊕ ⌊(n ⊕ s) / y⌋` — for `n < 0`, `n ⊕ s` is
    /// `|n| − 1` and `¬⌊(|n| − 1)/y⌋` is the floor of the negative quotient — around one
    /// restoring digit recurrence over the magnitude.
    fn div(&mut self, h: Handle<Value>, x: Src, fx: i32, y: Src, fy: i32) -> Src {
        let fd = self.frac(h);
        let e = fd + fy - fx;
        if let (Src::Const(n), Src::Const(d)) = (x, y) {
            let q = crate::analysis::fixed::div(n, fx as u8, d, fy as u8, fd as u8);
            return Src::Const(q);
        }
        let n = x.shifted(e);
        let sign = n.bit(i64::from(u16::MAX));
        let name = self.name(h);
        let m = match (n, sign) {
            (_, Bit::K(false)) => n,
            _ => {
                let mw = n.signed_bits() as u16;
                let m = self
                    .s
                    .field(format!("{name} |numerator|"), mw, false, Role::Value);
                for j in 0..mw {
                    self.s
                        .op(n.bit(i64::from(j)), sign, Some(m + j), |a, s, c| (a ^ s, c));
                }
                Src::field(m, mw, false)
            }
        };
        let wd = y.signed_bits().max(1) as u16;
        let wq = bits_for(self.mag(h), fd);
        let q = self.s.div_floor(&name, m, y, wd, wq);
        match sign {
            Bit::K(false) => q,
            _ => {
                let (dst, w, signed) = self.out_field(h, "");
                for j in 0..w {
                    self.s
                        .op(q.bit(i64::from(j)), sign, Some(dst + j), |a, s, c| {
                            (a ^ s, c)
                        });
                }
                Src::field(dst, w, signed)
            }
        }
    }

    /// `−x` exactly, in a signed field one bit wider than `x` (a constant stays one).
    fn negated(&mut self, h: Handle<Value>, x: Src, what: &str) -> Src {
        if let Src::Const(c) = x {
            return Src::Const(-c);
        }
        let w = (x.signed_bits() + 1) as u16;
        let name = format!("{} −{what}", self.name(h));
        let dst = self.s.field(name, w, true, Role::Value);
        self.s.add(dst, w, Src::Const(0), x, true, 0);
        Src::field(dst, w, true)
    }

    /// `floor_to(x ± y)` at `h`'s format.
    fn add(&mut self, h: Handle<Value>, x: Src, fx: i32, y: Src, fy: i32, sub: bool) -> Src {
        let fd = self.frac(h);
        let base = fx.max(fy).max(fd);
        let (dst, w, signed) = self.out_field(h, "");
        self.s.add(
            dst,
            w,
            x.shifted(base - fx),
            y.shifted(base - fy),
            sub,
            i64::from(base - fd),
        );
        Src::field(dst, w, signed)
    }

    /// Half-up of an exact sum of terms at `from` fraction bits, to `h`'s format.
    fn acc(&mut self, h: Handle<Value>, terms: &[Term], from: i32) -> Src {
        let f = self.fmt(h);
        let name = self.name(h);
        self.acc_to(
            &name,
            terms,
            from,
            i32::from(f.frac_bits),
            f.width() as u16,
            f.signed,
        )
    }

    fn acc_to(
        &mut self,
        name: &str,
        terms: &[Term],
        from: i32,
        to: i32,
        w: u16,
        signed: bool,
    ) -> Src {
        self.s.accumulate_to(name, terms, from - to, w, signed)
    }

    fn bitwise1(&mut self, h: Handle<Value>, x: Src, y: Src, f: fn(bool, bool) -> bool) -> Src {
        let name = self.name(h);
        let dst = self.s.field(name, 1, false, Role::Value);
        self.s.bitwise(dst, 1, x, y, f);
        Src::field(dst, 1, false)
    }

    fn compare(&mut self, op: BinaryOp, x: Src, fx: i32, y: Src, fy: i32) -> Src {
        let m = fx.max(fy);
        let (x, y) = (x.shifted(m - fx), y.shifted(m - fy));
        let (first, second, invert) = match op {
            BinaryOp::Lt => (x, y, false),
            BinaryOp::Gt => (y, x, false),
            BinaryOp::Le => (y, x, true),
            BinaryOp::Ge => (x, y, true),
            _ => (x, y, false),
        };
        let dst = self.s.field("comparison", 1, false, Role::Value);
        match op {
            BinaryOp::Eq | BinaryOp::Ne => {
                self.s.equal_into_carry(x, y);
                self.s.store_carry(dst, op == BinaryOp::Ne);
            }
            _ => {
                self.s.less_into_carry(first, second);
                self.s.store_carry(dst, invert);
            }
        }
        Src::field(dst, 1, false)
    }

    /// `min`/`max` of two aligned operands, read at `to` fraction bits into `h`'s format.
    fn minmax(&mut self, h: Handle<Value>, x: Src, fx: i32, y: Src, fy: i32, max: bool) -> Src {
        let fd = self.frac(h);
        let (dst, w, signed) = self.out_field(h, "");
        if max && y == Src::Const(0) && fx >= fd {
            if let Src::Field { signed: true, .. } = x {
                // max(x, 0): clear every bit where the sign is set (one clock per bit).
                let sign = x.bit(x.signed_bits() + 4);
                if let Bit::Mem(s) = sign {
                    let sx = Src::field(s, 1, true);
                    self.s
                        .bitwise(dst, w, x.shifted(fd - fx), sx, |a, b| a & !b);
                    return Src::field(dst, w, signed);
                }
            } else if let Src::Field { signed: false, .. } = x {
                self.s.copy(dst, w, x.shifted(fd - fx));
                return Src::field(dst, w, signed);
            }
        }
        let m = fx.max(fy);
        self.s.less_into_carry(x.shifted(m - fx), y.shifted(m - fy));
        let (a, b) = (x.shifted(fd - fx), y.shifted(fd - fy));
        // C = x < y: min takes x, max takes y.
        if max {
            self.s.select_by_carry(dst, w, b, a);
        } else {
            self.s.select_by_carry(dst, w, a, b);
        }
        Src::field(dst, w, signed)
    }

    /// The magnitude bound of a value on the machine.
    fn mag(&self, h: Handle<Value>) -> f64 {
        let r = &self.plan.machine_bounds[h.index()];
        (0..r.components())
            .map(|i| r.lo[i].abs().max(r.hi[i].abs()))
            .fold(0.0, f64::max)
    }

    /// `dst = max(x, 0)` over `w` bits (for operands of sqrt).
    fn minmax_raw(&mut self, dst: Addr, w: u16, x: Src, zero: Src) {
        self.s.less_into_carry(x, zero);
        self.s.select_by_carry(dst, w, zero, x);
    }

    /// `Σ aᵢ²` exactly, with its width (unsigned).
    fn sum_of_squares(&mut self, a: &[Src]) -> (Src, u16) {
        let max: i128 = a
            .iter()
            .map(|x| {
                let b = x.signed_bits() - 1;
                1i128 << (2 * b).clamp(0, 120)
            })
            .sum();
        let w = (128 - max.leading_zeros()) as u16;
        let terms: Vec<Term> = a.iter().map(|&x| Term::prod(x, x, 0)).collect();
        (self.s.accumulate("length²", &terms, 0, w, false, false), w)
    }

    #[allow(clippy::too_many_arguments)]
    fn pow(
        &mut self,
        h: Handle<Value>,
        x: Src,
        fx: i32,
        mag: f64,
        xsigned: bool,
        n: u64,
        fracs: &[i32],
    ) -> Src {
        let fmt = self.fmt(h);
        let fd = i32::from(fmt.frac_bits);
        if n == 0 {
            return Src::Const(1i128 << fd);
        }
        let steps = pow_steps(n);
        let last = steps.iter().rposition(|s| *s != PowStep::Copy);
        let mut base = (x, fx, mag, xsigned);
        let mut acc: Option<(Src, i32, f64, bool)> = None;
        for (i, step) in steps.iter().enumerate() {
            let is_last = Some(i) == last;
            let to = if is_last {
                fd
            } else {
                fracs.get(i).copied().unwrap_or(fd)
            };
            match step {
                PowStep::Copy => acc = Some(base),
                PowStep::Square => {
                    let (b, fb, m, _) = base;
                    let bound = m * m;
                    let (w, signed) = if is_last {
                        (fmt.width() as u16, fmt.signed)
                    } else {
                        (bits_for(bound, to), false)
                    };
                    let r =
                        self.acc_to("pow square", &[Term::prod(b, b, 0)], 2 * fb, to, w, signed);
                    base = (r, to, bound, false);
                }
                PowStep::Accumulate => {
                    let (ac, fa, ma, sa) = acc.unwrap_or((Src::Const(1), 0, 1.0, false));
                    let (b, fb, mb, sb) = base;
                    let bound = ma * mb;
                    let signed = sa || sb;
                    let (w, signed) = if is_last {
                        (fmt.width() as u16, fmt.signed)
                    } else {
                        (bits_for(bound, to) + signed as u16, signed)
                    };
                    let r = self.acc_to(
                        "pow product",
                        &[Term::prod(ac, b, 0)],
                        fa + fb,
                        to,
                        w,
                        signed,
                    );
                    acc = Some((r, to, bound, signed));
                }
            }
        }
        let (a, fa, _, _) = acc.unwrap_or((Src::Const(1), 0, 1.0, false));
        a.shifted(fd - fa)
    }

    /// The stored output code of every channel, in output fields.
    fn outputs(&mut self) -> Result<Vec<OutputField>, Diagnostic> {
        let plan = self.plan;
        let out = plan.surface.output;
        let f = self.fmt(out);
        let fo = i32::from(f.frac_bits);
        let bits = plan.target.output_bits;
        let maxcode = (1i128 << bits) - 1;
        let one = 1i128 << fo;
        let srcs = self.src(out).to_vec();
        self.s.at(plan.surface.span);
        let names = if srcs.len() == 1 {
            vec!["intensity"]
        } else {
            vec!["r", "g", "b"]
        };
        let mut fields = Vec::new();
        for (c, raw) in srcs.into_iter().enumerate() {
            // c = clamp(raw, 0, 2^F), then half-up(c · maxcode) from F to 0.
            let cw = (fo + 1) as u16 + 1;
            let mut v = raw;
            let bounds = &plan.machine_bounds[out.index()];
            let above_one = bounds.hi.iter().any(|&x| x > 1.0);
            if bounds.lo.iter().any(|&x| x < 0.0) {
                // `max(raw, 0)` keeps raw's width when the `≤ 1` clamp still has to see it:
                // cut to `cw` bits, a value of 2 or more would wrap (to a negative, or below
                // one) before that compare.
                let w = if above_one {
                    cw.max(self.width(out))
                } else {
                    cw
                };
                let t = self.s.field("output ≥ 0", w, true, Role::Value);
                self.minmax_raw_max0(t, w, v);
                v = Src::field(t, w, true);
            }
            if above_one {
                let t = self.s.field("output ≤ 1", cw, true, Role::Value);
                self.s.less_into_carry(Src::Const(one), v);
                self.s.select_by_carry(t, cw, Src::Const(one), v);
                v = Src::field(t, cw, true);
            }
            let code = self.acc_to(
                "output code",
                &[Term::prod(v, Src::Const(maxcode), 0)],
                fo,
                0,
                u16::from(bits),
                false,
            );
            let name = names[c].to_string();
            let dst = self
                .s
                .field(name.clone(), u16::from(bits), false, Role::Output);
            self.s.copy(dst, u16::from(bits), code);
            fields.push(OutputField {
                name,
                component: c,
                field: self.s.v.fields.len() - 1,
                bits,
            });
        }
        Ok(fields)
    }

    /// `dst = max(x, 0)`.
    fn minmax_raw_max0(&mut self, dst: Addr, w: u16, x: Src) {
        self.minmax_raw(dst, w, x, Src::Const(0));
    }
}

/// Bits of an unsigned field holding `bound` at `frac` fraction bits (with one spare for
/// rounding up).
fn bits_for(bound: f64, frac: i32) -> u16 {
    let max = (bound * 2f64.powi(frac)).ceil() + 1.0;
    let mut w = 1u16;
    while 2f64.powi(i32::from(w)) <= max && w < 120 {
        w += 1;
    }
    w
}
