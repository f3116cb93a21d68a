//! Allocation of the machine's memory bits: maps every virtual bit of a [`VProgram`] to a
//! physical bit of pixel memory, over the lifetimes of [`super::liveness`]: allocation
//! succeeds exactly when the program's peak of live bits fits in memory.
//!
//! Placement sweeps the program once: a field born at instruction `t` takes the lowest run of
//! free bits of its width (first fit), or — when memory is too fragmented for a run but has
//! enough free bits — the lowest free bits one by one (an ALU instruction addresses single
//! bits, so a field need not be contiguous; inputs are placed first and always are). Bits
//! dying at `t` are freed after `t`'s births, so a result never shares a bit with an operand
//! of its own instruction.
//!
//! A program whose peak exceeds memory is spilled to the backing store ([`super::spill`],
//! then allocated again by the pipeline, [`super::allocate_spilling`]); one that does not
//! fit even so is an error (E0900) naming the source line where memory peaks and the values
//! live there with their sizes.

use super::liveness::{lifetimes, pressure};
use super::vprog::{Role, VProgram};
use crate::arch::Machine;
use crate::arch::isa::{Addr, Dst, Instr, Program, SrcB};
use crate::diag::{Code, Diagnostic};
use crate::span::Span;

/// The result of allocation.
#[derive(Debug, Clone)]
pub struct Allocation {
    /// The program with physical addresses (notes and QEE loads kept).
    pub program: Program,
    /// Per virtual field: the physical address of each bit (empty for a field never used).
    pub placement: Vec<Vec<Addr>>,
    /// Per instruction: bits live there.
    pub live_bits: Vec<u32>,
    /// The most bits live at once, and the first instruction where that happens.
    pub peak_bits: u32,
    pub peak_at: usize,
}

impl Allocation {
    /// Whether field `f`'s bits are one run `start..start + width`, and its start.
    pub fn contiguous_start(&self, f: usize) -> Option<Addr> {
        let bits = &self.placement[f];
        let first = *bits.first()?;
        bits.iter()
            .enumerate()
            .all(|(i, &a)| a as usize == first as usize + i)
            .then_some(first)
    }
}

/// Why allocation failed: more bits live at `at` than memory holds.
#[derive(Debug, Clone, PartialEq)]
pub struct OutOfMemory {
    pub peak_bits: u32,
    pub memory_bits: u32,
    /// The instruction where memory peaks and its source.
    pub at: usize,
    pub span: Span,
    /// `(field name, live bits)` at the peak, largest first.
    pub live: Vec<(String, u32)>,
    /// Spilling to the backing store was tried and did not make it fit.
    pub spilled: bool,
}

impl OutOfMemory {
    pub fn to_diagnostic(&self) -> Diagnostic {
        let listed: Vec<String> = self
            .live
            .iter()
            .take(12)
            .map(|(name, bits)| format!("{name} ({bits} bits)"))
            .collect();
        let more = self.live.len().saturating_sub(12);
        let mut d = Diagnostic::new(
            Code::OutOfMemory,
            self.span,
            format!(
                "the shader needs {} bits of pixel memory here, more than the machine's {}",
                self.peak_bits, self.memory_bits
            ),
        )
        .with_label("memory peaks while computing this")
        .with_note(format!(
            "live here: {}{}",
            listed.join(", "),
            if more > 0 {
                format!(" and {more} more")
            } else {
                String::new()
            }
        ));
        if self.spilled {
            d = d.with_note(
                "spilling to the backing store does not make it fit: the values used together here (or the G-buffer) need more than the memory outside the 32-bit transfer window",
            );
        }
        d = d.with_note(
            "use fewer or narrower values here (a tighter declared range needs fewer bits), or a machine with more memory (--bits N)",
        );
        d
    }
}

/// Maps `v` onto `machine`'s memory. A program with spill windows ([`Role::Window`]) has them
/// pinned to the top `block_bits` of memory and the rest allocated below.
pub fn allocate(v: &VProgram, machine: &Machine) -> Result<Allocation, Box<OutOfMemory>> {
    let n = v.program.instrs.len();
    let lt = lifetimes(v);
    let windowed = v.fields.iter().any(|f| f.role == Role::Window);
    let window = if windowed {
        machine.block_bits.min(machine.memory_bits) as usize
    } else {
        0
    };
    let mem = machine.memory_bits as usize - window;
    let live_bits: Vec<u32> = pressure(v, &lt)
        .into_iter()
        .map(|bits| bits + window as u32)
        .collect();
    let (peak_at, peak_bits) = live_bits
        .iter()
        .enumerate()
        .max_by_key(|&(i, &b)| (b, std::cmp::Reverse(i)))
        .map_or((0, 0), |(i, &b)| (i, b));
    if peak_bits as usize > mem + window {
        let mut live: Vec<(String, u32)> = v
            .fields
            .iter()
            .enumerate()
            .filter_map(|(f, field)| {
                let b = lt.birth[f]?;
                let bits = (field.start as usize..field.end() as usize)
                    .filter(|&bit| b <= peak_at && peak_at <= lt.death[bit])
                    .count() as u32;
                (bits > 0).then(|| (field.name.clone(), bits))
            })
            .collect();
        live.sort_by_key(|l| std::cmp::Reverse(l.1));
        return Err(Box::new(OutOfMemory {
            peak_bits,
            memory_bits: machine.memory_bits,
            at: peak_at,
            span: v.origin(peak_at),
            live,
            spilled: false,
        }));
    }

    // Births and deaths by instruction.
    let mut born_at: Vec<Vec<usize>> = vec![Vec::new(); n.max(1)];
    for (f, b) in lt.birth.iter().enumerate() {
        if let Some(b) = b {
            born_at[*b].push(f);
        }
    }
    // Inputs first (in declaration order), so they take one run from bit 0.
    for list in &mut born_at {
        list.sort_by_key(|&f| (v.fields[f].role != Role::Input, f));
    }
    let mut dying_at: Vec<Vec<u32>> = vec![Vec::new(); n.max(1)];
    for (f, field) in v.fields.iter().enumerate() {
        if lt.birth[f].is_some() {
            for bit in field.start as u32..field.end() {
                dying_at[lt.death[bit as usize]].push(bit);
            }
        }
    }
    let mut free = vec![true; mem];
    let mut phys = vec![Addr::MAX; v.virtual_bits() as usize];
    let mut placement = vec![Vec::new(); v.fields.len()];
    for t in 0..n.max(1) {
        for &f in &born_at[t] {
            let field = &v.fields[f];
            let w = field.width as usize;
            let bits = if field.role == Role::Window {
                (mem..mem + w.min(window)).map(|a| a as Addr).collect()
            } else if v.pinned(f).is_some() {
                // In the backing store from the start, not in memory.
                Vec::new()
            } else {
                first_fit(&free, w).unwrap_or_else(|| scattered(&free, w))
            };
            for (i, &p) in bits.iter().enumerate() {
                if let Some(slot) = free.get_mut(p as usize) {
                    *slot = false;
                }
                phys[field.start as usize + i] = p;
            }
            placement[f] = bits;
        }
        for &bit in &dying_at[t] {
            let p = phys[bit as usize];
            if (p as usize) < mem {
                free[p as usize] = true;
            }
        }
    }
    let map = |a: Addr| phys.get(a as usize).copied().filter(|&p| p != Addr::MAX);
    let mut program = v.program.clone();
    for instr in &mut program.instrs {
        match instr {
            Instr::Alu(alu) => {
                alu.a = map(alu.a).unwrap_or(0);
                if let SrcB::Mem(b) = alu.b {
                    alu.b = SrcB::Mem(map(b).unwrap_or(0));
                }
                if let Dst::Mem(d) = alu.d {
                    alu.d = Dst::Mem(map(d).unwrap_or(0));
                }
            }
            Instr::StoreBlock { base, .. } | Instr::LoadBlock { base, .. } => {
                *base = mem as Addr;
            }
            Instr::LoadQee(_) => {}
        }
    }
    Ok(Allocation {
        program,
        placement,
        live_bits,
        peak_bits,
        peak_at,
    })
}

/// The lowest run of `w` free bits.
fn first_fit(free: &[bool], w: usize) -> Option<Vec<Addr>> {
    if w == 0 {
        return Some(Vec::new());
    }
    let mut run = 0;
    for (i, &f) in free.iter().enumerate() {
        run = if f { run + 1 } else { 0 };
        if run == w {
            let start = i + 1 - w;
            return Some((start..=i).map(|a| a as Addr).collect());
        }
    }
    None
}

/// The lowest `w` free bits (the pressure check guarantees there are enough).
fn scattered(free: &[bool], w: usize) -> Vec<Addr> {
    free.iter()
        .enumerate()
        .filter(|(_, f)| **f)
        .map(|(i, _)| i as Addr)
        .take(w)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::super::vprog::VField;
    use super::*;
    use crate::arch::isa::{Alu, tt};

    fn field(name: &str, start: Addr, width: u16, role: Role) -> VField {
        VField {
            name: name.into(),
            start,
            width,
            signed: false,
            role,
            span: Span::default(),
        }
    }

    /// `z = x + y` bit by bit (virtual x at 0, y at 8, z at 16), then `w = z` copied.
    fn adder() -> VProgram {
        let mut p = Program::new();
        for i in 0..8 {
            let f = if i == 0 { tt::XOR } else { tt::SUM };
            p.alu(Alu::new(
                f,
                tt::CARRY,
                Dst::Mem(16 + i),
                i,
                SrcB::Mem(8 + i),
            ));
        }
        for i in 0..8 {
            p.alu(Alu::new(
                tt::A,
                tt::C,
                Dst::Mem(24 + i),
                16 + i,
                SrcB::Const(false),
            ));
        }
        VProgram {
            program: p,
            fields: vec![
                field("x", 0, 8, Role::Input),
                field("y", 8, 8, Role::Input),
                field("z", 16, 8, Role::Value),
                field("w", 24, 8, Role::Output),
            ],
            origins: Vec::new(),
            pins: Vec::new(),
            prestored: Vec::new(),
        }
    }

    #[test]
    fn inputs_first_and_bits_reused_after_last_use() {
        let v = adder();
        let a = allocate(&v, &Machine::default()).unwrap();
        assert_eq!(a.contiguous_start(0), Some(0));
        assert_eq!(a.contiguous_start(1), Some(8));
        // z is born at instruction 0 while x and y are all live: it goes above them.
        assert_eq!(a.contiguous_start(2), Some(16));
        // w is born at instruction 8, when x and y are dead: it reuses bit 0 on.
        assert_eq!(a.contiguous_start(3), Some(0));
        assert_eq!(a.peak_bits, 24);
        super::super::check::check(&v, &a, &Machine::default()).unwrap();
    }

    #[test]
    fn too_little_memory_names_the_peak() {
        let v = adder();
        let m = Machine {
            memory_bits: 20,
            ..Machine::default()
        };
        let e = allocate(&v, &m).unwrap_err();
        assert_eq!(e.peak_bits, 24);
        assert_eq!(e.at, 0);
        assert_eq!(e.live[0].1, 8);
        let d = e.to_diagnostic();
        assert_eq!(d.code, Code::OutOfMemory);
        assert!(d.message.contains("24 bits"), "{}", d.message);
    }
}
