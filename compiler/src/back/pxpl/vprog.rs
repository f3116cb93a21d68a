//! The lowering's output before allocation: a microcode [`Program`] whose memory addresses are
//! *virtual* — every bit of every value, temporary and scratch field the lowering asks for
//! gets a fresh virtual address that is never reused — plus the table of those fields and
//! the source span each instruction comes from. Allocation ([`super::alloc`]) maps virtual
//! bits to the machine's memory bits by their lifetimes; the checker ([`super::check`])
//! re-verifies the mapping.

use crate::arch::isa::{Addr, Instr, Program};
use crate::span::Span;

/// What a virtual field holds, which fixes its lifetime's ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Role {
    /// A G-buffer input: written by the geometry pass, so live from the program's start.
    Input,
    /// A stored result: live to the program's end (the runtime reads it afterwards).
    Output,
    /// An IR value or a temporary of the lowering.
    Value,
    /// Scratch bits a routine took and gave back.
    Scratch,
    /// A spill window ([`super::spill`]): 32 bits pinned to the top block of memory, through
    /// which a spilled value goes to and comes back from the backing store.
    Window,
}

/// One contiguous range of virtual bits.
#[derive(Debug, Clone, PartialEq)]
pub struct VField {
    /// A readable name (`N.x`, `normalize`, `mul scratch`).
    pub name: String,
    /// First virtual address.
    pub start: Addr,
    pub width: u16,
    pub signed: bool,
    pub role: Role,
    /// The source this field belongs to.
    pub span: Span,
}

impl VField {
    pub fn end(&self) -> u32 {
        u32::from(self.start) + u32::from(self.width)
    }
}

/// A program over virtual addresses.
#[derive(Debug, Clone, Default)]
pub struct VProgram {
    pub program: Program,
    pub fields: Vec<VField>,
    /// `(first instruction, span)`: instructions from `at` up to the next entry come from
    /// `span` (non-decreasing `at`).
    pub origins: Vec<(u32, Span)>,
    /// G-buffer inputs that the geometry pass leaves in the backing store, not in memory
    /// ([`super::spill`]): `(window field, input field, first bit within the block)`.
    pub pins: Vec<(usize, usize, u16)>,
    /// The blocks of those inputs: `(window field, backing-store block)`, stored before the
    /// program starts.
    pub prestored: Vec<(usize, u16)>,
}

impl VProgram {
    /// Total virtual bits handed out.
    pub fn virtual_bits(&self) -> u32 {
        self.fields.last().map_or(0, VField::end)
    }

    /// For every virtual address, the index of its field.
    pub fn field_of_addr(&self) -> Vec<u32> {
        let mut out = vec![u32::MAX; self.virtual_bits() as usize];
        for (i, f) in self.fields.iter().enumerate() {
            for a in f.start..f.start + f.width {
                out[a as usize] = i as u32;
            }
        }
        out
    }

    /// The virtual bits a block move at `base` touches: the window field starting there.
    pub fn block_bits(&self, base: Addr) -> std::ops::Range<u32> {
        match self.fields.iter().find(|f| f.start == base) {
            Some(f) => u32::from(f.start)..f.end(),
            None => 0..0,
        }
    }

    /// The virtual bits a store of the window starting at `base` means to save, per bit of
    /// the block: the pinned inputs there, or else the window's own bits.
    pub fn stored_bits(&self, base: Addr, block_bits: u32) -> Vec<Option<Addr>> {
        let mut out = vec![None; block_bits as usize];
        let Some(w) = self.fields.iter().position(|f| f.start == base) else {
            return out;
        };
        let pinned: Vec<_> = self.pins.iter().filter(|p| p.0 == w).collect();
        if pinned.is_empty() {
            for (k, slot) in out
                .iter_mut()
                .enumerate()
                .take(self.fields[w].width as usize)
            {
                *slot = Some(base + k as Addr);
            }
        }
        for &&(_, f, at) in &pinned {
            let field = &self.fields[f];
            for i in 0..field.width {
                if let Some(slot) = out.get_mut((at + i) as usize) {
                    *slot = Some(field.start + i);
                }
            }
        }
        out
    }

    /// Whether input field `f` starts in the backing store: `(block, first bit in it)`.
    pub fn pinned(&self, f: usize) -> Option<(u16, u16)> {
        let &(w, _, at) = self.pins.iter().find(|p| p.1 == f)?;
        let &(_, block) = self.prestored.iter().find(|p| p.0 == w)?;
        Some((block, at))
    }

    /// The span instruction `index` comes from.
    pub fn origin(&self, index: usize) -> Span {
        let at = self
            .origins
            .partition_point(|(start, _)| *start as usize <= index);
        if at == 0 {
            Span::default()
        } else {
            self.origins[at - 1].1
        }
    }
}

/// The memory bits one instruction reads and writes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Access {
    pub reads: [Option<Addr>; 2],
    pub write: Option<Addr>,
}

impl Access {
    /// What `instr`'s ALU part touches in memory (block moves: [`VProgram::block_bits`]).
    pub fn of(instr: &Instr) -> Access {
        match instr {
            Instr::Alu(alu) => {
                let (reads, write) = alu.memory_accesses();
                Access { reads, write }
            }
            _ => Access::default(),
        }
    }
}
