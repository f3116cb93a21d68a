//! Decoding a program for one machine: each ALU instruction's (f, g) pair classified once
//! into a word kernel, addresses made plane offsets, each QEE read told which bit it takes,
//! and runs of one kernel over strided planes (multi-bit arithmetic) made one step.

use ppsl_compiler::arch::Machine;
use ppsl_compiler::arch::isa::{Alu, Dst, Instr, Program, QeeLoad, SrcB, Timing, tt};

use super::{K, SimError};
use crate::machine::qee;

/// Which word kernel an ALU instruction runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Kernel {
    Add,
    Sub,
    And,
    Or,
    Xor,
    Andn,
    MovA,
    MovB,
    NotA,
    Sel,
    /// Carry only: C = constant (clc / sec).
    SetCarry(bool),
    /// Carry only: C = A.
    CarryA,
    /// Carry only: C = B.
    CarryB,
    /// Half adder on A and the carry: r = A ⊕ C, C = A ∧ C (carry propagation into the
    /// upper bits of a sum, as the lowering emits it).
    HalfAdd,
    /// Half subtracter on A and the carry: r = ¬(A ⊕ C), C = A ∨ C (borrow propagation).
    HalfSub,
    /// r = ¬A, C = A.
    NotACarryA,
    /// r = A ∧ ¬C, carry unchanged.
    AndNotC,
    /// r = C (the carry stored), carry unchanged.
    MovC,
    /// Any other pair of tables; `carry` false when g keeps C.
    Generic {
        f: u8,
        g: u8,
        carry: bool,
    },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum WriteDest {
    Mem(u32),
    Enable,
    None,
}

/// One decoded operation; operand fields are word offsets inside a chunk.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Step {
    /// `n` instructions of one kernel in a row, instruction `i` on planes `a + i·sa`,
    /// `b + i·sb` into `d + i·sd` (word offsets and strides; a single instruction has
    /// `n = 1`). Multi-bit arithmetic is exactly such runs (an add of 16 bits is 16 adds
    /// on consecutive planes), and running a run as one step keeps the carry words in
    /// registers and pays the dispatch once, not once per bit.
    Alu {
        kernel: Kernel,
        masked: bool,
        a: u32,
        b: u32,
        d: WriteDest,
        n: u32,
        sa: i32,
        sb: i32,
        sd: i32,
    },
    Qee(u32),
    Store {
        base: u32,
        block: u32,
    },
    Load {
        base: u32,
        block: u32,
    },
}

/// A program decoded for one machine, ready to run on any number of regions.
#[derive(Debug, Clone)]
pub struct DecodedProgram {
    pub(super) machine: Machine,
    pub(super) steps: Vec<Step>,
    pub(super) qee: Vec<QeeLoad>,
    /// Per expression linear in x, the planes of `A·i` along a row ([`qee::row_table`]).
    pub(super) row_tables: Vec<Option<Box<[u64; 64]>>>,
    pub(super) clocks: u64,
    pub(super) uses_store: bool,
}

impl DecodedProgram {
    /// Validates `program` against `machine` and decodes it.
    pub fn new(machine: &Machine, program: &Program) -> Result<DecodedProgram, SimError> {
        program.validate(machine)?;
        let layout = Layout::new(machine);
        let mut steps = Vec::with_capacity(program.instrs.len());
        let mut timing = Timing::default();
        let mut qee_bit = 0u32;
        let mut uses_store = false;
        for instr in &program.instrs {
            timing.step(machine, instr);
            let step = match *instr {
                Instr::Alu(alu) => {
                    let b = match alu.b {
                        SrcB::Mem(b) => layout.plane(b as u32),
                        SrcB::Const(v) => layout.plane(layout.const_plane(v)),
                        SrcB::Qee => {
                            qee_bit += 1;
                            layout.plane(layout.qee_plane(qee_bit - 1))
                        }
                    };
                    match decode_alu(&alu, layout.plane(alu.a as u32), b, &layout) {
                        Some(step) => {
                            if let Some(last) = steps.last_mut()
                                && extend_run(last, &step)
                            {
                                continue;
                            }
                            step
                        }
                        None => continue,
                    }
                }
                Instr::LoadQee(q) => {
                    qee_bit = 0;
                    Step::Qee(q)
                }
                Instr::StoreBlock { base, block } => {
                    uses_store = true;
                    Step::Store {
                        base: base as u32,
                        block: block as u32,
                    }
                }
                Instr::LoadBlock { base, block } => {
                    uses_store = true;
                    Step::Load {
                        base: base as u32,
                        block: block as u32,
                    }
                }
            };
            steps.push(step);
        }
        Ok(DecodedProgram {
            machine: machine.clone(),
            steps,
            qee: program.qee.clone(),
            row_tables: program
                .qee
                .iter()
                .map(|q| qee::is_linear_in_x(q).then(|| Box::new(qee::row_table(q.coeffs[0]))))
                .collect(),
            clocks: timing.finish(),
            uses_store,
        })
    }

    /// Clocks the program takes (the same as [`Machine::program_clocks`]).
    pub fn clocks(&self) -> u64 {
        self.clocks
    }
}

fn decode_alu(alu: &Alu, a: u32, b: u32, layout: &Layout) -> Option<Step> {
    let d = match alu.d {
        Dst::Mem(d) => WriteDest::Mem(layout.plane(d as u32)),
        Dst::Enable => WriteDest::Enable,
        Dst::None => WriteDest::None,
    };
    let kernel = match (alu.f, alu.g) {
        (tt::SUM, tt::CARRY) => Kernel::Add,
        (tt::DIFF, tt::NO_BORROW) => Kernel::Sub,
        (_, tt::C) if d == WriteDest::None => return None, // writes nothing at all
        (tt::AND, tt::C) => Kernel::And,
        (tt::OR, tt::C) => Kernel::Or,
        (tt::XOR, tt::C) => Kernel::Xor,
        (tt::ANDN, tt::C) => Kernel::Andn,
        (tt::A, tt::C) => Kernel::MovA,
        (tt::B, tt::C) => Kernel::MovB,
        (tt::NOT_A, tt::C) => Kernel::NotA,
        (tt::SEL, tt::C) => Kernel::Sel,
        (0x5a, 0xa0) => Kernel::HalfAdd,
        (0xa5, 0xfa) => Kernel::HalfSub,
        (tt::NOT_A, tt::A) => Kernel::NotACarryA,
        (0x50, tt::C) => Kernel::AndNotC,
        (tt::C, tt::C) => Kernel::MovC,
        (_, tt::ZERO) if d == WriteDest::None => Kernel::SetCarry(false),
        (_, tt::ONE) if d == WriteDest::None => Kernel::SetCarry(true),
        (_, tt::A) if d == WriteDest::None => Kernel::CarryA,
        (_, tt::B) if d == WriteDest::None => Kernel::CarryB,
        (f, g) => Kernel::Generic {
            f,
            g,
            carry: g != tt::C,
        },
    };
    Some(Step::Alu {
        kernel,
        masked: !alu.unmasked,
        a,
        b,
        d,
        n: 1,
        sa: 0,
        sb: 0,
        sd: 0,
    })
}

/// Appends the single instruction `next` to the run `last` when it is the run's next
/// instruction: same kernel and masking, operands one stride on (the first two instructions
/// fix the strides). Enable writes stay alone: they change the mask the run would be using.
fn extend_run(last: &mut Step, next: &Step) -> bool {
    let (
        Step::Alu {
            kernel,
            masked,
            a,
            b,
            d,
            n,
            sa,
            sb,
            sd,
        },
        &Step::Alu {
            kernel: k2,
            masked: m2,
            a: a2,
            b: b2,
            d: d2,
            ..
        },
    ) = (last, next)
    else {
        return false;
    };
    if *kernel != k2 || *masked != m2 || *n >= 1 << 16 {
        return false;
    }
    let (d1, d2) = match (*d, d2) {
        (WriteDest::Mem(x), WriteDest::Mem(y)) => (x as i64, y as i64),
        (WriteDest::None, WriteDest::None) => (0, 0),
        _ => return false,
    };
    // Where instruction `n` of the run would read and write.
    let m = *n as i64;
    let (da, db, dd) = (a2 as i64 - *a as i64, b2 as i64 - *b as i64, d2 - d1);
    if *n == 1 {
        *sa = da as i32;
        *sb = db as i32;
        *sd = dd as i32;
    } else if da != m * *sa as i64 || db != m * *sb as i64 || dd != m * *sd as i64 {
        return false;
    }
    *n += 1;
    true
}

/// Where things live inside one chunk: memory planes, then a zero and a ones plane (constant
/// operands), then one plane per QEE bit.
#[derive(Debug, Clone, Copy)]
pub(super) struct Layout {
    pub(super) memory_bits: u32,
    /// Planes per chunk.
    pub(super) planes: u32,
}

impl Layout {
    pub(super) fn new(m: &Machine) -> Self {
        Layout {
            memory_bits: m.memory_bits,
            planes: m.memory_bits + 2 + m.qee_word_bits,
        }
    }
    pub(super) fn const_plane(&self, v: bool) -> u32 {
        self.memory_bits + v as u32
    }
    pub(super) fn qee_plane(&self, bit: u32) -> u32 {
        self.memory_bits + 2 + bit
    }
    /// Word offset of a plane inside a chunk.
    pub(super) fn plane(&self, p: u32) -> u32 {
        p * K as u32
    }
    pub(super) fn chunk_words(&self) -> usize {
        self.planes as usize * K
    }
}
