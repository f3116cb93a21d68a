//! Random tests: wide operands (up to 32 bits), every signedness, shifts, random enable masks,
//! on a non-default machine (64×64 PEs, 256 bits); every pixel is a random case.

use ppsl_compiler::back::pxpl::routines::{Cmp, Emitter, Loc, Operand};
use ppsl_compiler::target::Machine;
use proptest::prelude::*;

use crate::exhaustive::{div_ref, isqrt};
use crate::harness::{Rng, Run, check};

fn machine() -> Machine {
    Machine {
        array_width: 64,
        array_height: 64,
        memory_bits: 256,
        ..Machine::default()
    }
}

const A: u16 = 0;
const B: u16 = 32;
const F: u16 = 64;
const D: u16 = 72;
const SCRATCH: u16 = 136;

fn run2(
    what: &str,
    a: Loc,
    b: Loc,
    dst: Loc,
    seed: u64,
    emit: impl Fn(&mut Emitter) -> u64,
    f: impl Fn(i128, i128) -> Option<i128>,
) {
    let m = machine();
    let n = m.pixels();
    let mut rng = Rng::new(seed);
    let av: Vec<i64> = (0..n).map(|_| rng.value(a)).collect();
    let bv: Vec<i64> = (0..n).map(|_| rng.value(b)).collect();
    let en: Vec<bool> = (0..n).map(|_| rng.flag(75)).collect();
    let out = Run {
        machine: &m,
        inputs: vec![(a, av.clone()), (b, bv.clone())],
        dst,
        scratch_from: SCRATCH,
        enable: Some(en),
        seed,
        extra: vec![Loc::unsigned(F, 1)],
    }
    .go(emit);
    check(&out, dst, what, |p| f(i128::from(av[p]), i128::from(bv[p])));
}

fn field(start: u16) -> impl Strategy<Value = Loc> {
    (1u16..=32, any::<bool>()).prop_map(move |(w, s)| Loc::new(start, w, s))
}

fn dst_field() -> impl Strategy<Value = Loc> {
    (1u16..=64, any::<bool>()).prop_map(|(w, s)| Loc::new(D, w, s))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn add_sub(a in field(A), b in field(B), dst in dst_field(), sa in 0u32..8, sb in 0u32..8, r in 0u32..6, seed in any::<u64>()) {
        run2("add", a, b, dst, seed, |e| e.add_shr(dst, a, sa, b, sb, r), |x, y| Some(((x << sa) + (y << sb)) >> r));
        run2("sub", a, b, dst, seed, |e| e.sub_shr(dst, a, sa, b, sb, r), |x, y| Some(((x << sa) - (y << sb)) >> r));
    }

    #[test]
    fn compare_select_minmax(a in field(A), b in field(B), dst in dst_field(), sb in -4i32..6, cmp in 0usize..6, seed in any::<u64>()) {
        let cmp = [Cmp::Lt, Cmp::Le, Cmp::Gt, Cmp::Ge, Cmp::Eq, Cmp::Ne][cmp];
        let yb = Operand::shifted(b, sb);
        let sh = |y: i128| if sb >= 0 { y << sb } else { y >> -sb };
        let flag = Loc::unsigned(F, 1);
        run2("compare", a, b, flag, seed, |e| e.compare(flag, cmp, a.into(), yb), |x, y| Some(i128::from(cmp.eval(x, sh(y)))));
        run2("select", a, b, dst, seed, |e| e.compare(flag, cmp, a.into(), yb) + e.select(dst, flag, a.into(), yb),
            |x, y| Some(if cmp.eval(x, sh(y)) { x } else { sh(y) }));
        run2("min", a, b, dst, seed, |e| e.min(dst, a.into(), yb), |x, y| Some(x.min(sh(y))));
        run2("max", a, b, dst, seed, |e| e.max(dst, a.into(), yb), |x, y| Some(x.max(sh(y))));
    }

    #[test]
    fn multiply(a in field(A), b in field(B), dst in dst_field(), shift in 0u32..40, seed in any::<u64>()) {
        run2("mul", a, b, dst, seed, |e| e.mul(dst, a, b, shift), |x, y| Some((x * y) >> shift));
    }

    #[test]
    fn square_and_const(a in field(A), dst in dst_field(), shift in 0u32..40, k in any::<i32>(), seed in any::<u64>()) {
        let b = Loc::unsigned(B, 0);
        run2("square", a, b, dst, seed, |e| e.square(dst, a, shift), |x, _| Some((x * x) >> shift));
        let k = i128::from(k);
        run2("mul_const", a, b, dst, seed, |e| e.mul_const(dst, a, k, shift), |x, _| Some((x * k) >> shift));
    }

    #[test]
    fn divide(a in field(A), b in field(B), dw in 1u16..=32, ds in any::<bool>(), shift in 0u32..12, seed in any::<u64>()) {
        let dst = Loc::new(D, dw, ds);
        run2("div", a, b, dst, seed, |e| e.div(dst, a, b, shift), |x, y| div_ref(x, y, a, shift, dst));
    }

    #[test]
    fn square_root(a in field(A), dw in 1u16..=32, shift in 0u32..16, seed in any::<u64>()) {
        let dst = Loc::new(D, dw, false);
        run2("sqrt", a, Loc::unsigned(B, 0), dst, seed, |e| e.sqrt(dst, a, shift), |x, _| Some(isqrt(x << shift)));
    }
}
