//! Random tests: operands up to 32 bits, every signedness, shifts and drops, random enable
//! masks, on 64×64 PEs; every pixel is a random case.

use ppsl_compiler::back::pxpl::serial::{Serial, Src, Term};
use ppsl_compiler::back::pxpl::vprog::Role;
use ppsl_compiler::interp::random::Rng;
use proptest::prelude::*;

use crate::exhaustive::isqrt;
use crate::harness::{check, emitter, machine, run, value};

/// Emits over input fields of the given formats, runs random values (edge values among
/// them) under a random mask, checks `f` wrapped to `wrap_to`.
pub(crate) fn random(
    fields: &[(u16, bool)],
    wrap_to: Option<(u16, bool)>,
    seed: u64,
    emit: impl FnOnce(&mut Serial, &[Src]) -> Src,
    f: impl Fn(&[i128]) -> Option<i128>,
) {
    let (mut s, ins) = emitter(fields);
    let srcs: Vec<Src> = ins.iter().map(|i| i.src()).collect();
    let result = emit(&mut s, &srcs);
    s.finish();
    let m = machine(&s, 64);
    let n = m.pixels();
    let mut rng = Rng::new(seed);
    let inputs: Vec<_> = ins
        .iter()
        .map(|&i| (i, (0..n).map(|_| value(&mut rng, i)).collect::<Vec<i64>>()))
        .collect();
    let mask: Vec<bool> = (0..n).map(|_| !rng.next_u64().is_multiple_of(4)).collect();
    let out = run(&s, &m, &inputs, Some(&mask), result, seed);
    check(&out, wrap_to, "random", |p| {
        let v: Vec<i128> = inputs.iter().map(|(_, c)| i128::from(c[p])).collect();
        f(&v)
    });
}

fn field() -> impl Strategy<Value = (u16, bool)> {
    (1u16..=32, any::<bool>())
}

fn dst() -> impl Strategy<Value = (u16, bool)> {
    (1u16..=64, any::<bool>())
}

fn sh(v: i128, s: i32) -> i128 {
    if s >= 0 { v << s } else { v >> -s }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn add_sub(a in field(), b in field(), (w, signed) in dst(), sa in -4i32..8, sb in -4i32..8, drop in 0i64..6, subtract in any::<bool>(), seed in any::<u64>()) {
        random(&[a, b], Some((w, signed)), seed, |s, x| {
            let d = s.field("d", w, signed, Role::Value);
            s.add(d, w, x[0].shifted(sa), x[1].shifted(sb), subtract, drop);
            Src::field(d, w, signed)
        }, |v| {
            let (x, y) = (sh(v[0], sa), sh(v[1], sb));
            Some(if subtract { x - y } else { x + y } >> drop)
        });
    }

    #[test]
    fn compare_select_negate(a in field(), b in field(), (w, signed) in dst(), sb in -4i32..6, eq in any::<bool>(), seed in any::<u64>()) {
        random(&[a, b], None, seed, |s, x| {
            if eq { s.equal_into_carry(x[0], x[1].shifted(sb)) } else { s.less_into_carry(x[0], x[1].shifted(sb)) }
            let d = s.field("flag", 1, false, Role::Value);
            s.store_carry(d, false);
            Src::field(d, 1, false)
        }, |v| Some(i128::from(if eq { v[0] == sh(v[1], sb) } else { v[0] < sh(v[1], sb) })));
        random(&[a, b], Some((w, signed)), seed, |s, x| {
            s.less_into_carry(x[1].shifted(sb), x[0]);
            let d = s.field("d", w, signed, Role::Value);
            s.select_by_carry(d, w, x[0], x[1].shifted(sb));
            Src::field(d, w, signed)
        }, |v| Some(v[0].max(sh(v[1], sb))));
        random(&[a, b], Some((w, signed)), seed, |s, x| {
            let d = s.field("d", w, signed, Role::Value);
            s.cond_negate(d, w, x[0], x[1].bit(i64::from(u16::MAX)));
            Src::field(d, w, signed)
        }, |v| Some(if v[1] < 0 { -v[0] } else { v[0] }));
    }

    #[test]
    fn multiply(a in field(), b in field(), (w, signed) in dst(), drop in 0i64..40, half_up in any::<bool>(), seed in any::<u64>()) {
        random(&[a, b], Some((w, signed)), seed,
            |s, x| s.accumulate("p", &[Term::prod(x[0], x[1], 0)], drop, w, signed, half_up),
            |v| Some(rounded(v[0] * v[1], drop, half_up)));
    }

    #[test]
    fn square_constant_and_sum(a in field(), b in (1u16..=16, any::<bool>()), (w, signed) in dst(), drop in 0i64..40, k in any::<i32>(), seed in any::<u64>()) {
        random(&[a], Some((w, signed)), seed,
            |s, x| s.accumulate("sq", &[Term::prod(x[0], x[0], 0)], drop, w, signed, true),
            |v| Some(rounded(v[0] * v[0], drop, true)));
        let k = i128::from(k);
        random(&[a], Some((w, signed)), seed,
            |s, x| s.accumulate("k", &[Term::prod(x[0], Src::Const(k), 0)], drop, w, signed, true),
            |v| Some(rounded(v[0] * k, drop, true)));
        random(&[a, b], Some((w, signed)), seed,
            |s, x| s.accumulate("dot", &[Term::prod(x[0], x[1], 0), Term::prod(x[1], x[1], 2).negated(), Term::lin(x[0], 5)], drop, w, signed, true),
            |v| Some(rounded(v[0] * v[1] - ((v[1] * v[1]) << 2) + (v[0] << 5), drop, true)));
    }

    #[test]
    fn divide(n in 1u16..=24, d in 1u16..=16, e in 0i32..8, seed in any::<u64>()) {
        let nbits = n + e as u16;
        random(&[(n, false), (d, false)], None, seed,
            |s, x| s.div_floor("q", x[0].shifted(e), x[1], d, nbits),
            |v| (v[1] > 0).then(|| (v[0] << e) / v[1]));
    }

    #[test]
    fn square_root(y in 1u16..=32, e in 0i32..8, seed in any::<u64>()) {
        let wy = y + e as u16;
        random(&[(y, false)], None, seed,
            |s, x| s.isqrt("r", x[0].shifted(e), wy),
            |v| Some(isqrt(v[0] << e)));
    }
}

fn rounded(v: i128, drop: i64, half_up: bool) -> i128 {
    let bias = if half_up && drop > 0 {
        1i128 << (drop - 1)
    } else {
        0
    };
    (v + bias) >> drop
}
