//! `Serial::atan2` (CORDIC vectoring) and `Serial::asin` on the simulator against their
//! integer models (`atan2_model`, `asin_model`): exhaustive over 6-bit operands, random up to
//! 20 bits; the models against f64 within the stated bound; exact clocks.

use ppsl_compiler::arch::Machine;
use ppsl_compiler::back::pxpl::serial::{asin_model, atan2_model, cordic_angles, cordic_gain};
use ppsl_compiler::interp::random::Rng;
use proptest::prelude::*;

use crate::exhaustive::all;
use crate::harness::emitter;

#[test]
fn atan2_is_its_model_for_every_6_bit_pair() {
    for (iters, zf) in [(8u16, 10u16), (3, 6), (1, 4)] {
        all(
            &format!("atan2 s6 s6, {iters} steps, {zf} bits"),
            &[(6, true), (6, true)],
            None,
            |s, x| s.atan2("a", x[0], x[1], 6, iters, zf).angle,
            |v| Some(atan2_model(v[0], v[1], u32::from(iters), u32::from(zf)).0),
        );
    }
    // Unsigned x (no half turn) and the magnitude output.
    all(
        "atan2 s6 u6 magnitude",
        &[(6, true), (6, false)],
        None,
        |s, x| s.atan2("a", x[0], x[1], 7, 6, 8).magnitude,
        |v| Some(atan2_model(v[0], v[1], 6, 8).1),
    );
}

#[test]
fn asin_is_its_model_for_every_7_bit_sine() {
    let one = 32;
    all(
        "asin s7 / 32",
        &[(7, true)],
        None,
        |s, x| s.asin("s", x[0], one, 7, 8, 10),
        |v| (v[0].abs() <= one).then(|| asin_model(v[0], one, 8, 10)),
    );
}

fn random(w: u16, iters: u16, zf: u16, seed: u64, magnitude: bool) {
    crate::random::random(
        &[(w, true), (w, true)],
        None,
        seed,
        |s, srcs| {
            let c = s.atan2("a", srcs[0], srcs[1], w, iters, zf);
            if magnitude { c.magnitude } else { c.angle }
        },
        |v| {
            let (z, mag) = atan2_model(v[0], v[1], u32::from(iters), u32::from(zf));
            Some(if magnitude { mag } else { z })
        },
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn atan2_is_its_model_up_to_20_bits(w in 2u16..=20, iters in 1u16..=18, zf in 3u16..=20, magnitude in any::<bool>(), seed in any::<u64>()) {
        random(w, iters, zf, seed, magnitude);
    }
}

/// The stated bound of `atan2_model` from the exact angle, in units of `2^-zf` turns, for
/// a vector of length `r` (in input units) after `n` steps: the residual angle of the last
/// step, `atan(2^-(n−1))`, plus the floors' `≤ 2` units per step in `y` over the length,
/// plus the angle constants' roundings (`n/2` units).
pub fn atan2_bound(r: f64, n: u32, zf: u32) -> f64 {
    let unit = 2f64.powi(zf as i32) / std::f64::consts::TAU;
    (2f64.powi(1 - n as i32).atan() + 2.0 * f64::from(n) / r) * unit + 0.5 * f64::from(n)
}

#[test]
fn atan2_model_is_within_its_bound_of_f64() {
    let mut rng = Rng::new(14);
    for (w, n, zf) in [
        (18u32, 16u32, 16u32),
        (20, 20, 18),
        (12, 10, 10),
        (24, 22, 20),
    ] {
        let half = 1i64 << (w - 1);
        let mut worst: f64 = 0.0;
        for _ in 0..20_000 {
            let y = (rng.next_u64() as i64).rem_euclid(2 * half) - half;
            let x = (rng.next_u64() as i64).rem_euclid(2 * half) - half;
            let r = ((x * x + y * y) as f64).sqrt();
            if r < 1.0 {
                continue;
            }
            let (z, mag) = atan2_model(i128::from(y), i128::from(x), n, zf);
            let exact = (y as f64).atan2(x as f64) / std::f64::consts::TAU * 2f64.powi(zf as i32);
            // A vector on the negative x axis is ±½ turn: either is right.
            let mut err = (z as f64 - exact).abs();
            let turn = 2f64.powi(zf as i32);
            if y == 0 && x < 0 {
                err = err.min((err - turn).abs());
            }
            let bound = atan2_bound(r, n, zf);
            assert!(err <= bound, "atan2({y}, {x}): {err} > {bound} units");
            worst = worst.max(err / bound);
            // The magnitude: r times the gain, less at most 2 units per step.
            let g = r * cordic_gain(n);
            assert!(
                (mag as f64 - g).abs() <= 2.0 * f64::from(n) + 2.0,
                "|({y}, {x})|"
            );
        }
        println!("s{w}, {n} steps, {zf} bits: worst {worst:.3} of the bound");
    }
    assert_eq!(cordic_angles(3, 16), vec![8192, 4836, 2555]);
    // asin: the same bound at r = one, plus the root's floor (below one unit of x).
    let (one, n, zf) = (1i128 << 16, 16u32, 16u32);
    for y in (-one..=one).step_by(37) {
        let z = asin_model(y, one, n, zf) as f64;
        let exact = (y as f64 / one as f64).asin() / std::f64::consts::TAU * 2f64.powi(zf as i32);
        let bound = atan2_bound(one as f64, n, zf)
            + 2f64.powi(zf as i32) / (std::f64::consts::TAU * one as f64);
        assert!((z - exact).abs() <= bound, "asin({y}/{one})");
    }
}

#[test]
fn cordic_clocks() {
    let clocks = |w: u16, iters: u16, zf: u16| {
        let (mut s, ins) = emitter(&[(w, true), (w, true)]);
        s.atan2("a", ins[0].src(), ins[1].src(), w, iters, zf);
        s.finish();
        Machine::default().program_clocks(&s.v.program)
    };
    let asin = |w: u16, iters: u16, zf: u16| {
        let (mut s, ins) = emitter(&[(w, true)]);
        s.asin("s", ins[0].src(), 1 << (w - 2), w, iters, zf);
        s.finish();
        Machine::default().program_clocks(&s.v.program)
    };
    let table = [
        ("atan2 s16 s16, 16 steps, 16 bits", clocks(16, 16, 16), 1187),
        ("atan2 s20 s20, 18 steps, 18 bits", clocks(20, 18, 18), 1589),
        ("asin s16, 16 steps, 16 bits", asin(16, 16, 16), 1806),
    ];
    for (name, got, _) in &table {
        println!("{name:<36} {got:>6}");
    }
    for (name, got, want) in &table {
        assert_eq!(got, want, "{name}");
    }
}
