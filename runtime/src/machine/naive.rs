//! A naive reference simulator, for tests only: one pixel at a time, one `bool` per bit,
//! every rule of the instruction set written out as plainly as possible. The fast
//! [`super::Simulator`] must agree with it bit for bit; it has the same inspection API.

use ppsl_compiler::arch::Machine;
use ppsl_compiler::arch::isa::{Dst, Instr, Program, SrcB, tt};

use super::SimError;

/// The reference model of one region.
#[derive(Debug, Clone)]
pub struct NaiveSimulator {
    machine: Machine,
    origin: (i64, i64),
    /// `mem[pixel][bit]`.
    mem: Vec<Vec<bool>>,
    /// `store[pixel][bit]`, allocated on the first transfer (all zero before).
    store: Vec<Vec<bool>>,
    carry: Vec<bool>,
    enable: Vec<bool>,
}

impl NaiveSimulator {
    /// Memory, carry and store zero; every pixel enabled; origin (0, 0).
    pub fn new(machine: &Machine) -> Self {
        let n = machine.pixels();
        NaiveSimulator {
            machine: machine.clone(),
            origin: (0, 0),
            mem: vec![vec![false; machine.memory_bits as usize]; n],
            store: Vec::new(),
            carry: vec![false; n],
            enable: vec![true; n],
        }
    }

    /// Sets the screen coordinates of the region's first pixel.
    pub fn set_origin(&mut self, x: i64, y: i64) {
        self.origin = (x, y);
    }

    /// Runs a program; returns its clocks.
    pub fn run(&mut self, program: &Program) -> Result<u64, SimError> {
        program.validate(&self.machine)?;
        let w = self.machine.array_width as usize;
        let bb = self.machine.block_bits as usize;
        let mut qee = None;
        let uses_store = program
            .instrs
            .iter()
            .any(|i| matches!(i, Instr::StoreBlock { .. } | Instr::LoadBlock { .. }));
        if uses_store && self.store.is_empty() {
            self.store =
                vec![vec![false; self.machine.backing_store_bits as usize]; self.mem.len()];
        }
        let mut qee_bit = 0;
        for instr in &program.instrs {
            match *instr {
                Instr::Alu(alu) => {
                    let reads_qee = alu.b == SrcB::Qee;
                    for p in 0..self.mem.len() {
                        let a = self.mem[p][alu.a as usize];
                        let b = match alu.b {
                            SrcB::Mem(b) => self.mem[p][b as usize],
                            SrcB::Const(v) => v,
                            SrcB::Qee => {
                                let load: &ppsl_compiler::arch::isa::QeeLoad =
                                    qee.expect("validated: QEE loaded");
                                let x = self.origin.0 + (p % w) as i64;
                                let y = self.origin.1 + (p / w) as i64;
                                (load.value(x, y) >> qee_bit) & 1 == 1
                            }
                        };
                        let c = self.carry[p];
                        let r = tt::eval(alu.f, a, b, c);
                        let g = tt::eval(alu.g, a, b, c);
                        if alu.unmasked || self.enable[p] {
                            match alu.d {
                                Dst::Mem(d) => self.mem[p][d as usize] = r,
                                Dst::Enable => self.enable[p] = r,
                                Dst::None => {}
                            }
                            self.carry[p] = g;
                        }
                    }
                    if reads_qee {
                        qee_bit += 1;
                    }
                }
                Instr::LoadQee(q) => {
                    qee = program.qee.get(q as usize);
                    qee_bit = 0;
                }
                Instr::StoreBlock { base, block } => {
                    for p in 0..self.mem.len() {
                        for i in 0..bb {
                            self.store[p][block as usize * bb + i] = self.mem[p][base as usize + i];
                        }
                    }
                }
                Instr::LoadBlock { base, block } => {
                    for p in 0..self.mem.len() {
                        for i in 0..bb {
                            self.mem[p][base as usize + i] = self.store[p][block as usize * bb + i];
                        }
                    }
                }
            }
        }
        Ok(self.machine.program_clocks(program))
    }

    fn read(bits: &[Vec<bool>], start: u32, width: u32, signed: bool) -> Vec<i64> {
        bits.iter()
            .map(|px| {
                let mut v: i64 = 0;
                for b in 0..width {
                    if px[(start + b) as usize] {
                        v |= 1 << b;
                    }
                }
                if signed && width < 64 && px[(start + width - 1) as usize] {
                    v -= 1 << width;
                }
                v
            })
            .collect()
    }

    /// Bits `start..start + width` of every pixel as integers.
    pub fn read_field(&self, start: u32, width: u32, signed: bool) -> Result<Vec<i64>, SimError> {
        if width == 0 || width > 64 || start + width > self.machine.memory_bits {
            return Err(SimError::Inspect("field outside memory".into()));
        }
        Ok(Self::read(&self.mem, start, width, signed))
    }

    /// Bits of every pixel's backing store.
    pub fn read_store_field(
        &self,
        start: u32,
        width: u32,
        signed: bool,
    ) -> Result<Vec<i64>, SimError> {
        if width == 0 || width > 64 || start + width > self.machine.backing_store_bits {
            return Err(SimError::Inspect("field outside the store".into()));
        }
        if self.store.is_empty() {
            return Ok(vec![0; self.mem.len()]);
        }
        Ok(Self::read(&self.store, start, width, signed))
    }

    /// Writes the low `width` bits of each value.
    pub fn write_field(&mut self, start: u32, width: u32, values: &[i64]) -> Result<(), SimError> {
        if width == 0
            || width > 64
            || start + width > self.machine.memory_bits
            || values.len() != self.mem.len()
        {
            return Err(SimError::Inspect("bad field write".into()));
        }
        for (px, &v) in self.mem.iter_mut().zip(values) {
            for b in 0..width {
                px[(start + b) as usize] = (v >> b) & 1 == 1;
            }
        }
        Ok(())
    }

    /// The enable register of every pixel.
    pub fn read_enable(&self) -> Vec<bool> {
        self.enable.clone()
    }

    /// Sets the enable register of every pixel.
    pub fn write_enable(&mut self, flags: &[bool]) -> Result<(), SimError> {
        if flags.len() != self.enable.len() {
            return Err(SimError::Inspect("bad enable write".into()));
        }
        self.enable.copy_from_slice(flags);
        Ok(())
    }

    /// The carry bit of every pixel.
    pub fn read_carry(&self) -> Vec<bool> {
        self.carry.clone()
    }

    /// Sets the carry bit of every pixel.
    pub fn write_carry(&mut self, flags: &[bool]) -> Result<(), SimError> {
        if flags.len() != self.carry.len() {
            return Err(SimError::Inspect("bad carry write".into()));
        }
        self.carry.copy_from_slice(flags);
        Ok(())
    }
}
