//! One region of a machine frame on the simulator: after the geometry pass, the G-buffer
//! `[0, G)` saved to the frame's backing-store blocks; then per shading pass present in the
//! region the saved G-buffer reloaded (before every pass but the first: block moves are
//! ungated, so a reload restores every pixel a previous pass overwrote), the enable set to
//! the pass's material ids ([`select_program`]), the pass run and its output codes read out.

use ppsl_compiler::arch::Machine;
use ppsl_compiler::arch::isa::{Alu, Dst, Instr, Program, SrcB, tt};

use crate::machine::raster::FrameLayout;

/// The frame's saved G-buffer: `blocks[i]` holds memory `[bases[i], bases[i] + block_bits)`;
/// `copies` are (a pass's G-buffer block, the frame's copy of it): the passes' own
/// backing-store fields, which another pass's spills may overwrite (block moves are ungated),
/// are copied once after the geometry pass and restored before each later pass reading them.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SavedGBuffer {
    /// G: the G-buffer bits saved, `[0, G)` (the largest on-chip extent of any pass's layout).
    pub bits: u32,
    pub bases: Vec<u16>,
    pub blocks: Vec<u16>,
    pub copies: Vec<(u16, u16)>,
    /// The block moves go through memory `[window, window + block_bits)`, below the reserve.
    pub window: u16,
}

impl SavedGBuffer {
    /// The blocks at the top of `machine`'s store that hold `[0, bits)`, below `limit` (the
    /// reserve's first bit), then the copies of `pass_blocks` below them. The last block's
    /// base is pulled down to `limit − block_bits` when `bits` is not a multiple of the block
    /// (it then saves a few bits twice). `None` when they do not fit.
    pub fn new(
        machine: &Machine,
        bits: u32,
        limit: u32,
        pass_blocks: &[u16],
    ) -> Option<SavedGBuffer> {
        let bb = machine.block_bits;
        if bb > limit {
            return (bits == 0 && pass_blocks.is_empty()).then(|| SavedGBuffer {
                bits,
                bases: Vec::new(),
                blocks: Vec::new(),
                copies: Vec::new(),
                window: 0,
            });
        }
        let count = bits.div_ceil(bb);
        let total = count + pass_blocks.len() as u32;
        let top = machine.store_blocks();
        if total > top {
            return None;
        }
        let bases = (0..count)
            .map(|i| (i * bb).min(limit - bb) as u16)
            .collect();
        let blocks = (0..count).map(|i| (top - 1 - i) as u16).collect();
        let copies = pass_blocks
            .iter()
            .enumerate()
            .map(|(j, &b)| (b, (top - 1 - count - j as u32) as u16))
            .collect();
        Some(SavedGBuffer {
            bits,
            bases,
            blocks,
            copies,
            window: (limit - bb) as u16,
        })
    }

    /// Every block the frame keeps for itself.
    pub fn reserved_blocks(&self) -> Vec<u16> {
        let mut v = self.blocks.clone();
        v.extend(self.copies.iter().map(|c| c.1));
        v
    }

    /// Stores the G-buffer to its blocks, then copies the passes' G-buffer blocks (through
    /// the window, which the G-buffer may overlap: reload before the next pass).
    pub fn store(&self) -> Program {
        let mut p = Program::new();
        for (&base, &block) in self.bases.iter().zip(&self.blocks) {
            p.instrs.push(Instr::StoreBlock { base, block });
        }
        for &(orig, copy) in &self.copies {
            p.instrs.push(Instr::LoadBlock {
                base: self.window,
                block: orig,
            });
            p.instrs.push(Instr::StoreBlock {
                base: self.window,
                block: copy,
            });
        }
        p
    }

    /// Restores the pass G-buffer blocks `blocks` from their copies, then reloads the
    /// on-chip G-buffer.
    pub fn reload(&self, blocks: &[u16]) -> Program {
        let mut p = Program::new();
        for &(orig, copy) in self.copies.iter().filter(|c| blocks.contains(&c.0)) {
            p.instrs.push(Instr::LoadBlock {
                base: self.window,
                block: copy,
            });
            p.instrs.push(Instr::StoreBlock {
                base: self.window,
                block: orig,
            });
        }
        for (&base, &block) in self.bases.iter().zip(&self.blocks) {
            p.instrs.push(Instr::LoadBlock { base, block });
        }
        p
    }
}

/// The enable of one pass: `E` = (material id ∈ `ids`). Per id, an unmasked load of `E`
/// with the first bit's equality, then a masked `E &= (bit == constant)` per further bit
/// (masked writes of `E` narrow it: the ISA's model), and a masked set of the carry, which
/// collects the OR of the ids; finally `E = C` and `C = 0`, unmasked. Clocks:
/// `ids × (material_bits + 1) + 2`, all unmasked or masked ALU instructions — no memory
/// written, so the G-buffer and the frame's bits are untouched.
pub fn select_program(layout: &FrameLayout, ids: &[u32]) -> Program {
    let mut p = Program::new();
    let alu = |f: u8, g: u8, d: Dst, a: u16, b: SrcB| Instr::Alu(Alu::new(f, g, d, a, b));
    // C = 0 in every pixel.
    p.instrs
        .push(alu(tt::ZERO, tt::ZERO, Dst::None, 0, SrcB::Const(false)).unmasked_instr());
    for &id in ids {
        for bit in 0..layout.material_bits {
            let a = layout.material_start + bit;
            let want = id >> bit & 1 == 1;
            // A == B: ¬(A ⊕ B), the carry unchanged.
            let instr = Alu::new(!tt::XOR, tt::C, Dst::Enable, a, SrcB::Const(want));
            p.instrs
                .push(Instr::Alu(if bit == 0 { instr.unmasked() } else { instr }));
        }
        // C |= 1 where enabled.
        p.instrs
            .push(alu(tt::ZERO, tt::ONE, Dst::None, 0, SrcB::Const(false)));
    }
    // E = C, then C = 0, in every pixel.
    p.instrs
        .push(alu(tt::C, tt::C, Dst::Enable, 0, SrcB::Const(false)).unmasked_instr());
    p.instrs
        .push(alu(tt::ZERO, tt::ZERO, Dst::None, 0, SrcB::Const(false)).unmasked_instr());
    p
}

/// An [`Instr::Alu`] made unmasked.
trait Unmasked {
    fn unmasked_instr(self) -> Instr;
}

impl Unmasked for Instr {
    fn unmasked_instr(self) -> Instr {
        match self {
            Instr::Alu(a) => Instr::Alu(a.unmasked()),
            other => other,
        }
    }
}

/// The clocks of the readout of `bits` output bit planes after a pass.
pub fn readout_clocks(machine: &Machine, bits: usize) -> u64 {
    bits as u64 * u64::from(machine.readout_clocks_per_bit)
}
