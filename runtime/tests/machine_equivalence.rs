//! The fast simulator against the naive reference model: random programs (every kind of
//! operation, masked and unmasked, QEE operands, backing-store moves) on random state must
//! leave identical memory, carry, enable and store, on several machine shapes. Runs of one
//! kind of instruction over strided planes (multi-bit arithmetic, as the fast simulator
//! fuses it) come in every kernel, with the enable mask all ones and not, on every copy of
//! the fast simulator's kernels the processor runs (baseline, AVX2, AVX-512).

use ppsl_compiler::arch::Machine;
use ppsl_compiler::arch::isa::{Alu, Dst, Instr, Program, QeeLoad, SrcB, tt};
use ppsl_compiler::interp::Rng;
use ppsl_runtime::machine::{NaiveSimulator, Simulator, Vector};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};

#[derive(Debug, Clone)]
enum Raw {
    Alu {
        f: u8,
        g: u8,
        a: u16,
        b: (u8, u16),
        d: (u8, u16),
        unmasked: bool,
    },
    /// `n` instructions of one kind, operands `i·stride` on (modulo memory) for the `i`-th.
    Run {
        f: u8,
        g: u8,
        a: u16,
        b: (u8, u16),
        d: (u8, u16),
        unmasked: bool,
        n: u16,
        strides: (i16, i16, i16),
    },
    Qee {
        coeffs: [i64; 6],
        bits: u8,
    },
    Store {
        base: u16,
        block: u16,
    },
    Load {
        base: u16,
        block: u16,
    },
}

const COMMON: [(u8, u8); 21] = [
    (tt::SUM, tt::CARRY),
    (tt::DIFF, tt::NO_BORROW),
    (tt::AND, tt::C),
    (tt::OR, tt::C),
    (tt::XOR, tt::C),
    (tt::ANDN, tt::C),
    (tt::A, tt::C),
    (tt::B, tt::C),
    (tt::NOT_A, tt::C),
    (tt::SEL, tt::C),
    (tt::ZERO, tt::ZERO),
    (tt::ZERO, tt::ONE),
    (tt::ZERO, tt::A),
    (tt::ZERO, tt::B),
    (0x33, tt::C),
    (tt::A, tt::CARRY),
    // The carry-propagation and bookkeeping pairs the microcode backend emits most.
    (0x5a, 0xa0),
    (0xa5, 0xfa),
    (tt::NOT_A, tt::A),
    (0x50, tt::C),
    (tt::C, tt::C),
];

fn raw(m: &Machine) -> impl Strategy<Value = Raw> + use<> {
    let nb = m.memory_bits as u16;
    let max_base = (m.memory_bits - m.block_bits) as u16;
    let blocks = m.store_blocks() as u16;
    let word = m.qee_word_bits as u8;
    let tables = prop_oneof![
        3 => proptest::sample::select(&COMMON[..]),
        1 => (any::<u8>(), any::<u8>()),
    ];
    let coeff = prop_oneof![3 => -300i64..300, 1 => any::<i64>()];
    let stride = prop_oneof![4 => Just(1i16), 1 => Just(0i16), 1 => -2i16..=3];
    prop_oneof![
        4 => (
            (tables.clone(), 0..nb, (0u8..4, 0..nb), (0u8..3, 0..nb)),
            (proptest::bool::weighted(0.2), 2u16..24, (stride.clone(), stride.clone(), stride)),
        )
            .prop_map(|((fg, a, b, d), (unmasked, n, strides))| Raw::Run {
                f: fg.0,
                g: fg.1,
                a,
                b,
                d,
                unmasked,
                n,
                strides,
            }),
        12 => (tables, 0..nb, (0u8..4, 0..nb), (0u8..3, 0..nb), proptest::bool::weighted(0.2)).prop_map(
            |((f, g), a, b, d, unmasked)| Raw::Alu { f, g, a, b, d, unmasked }
        ),
        // Half the expressions are linear in x (no Dx², Exy): the simulator's fast QEE path.
        1 => (proptest::array::uniform6(coeff), 1..=word, any::<bool>()).prop_map(|(mut coeffs, bits, linear)| {
            if linear {
                coeffs[3] = 0;
                coeffs[4] = 0;
            }
            Raw::Qee { coeffs, bits }
        }),
        1 => (0..=max_base, 0..blocks).prop_map(|(base, block)| Raw::Store { base, block }),
        1 => (0..=max_base, 0..blocks).prop_map(|(base, block)| Raw::Load { base, block }),
    ]
}

/// Builds a valid program: a QEE read with no bits left becomes a constant operand.
fn build(raws: &[Raw], nb: u16) -> Program {
    let mut p = Program::new();
    let mut left = 0u32;
    let mut expanded = Vec::new();
    for r in raws {
        match *r {
            Raw::Run {
                f,
                g,
                a,
                b,
                d,
                unmasked,
                n,
                strides: (sa, sb, sd),
            } => {
                let at = |x: u16, s: i16, i: u16| {
                    (i32::from(x) + i32::from(s) * i32::from(i)).rem_euclid(i32::from(nb)) as u16
                };
                expanded.extend((0..n).map(|i| Raw::Alu {
                    f,
                    g,
                    a: at(a, sa, i),
                    b: (b.0, at(b.1, sb, i)),
                    d: (d.0, at(d.1, sd, i)),
                    unmasked,
                }))
            }
            _ => expanded.push(r.clone()),
        }
    }
    for r in &expanded {
        match *r {
            Raw::Run { .. } => {}
            Raw::Alu {
                f,
                g,
                a,
                b,
                d,
                unmasked,
            } => {
                // Kinds 1 and 3 ask for the QEE; granted while the expression has bits left.
                let b = match b.0 {
                    0 => SrcB::Mem(b.1),
                    1 | 3 if left > 0 => {
                        left -= 1;
                        SrcB::Qee
                    }
                    _ => SrcB::Const(b.1 & 1 == 1),
                };
                let d = match d.0 {
                    0 => Dst::Mem(d.1),
                    1 => Dst::Enable,
                    _ => Dst::None,
                };
                let alu = Alu::new(f, g, d, a, b);
                p.alu(if unmasked { alu.unmasked() } else { alu });
            }
            Raw::Qee { coeffs, bits } => {
                p.load_qee(QeeLoad { coeffs, bits });
                left = bits as u32;
            }
            Raw::Store { base, block } => p.instrs.push(Instr::StoreBlock { base, block }),
            Raw::Load { base, block } => p.instrs.push(Instr::LoadBlock { base, block }),
        }
    }
    p
}

fn randomize(m: &Machine, seed: u64, fast: &mut Simulator, naive: &mut NaiveSimulator) {
    let mut rng = Rng::new(seed);
    let n = m.pixels();
    let mut start = 0;
    while start < m.memory_bits {
        let w = (m.memory_bits - start).min(64);
        let vals: Vec<i64> = (0..n).map(|_| rng.next_u64() as i64).collect();
        fast.write_field(start, w, &vals).unwrap();
        naive.write_field(start, w, &vals).unwrap();
        start += w;
    }
    let en: Vec<bool> = (0..n).map(|_| !rng.next_u64().is_multiple_of(4)).collect();
    let ca: Vec<bool> = (0..n).map(|_| rng.next_u64().is_multiple_of(2)).collect();
    fast.write_enable(&en).unwrap();
    naive.write_enable(&en).unwrap();
    fast.write_carry(&ca).unwrap();
    naive.write_carry(&ca).unwrap();
}

fn compare(m: &Machine, fast: &Simulator, naive: &NaiveSimulator) -> Result<(), TestCaseError> {
    let mut start = 0;
    while start < m.memory_bits {
        let w = (m.memory_bits - start).min(64);
        prop_assert_eq!(
            fast.read_field(start, w, false).unwrap(),
            naive.read_field(start, w, false).unwrap(),
            "memory bits {}..",
            start
        );
        start += w;
    }
    prop_assert_eq!(fast.read_carry(), naive.read_carry(), "carry");
    prop_assert_eq!(fast.read_enable(), naive.read_enable(), "enable");
    let mut start = 0;
    while start < m.backing_store_bits {
        let w = (m.backing_store_bits - start).min(64);
        prop_assert_eq!(
            fast.read_store_field(start, w, false).unwrap(),
            naive.read_store_field(start, w, false).unwrap(),
            "store bits {}..",
            start
        );
        start += w;
    }
    Ok(())
}

fn check_machine(m: Machine, cases: u32, max_len: usize) {
    // The simulators are exact for any i64 coefficients: test them unbounded.
    let m = Machine {
        qee_coeff_bits: 64,
        ..m
    };
    m.validate().unwrap();
    let mut runner = TestRunner::new(Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    });
    let strategy = (
        proptest::collection::vec(raw(&m), 1..max_len),
        any::<u64>(),
        -2000i64..2000,
        -2000i64..2000,
    );
    runner
        .run(&strategy, |(raws, seed, ox, oy)| {
            let program = build(&raws, m.memory_bits as u16);
            let mut fast = Simulator::new(&m);
            // Every copy of the kernels the processor runs.
            fast.set_vector([Vector::Baseline, Vector::Avx2, Vector::Avx512][seed as usize % 3]);
            let mut naive = NaiveSimulator::new(&m);
            fast.set_origin(ox, oy);
            naive.set_origin(ox, oy);
            randomize(&m, seed, &mut fast, &mut naive);
            let cf = fast
                .run(&program)
                .map_err(|e| TestCaseError::fail(e.to_string()))?;
            let cn = naive
                .run(&program)
                .map_err(|e| TestCaseError::fail(e.to_string()))?;
            prop_assert_eq!(cf, cn);
            prop_assert_eq!(cf, m.program_clocks(&program));
            compare(&m, &fast, &naive)
        })
        .unwrap();
}

fn small(w: u32, h: u32, bits: u32, store: u32) -> Machine {
    Machine {
        array_width: w,
        array_height: h,
        memory_bits: bits,
        backing_store_bits: store,
        ..Machine::default()
    }
}

#[test]
fn tiny_array_many_cases() {
    check_machine(small(7, 3, 40, 128), 200, 80);
}

#[test]
fn width_not_a_multiple_of_64() {
    check_machine(small(100, 36, 64, 256), 24, 40);
}

#[test]
fn array_64x64_with_256_bits() {
    check_machine(small(64, 64, 256, 512), 10, 40);
}

#[test]
fn default_pixel_planes_5() {
    check_machine(Machine::default(), 3, 24);
}

#[test]
fn qee_word_width_64_and_overlapped_transfers() {
    let m = Machine {
        qee_word_bits: 64,
        overlap_transfers: true,
        block_bits: 16,
        ..small(9, 9, 100, 160)
    };
    check_machine(m, 60, 60);
}

/// Found by the random programs (CI, once in many runs): two instructions of one kind, the
/// first reading memory plane 0 and the second the QEE, fuse into one strided step that
/// starts in memory; the QEE load, computed only when a step reads it, was skipped.
#[test]
fn fused_step_striding_from_memory_into_the_qee() {
    let m = Machine {
        qee_word_bits: 64,
        ..small(9, 9, 100, 160)
    };
    let mut p = Program::new();
    p.load_qee(QeeLoad {
        coeffs: [0, 0, 0, 0, 89, 0],
        bits: 1,
    });
    p.alu(Alu::new(0, tt::B, Dst::None, 0, SrcB::Mem(0)).unmasked());
    p.alu(Alu::new(0, tt::B, Dst::None, 0, SrcB::Qee).unmasked());
    for v in [Vector::Baseline, Vector::Avx2, Vector::Avx512] {
        let mut fast = Simulator::new(&m);
        fast.set_vector(v);
        let mut naive = NaiveSimulator::new(&m);
        randomize(&m, 0, &mut fast, &mut naive);
        fast.run(&p).unwrap();
        naive.run(&p).unwrap();
        // Carry is bit 0 of 89·x·y: set where x and y are both odd.
        let want: Vec<bool> = (0..81).map(|i| (i % 9) * (i / 9) % 2 == 1).collect();
        assert_eq!(naive.read_carry(), want);
        compare(&m, &fast, &naive).unwrap();
    }
}
