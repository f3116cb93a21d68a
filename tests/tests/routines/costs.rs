//! Clock counts: exact values for fixed cases (deterministic products of the model), the
//! closed forms against emission, the cost table, listing comments, and the naive simulator
//! cross-check.

use ppsl_compiler::back::pxpl::routines::{BumpScratch, Emitter, Loc, Operand, cost, csd_digits};
use ppsl_compiler::target::Machine;
use ppsl_compiler::target::isa::{Program, QeeLoad};

use crate::harness::{Run, check, cross_check};

fn emit(m: &Machine, f: impl FnOnce(&mut Emitter) -> u64) -> (u64, Program) {
    let mut p = Program::new();
    let mut s = BumpScratch::new(120, m.memory_bits);
    let c = {
        let mut e = Emitter::new(&mut p, m, &mut s);
        f(&mut e)
    };
    assert_eq!(c, m.program_clocks(&p));
    (c, p)
}

const X: Loc = Loc {
    start: 0,
    width: 16,
    signed: true,
};
const Y: Loc = Loc {
    start: 16,
    width: 16,
    signed: true,
};
const UX: Loc = Loc {
    start: 0,
    width: 16,
    signed: false,
};
const Z16: Loc = Loc {
    start: 32,
    width: 16,
    signed: true,
};
const Z32: Loc = Loc {
    start: 48,
    width: 32,
    signed: true,
};
const U8: Loc = Loc {
    start: 32,
    width: 8,
    signed: false,
};
const U16: Loc = Loc {
    start: 32,
    width: 16,
    signed: false,
};
/// round(0.7071 · 2^15): 0.7071 in s1.15.
const K: i128 = 23170;

#[test]
fn fixed_clock_counts() {
    let m = Machine::default();
    let c = |f: &dyn Fn(&mut Emitter) -> u64| emit(&m, |e| f(e)).0;
    assert_eq!(c(&|e| e.add(Z16, X, 0, Y, 0)), 16);
    assert_eq!(c(&|e| e.sub(Z16, X, 0, Y, 0)), 16);
    assert_eq!(c(&|e| e.lt(Loc::unsigned(40, 1), X, Y)), 16);
    assert_eq!(c(&|e| e.mul(Z32, X, Y, 0)), cost::mul(Z32, X, Y, 0));
    assert_eq!(c(&|e| e.mul(Z32, X, Y, 0)), 305);
    assert_eq!(c(&|e| e.mul(Z16, X, Y, 8)), 261);
    assert_eq!(c(&|e| e.square(Loc::unsigned(48, 32), X, 0)), 215);
    assert_eq!(c(&|e| e.mul_const(Z16, X, K, 15)), 88);
    assert_eq!(c(&|e| e.div(Z16, X, Y, 0)), 425);
    assert_eq!(c(&|e| e.sqrt(U8, UX, 0)), 120);
    assert_eq!(
        c(&|e| e.mov_from_qee(Loc::signed(40, 24), QeeLoad::linear(1, 2, 3, 24))),
        30
    );
}

#[test]
fn closed_forms_match_emission() {
    let m = Machine::default();
    for (a, b) in [
        (X, Y),
        (UX, Loc::unsigned(16, 9)),
        (Loc::signed(0, 12), Loc::unsigned(16, 16)),
    ] {
        for (dst, shift) in [
            (Z32, 0),
            (Z16, 8),
            (Loc::unsigned(48, 10), 20),
            (Loc::signed(48, 40), 0),
        ] {
            assert_eq!(
                emit(&m, |e| e.mul(dst, a, b, shift)).0,
                cost::mul(dst, a, b, shift)
            );
            assert_eq!(
                emit(&m, |e| e.square(dst, a, shift)).0,
                cost::square(dst, a, shift)
            );
            assert_eq!(
                emit(&m, |e| e.div(dst, a, b, shift.min(6))).0,
                cost::div(dst, a, b, shift.min(6))
            );
            assert_eq!(
                emit(&m, |e| e.sqrt(dst, a, shift)).0,
                cost::sqrt(dst, a, shift)
            );
            for k in [K, -K, 3, -5, 1 << 20, 0x7fff_ffff, -0x1234_5678, 7] {
                assert_eq!(
                    emit(&m, |e| e.mul_const(dst, a, k, shift)).0,
                    cost::mul_const(dst, a, k, shift),
                    "k={k}"
                );
            }
            assert_eq!(
                emit(&m, |e| e.min(dst, a.into(), b.into())).0,
                cost::min_max(dst, a, b)
            );
            assert_eq!(
                emit(&m, |e| e.select(
                    dst,
                    Loc::unsigned(100, 1),
                    a.into(),
                    b.into()
                ))
                .0,
                cost::select(dst)
            );
        }
    }
}

#[test]
fn cost_table() {
    let m = Machine::default();
    let c = |f: &dyn Fn(&mut Emitter) -> u64| emit(&m, |e| f(e)).0;
    let digits = csd_digits(K).len();
    let rows = [
        (
            "add s16 + s16 → s16",
            c(&|e| e.add(Z16, X, 0, Y, 0)),
            "n = 16",
        ),
        (
            "compare s16 < s16",
            c(&|e| e.lt(Loc::unsigned(40, 1), X, Y)),
            "n = 16",
        ),
        (
            "mul s16 × s16 → s32 (full)",
            c(&|e| e.mul(Z32, X, Y, 0)),
            "n² = 256",
        ),
        (
            "mul s16.8 × s16.8 → s16.8",
            c(&|e| e.mul(Z16, X, Y, 8)),
            "n² = 256",
        ),
        (
            "square s16 → u32",
            c(&|e| e.square(Loc::unsigned(48, 32), X, 0)),
            "< n²",
        ),
        (
            "mul_const s1.15 × 0.7071 → s1.15",
            c(&|e| e.mul_const(Z16, X, K, 15)),
            "digits × n",
        ),
        (
            "div s16 / s16 → s16",
            c(&|e| e.div(Z16, X, Y, 0)),
            "n²..1.5n² = 256..384",
        ),
        (
            "div s16 << 8 / s16 → s16",
            c(&|e| e.div(Z16, X, Y, 8)),
            "n²..1.5n²",
        ),
        ("sqrt u16 → u8", c(&|e| e.sqrt(U8, UX, 0)), "n²/4 = 64"),
        (
            "sqrt u16 << 16 → u16",
            c(&|e| e.sqrt(U16, UX, 16)),
            "(2n)²/4 = 256",
        ),
    ];
    println!("\n{:<36} {:>7}  DESIGN.md floor", "routine", "clocks");
    for (name, clocks, floor) in rows {
        println!("{name:<36} {clocks:>7}  {floor}");
    }
    println!("(0.7071 · 2^15 = {K} has {digits} nonzero CSD digits)");
    // Square root is cheaper than a multiply of the same width, as DESIGN.md expects.
    assert!(rows[8].1 < rows[3].1);
}

#[test]
fn listing_names_each_call() {
    let m = Machine::default();
    let (_, p) = emit(&m, |e| e.mul(Z16, X, Loc::unsigned(16, 8), 8));
    let text = ppsl_compiler::target::asm::format_program(&p);
    assert!(
        text.contains("; mul s16@m0 × u8@m16 >> 8 → s16@m32"),
        "{text}"
    );
    // inner routines do not add their own comments
    assert_eq!(text.matches("; ").count(), 1, "{text}");
    let back = ppsl_compiler::target::asm::parse_program(&text).unwrap();
    assert_eq!(back.instrs, p.instrs);
}

#[test]
fn measure_reports_clocks_and_scratch() {
    let m = Machine::default();
    let got = Emitter::measure(&m, |e| {
        e.div(Z16, X, Y, 4);
    });
    assert_eq!(got.clocks, cost::div(Z16, X, Y, 4));
    // saved mask + sign + remainder (20) + |b| (16) + quotient (15)
    assert_eq!(got.scratch_bits, 1 + 1 + 20 + 16 + 15);
}

#[test]
fn naive_simulator_agrees() {
    let m = Machine {
        array_width: 16,
        array_height: 16,
        ..Machine::default()
    };
    let progs = [
        emit(&m, |e| e.mul(Z16, X, Loc::unsigned(16, 7), 4)).1,
        emit(&m, |e| e.div(Loc::signed(32, 10), X, Loc::signed(16, 6), 2)).1,
        emit(&m, |e| e.sqrt(U8, X, 3)).1,
        emit(&m, |e| {
            e.mul_const(Z16, X, -K, 12)
                + e.max(Loc::signed(60, 18), X.into(), Operand::shifted(Y, 1))
        })
        .1,
    ];
    for (i, p) in progs.iter().enumerate() {
        cross_check(&m, p, i as u64);
    }
}

#[test]
fn qee_stream() {
    let m = Machine::default();
    let n = m.pixels();
    for (dst, load) in [
        (Loc::signed(40, 24), QeeLoad::linear(3, -5, 7, 16)),
        (Loc::unsigned(40, 12), QeeLoad::linear(1, 1, 0, 20)),
        (
            Loc::signed(40, 8),
            QeeLoad {
                coeffs: [1, 0, -3000, 2, 0, 1],
                bits: 32,
            },
        ),
    ] {
        let out = Run {
            machine: &m,
            inputs: vec![],
            dst,
            scratch_from: 120,
            enable: None,
            seed: 9,
            extra: vec![],
        }
        .go(|e| e.mov_from_qee(dst, load));
        assert_eq!(out.clocks, cost::mov_from_qee(&m, dst));
        let bits = u32::from(load.bits);
        check(&out, dst, "qee", |p| {
            let v = load.value((p % 128) as i64, (p / 128) as i64);
            // the delivered bits-bit two's complement value, extended by dst's signedness
            let low = v.rem_euclid(1i128 << bits);
            let delivered = if dst.signed && low >= 1i128 << (bits - 1) {
                low - (1i128 << bits)
            } else {
                low
            };
            Some(delivered)
        });
        let _ = n;
    }
}
