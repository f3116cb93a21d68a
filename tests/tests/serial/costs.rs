//! Clock counts: exact values for fixed 16-bit cases (deterministic products of the model;
//! the comments give the `routines` library's count for the same operands, the figures
//! that decided the fold).

use ppsl_compiler::arch::Machine;
use ppsl_compiler::back::pxpl::serial::{Serial, Src, Term};
use ppsl_compiler::back::pxpl::vprog::Role;

fn clocks(fields: &[(u16, bool)], emit: impl FnOnce(&mut Serial, &[Src])) -> u64 {
    let (mut s, ins) = crate::harness::emitter(fields);
    let srcs: Vec<Src> = ins.iter().map(|i| i.src()).collect();
    emit(&mut s, &srcs);
    s.finish();
    Machine::default().program_clocks(&s.v.program)
}

const S16: (u16, bool) = (16, true);
const U16: (u16, bool) = (16, false);

#[test]
fn fixed_clock_counts() {
    let ss = [S16, S16];
    let uu = [U16, U16];
    let flag = |s: &mut Serial| {
        let d = s.field("f", 1, false, Role::Value);
        s.store_carry(d, false);
    };
    let table: Vec<(&str, u64, u64)> = vec![
        (
            "add s16 + s16 → s16",
            clocks(&ss, |s, x| {
                let d = s.field("d", 16, true, Role::Value);
                s.add(d, 16, x[0], x[1], false, 0);
            }),
            16,
        ),
        (
            "s16 < s16 → flag",
            clocks(&ss, |s, x| {
                s.less_into_carry(x[0], x[1]);
                flag(s);
            }),
            17,
        ), // routines 16 (the flag written by the last step)
        (
            "u16 < u16 → flag",
            clocks(&uu, |s, x| {
                s.less_into_carry(x[0], x[1]);
                flag(s);
            }),
            17,
        ),
        (
            "s16 == s16 → flag",
            clocks(&ss, |s, x| {
                s.equal_into_carry(x[0], x[1]);
                flag(s);
            }),
            17,
        ),
        (
            "min s16",
            clocks(&ss, |s, x| {
                s.less_into_carry(x[0], x[1]);
                let d = s.field("d", 16, true, Role::Value);
                s.select_by_carry(d, 16, x[0], x[1]);
            }),
            32,
        ),
        (
            "|s16|",
            clocks(&ss, |s, x| {
                let d = s.field("d", 16, false, Role::Value);
                s.cond_negate(d, 16, x[0], x[0].bit(15));
            }),
            16,
        ),
        (
            "s16 × s16 → s32",
            clocks(&ss, |s, x| {
                s.accumulate("p", &[Term::prod(x[0], x[1], 0)], 0, 32, true, false);
            }),
            319,
        ), // routines 305
        (
            "s16 × s16 >> 8 → s16",
            clocks(&ss, |s, x| {
                s.accumulate("p", &[Term::prod(x[0], x[1], 0)], 8, 16, true, false);
            }),
            267,
        ), // routines 261
        (
            "s16² → u32",
            clocks(&ss, |s, x| {
                s.accumulate("p", &[Term::prod(x[0], x[0], 0)], 0, 32, false, false);
            }),
            212,
        ), // routines 215 (with |a|)
        (
            "s16 × 23170 >> 15 → s16",
            clocks(&ss, |s, x| {
                s.accumulate(
                    "p",
                    &[Term::prod(x[0], Src::Const(23170), 0)],
                    15,
                    16,
                    true,
                    false,
                );
            }),
            110,
        ), // routines 88 (one pass for the first two digits)
        (
            "u16 / u16 → u16",
            clocks(&uu, |s, x| {
                s.div_floor("q", x[0], x[1], 16, 16);
            }),
            392,
        ), // routines 426
        (
            "sqrt u16 → u8",
            clocks(&uu, |s, x| {
                s.isqrt("r", x[0], 16);
            }),
            94,
        ), // routines 120
    ];
    for (name, got, _) in &table {
        println!("{name:<28} {got:>5}");
    }
    for (name, got, want) in &table {
        assert_eq!(got, want, "{name}");
    }
}
