//! Lowering of built-in calls: one method per built-in whose code is more than a few lines,
//! each computing exactly the raw integers of [`crate::analysis::fixed`]'s meaning.

use super::transcendental;
use super::{Lowerer, bits_for, unsupported};
use crate::analysis::fixed::Internal;
use crate::back::pxpl::serial::{Bit, Src, Term};
use crate::back::pxpl::vprog::Role;
use crate::diag::Diagnostic;
use crate::ir::{BinaryOp, Builtin, Handle, Value};

impl Lowerer<'_> {
    pub(super) fn call(
        &mut self,
        h: Handle<Value>,
        fun: Builtin,
        args: &[Handle<Value>],
        k: usize,
    ) -> Result<Vec<Src>, Diagnostic> {
        let plan = self.plan;
        let fd = self.frac(h);
        let a: Vec<Vec<Src>> = args.iter().map(|&x| self.src(x).to_vec()).collect();
        let f: Vec<i32> = args.iter().map(|&x| self.frac(x)).collect();
        Ok(match fun {
            Builtin::Abs => self
                .comps(k)
                .into_iter()
                .map(|c| {
                    let neg = self.add(h, Src::Const(0), 0, a[0][c], f[0], true);
                    let (dst, w, signed) = self.out_field(h, "");
                    let sign = a[0][c].bit(i64::from(u16::MAX));
                    self.s.load_carry(sign);
                    self.s
                        .select_by_carry(dst, w, neg, a[0][c].shifted(fd - f[0]));
                    Src::field(dst, w, signed)
                })
                .collect(),
            Builtin::Min | Builtin::Max => self
                .comps(k)
                .into_iter()
                .map(|c| self.minmax(h, a[0][c], f[0], a[1][c], f[1], fun == Builtin::Max))
                .collect(),
            Builtin::Clamp => self.clamp(h, &a, &f, k)?,
            Builtin::Step => self
                .comps(k)
                .into_iter()
                .map(|c| self.compare(BinaryOp::Ge, a[1][c], f[1], a[0][c], f[0]))
                .collect(),
            Builtin::Floor => self
                .comps(k)
                .into_iter()
                .map(|c| {
                    let fl = a[0][c].shifted(-f[0]);
                    if fd == 0 {
                        fl
                    } else {
                        let (dst, w, signed) = self.out_field(h, "");
                        self.s.copy(dst, w, fl.shifted(fd));
                        Src::field(dst, w, signed)
                    }
                })
                .collect(),
            Builtin::Fract => self
                .comps(k)
                .into_iter()
                .map(|c| {
                    let fa = f[0].max(0) as u16;
                    let low = self.s.field("fract", fa.max(1), false, Role::Value);
                    self.s.copy(low, fa.max(1), a[0][c]);
                    Src::field(low, fa, false).shifted(fd - f[0])
                })
                .collect(),
            Builtin::Dot => {
                let terms: Vec<Term> = (0..a[0].len())
                    .map(|c| Term::prod(a[0][c], a[1][c], 0))
                    .collect();
                vec![self.acc(h, &terms, f[0] + f[1])]
            }
            Builtin::Cross => {
                let t = |i: usize, j: usize| {
                    [
                        Term::prod(a[0][i], a[1][j], 0),
                        Term::prod(a[0][j], a[1][i], 0).negated(),
                    ]
                };
                let pairs = [(1, 2), (2, 0), (0, 1)];
                self.comps(k)
                    .into_iter()
                    .map(|c| self.acc(h, &t(pairs[c].0, pairs[c].1), f[0] + f[1]))
                    .collect()
            }
            Builtin::Mix => self.mix(h, &a, &f, k)?,
            Builtin::Length => {
                let s = self.sum_of_squares(&a[0]);
                let (sv, sw) = s;
                // sqrt(s at 2fa) to fd: isqrt(s · 2^(2fd − 2fa)).
                let y = sv.shifted(2 * fd - 2 * f[0]);
                let wy = (i64::from(sw) + i64::from(2 * fd - 2 * f[0])).max(1) as u16;
                vec![self.s.isqrt(&self.name(h), y, wy)]
            }
            Builtin::Sqrt => self.sqrt(h, &a, &f, k)?,
            Builtin::Normalize => self.normalize(h, &a, &f, k)?,
            Builtin::Reflect => self.reflect(h, args, &a, &f, k)?,
            Builtin::Pow => self.pow_call(h, args, &a, &f, k)?,
            Builtin::InverseSqrt | Builtin::Sin | Builtin::Cos | Builtin::Smoothstep => {
                let call = transcendental::Call {
                    plan,
                    h,
                    args,
                    a: &a,
                    comps: self.comps(k),
                };
                transcendental::lower(&mut self.s, &call, fun)?
            }
            Builtin::Sample => self.sample(h, args, &a, &f, k)?,
        })
    }

    /// `clamp` of `h`, per component of `k`: the operands' sources `a` at fractions `f`.
    fn clamp(
        &mut self,
        h: Handle<Value>,
        a: &[Vec<Src>],
        f: &[i32],
        k: usize,
    ) -> Result<Vec<Src>, Diagnostic> {
        Ok(self
            .comps(k)
            .into_iter()
            .map(|c| {
                let m = f[0].max(f[1]).max(f[2]);
                // t = max(x, lo) exactly at m, then min(t, hi) to the format.
                let hi_bits = a[0][c]
                    .shifted(m - f[0])
                    .signed_bits()
                    .max(a[1][c].shifted(m - f[1]).signed_bits());
                let tw = hi_bits as u16;
                let t = self.s.field("clamp", tw, true, Role::Value);
                self.s
                    .less_into_carry(a[0][c].shifted(m - f[0]), a[1][c].shifted(m - f[1]));
                self.s
                    .select_by_carry(t, tw, a[1][c].shifted(m - f[1]), a[0][c].shifted(m - f[0]));
                self.minmax(h, Src::field(t, tw, true), m, a[2][c], f[2], false)
            })
            .collect())
    }

    /// `sqrt` of `h`, per component of `k`: the operands' sources `a` at fractions `f`.
    fn sqrt(
        &mut self,
        h: Handle<Value>,
        a: &[Vec<Src>],
        f: &[i32],
        k: usize,
    ) -> Result<Vec<Src>, Diagnostic> {
        let fd = self.frac(h);
        Ok(self
            .comps(k)
            .into_iter()
            .map(|c| {
                let x = match a[0][c] {
                    // `sqrt` of a negative is 0 (fixed.rs): a negative constant (a folded
                    // uniform) too, not only a signed field.
                    Src::Const(v) if v < 0 => Src::Const(0),
                    x @ Src::Field { signed: true, .. } => {
                        let xw = x.signed_bits() as u16;
                        let z = self.s.field("sqrt operand", xw, true, Role::Value);
                        self.minmax_raw(z, xw, x, Src::Const(0));
                        Src::field(z, xw, true)
                    }
                    x => x,
                };
                let e = 2 * fd - f[0];
                let wy = (x.signed_bits() + i64::from(e)).max(1) as u16;
                self.s.isqrt(&self.name(h), x.shifted(e), wy)
            })
            .collect())
    }

    /// `normalize` of `h`, per component of `k`: the operands' sources `a` at fractions `f`.
    fn normalize(
        &mut self,
        h: Handle<Value>,
        a: &[Vec<Src>],
        f: &[i32],
        k: usize,
    ) -> Result<Vec<Src>, Diagnostic> {
        let plan = self.plan;
        let fd = self.frac(h);
        Ok({
            let Internal::Normalize { limit, len_frac } = plan.internals[h.index()] else {
                return Err(unsupported(plan, h, "this `normalize`"));
            };
            let fa = f[0];
            let fl = i32::from(len_frac);
            let (s, sw) = self.sum_of_squares(&a[0]);
            let lim = limit.max(1);
            // s' = s + limit where s < limit: for a power of two within the sum's bits, that
            // bit is 0 there, so the sum's own bit is set to the comparison's carry in place.
            self.s.less_into_carry(s, Src::Const(lim));
            let (sc, w) = match s {
                Src::Field {
                    start,
                    width,
                    signed: false,
                    shift: 0,
                } if lim.count_ones() == 1 && lim.trailing_zeros() < u32::from(width) => {
                    let at = start + lim.trailing_zeros() as u16;
                    self.s
                        .op(Bit::Mem(at), Bit::K(false), Some(at), |a, _, c| (a | c, c));
                    (start, width)
                }
                _ => {
                    let w = sw.max((128 - lim.leading_zeros()) as u16) + 1;
                    let t = self.s.field("normalize limit", w, false, Role::Value);
                    self.s.select_by_carry(t, w, Src::Const(lim), Src::Const(0));
                    let sc = self.s.field("normalize length²", w, false, Role::Value);
                    self.s.add(sc, w, s, Src::field(t, w, false), false, 0);
                    (sc, w)
                }
            };
            // ℓ = isqrt(s'·2^(2fl − 2fa)).
            let up = 2 * (fl - fa).max(0);
            let len = self.s.isqrt(
                "normalize length",
                Src::field(sc, w, false).shifted(up),
                w + up as u16,
            );
            let Src::Field { width: lw, .. } = len else {
                unreachable!("isqrt returns a field")
            };
            // dᵢ = sign(aᵢ)·⌊|aᵢ|·2^(fd + fl − fa) / ℓ + ½⌋, |dᵢ| ≤ 2^fd: the quotient with
            // one bit more (below 2^(fd+2)), then ⌊(q + 1) / 2⌋.
            let e = fd + 1 + (fl - fa).max(0);
            let wq = (fd + 1) as u16;
            let name = self.name(h);
            let x = a[0].clone();
            let comps = self.comps(k);
            let mut out = Vec::new();
            for c in comps {
                let l = &mut *self;
                let xc = x[c];
                let sign = xc.bit(i64::from(u16::MAX));
                let mag = match (xc, sign) {
                    (Src::Const(v), _) => Src::Const(v.abs()),
                    (_, Bit::K(false)) => xc,
                    _ => {
                        let mw = xc.signed_bits() as u16;
                        let m =
                            l.s.field(format!("{name} |operand|"), mw, false, Role::Value);
                        l.s.cond_negate(m, mw, xc, sign);
                        Src::field(m, mw, false)
                    }
                };
                let q = l.s.div_floor(&name, mag.shifted(e), len, lw, wq + 1);
                let (dst, dw, signed) = l.out_field(h, "");
                l.s.round_half_negate(dst, dw, q, sign);
                out.push(Src::field(dst, dw, signed));
            }
            out
        })
    }

    /// `reflect` of `h`, per component of `k`: the operands' sources `a` at fractions `f`.
    fn reflect(
        &mut self,
        h: Handle<Value>,
        args: &[Handle<Value>],
        a: &[Vec<Src>],
        f: &[i32],
        k: usize,
    ) -> Result<Vec<Src>, Diagnostic> {
        let plan = self.plan;
        Ok({
            let Internal::Reflect { k_frac } = plan.internals[h.index()] else {
                return Err(unsupported(plan, h, "this `reflect`"));
            };
            let (fi, fnn, fk) = (f[0], f[1], i32::from(k_frac));
            if let Some(r) = self.reflect_on_an_axis(h, a, (fi, fnn, fk), k) {
                return Ok(r);
            }
            let terms: Vec<Term> = (0..a[0].len())
                .map(|c| Term::prod(a[1][c], a[0][c], 1))
                .collect();
            let bound = 2.0 * self.mag(args[0]) * self.mag(args[1]) * a[0].len() as f64;
            let kw = bits_for(bound, fk) + 1;
            let kk = self.acc_to("reflect 2·dot", &terms, fi + fnn, fk, kw, true);
            let m = fi.max(fk + fnn);
            self.comps(k)
                .into_iter()
                .map(|c| {
                    let terms = [
                        Term::lin(a[0][c], i64::from(m - fi)),
                        Term::prod(kk, a[1][c], i64::from(m - fk - fnn)).negated(),
                    ];
                    self.acc(h, &terms, m)
                })
                .collect()
        })
    }

    /// `reflect` of `h` for a constant `i` along one axis, `i = e·2^t` at component `x` (raw,
    /// `e = ±1`), when `k = half-up(2·dot(n, i))` is exact (`fk ≥ fi + fn`): then `k =
    /// e·2^(1+t+fk−fi−fn)·n_x`, so `k·n_j` is `e·n_x·n_j` shifted — a product of two components
    /// (the axis's own a square), bit for bit the same sum as by `k`, and `k`, wider than
    /// `n`, is never made. `None` for any other `i`.
    fn reflect_on_an_axis(
        &mut self,
        h: Handle<Value>,
        a: &[Vec<Src>],
        (fi, fnn, fk): (i32, i32, i32),
        k: usize,
    ) -> Option<Vec<Src>> {
        let raws: Vec<i128> = a[0]
            .iter()
            .map(|s| match s {
                Src::Const(v) => Some(*v),
                Src::Field { .. } => None,
            })
            .collect::<Option<_>>()?;
        let mut axes = (0..raws.len()).filter(|&j| raws[j] != 0);
        let (x, None) = (axes.next()?, axes.next()) else {
            return None;
        };
        let mag = raws[x].unsigned_abs();
        if !mag.is_power_of_two() || fk < fi + fnn {
            return None;
        }
        let t = mag.trailing_zeros() as i32;
        let m = fi.max(fk + fnn);
        let shift = i64::from(m + 1 + t - fi - 2 * fnn);
        Some(
            self.comps(k)
                .into_iter()
                .map(|c| {
                    let p = Term::prod(a[1][x], a[1][c], shift);
                    let terms = [
                        Term::lin(a[0][c], i64::from(m - fi)),
                        if raws[x] > 0 { p.negated() } else { p },
                    ];
                    self.acc(h, &terms, m)
                })
                .collect(),
        )
    }

    /// `pow` of `h`, per component of `k`: the operands' sources `a` at fractions `f`.
    fn pow_call(
        &mut self,
        h: Handle<Value>,
        args: &[Handle<Value>],
        a: &[Vec<Src>],
        f: &[i32],
        k: usize,
    ) -> Result<Vec<Src>, Diagnostic> {
        let plan = self.plan;
        Ok({
            let Src::Const(n) = a[1][0] else {
                return Err(unsupported(plan, h, "a `pow` with a varying exponent"));
            };
            let n = (n.max(0) >> f[1].max(0)) as u64;
            let fracs: Vec<i32> = match &plan.internals[h.index()] {
                Internal::Pow { fracs } => fracs.iter().map(|&x| i32::from(x)).collect(),
                _ => Vec::new(),
            };
            let mag = self.mag(args[0]);
            let xsigned = plan.machine_bounds[args[0].index()]
                .lo
                .iter()
                .any(|&x| x < 0.0);
            self.comps(k)
                .into_iter()
                .map(|c| self.pow(h, a[0][c], f[0], mag, xsigned, n, &fracs))
                .collect()
        })
    }

    /// `sample` of `h`, per component of `k`: the operands' sources `a` at fractions `f`.
    fn sample(
        &mut self,
        h: Handle<Value>,
        args: &[Handle<Value>],
        a: &[Vec<Src>],
        f: &[i32],
        k: usize,
    ) -> Result<Vec<Src>, Diagnostic> {
        let plan = self.plan;
        let fd = self.frac(h);
        Ok({
            let Internal::Sample(table) = &plan.internals[h.index()] else {
                return Err(crate::back::pxpl::texture::no_texels(
                    plan.surface.values.span(h),
                ));
            };
            let fw = (args.len() > 2).then(|| ([a[2][0], a[2][1]], f[2] as u8));
            let q = crate::back::pxpl::texture::Lookup {
                table,
                uv: [a[1][0], a[1][1]],
                fu: f[1] as u8,
                footprint: fw,
                fd: fd as u8,
                width: self.width(h),
                signed: self.fmt(h).signed,
                comps: self.comps(k),
            };
            crate::back::pxpl::texture::lower(&mut self.s, &q)
        })
    }

    /// `mix` of `h`, per component of `k`: the operands' sources `a` at fractions `f`.
    fn mix(
        &mut self,
        h: Handle<Value>,
        a: &[Vec<Src>],
        f: &[i32],
        k: usize,
    ) -> Result<Vec<Src>, Diagnostic> {
        Ok(self
            .comps(k)
            .into_iter()
            .map(|c| {
                let m = f[0].max(f[1]);
                let (x, y) = (a[0][c].shifted(m - f[0]), a[1][c].shifted(m - f[1]));
                let dw = (x.signed_bits().max(y.signed_bits()) + 1) as u16;
                let diff = self.s.field("mix difference", dw, true, Role::Value);
                self.s.add(diff, dw, y, x, true, 0);
                let terms = [
                    Term::lin(x, i64::from(f[2])),
                    Term::prod(a[2][c], Src::field(diff, dw, true), 0),
                ];
                self.acc(h, &terms, m + f[2])
            })
            .collect())
    }
}
