//! The fast simulator of one renderer's SIMD array (one region).
//!
//! Storage is bit planes: one bit of every pixel's memory per plane, 64 pixels per `u64`
//! word, pixels in row-major order packed across rows (only the region's last word can be
//! partial; its extra bits are phantom pixels that compute along but are never read out).
//!
//! Execution does not sweep the whole region once per instruction (the yardstick loop of
//! DESIGN.md). The words are grouped into chunks of [`CHUNK_WORDS`] words (1,024 pixels),
//! each chunk stores all its planes contiguously (≈ 30 KB for 208 bits, so it stays in L1),
//! and the whole program runs over one chunk before the next, with the chunk's carry and
//! enable words held in locals. Pixels are independent, so the order is free. Programs are
//! first decoded into [`Code`]: each (f, g) pair is classified once into a dedicated word
//! kernel (add, subtract, logic, copies, carry set, ...; a generic 3-input evaluator for the
//! rest), addresses become plane offsets, and each QEE read knows which bit it takes. Masked
//! instructions run the unmasked kernel while a chunk's enable words are all ones.

use ppsl_compiler::target::Machine;
use ppsl_compiler::target::isa::{
    Alu, Dst, Instr, Program, ProgramError, QeeLoad, SrcB, Timing, tt,
};
use rayon::prelude::*;

use super::qee;

/// Words (of 64 pixels) per execution chunk.
pub const CHUNK_WORDS: usize = 16;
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
enum Target {
    Mem(u32),
    Enable,
    None,
}

/// One decoded operation; operand fields are word offsets inside a chunk.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Step {
    Alu {
        kernel: Kernel,
        masked: bool,
        a: u32,
        b: u32,
        d: Target,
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
pub struct Code {
    machine: Machine,
    steps: Vec<Step>,
    qee: Vec<QeeLoad>,
    /// Per expression linear in x, the planes of `A·i` along a row ([`qee::row_table`]).
    row_tables: Vec<Option<Box<[u64; 64]>>>,
    clocks: u64,
    uses_store: bool,
}

impl Code {
    /// Validates `program` against `machine` and decodes it.
    pub fn new(machine: &Machine, program: &Program) -> Result<Code, SimError> {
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
                        Some(step) => step,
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
        Ok(Code {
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
        Dst::Mem(d) => Target::Mem(layout.plane(d as u32)),
        Dst::Enable => Target::Enable,
        Dst::None => Target::None,
    };
    let kernel = match (alu.f, alu.g) {
        (tt::SUM, tt::CARRY) => Kernel::Add,
        (tt::DIFF, tt::NO_BORROW) => Kernel::Sub,
        (_, tt::C) if d == Target::None => return None, // writes nothing at all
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
        (_, tt::ZERO) if d == Target::None => Kernel::SetCarry(false),
        (_, tt::ONE) if d == Target::None => Kernel::SetCarry(true),
        (_, tt::A) if d == Target::None => Kernel::CarryA,
        (_, tt::B) if d == Target::None => Kernel::CarryB,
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
    })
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
        };
        let ones = layout.plane(layout.const_plane(true)) as usize;
        for c in 0..chunks {
            let base = c * layout.chunk_words() + ones;
            sim.planes[base..base + K].fill(!0);
        }
        sim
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
        let code = Code::new(&self.machine, program)?;
        self.run_code(&code)
    }

    /// Runs decoded code; returns the clocks it took.
    pub fn run_code(&mut self, code: &Code) -> Result<u64, SimError> {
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
        let code = Code::new(&first.machine, program)?;
        Simulator::run_many_code(sims, &code)
    }

    /// [`Simulator::run_many`] with decoded code.
    pub fn run_many_code(sims: &mut [Simulator], code: &Code) -> Result<u64, SimError> {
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
        let cw = self.layout.chunk_words();
        Ok(read_planes(
            self.machine.pixels(),
            width,
            signed,
            |pixel, bit| {
                let (c, k, i) = self.locate(pixel);
                self.planes[c * cw + (start + bit) as usize * K + k] >> i & 1
            },
        ))
    }

    /// Writes the low `width` bits of each value to bits `start..` of every pixel.
    pub fn write_field(&mut self, start: u32, width: u32, values: &[i64]) -> Result<(), SimError> {
        self.check_field(start, width, self.machine.memory_bits, "memory")?;
        self.check_len(values.len())?;
        let cw = self.layout.chunk_words();
        // A word (64 pixels) at a time: gather each bit plane's 64 lanes, then store the
        // word once (a G-buffer load is a whole-region write, so this is the hot path).
        for (w, lanes) in values.chunks(64).enumerate() {
            let (c, k, _) = self.locate(w * 64);
            let mask = if lanes.len() == 64 {
                !0u64
            } else {
                (1u64 << lanes.len()) - 1
            };
            for bit in 0..width {
                let word = lanes
                    .iter()
                    .enumerate()
                    .fold(0u64, |acc, (i, &v)| acc | (((v as u64) >> bit & 1) << i));
                let plane = &mut self.planes[c * cw + (start + bit) as usize * K + k];
                *plane = (*plane & !mask) | word;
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
        Ok(read_planes(
            self.machine.pixels(),
            width,
            signed,
            |pixel, bit| {
                let (c, k, i) = self.locate(pixel);
                self.store
                    .get(c * sw + (start + bit) as usize * K + k)
                    .map_or(0, |w| w >> i & 1)
            },
        ))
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

/// Reads `width` bits per pixel through `bit(pixel, bit) -> 0 | 1` into integers.
fn read_planes(
    pixels: usize,
    width: u32,
    signed: bool,
    bit: impl Fn(usize, u32) -> u64,
) -> Vec<i64> {
    (0..pixels)
        .map(|p| {
            let mut v = 0u64;
            for b in 0..width {
                v |= bit(p, b) << b;
            }
            if signed && width < 64 && v >> (width - 1) & 1 == 1 {
                v |= !0u64 << width;
            }
            v as i64
        })
        .collect()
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

/// One ALU instruction over one chunk, one fused loop over its words. `MASKED`: gate writes
/// by `e`; `CARRY`: write the carry; `DST`: where `r` goes (`TO_MEM` at word offset `d`).
/// `op(a, b, c) -> (r, g)` is the kernel, inlined into the loop.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn alu<const MASKED: bool, const CARRY: bool, const DST: u8>(
    planes: &mut [u64],
    c: &mut [u64; K],
    e: &mut [u64; K],
    a: u32,
    b: u32,
    d: u32,
    op: impl Fn(u64, u64, u64) -> (u64, u64),
) {
    let (a, b, d) = (a as usize, b as usize, d as usize);
    // Decoding put every offset inside the chunk; this check lets the compiler drop the
    // per-word bounds checks.
    if a.max(b).max(d) + K > planes.len() {
        return;
    }
    for k in 0..K {
        let (r, g) = op(planes[a + k], planes[b + k], c[k]);
        let m = if MASKED { e[k] } else { !0 };
        match DST {
            TO_MEM => {
                let old = planes[d + k];
                planes[d + k] = if MASKED { old ^ ((old ^ r) & m) } else { r };
            }
            TO_ENABLE => e[k] = if MASKED { e[k] & r } else { r },
            _ => {}
        }
        if CARRY {
            c[k] = if MASKED { c[k] ^ ((c[k] ^ g) & m) } else { g };
        }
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
    fn run_chunk(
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
                } => {
                    if masked && !e_full {
                        exec::<true>(kernel, planes, c, e, a, b, d);
                    } else {
                        exec::<false>(kernel, planes, c, e, a, b, d);
                    }
                    if d == Target::Enable {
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
    a: u32,
    b: u32,
    d: Target,
) {
    match d {
        Target::Mem(d) => exec_to::<MASKED, TO_MEM>(kernel, p, c, e, a, b, d),
        Target::Enable => exec_to::<MASKED, TO_ENABLE>(kernel, p, c, e, a, b, 0),
        Target::None => exec_to::<MASKED, TO_NONE>(kernel, p, c, e, a, b, 0),
    }
}

#[inline(always)]
fn exec_to<const MASKED: bool, const DST: u8>(
    kernel: Kernel,
    p: &mut [u64],
    c: &mut [u64; K],
    e: &mut [u64; K],
    a: u32,
    b: u32,
    d: u32,
) {
    match kernel {
        Kernel::Add => alu::<MASKED, true, DST>(p, c, e, a, b, d, |a, b, c| {
            let h = a ^ b;
            (h ^ c, (a & b) | (c & h))
        }),
        Kernel::Sub => alu::<MASKED, true, DST>(p, c, e, a, b, d, |a, b, c| {
            let h = a ^ !b;
            (h ^ c, (a & !b) | (c & h))
        }),
        Kernel::And => alu::<MASKED, false, DST>(p, c, e, a, b, d, |a, b, _| (a & b, 0)),
        Kernel::Or => alu::<MASKED, false, DST>(p, c, e, a, b, d, |a, b, _| (a | b, 0)),
        Kernel::Xor => alu::<MASKED, false, DST>(p, c, e, a, b, d, |a, b, _| (a ^ b, 0)),
        Kernel::Andn => alu::<MASKED, false, DST>(p, c, e, a, b, d, |a, b, _| (a & !b, 0)),
        Kernel::MovA => alu::<MASKED, false, DST>(p, c, e, a, b, d, |a, _, _| (a, 0)),
        Kernel::MovB => alu::<MASKED, false, DST>(p, c, e, a, b, d, |_, b, _| (b, 0)),
        Kernel::NotA => alu::<MASKED, false, DST>(p, c, e, a, b, d, |a, _, _| (!a, 0)),
        Kernel::Sel => {
            alu::<MASKED, false, DST>(p, c, e, a, b, d, |a, b, c| (b ^ ((a ^ b) & c), 0))
        }
        Kernel::SetCarry(v) => {
            let v = if v { !0 } else { 0 };
            alu::<MASKED, true, TO_NONE>(p, c, e, a, b, d, |_, _, _| (0, v))
        }
        Kernel::CarryA => alu::<MASKED, true, TO_NONE>(p, c, e, a, b, d, |a, _, _| (0, a)),
        Kernel::CarryB => alu::<MASKED, true, TO_NONE>(p, c, e, a, b, d, |_, b, _| (0, b)),
        Kernel::HalfAdd => alu::<MASKED, true, DST>(p, c, e, a, b, d, |a, _, c| (a ^ c, a & c)),
        Kernel::HalfSub => alu::<MASKED, true, DST>(p, c, e, a, b, d, |a, _, c| (!(a ^ c), a | c)),
        Kernel::NotACarryA => alu::<MASKED, true, DST>(p, c, e, a, b, d, |a, _, _| (!a, a)),
        Kernel::AndNotC => alu::<MASKED, false, DST>(p, c, e, a, b, d, |a, _, c| (a & !c, 0)),
        Kernel::MovC => alu::<MASKED, false, DST>(p, c, e, a, b, d, |_, _, c| (c, 0)),
        Kernel::Generic { f, g, carry: true } => {
            alu::<MASKED, true, DST>(p, c, e, a, b, d, |a, b, c| {
                (table(f, a, b, c), table(g, a, b, c))
            })
        }
        Kernel::Generic {
            f, carry: false, ..
        } => alu::<MASKED, false, DST>(p, c, e, a, b, d, |a, b, c| (table(f, a, b, c), 0)),
    }
}
