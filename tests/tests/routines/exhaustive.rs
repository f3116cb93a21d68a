//! Exhaustive tests: every pair of operand values (up to 8 bits) at once, one pixel each.

use ppsl_compiler::back::pxpl::routines::{Cmp, Emitter, Loc, Logic, Operand};
use ppsl_compiler::target::Machine;

use crate::harness::{Outcome, Run, check, exhaustive};

const A: u16 = 0;
const B: u16 = 16;
const F: u16 = 32;
const D: u16 = 40;
const SCRATCH: u16 = 72;

/// Runs `emit` once per batch of all (a, b) values, checking `f(a, b)`.
fn pairs(
    what: &str,
    a: Loc,
    b: Loc,
    dst: Loc,
    emit: impl Fn(&mut Emitter) -> u64,
    f: impl Fn(i128, i128) -> Option<i128>,
) -> u64 {
    let m = Machine::default();
    let mut clocks = None;
    for (i, cols) in exhaustive(&[a, b], m.pixels()).into_iter().enumerate() {
        let (av, bv) = (cols[0].clone(), cols[1].clone());
        let out: Outcome = Run {
            machine: &m,
            inputs: vec![(a, av.clone()), (b, bv.clone())],
            dst,
            scratch_from: SCRATCH,
            enable: None,
            seed: i as u64 + 1,
            extra: vec![u(F, 3)],
        }
        .go(&emit);
        check(&out, dst, what, |p| f(i128::from(av[p]), i128::from(bv[p])));
        assert!(clocks.is_none_or(|c| c == out.clocks));
        clocks = Some(out.clocks);
    }
    clocks.unwrap()
}

fn s(start: u16, w: u16) -> Loc {
    Loc::signed(start, w)
}
fn u(start: u16, w: u16) -> Loc {
    Loc::unsigned(start, w)
}

#[test]
fn add_sub_with_shifts() {
    for (a, b) in [(s(A, 7), s(B, 7)), (u(A, 7), s(B, 6)), (s(A, 5), u(B, 8))] {
        for (sa, sb, r) in [(0, 0, 0), (2, 0, 1), (0, 3, 2), (1, 1, 4)] {
            for dst in [s(D, 12), u(D, 5), s(D, 3)] {
                let what = format!("add {a} {sa} {b} {sb} >> {r} → {dst}");
                let c = pairs(
                    &what,
                    a,
                    b,
                    dst,
                    |e| e.add_shr(dst, a, sa, b, sb, r),
                    |x, y| Some(((x << sa) + (y << sb)) >> r),
                );
                assert_eq!(
                    c,
                    ppsl_compiler::back::pxpl::routines::cost::add(dst, a, sa, b, sb, r),
                    "{what}"
                );
                let what = format!("sub {a} {sa} {b} {sb} >> {r} → {dst}");
                let c = pairs(
                    &what,
                    a,
                    b,
                    dst,
                    |e| e.sub_shr(dst, a, sa, b, sb, r),
                    |x, y| Some(((x << sa) - (y << sb)) >> r),
                );
                assert_eq!(
                    c,
                    ppsl_compiler::back::pxpl::routines::cost::sub(dst, a, sa, b, sb, r),
                    "{what}"
                );
            }
        }
    }
}

#[test]
fn in_place_add_and_shifted_moves() {
    // dst = a: the destination is one of the sources.
    let (a, b) = (s(A, 7), s(B, 7));
    pairs(
        "a += b",
        a,
        b,
        a,
        |e| e.add(a, a, 0, b, 0),
        |x, y| Some(x + y),
    );
    pairs(
        "a = b - a",
        a,
        b,
        a,
        |e| e.sub(a, b, 0, a, 0),
        |x, y| Some(y - x),
    );
    let wide = s(A, 12);
    pairs(
        "a = a + b<<2 (wider, in place)",
        s(A, 7),
        b,
        wide,
        |e| e.add(wide, s(A, 7), 0, b, 2),
        |x, y| Some(x + (y << 2)),
    );
    // b overlaps the destination from below: needs staging.
    let d = s(B + 2, 10);
    pairs(
        "dst over b",
        a,
        b,
        d,
        |e| e.add(d, a, 1, b, 0),
        |x, y| Some((x << 1) + y),
    );
    for shift in [-9, -7, -3, -1, 0, 1, 4] {
        for dst in [s(D, 9), u(D, 4), s(A + 1, 9)] {
            let what = format!("mov {shift} → {dst}");
            pairs(
                &what,
                s(A, 7),
                u(B, 1),
                dst,
                |e| e.mov(dst, s(A, 7), shift),
                |x, _| Some(if shift >= 0 { x << shift } else { x >> -shift }),
            );
        }
    }
}

#[test]
fn neg_abs_logic_floor_fract_consts() {
    let (a, b) = (s(A, 7), u(B, 7));
    for dst in [s(D, 8), s(D, 7), u(D, 5)] {
        pairs("neg", a, b, dst, |e| e.neg(dst, a), |x, _| Some(-x));
        pairs("abs", a, b, dst, |e| e.abs(dst, a), |x, _| Some(x.abs()));
        pairs(
            "abs in place",
            a,
            b,
            a,
            |e| e.abs(a, a),
            |x, _| Some(x.abs()),
        );
        pairs(
            "add_const",
            a,
            b,
            dst,
            |e| e.add_const(dst, a, -37),
            |x, _| Some(x - 37),
        );
        pairs(
            "rsub_const",
            a,
            b,
            dst,
            |e| e.rsub_const(dst, 21, b),
            |_, y| Some(21 - y),
        );
        for op in [Logic::And, Logic::Or, Logic::Xor, Logic::AndNot] {
            pairs(
                "logic",
                a,
                b,
                dst,
                |e| e.logic(dst, op, a.into(), Operand::shifted(b, 1)),
                |x, y| {
                    let y = y << 1;
                    Some(match op {
                        Logic::And => x & y,
                        Logic::Or => x | y,
                        Logic::Xor => x ^ y,
                        Logic::AndNot => x & !y,
                    })
                },
            );
        }
        pairs("not", a, b, dst, |e| e.not(dst, a.into()), |x, _| Some(!x));
        for f in [0, 2, 5, 9] {
            pairs(
                "floor",
                a,
                b,
                dst,
                |e| e.floor(dst, a, f),
                |x, _| Some((x >> f) << f),
            );
            pairs(
                "fract",
                a,
                b,
                dst,
                |e| e.fract(dst, a, f),
                |x, _| Some(x & ((1 << f) - 1)),
            );
        }
        pairs(
            "set_const",
            a,
            b,
            dst,
            |e| e.set_const(dst, -77),
            |_, _| Some(-77),
        );
    }
}

#[test]
fn comparisons() {
    let cmps = [Cmp::Lt, Cmp::Le, Cmp::Gt, Cmp::Ge, Cmp::Eq, Cmp::Ne];
    let flag = u(F, 1);
    for (a, b, sb) in [
        (s(A, 7), s(B, 7), 0),
        (u(A, 7), s(B, 7), 0),
        (s(A, 7), u(B, 7), 0),
        (u(A, 7), u(B, 7), 0),
        (s(A, 5), u(B, 8), 0),
        (s(A, 7), s(B, 4), 3),
        (u(A, 6), s(B, 7), -2),
    ] {
        for cmp in cmps {
            let what = format!("{a} {cmp:?} {b}<<{sb}");
            let yb = Operand::shifted(b, sb);
            let c = pairs(
                &what,
                a,
                b,
                flag,
                |e| e.compare(flag, cmp, a.into(), yb),
                |x, y| {
                    let y = if sb >= 0 { y << sb } else { y >> -sb };
                    Some(i128::from(cmp.eval(x, y)))
                },
            );
            if sb == 0 && matches!(cmp, Cmp::Lt | Cmp::Ge | Cmp::Eq | Cmp::Ne) {
                assert_eq!(
                    c,
                    ppsl_compiler::back::pxpl::routines::cost::compare(a, b),
                    "{what}"
                );
            }
        }
        // Against constants, including ones outside the field's range.
        for k in [-300, -1, 0, 5, 64, 200] {
            for cmp in cmps {
                let what = format!("{a} {cmp:?} #{k}");
                pairs(
                    &what,
                    a,
                    b,
                    u(F, 3),
                    |e| e.cmp_const(u(F, 3), cmp, a, k),
                    |x, _| Some(i128::from(cmp.eval(x, k))),
                );
            }
        }
    }
}

#[test]
fn select_min_max() {
    let flag = u(F, 1);
    for (a, b) in [(s(A, 7), s(B, 7)), (u(A, 7), s(B, 6)), (s(A, 4), u(B, 7))] {
        for dst in [s(D, 9), u(D, 6)] {
            pairs(
                "min",
                a,
                b,
                dst,
                |e| e.min(dst, a.into(), b.into()),
                |x, y| Some(x.min(y)),
            );
            pairs(
                "max",
                a,
                b,
                dst,
                |e| e.max(dst, a.into(), b.into()),
                |x, y| Some(x.max(y)),
            );
            pairs(
                "max in place",
                a,
                b,
                a,
                |e| e.max(a, a.into(), b.into()),
                |x, y| Some(x.max(y)),
            );
            // select on a computed flag (flag = a < b), so both arms are exercised
            pairs(
                "select",
                a,
                b,
                dst,
                |e| e.lt(flag, a, b) + e.select(dst, flag, Operand::shifted(a, 1), b.into()),
                |x, y| Some(if x < y { x << 1 } else { y }),
            );
            pairs(
                "select const",
                a,
                b,
                dst,
                |e| e.le(flag, a, b) + e.select(dst, flag, Operand::Const(-5), b.into()),
                |x, y| Some(if x <= y { -5 } else { y }),
            );
        }
    }
}

#[test]
fn multiply() {
    let cases = [
        (s(A, 8), s(B, 8)),
        (u(A, 8), u(B, 8)),
        (s(A, 8), u(B, 8)),
        (u(A, 8), s(B, 8)),
        (s(A, 5), s(B, 9)),
        (u(A, 9), s(B, 1)),
        (s(A, 10), s(B, 1)),
        (u(A, 11), u(B, 2)),
    ];
    for (a, b) in cases {
        let full = (a.width + b.width) as u32;
        for (shift, dst) in [
            (0, s(D, full as u16)),
            (0, s(D, 6)),
            (4, s(D, 12)),
            (full - 5, s(D, 5)),
            (3, u(D, 20)),
        ] {
            let what = format!("mul {a} × {b} >> {shift} → {dst}");
            let c = pairs(
                &what,
                a,
                b,
                dst,
                |e| e.mul(dst, a, b, shift),
                |x, y| Some((x * y) >> shift),
            );
            assert_eq!(
                c,
                ppsl_compiler::back::pxpl::routines::cost::mul(dst, a, b, shift),
                "{what}"
            );
        }
        // in place: the destination overlaps an operand
        let what = format!("mul in place {a} × {b}");
        let d = s(A, 12);
        pairs(
            &what,
            a,
            b,
            d,
            |e| e.mul(d, a, b, 2),
            |x, y| Some((x * y) >> 2),
        );
    }
}

#[test]
fn square() {
    for a in [s(A, 8), u(A, 8), s(A, 1), u(A, 3)] {
        for (shift, dst) in [(0, u(D, 16)), (3, s(D, 10)), (6, u(D, 4)), (0, s(A, 12))] {
            let what = format!("square {a} >> {shift} → {dst}");
            let c = pairs(
                &what,
                a,
                u(B, 0),
                dst,
                |e| e.square(dst, a, shift),
                |x, _| Some((x * x) >> shift),
            );
            if !dst.overlaps(&a) {
                assert_eq!(
                    c,
                    ppsl_compiler::back::pxpl::routines::cost::square(dst, a, shift),
                    "{what}"
                );
            }
        }
    }
}

#[test]
fn multiply_by_constants() {
    let ks: Vec<i128> = (-12..=12)
        .chain([
            -27, 45, 127, 255, 256, 1000, -1000, 23170, 46341, -32768, 0x5555,
        ])
        .collect();
    for a in [s(A, 8), u(A, 8)] {
        for (shift, dst) in [(0, s(D, 24)), (5, s(D, 10)), (0, s(A, 12))] {
            let m = Machine::default();
            // each k is one run over all values of a (256 pixels per k, many k per run)
            let per = 1usize << a.width;
            let values: Vec<i64> = (0..m.pixels())
                .map(|p| (a.range().0 + (p % per) as i128) as i64)
                .collect();
            for (i, &k) in ks.iter().enumerate() {
                let what = format!("mul_const {a} × {k} >> {shift} → {dst}");
                let out = Run {
                    machine: &m,
                    inputs: vec![(a, values.clone())],
                    dst,
                    scratch_from: SCRATCH,
                    enable: None,
                    seed: i as u64,
                    extra: vec![],
                }
                .go(|e| e.mul_const(dst, a, k, shift));
                check(&out, dst, &what, |p| {
                    Some((i128::from(values[p]) * k) >> shift)
                });
                if !dst.overlaps(&a) {
                    assert_eq!(
                        out.clocks,
                        ppsl_compiler::back::pxpl::routines::cost::mul_const(dst, a, k, shift),
                        "{what}"
                    );
                }
            }
        }
    }
}

/// The documented quotient: truncated, exact when the magnitude fits, ±max for b = 0.
pub fn div_ref(x: i128, y: i128, a: Loc, shift: u32, dst: Loc) -> Option<i128> {
    let q_bits = if dst.signed { dst.width - 1 } else { dst.width }.min(a.width + shift as u16);
    let max = (1i128 << q_bits) - 1;
    if y == 0 {
        return Some(if x < 0 { -max } else { max });
    }
    let q = (x << shift) / y;
    (q.abs() <= max).then_some(q)
}

#[test]
fn divide() {
    for (a, b) in [
        (s(A, 7), s(B, 7)),
        (u(A, 7), u(B, 7)),
        (s(A, 8), u(B, 6)),
        (u(A, 6), s(B, 8)),
        (s(A, 4), s(B, 10)),
    ] {
        for (shift, dst) in [
            (0, s(D, 8)),
            (3, s(D, 11)),
            (0, u(D, 7)),
            (5, s(D, 6)),
            (2, u(D, 12)),
        ] {
            let what = format!("div {a} << {shift} / {b} → {dst}");
            let c = pairs(
                &what,
                a,
                b,
                dst,
                |e| e.div(dst, a, b, shift),
                |x, y| div_ref(x, y, a, shift, dst),
            );
            assert_eq!(
                c,
                ppsl_compiler::back::pxpl::routines::cost::div(dst, a, b, shift),
                "{what}"
            );
        }
        let d = s(A, 8);
        pairs(
            "div in place",
            a,
            b,
            d,
            |e| e.div(d, a, b, 1),
            |x, y| div_ref(x, y, a, 1, d),
        );
    }
}

pub fn isqrt(v: i128) -> i128 {
    if v <= 0 {
        return 0;
    }
    let mut r = (v as f64).sqrt() as i128;
    while r * r > v {
        r -= 1;
    }
    while (r + 1) * (r + 1) <= v {
        r += 1;
    }
    r
}

#[test]
fn square_root() {
    for a in [u(A, 8), s(A, 8), u(A, 7), s(A, 1), u(A, 1)] {
        for (shift, dst) in [
            (0, u(D, 4)),
            (1, u(D, 5)),
            (3, s(D, 7)),
            (8, u(D, 8)),
            (0, s(A, 9)),
        ] {
            let what = format!("sqrt {a} << {shift} → {dst}");
            let c = pairs(
                &what,
                a,
                u(B, 0),
                dst,
                |e| e.sqrt(dst, a, shift),
                |x, _| Some(isqrt(x << shift)),
            );
            assert_eq!(
                c,
                ppsl_compiler::back::pxpl::routines::cost::sqrt(dst, a, shift),
                "{what}"
            );
        }
    }
}
