//! The fast simulator of one renderer's SIMD array (one region).
//!
//! Storage is bit planes: one bit of every pixel's memory per plane, 64 pixels per `u64`
//! word, pixels in row-major order packed across rows (only the region's last word can be
//! partial; its extra bits are phantom pixels that compute along but are never read out).
//!
//! Execution does not sweep the whole region once per instruction (the yardstick loop of
//! DESIGN.md). The words are grouped into chunks of [`CHUNK_WORDS`] words (2,048 pixels),
//! each chunk stores all its planes contiguously (≈ 58 KB for 208 bits: L1 and L2; 32 words
//! measured faster than 16, fewer dispatches per instruction, and than 64),
//! and the whole program runs over one chunk before the next, with the chunk's carry and
//! enable words held in locals. Pixels are independent, so the order is free. Programs are
//! first decoded into [`DecodedProgram`]: each (f, g) pair is classified once into a dedicated word
//! kernel (add, subtract, logic, copies, carry set, ...; a generic 3-input evaluator for the
//! rest), addresses become plane offsets, and each QEE read knows which bit it takes; runs of
//! one kernel over strided planes (multi-bit arithmetic) become one step. Masked
//! instructions run the unmasked kernel while a chunk's enable words are all ones.

use ppsl_compiler::arch::Machine;
use ppsl_compiler::arch::isa::{Alu, Dst, Instr, Program, ProgramError, QeeLoad, SrcB, Timing, tt};
use rayon::prelude::*;

use super::qee::{self, transpose64};

/// Words (of 64 pixels) per execution chunk.
pub const CHUNK_WORDS: usize = 32;
const K: usize = CHUNK_WORDS;

/// An error from running or inspecting the simulator.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SimError {
    /// The program does not fit the machine.
    #[error(transparent)]
    Program(#[from] ProgramError),
    /// Decoded code made for a different machine.
    #[error("the code was decoded for a different machine")]
    WrongMachine,
    /// A bad inspection request (field outside memory, wrong number of values, ...).
    #[error("{0}")]
    Inspect(String),
}

/// Which word kernel an ALU instruction runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kernel {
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
enum WriteDest {
    Mem(u32),
    Enable,
    None,
}

/// One decoded operation; operand fields are word offsets inside a chunk.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Step {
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
    machine: Machine,
    steps: Vec<Step>,
    qee: Vec<QeeLoad>,
    /// Per expression linear in x, the planes of `A·i` along a row ([`qee::row_table`]).
    row_tables: Vec<Option<Box<[u64; 64]>>>,
    clocks: u64,
    uses_store: bool,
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
struct Layout {
    memory_bits: u32,
    /// Planes per chunk.
    planes: u32,
}

impl Layout {
    fn new(m: &Machine) -> Self {
        Layout {
            memory_bits: m.memory_bits,
            planes: m.memory_bits + 2 + m.qee_word_bits,
        }
    }
    fn const_plane(&self, v: bool) -> u32 {
        self.memory_bits + v as u32
    }
    fn qee_plane(&self, bit: u32) -> u32 {
        self.memory_bits + 2 + bit
    }
    /// Word offset of a plane inside a chunk.
    fn plane(&self, p: u32) -> u32 {
        p * K as u32
    }
    fn chunk_words(&self) -> usize {
        self.planes as usize * K
    }
}

/// One region of the modeled machine: memory, carry, enable and backing store of every pixel,
/// and the region's screen origin (what the QEE sees as coordinates).
#[derive(Debug, Clone)]
pub struct Simulator {
    machine: Machine,
    layout: Layout,
    origin: (i64, i64),
    chunks: usize,
    /// `chunks × layout.planes × K` words.
    planes: Vec<u64>,
    carry: Vec<u64>,
    enable: Vec<u64>,
    /// `chunks × backing_store_bits × K` words, allocated on first use (8 MB for a default
    /// region: too much to hold for 80 regions that never spill).
    store: Vec<u64>,
    clocks: u64,
    /// Which copy of the kernels runs.
    vector: Vector,
}

impl Simulator {
    /// A region of `machine` at screen origin (0, 0): memory, carry and store zero, every
    /// pixel enabled. The machine should be valid ([`Machine::validate`]).
    pub fn new(machine: &Machine) -> Self {
        let layout = Layout::new(machine);
        let words = machine.pixels().div_ceil(64);
        let chunks = words.div_ceil(K);
        let mut sim = Simulator {
            machine: machine.clone(),
            layout,
            origin: (0, 0),
            chunks,
            planes: vec![0; chunks * layout.chunk_words()],
            carry: vec![0; chunks * K],
            enable: vec![!0; chunks * K],
            store: Vec::new(),
            clocks: 0,
            vector: Vector::best(),
        };
        let ones = layout.plane(layout.const_plane(true)) as usize;
        for c in 0..chunks {
            let base = c * layout.chunk_words() + ones;
            sim.planes[base..base + K].fill(!0);
        }
        sim
    }

    /// Chooses which copy of the kernels runs (default: the widest this
    /// processor has). The results are the same bit for bit, and the tests run every copy;
    /// one the processor lacks falls back to the baseline.
    pub fn set_vector(&mut self, v: Vector) {
        self.vector = if v.available() { v } else { Vector::Baseline };
    }

    /// The machine this region belongs to.
    pub fn machine(&self) -> &Machine {
        &self.machine
    }

    /// Sets the screen coordinates of the region's first pixel (the QEE's x and y offset).
    pub fn set_origin(&mut self, x: i64, y: i64) {
        self.origin = (x, y);
    }

    /// The screen coordinates of the region's first pixel.
    pub fn origin(&self) -> (i64, i64) {
        self.origin
    }

    /// Clocks run so far (sum over every `run`).
    pub fn clocks(&self) -> u64 {
        self.clocks
    }

    /// Validates, decodes and runs a program; returns the clocks it took.
    pub fn run(&mut self, program: &Program) -> Result<u64, SimError> {
        let code = DecodedProgram::new(&self.machine, program)?;
        self.run_code(&code)
    }

    /// Runs decoded code; returns the clocks it took.
    pub fn run_code(&mut self, code: &DecodedProgram) -> Result<u64, SimError> {
        if code.machine != self.machine {
            return Err(SimError::WrongMachine);
        }
        if code.uses_store && self.store.is_empty() {
            self.store = vec![0; self.chunks * self.machine.backing_store_bits as usize * K];
        }
        let cw = self.layout.chunk_words();
        let sw = self.machine.backing_store_bits as usize * K;
        let ctx = ChunkContext {
            layout: self.layout,
            block_bits: self.machine.block_bits as usize,
            width: self.machine.array_width as usize,
            pixels: self.machine.pixels(),
            origin: self.origin,
            qee: &code.qee,
            row_tables: &code.row_tables,
        };
        for c in 0..self.chunks {
            let store = if self.store.is_empty() {
                &mut [][..]
            } else {
                &mut self.store[c * sw..(c + 1) * sw]
            };
            let mut carry: [u64; K] = self.carry[c * K..(c + 1) * K].try_into().unwrap_or([0; K]);
            let mut enable: [u64; K] = self.enable[c * K..(c + 1) * K].try_into().unwrap_or([0; K]);
            ctx.run_chunk(
                self.vector,
                c,
                &code.steps,
                &mut self.planes[c * cw..(c + 1) * cw],
                store,
                &mut carry,
                &mut enable,
            );
            self.carry[c * K..(c + 1) * K].copy_from_slice(&carry);
            self.enable[c * K..(c + 1) * K].copy_from_slice(&enable);
        }
        self.clocks += code.clocks;
        Ok(code.clocks)
    }

    /// Runs one program on many regions at once (rayon); returns the clocks per region
    /// (equal: programs are straight-line).
    pub fn run_many(sims: &mut [Simulator], program: &Program) -> Result<u64, SimError> {
        let Some(first) = sims.first() else {
            return Ok(0);
        };
        let code = DecodedProgram::new(&first.machine, program)?;
        Simulator::run_many_code(sims, &code)
    }

    /// [`Simulator::run_many`] with decoded code.
    pub fn run_many_code(sims: &mut [Simulator], code: &DecodedProgram) -> Result<u64, SimError> {
        sims.par_iter_mut()
            .map(|s| s.run_code(code))
            .try_reduce(|| 0, |a, b| Ok(a.max(b)))
    }

    // ---- inspection -------------------------------------------------------------------

    fn locate(&self, pixel: usize) -> (usize, usize, u32) {
        let w = pixel / 64;
        (w / K, w % K, (pixel % 64) as u32)
    }

    fn check_field(&self, start: u32, width: u32, limit: u32, what: &str) -> Result<(), SimError> {
        if width == 0 || width > 64 || start + width > limit {
            return Err(SimError::Inspect(format!(
                "field m{start}, {width} bits is not a 1..=64-bit range inside the {what} (0..{limit})"
            )));
        }
        Ok(())
    }

    /// Reads bits `start..start + width` of every pixel as integers (two's complement when
    /// `signed`), in row-major pixel order.
    pub fn read_field(&self, start: u32, width: u32, signed: bool) -> Result<Vec<i64>, SimError> {
        self.check_field(start, width, self.machine.memory_bits, "memory")?;
        let bits: Vec<u32> = (start..start + width).collect();
        let mut values = self.read_bits(&bits)?;
        Ok(values.drain(..).map(|v| extend(v, width, signed)).collect())
    }

    /// Gathers up to 64 arbitrary memory bits of every pixel: bit `j` of pixel `p`'s value is
    /// memory bit `bits[j]` (row-major pixel order). One 64×64 bit transpose per 64 pixels,
    /// so reading a pass's outputs costs a fraction of a bit-by-bit walk.
    pub fn read_bits(&self, bits: &[u32]) -> Result<Vec<u64>, SimError> {
        if bits.len() > 64 {
            return Err(SimError::Inspect(format!(
                "{} bits asked for at once; at most 64",
                bits.len()
            )));
        }
        for &b in bits {
            self.check_field(b, 1, self.machine.memory_bits, "memory")?;
        }
        let cw = self.layout.chunk_words();
        let offsets: Vec<usize> = bits.iter().map(|&b| b as usize * K).collect();
        Ok(gather(
            self.machine.pixels(),
            |w, j| {
                let (c, k) = (w / K, w % K);
                self.planes[c * cw + offsets[j] + k]
            },
            bits.len(),
        ))
    }

    /// Writes the low `width` bits of each value to bits `start..` of every pixel.
    pub fn write_field(&mut self, start: u32, width: u32, values: &[i64]) -> Result<(), SimError> {
        self.write_fields(&[(start, width, values)])
    }

    /// Writes several fields at once, `(start, width, value per pixel)` each, in order (a
    /// later field wins where two overlap): the G-buffer load of a shading pass. Per 64
    /// pixels and per 64 memory bits that any field touches, the fields' bits are packed
    /// into one row per pixel and turned into bit-plane words by one 64×64 bit transpose.
    pub fn write_fields(&mut self, fields: &[(u32, u32, &[i64])]) -> Result<(), SimError> {
        for &(start, width, values) in fields {
            self.check_field(start, width, self.machine.memory_bits, "memory")?;
            self.check_len(values.len())?;
        }
        // Per group of 64 memory bits: the fields touching it, each with its shift into the
        // group's rows and the mask of the row bits it covers.
        struct Part<'v> {
            values: &'v [i64],
            width_mask: u64,
            shift: i32,
            cover: u64,
        }
        let groups = self.machine.memory_bits.div_ceil(64);
        let mut plan: Vec<(u32, u64, Vec<Part>)> = Vec::new();
        for g in 0..groups {
            let base = g * 64;
            let mut cover = 0u64;
            let mut parts = Vec::new();
            for &(start, width, values) in fields {
                let (lo, hi) = (start.max(base), (start + width).min(base + 64));
                if lo >= hi {
                    continue;
                }
                let part_cover = field_mask(hi - lo) << (lo - base);
                cover |= part_cover;
                parts.push(Part {
                    values,
                    width_mask: field_mask(width),
                    shift: start as i32 - base as i32,
                    cover: part_cover,
                });
            }
            if cover != 0 {
                plan.push((base, cover, parts));
            }
        }
        let cw = self.layout.chunk_words();
        let pixels = self.machine.pixels();
        let planes = &mut self.planes;
        {
            for w in 0..pixels.div_ceil(64) {
                let first = w * 64;
                let n = (pixels - first).min(64);
                let lanes = field_mask(n as u32);
                let (c, k) = (w / K, w % K);
                for (base, cover, parts) in &plan {
                    let mut rows = [0u64; 64];
                    for part in parts {
                        let vals = &part.values[first..first + n];
                        for (row, &v) in rows.iter_mut().zip(vals) {
                            let v = v as u64 & part.width_mask;
                            let v = if part.shift >= 0 {
                                v << part.shift
                            } else {
                                v >> -part.shift
                            };
                            *row = (*row & !part.cover) | (v & part.cover);
                        }
                    }
                    transpose64(&mut rows);
                    let mut left = *cover;
                    while left != 0 {
                        let bit = left.trailing_zeros();
                        left &= left - 1;
                        let plane = &mut planes[c * cw + (base + bit) as usize * K + k];
                        *plane = (*plane & !lanes) | (rows[bit as usize] & lanes);
                    }
                }
            }
        }
        Ok(())
    }

    /// Reads bits of every pixel's backing store (zero until a transfer writes them).
    pub fn read_store_field(
        &self,
        start: u32,
        width: u32,
        signed: bool,
    ) -> Result<Vec<i64>, SimError> {
        self.check_field(
            start,
            width,
            self.machine.backing_store_bits,
            "backing store",
        )?;
        let sw = self.machine.backing_store_bits as usize * K;
        let values = gather(
            self.machine.pixels(),
            |w, j| {
                let (c, k) = (w / K, w % K);
                self.store
                    .get(c * sw + (start as usize + j) * K + k)
                    .copied()
                    .unwrap_or(0)
            },
            width as usize,
        );
        Ok(values
            .into_iter()
            .map(|v| extend(v, width, signed))
            .collect())
    }

    fn check_len(&self, n: usize) -> Result<(), SimError> {
        if n != self.machine.pixels() {
            return Err(SimError::Inspect(format!(
                "{n} values given for {} pixels",
                self.machine.pixels()
            )));
        }
        Ok(())
    }

    fn read_flags(&self, words: &[u64]) -> Vec<bool> {
        (0..self.machine.pixels())
            .map(|p| {
                let (c, k, i) = self.locate(p);
                words[c * K + k] >> i & 1 == 1
            })
            .collect()
    }

    fn write_flags(&self, words: &mut [u64], flags: &[bool]) {
        for (p, &f) in flags.iter().enumerate() {
            let w = p / 64;
            let i = p % 64;
            words[w] = (words[w] & !(1 << i)) | ((f as u64) << i);
        }
    }

    /// The enable register of every pixel.
    pub fn read_enable(&self) -> Vec<bool> {
        self.read_flags(&self.enable)
    }

    /// Sets the enable register of every pixel.
    pub fn write_enable(&mut self, flags: &[bool]) -> Result<(), SimError> {
        self.check_len(flags.len())?;
        let mut words = std::mem::take(&mut self.enable);
        self.write_flags(&mut words, flags);
        self.enable = words;
        Ok(())
    }

    /// The carry bit of every pixel.
    pub fn read_carry(&self) -> Vec<bool> {
        self.read_flags(&self.carry)
    }

    /// Sets the carry bit of every pixel.
    pub fn write_carry(&mut self, flags: &[bool]) -> Result<(), SimError> {
        self.check_len(flags.len())?;
        let mut words = std::mem::take(&mut self.carry);
        self.write_flags(&mut words, flags);
        self.carry = words;
        Ok(())
    }
}

/// The low `width` bits set (`width` ≤ 64).
fn field_mask(width: u32) -> u64 {
    if width >= 64 { !0 } else { (1u64 << width) - 1 }
}

/// Sign-extends the low `width` bits of `v` when `signed`.
fn extend(v: u64, width: u32, signed: bool) -> i64 {
    if signed && width < 64 && v >> (width - 1) & 1 == 1 {
        (v | !0u64 << width) as i64
    } else {
        v as i64
    }
}

/// Per pixel, the integer whose bit `j` (`j < n`, `n` ≤ 64) is that pixel's lane of
/// `word(w, j)`, the bit-plane word `w` (pixels `64w..`) of the `j`-th bit asked for.
fn gather(pixels: usize, word: impl Fn(usize, usize) -> u64, n: usize) -> Vec<u64> {
    let mut out = Vec::with_capacity(pixels);
    for w in 0..pixels.div_ceil(64) {
        let mut rows = [0u64; 64];
        for (j, row) in rows.iter_mut().enumerate().take(n) {
            *row = word(w, j);
        }
        transpose64(&mut rows);
        out.extend_from_slice(&rows[..(pixels - w * 64).min(64)]);
    }
    out
}

/// The copies of the simulator's kernels. The binary is built for the baseline x86-64
/// (SSE2: it must run anywhere, no `target-cpu`), so the same code is compiled again with
/// AVX2 and with AVX-512 enabled, and the widest copy the processor has is picked at run
/// time. Measured on the Phong pass (`ppsl bench sim`, single thread): AVX-512 about 2.7×
/// the baseline (its 32 registers hold a chunk's carry words across a run), AVX2 about
/// 1.4× (its 16 registers spill them).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Vector {
    /// SSE2 (every x86-64), or whatever the target has elsewhere.
    Baseline,
    /// x86-64 with AVX2.
    Avx2,
    /// x86-64 with AVX-512F.
    Avx512,
}

impl Vector {
    /// The widest copy this processor runs.
    pub fn best() -> Vector {
        [Vector::Avx512, Vector::Avx2]
            .into_iter()
            .find(|v| v.available())
            .unwrap_or(Vector::Baseline)
    }

    /// Whether this processor runs this copy.
    pub fn available(self) -> bool {
        #[cfg(target_arch = "x86_64")]
        return match self {
            Vector::Baseline => true,
            Vector::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            Vector::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
        };
        #[cfg(not(target_arch = "x86_64"))]
        return self == Vector::Baseline;
    }
}

/// What a chunk's run needs besides its own words.
struct ChunkContext<'a> {
    layout: Layout,
    block_bits: usize,
    width: usize,
    pixels: usize,
    origin: (i64, i64),
    qee: &'a [QeeLoad],
    row_tables: &'a [Option<Box<[u64; 64]>>],
}

const TO_MEM: u8 = 0;
const TO_ENABLE: u8 = 1;
const TO_NONE: u8 = 2;

/// Operands of a run of ALU instructions: word offsets of instruction 0 and strides.
#[derive(Clone, Copy)]
struct Operands {
    a: usize,
    b: usize,
    d: usize,
    n: usize,
    sa: isize,
    sb: isize,
    sd: isize,
}

impl Operands {
    /// Whether every plane the run touches (`d` too when `dst`) lies inside `len` words.
    fn inside(&self, len: usize, dst: bool) -> bool {
        let last = (self.n - 1) as isize;
        let fits = |o: usize, s: isize| {
            let end = o as isize + last * s;
            end >= 0 && o.max(end as usize) + K <= len
        };
        self.n > 0
            && fits(self.a, self.sa)
            && fits(self.b, self.sb)
            && (!dst || fits(self.d, self.sd))
    }
}

/// A run of ALU instructions over one chunk: per instruction, one fused loop over the
/// chunk's words. `MASKED`: gate writes by `e`; `CARRY`: write the carry; `DST`: where `r`
/// goes (`TO_MEM` at the run's `d` planes). `op(a, b, c) -> (r, g)` is the kernel, inlined
/// into the loop. The carry words live in a local across the run.
#[inline(always)]
fn alu<const MASKED: bool, const CARRY: bool, const DST: u8>(
    planes: &mut [u64],
    c: &mut [u64; K],
    e: &mut [u64; K],
    o: Operands,
    op: impl Fn(u64, u64, u64) -> (u64, u64),
) {
    // Decoding put every offset inside the chunk; checking once lets the loops below
    // index without surprises.
    if !o.inside(planes.len(), DST == TO_MEM) {
        return;
    }
    let mut cw = *c;
    let m = *e;
    for i in 0..o.n as isize {
        let at = |base: usize, s: isize| (base as isize + i * s) as usize;
        let (a, b, d) = (at(o.a, o.sa), at(o.b, o.sb), at(o.d, o.sd));
        let av: [u64; K] = planes[a..a + K].try_into().unwrap_or([0; K]);
        let bv: [u64; K] = planes[b..b + K].try_into().unwrap_or([0; K]);
        let mut r = [0u64; K];
        for k in 0..K {
            let (rk, g) = op(av[k], bv[k], cw[k]);
            r[k] = rk;
            if CARRY {
                cw[k] = if MASKED {
                    cw[k] ^ ((cw[k] ^ g) & m[k])
                } else {
                    g
                };
            }
        }
        match DST {
            TO_MEM => {
                let out = &mut planes[d..d + K];
                for k in 0..K {
                    out[k] = if MASKED {
                        out[k] ^ ((out[k] ^ r[k]) & m[k])
                    } else {
                        r[k]
                    };
                }
            }
            TO_ENABLE => {
                for k in 0..K {
                    e[k] = if MASKED { e[k] & r[k] } else { r[k] };
                }
            }
            _ => {}
        }
    }
    if CARRY {
        *c = cw;
    }
}

/// A 3-input truth table on words: the OR of the minterms whose table bit is set.
#[inline(always)]
fn table(t: u8, a: u64, b: u64, c: u64) -> u64 {
    // Branch-free: split on A, then B, then C, selecting between the table's bits as
    // all-ones or all-zeros words (a mux tree over the 8 entries).
    let bit = |i: u8| 0u64.wrapping_sub((t >> i & 1) as u64);
    let mux = |s: u64, one: u64, zero: u64| zero ^ ((zero ^ one) & s);
    let c0 = |i: u8| mux(c, bit(i + 1), bit(i));
    let b0 = |i: u8| mux(b, c0(i + 2), c0(i));
    mux(a, b0(4), b0(0))
}

impl ChunkContext<'_> {
    /// Runs `steps` over one chunk in the `vector` copy of the kernels ([`Vector`]).
    #[allow(clippy::too_many_arguments)]
    fn run_chunk(
        &self,
        vector: Vector,
        chunk: usize,
        steps: &[Step],
        planes: &mut [u64],
        store: &mut [u64],
        c: &mut [u64; K],
        e: &mut [u64; K],
    ) {
        #[cfg(target_arch = "x86_64")]
        match vector {
            // SAFETY: `vector` names only a copy the processor runs (`set_vector`,
            // `Vector::best`), the one requirement of calling a function compiled with it.
            Vector::Avx512 => {
                return unsafe { self.run_chunk_avx512(chunk, steps, planes, store, c, e) };
            }
            // SAFETY: as above.
            Vector::Avx2 => {
                return unsafe { self.run_chunk_avx2(chunk, steps, planes, store, c, e) };
            }
            Vector::Baseline => {}
        }
        let _ = vector;
        self.run_chunk_body(chunk, steps, planes, store, c, e);
    }

    // The wide copies: the body is `inline(always)`, so each is compiled with its feature.
    // (A closure handed to such a function is not inlined into it: measured, it ran at the
    // baseline's speed.)
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    fn run_chunk_avx512(
        &self,
        chunk: usize,
        steps: &[Step],
        planes: &mut [u64],
        store: &mut [u64],
        c: &mut [u64; K],
        e: &mut [u64; K],
    ) {
        self.run_chunk_body(chunk, steps, planes, store, c, e);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn run_chunk_avx2(
        &self,
        chunk: usize,
        steps: &[Step],
        planes: &mut [u64],
        store: &mut [u64],
        c: &mut [u64; K],
        e: &mut [u64; K],
    ) {
        self.run_chunk_body(chunk, steps, planes, store, c, e);
    }

    #[inline(always)]
    fn run_chunk_body(
        &self,
        chunk: usize,
        steps: &[Step],
        planes: &mut [u64],
        store: &mut [u64],
        c: &mut [u64; K],
        e: &mut [u64; K],
    ) {
        let mut e_full = e.iter().all(|&w| w == !0);
        for step in steps {
            match *step {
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
                } => {
                    let (dst, od) = match d {
                        WriteDest::Mem(d) => (TO_MEM, d),
                        WriteDest::Enable => (TO_ENABLE, 0),
                        WriteDest::None => (TO_NONE, 0),
                    };
                    let o = Operands {
                        a: a as usize,
                        b: b as usize,
                        d: od as usize,
                        n: n as usize,
                        sa: sa as isize,
                        sb: sb as isize,
                        sd: sd as isize,
                    };
                    if masked && !e_full {
                        exec::<true>(kernel, planes, c, e, o, dst);
                    } else {
                        exec::<false>(kernel, planes, c, e, o, dst);
                    }
                    if d == WriteDest::Enable {
                        e_full = e.iter().all(|&w| w == !0);
                    }
                }
                Step::Qee(q) => self.load_qee(chunk, q, planes),
                Step::Store { base, block } => {
                    for bit in 0..self.block_bits {
                        let from = self.layout.plane(base + bit as u32) as usize;
                        let to = (block as usize * self.block_bits + bit) * K;
                        store[to..to + K].copy_from_slice(&planes[from..from + K]);
                    }
                }
                Step::Load { base, block } => {
                    for bit in 0..self.block_bits {
                        let to = self.layout.plane(base + bit as u32) as usize;
                        let from = (block as usize * self.block_bits + bit) * K;
                        planes[to..to + K].copy_from_slice(&store[from..from + K]);
                    }
                }
            }
        }
    }

    fn load_qee(&self, chunk: usize, q: u32, planes: &mut [u64]) {
        let Some(load) = self.qee.get(q as usize) else {
            return; // validation rules this out
        };
        let table = self.row_tables.get(q as usize).and_then(|t| t.as_deref());
        let first_plane = self.layout.plane(self.layout.qee_plane(0)) as usize;
        let mut bits = [0u64; 64];
        for k in 0..K {
            let first = (chunk * K + k) * 64;
            let col = first % self.width;
            match table {
                // The word lies in one row: base value plus the row table.
                Some(table) if col + 64 <= self.width && first + 64 <= self.pixels => {
                    let x = self.origin.0 + col as i64;
                    let y = self.origin.1 + (first / self.width) as i64;
                    qee::row_word_planes(load, table, x, y, &mut bits);
                }
                _ => qee::word_planes(load, self.origin, self.width, self.pixels, first, &mut bits),
            }
            for (bit, &w) in bits.iter().enumerate().take(load.bits as usize) {
                planes[first_plane + bit * K + k] = w;
            }
        }
    }
}

#[inline(always)]
fn exec<const MASKED: bool>(
    kernel: Kernel,
    p: &mut [u64],
    c: &mut [u64; K],
    e: &mut [u64; K],
    o: Operands,
    dst: u8,
) {
    match dst {
        TO_MEM => exec_to::<MASKED, TO_MEM>(kernel, p, c, e, o),
        TO_ENABLE => exec_to::<MASKED, TO_ENABLE>(kernel, p, c, e, o),
        _ => exec_to::<MASKED, TO_NONE>(kernel, p, c, e, o),
    }
}

#[inline(always)]
fn exec_to<const MASKED: bool, const DST: u8>(
    kernel: Kernel,
    p: &mut [u64],
    c: &mut [u64; K],
    e: &mut [u64; K],
    o: Operands,
) {
    match kernel {
        Kernel::Add => alu::<MASKED, true, DST>(p, c, e, o, |a, b, c| {
            let h = a ^ b;
            (h ^ c, (a & b) | (c & h))
        }),
        Kernel::Sub => alu::<MASKED, true, DST>(p, c, e, o, |a, b, c| {
            let h = a ^ !b;
            (h ^ c, (a & !b) | (c & h))
        }),
        Kernel::And => alu::<MASKED, false, DST>(p, c, e, o, |a, b, _| (a & b, 0)),
        Kernel::Or => alu::<MASKED, false, DST>(p, c, e, o, |a, b, _| (a | b, 0)),
        Kernel::Xor => alu::<MASKED, false, DST>(p, c, e, o, |a, b, _| (a ^ b, 0)),
        Kernel::Andn => alu::<MASKED, false, DST>(p, c, e, o, |a, b, _| (a & !b, 0)),
        Kernel::MovA => alu::<MASKED, false, DST>(p, c, e, o, |a, _, _| (a, 0)),
        Kernel::MovB => alu::<MASKED, false, DST>(p, c, e, o, |_, b, _| (b, 0)),
        Kernel::NotA => alu::<MASKED, false, DST>(p, c, e, o, |a, _, _| (!a, 0)),
        Kernel::Sel => alu::<MASKED, false, DST>(p, c, e, o, |a, b, c| (b ^ ((a ^ b) & c), 0)),
        Kernel::SetCarry(v) => {
            let v = if v { !0 } else { 0 };
            alu::<MASKED, true, TO_NONE>(p, c, e, o, |_, _, _| (0, v))
        }
        Kernel::CarryA => alu::<MASKED, true, TO_NONE>(p, c, e, o, |a, _, _| (0, a)),
        Kernel::CarryB => alu::<MASKED, true, TO_NONE>(p, c, e, o, |_, b, _| (0, b)),
        Kernel::HalfAdd => alu::<MASKED, true, DST>(p, c, e, o, |a, _, c| (a ^ c, a & c)),
        Kernel::HalfSub => alu::<MASKED, true, DST>(p, c, e, o, |a, _, c| (!(a ^ c), a | c)),
        Kernel::NotACarryA => alu::<MASKED, true, DST>(p, c, e, o, |a, _, _| (!a, a)),
        Kernel::AndNotC => alu::<MASKED, false, DST>(p, c, e, o, |a, _, c| (a & !c, 0)),
        Kernel::MovC => alu::<MASKED, false, DST>(p, c, e, o, |_, _, c| (c, 0)),
        Kernel::Generic { f, g, carry: true } => {
            alu::<MASKED, true, DST>(p, c, e, o, |a, b, c| (table(f, a, b, c), table(g, a, b, c)))
        }
        Kernel::Generic {
            f, carry: false, ..
        } => alu::<MASKED, false, DST>(p, c, e, o, |a, b, c| (table(f, a, b, c), 0)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn write_fields_in_order_and_read_bits_gather() {
        let m = Machine {
            array_width: 10,
            array_height: 9,
            memory_bits: 140,
            ..Machine::default()
        };
        for v in [Vector::Baseline, Vector::Avx2, Vector::Avx512] {
            fields_round_trip(&m, v);
        }
    }

    fn fields_round_trip(m: &Machine, v: Vector) {
        let mut sim = Simulator::new(m);
        sim.set_vector(v);
        let n = m.pixels();
        let a: Vec<i64> = (0..n as i64).map(|p| p * 0x1234_5677 - 99).collect();
        let b: Vec<i64> = (0..n as i64).map(|p| -p).collect();
        // Spans the 64-bit groups; the second overlaps the first and wins there.
        sim.write_fields(&[(50, 40, &a), (60, 20, &b)]).unwrap();
        let lo = sim.read_field(50, 10, false).unwrap();
        let mid = sim.read_field(60, 20, true).unwrap();
        let hi = sim.read_field(80, 10, false).unwrap();
        for p in 0..n {
            assert_eq!(lo[p], a[p] & 0x3ff);
            assert_eq!(mid[p], b[p]);
            assert_eq!(hi[p], a[p] >> 30 & 0x3ff);
        }
        assert_eq!(sim.read_field(0, 50, false).unwrap(), vec![0; n]);
        let got = sim.read_bits(&[61, 50, 139]).unwrap();
        for p in 0..n {
            let want = (b[p] as u64 >> 1 & 1) | (a[p] as u64 & 1) << 1;
            assert_eq!(got[p], want);
        }
    }
}
