//! The allocation checker: re-verifies an allocated program at the bit level, independently
//! of how the allocator reasoned. It replays the virtual program beside the physical one and
//! checks, for every instruction:
//!
//! * the physical program is the virtual one with each address mapped through the placement
//!   (nothing else changed), and it passes [`Program::validate`] on the machine;
//! * every memory read of a virtual bit finds, in its physical bit, the last value written
//!   there by that same virtual bit — so nothing is read before it is written (G-buffer
//!   inputs count as written at the start) and no other value overwrote it in between;
//! * no two virtual bits that share a physical bit have overlapping lifetimes (first to last
//!   access; inputs from the start, outputs to the end);
//! * at the end, every output bit still holds its value;
//! * block moves ([`super::spill`]) happen at their window's place; a store remembers which
//!   virtual bit each memory bit held, and a load writes all `block_bits` bits, restoring a
//!   window bit only where the block holds the matching bit of the window stored there — so
//!   a reloaded value equals what was stored, and whatever else the load overwrote is gone
//!   (a later read of it fails).
//!
//! Every test that compiles a program runs it.

use std::fmt;

use super::alloc::Allocation;
use super::vprog::{Access, Role, VProgram};
use crate::arch::Machine;
use crate::arch::isa::{Addr, Dst, Instr, SrcB};

/// A violation found by [`check`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CheckError {
    /// The instruction (or the program's length for end-of-program checks).
    pub index: usize,
    pub message: String,
}

impl fmt::Display for CheckError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "instruction {}: {}", self.index, self.message)
    }
}

impl std::error::Error for CheckError {}

/// Checks `alloc` against the virtual program it came from.
pub fn check(v: &VProgram, alloc: &Allocation, machine: &Machine) -> Result<(), CheckError> {
    let err = |index: usize, message: String| Err(CheckError { index, message });
    if let Err(e) = alloc.program.validate(machine) {
        return err(e.index, e.message);
    }
    let n = v.program.instrs.len();
    if alloc.program.instrs.len() != n {
        return err(n, "the physical program has a different length".into());
    }
    let owner = v.field_of_addr();
    let name = |vb: Addr| -> String {
        match owner.get(vb as usize) {
            Some(&f) if f != u32::MAX => {
                let field = &v.fields[f as usize];
                format!("bit {} of `{}`", vb - field.start, field.name)
            }
            _ => format!("virtual bit {vb} (no field)"),
        }
    };
    // Physical address of each virtual bit.
    let mut phys = vec![None; v.virtual_bits() as usize];
    for (f, field) in v.fields.iter().enumerate() {
        for (i, &p) in alloc.placement[f].iter().enumerate() {
            phys[field.start as usize + i] = Some(p);
        }
    }
    let phys_of = |vb: Addr| phys.get(vb as usize).copied().flatten();
    let mem = machine.memory_bits as usize;
    // What each physical bit holds: the virtual bit that wrote it last.
    let mut holder: Vec<Option<Addr>> = vec![None; mem];
    for field in v.fields.iter().filter(|f| f.role == Role::Input) {
        for vb in field.start..field.start + field.width {
            if let Some(p) = phys_of(vb) {
                holder[p as usize] = Some(vb);
            }
        }
    }
    // Per backing-store block: the start of the window stored there and what it held.
    let mut stored: std::collections::HashMap<u16, Vec<bool>> = std::collections::HashMap::new();
    let block_bits = machine.block_bits;
    // The geometry pass's blocks hold the pinned inputs' bits from the start.
    for &(w, block) in &v.prestored {
        let meant = v.stored_bits(v.fields[w].start, block_bits);
        stored.insert(block, meant.iter().map(Option::is_some).collect());
    }
    // Lifetimes per virtual bit for the overlap check.
    let mut life: Vec<Option<(usize, usize)>> = vec![None; v.virtual_bits() as usize];
    for (t, (vi, pi)) in v
        .program
        .instrs
        .iter()
        .zip(&alloc.program.instrs)
        .enumerate()
    {
        let (va, pa) = match (vi, pi) {
            (Instr::Alu(va), Instr::Alu(pa)) => (va, pa),
            (
                &Instr::StoreBlock { base: vb, block },
                &Instr::StoreBlock {
                    base: pb,
                    block: pblock,
                },
            )
            | (
                &Instr::LoadBlock { base: vb, block },
                &Instr::LoadBlock {
                    base: pb,
                    block: pblock,
                },
            ) if block == pblock => {
                let window = v.block_bits(vb);
                let at = |k: u32| pb as usize + k as usize;
                let misplaced = window.is_empty()
                    || window
                        .clone()
                        .any(|b| phys_of(b as Addr).map(usize::from) != Some(at(b - window.start)));
                if misplaced {
                    return err(
                        t,
                        format!("a block move at m{pb} is not where its window was placed"),
                    );
                }
                if matches!(vi, Instr::StoreBlock { .. }) {
                    // The block keeps, per bit, which virtual bit the memory held, beside the
                    // bit the virtual program means to save there.
                    let content: Vec<Option<Addr>> = (0..block_bits)
                        .map(|k| holder.get(at(k)).copied().flatten())
                        .collect();
                    let meant = v.stored_bits(vb, block_bits);
                    for (c, m) in content.iter().zip(&meant) {
                        if let Some(b) = m
                            && c == m
                        {
                            stretch(&mut life, *b, t);
                        }
                    }
                    let ok: Vec<bool> = content
                        .iter()
                        .zip(&meant)
                        .map(|(c, m)| m.is_some() && c == m)
                        .collect();
                    stored.insert(block, ok);
                } else {
                    // All block_bits bits are written; a window bit holds its value only if
                    // the block saved what the virtual program meant to save there.
                    for k in 0..block_bits {
                        let Some(slot) = holder.get_mut(at(k)) else {
                            continue;
                        };
                        let vbit = window.start + k;
                        let restored = window.contains(&vbit)
                            && stored.get(&block).is_some_and(|ok| ok[k as usize]);
                        *slot = restored.then_some(vbit as Addr);
                        if restored {
                            stretch(&mut life, vbit as Addr, t);
                        }
                    }
                }
                continue;
            }
            (a, b) if a == b => continue,
            _ => return err(t, "the physical instruction is not the virtual one".into()),
        };
        let same_shape = va.f == pa.f
            && va.g == pa.g
            && va.unmasked == pa.unmasked
            && std::mem::discriminant(&va.b) == std::mem::discriminant(&pa.b)
            && std::mem::discriminant(&va.d) == std::mem::discriminant(&pa.d)
            && !matches!((va.b, pa.b), (SrcB::Const(x), SrcB::Const(y)) if x != y);
        if !same_shape {
            return err(t, "the physical instruction is not the virtual one".into());
        }
        let acc = Access::of(vi);
        let pacc = Access::of(pi);
        for (vr, pr) in acc.reads.iter().zip(&pacc.reads) {
            let (Some(vb), Some(pb)) = (vr, pr) else {
                continue;
            };
            if phys_of(*vb) != Some(*pb) {
                return err(
                    t,
                    format!(
                        "reads {} at m{pb}, which is not where it was placed",
                        name(*vb)
                    ),
                );
            }
            if holder[*pb as usize] != Some(*vb) {
                let what = match holder[*pb as usize] {
                    None => "nothing was written there".to_string(),
                    Some(other) if other == *vb => unreachable!(),
                    Some(other) => format!("{} was written there last", name(other)),
                };
                return err(t, format!("reads {} at m{pb}, but {what}", name(*vb)));
            }
            stretch(&mut life, *vb, t);
        }
        if let (Dst::Mem(vd), Dst::Mem(pd)) = (va.d, pa.d) {
            if phys_of(vd) != Some(pd) {
                return err(
                    t,
                    format!(
                        "writes {} at m{pd}, which is not where it was placed",
                        name(vd)
                    ),
                );
            }
            holder[pd as usize] = Some(vd);
            stretch(&mut life, vd, t);
        }
    }
    let last = n.saturating_sub(1);
    for field in &v.fields {
        for vb in field.start..field.start + field.width {
            match field.role {
                Role::Input => {
                    if let Some((_, e)) = life[vb as usize] {
                        life[vb as usize] = Some((0, e));
                    }
                }
                Role::Output => {
                    if let Some(p) = phys_of(vb) {
                        if holder[p as usize] != Some(vb) {
                            return err(
                                n,
                                format!("{} does not survive to the end of the program", name(vb)),
                            );
                        }
                        let s = life[vb as usize].map_or(0, |l| l.0);
                        life[vb as usize] = Some((s, last));
                    }
                }
                _ => {}
            }
        }
    }
    // Overlap: per physical bit, the lifetimes of the virtual bits placed there.
    let mut per_phys: Vec<Vec<(usize, usize, Addr)>> = vec![Vec::new(); mem];
    for (vb, l) in life.iter().enumerate() {
        if let (Some((s, e)), Some(p)) = (l, phys_of(vb as Addr)) {
            per_phys[p as usize].push((*s, *e, vb as Addr));
        }
    }
    for (p, list) in per_phys.iter_mut().enumerate() {
        list.sort_unstable();
        for pair in list.windows(2) {
            let (_, e0, a) = pair[0];
            let (s1, _, b) = pair[1];
            // Sharing one instruction is fine: it reads the old bit, then writes the new one
            // (the holder check above has verified the read).
            if s1 < e0 {
                return err(
                    s1,
                    format!("{} and {} are live at once in m{p}", name(a), name(b)),
                );
            }
        }
    }
    Ok(())
}

/// Extends a virtual bit's lifetime to instruction `t`.
fn stretch(life: &mut [Option<(usize, usize)>], vb: Addr, t: usize) {
    if let Some(slot) = life.get_mut(vb as usize) {
        *slot = Some(match *slot {
            None => (t, t),
            Some((s, _)) => (s, t),
        });
    }
}

#[cfg(test)]
mod tests {
    use super::super::alloc::allocate;
    use super::super::vprog::VField;
    use super::*;
    use crate::arch::isa::{Alu, Program, tt};
    use crate::span::Span;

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

    /// `t = !x` (4 bits), `o = t & x`: x is an input, o an output.
    fn program() -> VProgram {
        let mut p = Program::new();
        for i in 0..4 {
            p.alu(Alu::new(
                tt::NOT_A,
                tt::C,
                Dst::Mem(4 + i),
                i,
                SrcB::Const(false),
            ));
        }
        for i in 0..4 {
            p.alu(Alu::new(
                tt::AND,
                tt::C,
                Dst::Mem(8 + i),
                4 + i,
                SrcB::Mem(i),
            ));
        }
        VProgram {
            program: p,
            fields: vec![
                field("x", 0, 4, Role::Input),
                field("t", 4, 4, Role::Value),
                field("o", 8, 4, Role::Output),
            ],
            origins: Vec::new(),
            pins: Vec::new(),
            prestored: Vec::new(),
        }
    }

    #[test]
    fn accepts_the_allocators_work() {
        let v = program();
        let a = allocate(&v, &Machine::default()).unwrap();
        check(&v, &a, &Machine::default()).unwrap();
    }

    #[test]
    fn catches_a_clobbered_operand() {
        let v = program();
        let mut a = allocate(&v, &Machine::default()).unwrap();
        // Put t on top of x: t's first write destroys x before the second loop reads it.
        let x = a.placement[0].clone();
        a.placement[1] = x.clone();
        for (i, instr) in a.program.instrs.iter_mut().enumerate().take(4) {
            if let Instr::Alu(alu) = instr {
                alu.d = Dst::Mem(x[i]);
            }
        }
        for (i, instr) in a.program.instrs.iter_mut().enumerate().skip(4) {
            if let Instr::Alu(alu) = instr {
                alu.a = x[i - 4];
            }
        }
        let e = check(&v, &a, &Machine::default()).unwrap_err();
        assert!(e.message.contains("`x`"), "{e}");
    }

    #[test]
    fn catches_a_read_before_write() {
        let mut v = program();
        v.fields[0].role = Role::Value;
        let a = allocate(&v, &Machine::default()).unwrap();
        let e = check(&v, &a, &Machine::default()).unwrap_err();
        assert!(e.message.contains("nothing was written"), "{e}");
    }
}
