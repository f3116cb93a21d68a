//! The fast simulator of one renderer's SIMD array (one region).
//!
//! Storage is bit planes: one bit of every pixel's memory per plane, 64 pixels per `u64`
//! word, pixels in row-major order packed across rows (only the region's last word can be
//! partial; its extra bits are phantom pixels that compute along but are never read out).
//!
//! Execution does not sweep the whole region once per instruction (the yardstick loop of
//! docs/design.md). The words are grouped into chunks of [`CHUNK_WORDS`] words (2,048 pixels),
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
use ppsl_compiler::arch::isa::{Program, ProgramError};
use rayon::prelude::*;

mod decode;
mod fields;
mod kernels;

pub use decode::DecodedProgram;
pub use kernels::Vector;

use decode::Layout;
use kernels::ChunkContext;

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
