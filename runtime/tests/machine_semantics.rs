//! Properties of the simulator against plain integer formulas: the QEE on every pixel for
//! random coefficients and origins, enable gating, backing-store round trips, n-bit adds.

use ppsl_compiler::arch::Machine;
use ppsl_compiler::arch::asm::parse_program;
use ppsl_compiler::arch::isa::{Alu, Dst, Instr, Program, QeeLoad, SrcB, tt};
use ppsl_compiler::interp::Rng;
use ppsl_runtime::machine::Simulator;
use proptest::prelude::*;

fn machine(w: u32, h: u32) -> Machine {
    Machine {
        array_width: w,
        array_height: h,
        // The simulator is exact for any i64 coefficients: test it unbounded.
        qee_coeff_bits: 64,
        ..Machine::default()
    }
}

/// Loads `load` and moves all its bits to memory from bit 0.
fn qee_to_memory(load: QeeLoad) -> Program {
    let mut p = Program::new();
    p.load_qee(load);
    for i in 0..load.bits as u16 {
        p.alu(Alu::new(tt::B, tt::C, Dst::Mem(i), 0, SrcB::Qee));
    }
    p
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn qee_matches_the_formula_on_every_pixel(
        coeffs in proptest::array::uniform6(prop_oneof![-5000i64..5000, any::<i64>()]),
        linear in any::<bool>(),
        bits in 1u8..=32,
        (w, h) in prop_oneof![Just((128u32, 128u32)), Just((100, 36)), Just((64, 3)), Just((7, 5))],
        ox in -3000i64..3000, oy in -3000i64..3000,
    ) {
        let mut coeffs = coeffs;
        if linear {
            coeffs[3] = 0;
            coeffs[4] = 0;
        }
        let m = machine(w, h);
        let load = QeeLoad { coeffs, bits };
        let mut sim = Simulator::new(&m);
        sim.set_origin(ox, oy);
        let clocks = sim.run(&qee_to_memory(load)).unwrap();
        prop_assert_eq!(clocks, 6 + bits as u64);
        let got = sim.read_field(0, bits as u32, true).unwrap();
        for (p, &v) in got.iter().enumerate() {
            let x = ox + (p % w as usize) as i64;
            let y = oy + (p / w as usize) as i64;
            let exact = load.value(x, y);
            // The low `bits` bits, sign-extended.
            let want = ((exact << (128 - bits as u32)) >> (128 - bits as u32)) as i64;
            prop_assert_eq!(v, want, "pixel ({}, {})", x, y);
        }
    }

    #[test]
    fn masked_writes_only_touch_enabled_pixels(
        seed in any::<u64>(),
        unmasked in any::<bool>(),
    ) {
        let m = machine(100, 36);
        let mut sim = Simulator::new(&m);
        let mut rng = Rng::new(seed);
        let mut next = || rng.next_u64();
        let x: Vec<i64> = (0..m.pixels()).map(|_| (next() & 0xffff) as i64).collect();
        let y: Vec<i64> = (0..m.pixels()).map(|_| (next() & 0xffff) as i64).collect();
        let old: Vec<i64> = (0..m.pixels()).map(|_| (next() & 0x1ffff) as i64).collect();
        let en: Vec<bool> = (0..m.pixels()).map(|_| next() & 1 == 1).collect();
        sim.write_field(0, 16, &x).unwrap();
        sim.write_field(16, 16, &y).unwrap();
        sim.write_field(32, 17, &old).unwrap();
        sim.write_enable(&en).unwrap();
        // z = x + y, 17 bits with the carry out.
        let mut p = Program::new();
        let u = |a: Alu| if unmasked { a.unmasked() } else { a };
        p.alu(u(Alu::new(tt::ZERO, tt::ZERO, Dst::None, 0, SrcB::Const(false))));
        for i in 0..16 {
            p.alu(u(Alu::new(tt::SUM, tt::CARRY, Dst::Mem(32 + i), i, SrcB::Mem(16 + i))));
        }
        p.alu(u(Alu::new(tt::SUM, tt::CARRY, Dst::Mem(48), 49, SrcB::Const(false))));
        sim.run(&p).unwrap();
        let z = sim.read_field(32, 17, false).unwrap();
        for i in 0..m.pixels() {
            let want = if unmasked || en[i] { x[i] + y[i] } else { old[i] };
            prop_assert_eq!(z[i], want);
        }
        prop_assert_eq!(sim.read_enable(), en);
    }

    #[test]
    fn backing_store_round_trips(
        seed in any::<u64>(),
        block in 0u16..128,
        base in 0u16..=176,
        dest in 0u16..=176,
    ) {
        let m = machine(64, 8);
        let mut sim = Simulator::new(&m);
        let mut rng = Rng::new(seed);
        let vals: Vec<i64> = (0..m.pixels()).map(|_| (rng.next_u64() & 0xffff_ffff) as i64).collect();
        sim.write_field(base as u32, 32, &vals).unwrap();
        let mut p = Program::new();
        p.instrs.push(Instr::StoreBlock { base, block });
        for i in 0..32 {
            p.alu(Alu::new(tt::ZERO, tt::C, Dst::Mem(base + i), 0, SrcB::Const(false)).unmasked());
        }
        p.instrs.push(Instr::LoadBlock { base: dest, block });
        let clocks = sim.run(&p).unwrap();
        prop_assert_eq!(clocks, 64 + 32 + 64);
        prop_assert_eq!(sim.read_field(dest as u32, 32, false).unwrap(), vals.clone());
        prop_assert_eq!(sim.read_store_field(block as u32 * 32, 32, false).unwrap(), vals);
    }
}

#[test]
fn nested_masking_narrows_and_unmasked_ena_restores() {
    let m = machine(8, 1);
    let mut sim = Simulator::new(&m);
    sim.write_field(0, 1, &[1, 1, 1, 1, 0, 0, 0, 0]).unwrap();
    sim.write_field(1, 1, &[1, 1, 0, 0, 1, 1, 0, 0]).unwrap();
    let p = parse_program("ena m0\nena m1\nmov.u m2, #0\nmov m2, #1\n").unwrap();
    sim.run(&p).unwrap();
    assert_eq!(
        sim.read_field(2, 1, false).unwrap(),
        vec![1, 1, 0, 0, 0, 0, 0, 0]
    );
    sim.run(&parse_program("ena.u #1").unwrap()).unwrap();
    assert!(sim.read_enable().iter().all(|&e| e));
}

#[test]
fn run_many_matches_one_at_a_time() {
    let m = machine(128, 16);
    let p = qee_to_memory(QeeLoad {
        coeffs: [3, 5, -7, 1, 0, 0],
        bits: 24,
    });
    let mut many: Vec<Simulator> = (0..6)
        .map(|r| {
            let mut s = Simulator::new(&m);
            s.set_origin(r * 128, 0);
            s
        })
        .collect();
    assert_eq!(Simulator::run_many(&mut many, &p).unwrap(), 30);
    for (r, s) in many.iter().enumerate() {
        let mut one = Simulator::new(&m);
        one.set_origin(r as i64 * 128, 0);
        one.run(&p).unwrap();
        assert_eq!(
            one.read_field(0, 24, true).unwrap(),
            s.read_field(0, 24, true).unwrap()
        );
    }
}

#[test]
fn bad_programs_and_requests_are_errors() {
    let m = Machine::default();
    let mut sim = Simulator::new(&m);
    assert!(sim.run(&parse_program("mov m208, m0").unwrap()).is_err());
    assert!(sim.run(&parse_program("bstore m200, 0").unwrap()).is_err());
    assert!(sim.run(&parse_program("qee a=1 bits=33").unwrap()).is_err());
    assert!(sim.read_field(200, 9, false).is_err());
    assert!(sim.read_field(0, 0, false).is_err());
    assert!(sim.write_field(0, 8, &[1, 2, 3]).is_err());
    assert!(sim.write_enable(&[true]).is_err());
    assert_eq!(sim.clocks(), 0);
}
