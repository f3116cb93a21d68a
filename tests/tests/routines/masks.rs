//! Enable-mask management: nested conditionals on varying flags.

use ppsl_compiler::back::pxpl::routines::Loc;
use ppsl_compiler::target::Machine;

use crate::harness::{Rng, Run, check};

#[test]
fn nested_conditionals() {
    let m = Machine::default();
    let n = m.pixels();
    let (c1, c2, dst) = (Loc::unsigned(0, 1), Loc::unsigned(1, 1), Loc::signed(8, 8));
    let mut rng = Rng::new(7);
    let v1: Vec<i64> = (0..n).map(|_| i64::from(rng.flag(50))).collect();
    let v2: Vec<i64> = (0..n).map(|_| i64::from(rng.flag(50))).collect();
    let en: Vec<bool> = (0..n).map(|_| rng.flag(80)).collect();
    let out = Run {
        machine: &m,
        inputs: vec![(c1, v1.clone()), (c2, v2.clone())],
        dst,
        scratch_from: 100,
        enable: Some(en),
        seed: 3,
        extra: vec![],
    }
    .go(|e| {
        let mut c = 0;
        let s1 = e.push_enable(c1);
        c += 3;
        c += e.set_const(dst, 1);
        let s2 = e.push_enable(c2);
        c += 3;
        c += e.add_const(dst, dst, 10);
        c += e.invert_enable_within(&s2, c2);
        c += e.add_const(dst, dst, 20);
        c += e.pop_enable(s2);
        c += e.invert_enable_within(&s1, c1);
        c += e.set_const(dst, 5);
        let s3 = e.push_enable_not(c2);
        c += 3;
        c += e.add_const(dst, dst, 100);
        c += e.pop_enable(s3);
        c += e.pop_enable(s1);
        c
    });
    check(&out, dst, "nested if", |p| {
        Some(match (v1[p] == 1, v2[p] == 1) {
            (true, true) => 11,
            (true, false) => 21,
            (false, false) => 105,
            (false, true) => 5,
        })
    });
}

#[test]
fn enable_all_enables_everything() {
    let m = Machine::default();
    let n = m.pixels();
    let mut p = ppsl_compiler::target::isa::Program::new();
    let mut s = ppsl_compiler::back::pxpl::routines::BumpScratch::new(100, 208);
    let mut e = ppsl_compiler::back::pxpl::routines::Emitter::new(&mut p, &m, &mut s);
    assert_eq!(e.enable_all(), 1);
    let mut sim = ppsl_runtime::machine::Simulator::new(&m);
    sim.write_enable(&vec![false; n]).unwrap();
    sim.run(&p).unwrap();
    assert!(sim.read_enable().iter().all(|&x| x));
}
