//! Spilling to the backing store, only when the program's peak exceeds memory: a rewrite of
//! the [`VProgram`] that inserts block moves, before allocation.
//!
//! When spilling is needed, the top `block_bits` (32) of memory become the *window*, reserved
//! for block moves, and the other bits must hold everything else. While some instruction has
//! more live bits than that, the first such instruction `t` picks, among the fields live
//! across `t` but not touched there, the one whose next use is farthest (Belady), and spills
//! up to 32 of its live bits: after their last use before `t` they are copied into the window
//! (one unmasked clock per bit, carry untouched) and stored as one block; before their next
//! use the block is loaded back into the window (a `LoadBlock` writes all 32 window bits) and
//! copied out into a fresh field that later instructions read instead. Window fields have
//! role [`Role::Window`] and are pinned to the window by allocation; a store or a load and its
//! copies form one sequence that no other spill is inserted into, so window contents never
//! overlap. Transfers cost `block_transfer_clocks` each in the clocks like any instruction.
//!
//! A program that cannot be brought under the budget (every live field is used at the peak,
//! or the store runs out of blocks) is the allocator's E0900 for the original peak.

use super::vprog::{Access, Role, VField, VProgram};
use crate::target::Machine;
use crate::target::isa::{Addr, Alu, Dst, Instr, SrcB, tt};

/// The rewritten program, or `None` when spilling cannot make it fit.
pub fn spill(v: &VProgram, machine: &Machine) -> Option<VProgram> {
    let block = machine.block_bits as usize;
    let mem = machine.memory_bits as usize;
    if mem <= block {
        return None;
    }
    let budget = (mem - block) as u32;
    let mut v = v.clone();
    // Per instruction: the spill sequence it belongs to (0: none).
    let mut seq: Vec<u32> = vec![0; v.program.instrs.len()];
    let mut blocks = 0u32;
    loop {
        let lt = super::alloc::lifetimes(&v);
        let live = pressure(&v, &lt);
        let Some(t) = live.iter().position(|&b| b > budget) else {
            return Some(v);
        };
        if blocks >= machine.store_blocks() {
            return None;
        }
        let uses = accesses(&v);
        // Candidates: (next use, bits, field, store position, load position).
        let mut best: Option<(usize, usize, usize, usize, usize)> = None;
        for (f, field) in v.fields.iter().enumerate() {
            if matches!(field.role, Role::Output | Role::Window) {
                continue;
            }
            let Some(born) = lt.birth[f] else { continue };
            if born > t {
                continue;
            }
            let u = &uses[f];
            if u.binary_search(&t).is_ok() {
                continue;
            }
            let after = u.partition_point(|&x| x < t);
            let Some(&next) = u.get(after) else { continue };
            let bits = (field.start as usize..field.end() as usize)
                .filter(|&b| lt.death[b] > t)
                .count()
                .min(block);
            if bits == 0 {
                continue;
            }
            // Store right after the last use before t (the program's start for an input not
            // read yet), load right before the next use, outside other spill sequences.
            let mut store = if after == 0 { 0 } else { u[after - 1] + 1 };
            while store > 0 && store < seq.len() && seq[store] != 0 && seq[store] == seq[store - 1]
            {
                store += 1;
            }
            let mut load = next;
            while load > 0 && load < seq.len() && seq[load] != 0 && seq[load] == seq[load - 1] {
                load -= 1;
            }
            if store > t || load <= t {
                continue;
            }
            let key = (next, bits);
            if best.is_none_or(|b| key > (b.0, b.1)) {
                best = Some((next, bits, f, store, load));
            }
        }
        let (_, _, f, store, load) = best?;
        let field = v.fields[f].clone();
        let bits: Vec<Addr> = (field.start..field.start + field.width)
            .filter(|&b| lt.death[b as usize] > t)
            .take(block)
            .collect();
        blocks += 1;
        insert_spill(&mut v, &mut seq, &field, &bits, store, load, blocks, machine);
    }
}

/// Bits reserved per instruction outside the window (windows are pinned apart).
fn pressure(v: &VProgram, lt: &super::alloc::Lifetimes) -> Vec<u32> {
    let n = v.program.instrs.len();
    let mut diff = vec![0i64; n + 1];
    for (f, field) in v.fields.iter().enumerate() {
        if field.role == Role::Window {
            continue;
        }
        let Some(b) = lt.birth[f] else { continue };
        for bit in field.start as usize..field.end() as usize {
            diff[b] += 1;
            diff[lt.death[bit] + 1] -= 1;
        }
    }
    let mut run = 0i64;
    diff.iter()
        .take(n)
        .map(|d| {
            run += d;
            run as u32
        })
        .collect()
}

/// Per field: the sorted instruction indices that touch it.
fn accesses(v: &VProgram) -> Vec<Vec<usize>> {
    let owner = v.field_of_addr();
    let mut out = vec![Vec::new(); v.fields.len()];
    for (t, instr) in v.program.instrs.iter().enumerate() {
        let acc = Access::of(instr);
        for a in acc.reads.into_iter().flatten().chain(acc.write) {
            if let Some(&f) = owner.get(a as usize)
                && f != u32::MAX
            {
                let list = &mut out[f as usize];
                if list.last() != Some(&t) {
                    list.push(t);
                }
            }
        }
    }
    out
}

/// A copy of bit `from` to `to` in every PE, carry untouched.
fn copy(from: Addr, to: Addr) -> Instr {
    Instr::Alu(Alu::new(tt::A, tt::C, Dst::Mem(to), from, SrcB::Const(false)).unmasked())
}

#[allow(clippy::too_many_arguments)]
fn insert_spill(
    v: &mut VProgram,
    seq: &mut Vec<u32>,
    field: &VField,
    bits: &[Addr],
    store: usize,
    load: usize,
    block: u32,
    machine: &Machine,
) {
    let wb = machine.block_bits as u16;
    let new_field = |v: &mut VProgram, name: String, width: u16, role: Role| -> Addr {
        let start = v.virtual_bits() as Addr;
        v.fields.push(VField {
            name,
            start,
            width,
            signed: field.signed,
            role,
            span: field.span,
        });
        start
    };
    let out = new_field(v, format!("spill {}", field.name), wb, Role::Window);
    let inw = new_field(v, format!("reload {}", field.name), wb, Role::Window);
    let reloaded = new_field(v, field.name.clone(), bits.len() as u16, Role::Value);
    let block = (block - 1) as u16;
    let mut store_seq: Vec<Instr> = bits
        .iter()
        .enumerate()
        .map(|(i, &b)| copy(b, out + i as Addr))
        .collect();
    store_seq.push(Instr::StoreBlock { base: out, block });
    let mut load_seq = vec![Instr::LoadBlock { base: inw, block }];
    load_seq.extend(
        (0..bits.len()).map(|i| copy(inw + i as Addr, reloaded + i as Addr)),
    );
    // Later accesses of the spilled bits read the reloaded field.
    let rename = |a: Addr| match bits.iter().position(|&b| b == a) {
        Some(i) => reloaded + i as Addr,
        None => a,
    };
    for instr in &mut v.program.instrs[load..] {
        if let Instr::Alu(alu) = instr {
            alu.a = rename(alu.a);
            if let SrcB::Mem(b) = alu.b {
                alu.b = SrcB::Mem(rename(b));
            }
            if let Dst::Mem(d) = alu.d {
                alu.d = Dst::Mem(rename(d));
            }
        }
    }
    let id = seq.iter().copied().max().unwrap_or(0) + 1;
    let (ns, nl) = (store_seq.len(), load_seq.len());
    // Load first (the later position), so the store position stays valid.
    v.program.instrs.splice(load..load, load_seq);
    seq.splice(load..load, std::iter::repeat_n(id + 1, nl));
    v.program.instrs.splice(store..store, store_seq);
    seq.splice(store..store, std::iter::repeat_n(id, ns));
    for o in &mut v.origins {
        let at = o.0 as usize;
        if at > load || (at == load && load > 0) {
            o.0 += nl as u32;
        }
        if at > store || (at == store && store > 0) {
            o.0 += ns as u32;
        }
    }
    // Keep the notes' instruction indices in step (labels and comments of the lowering).
    for n in &mut v.program.notes {
        let at = n.at as usize;
        if at > load {
            n.at += nl as u32;
        }
        if at > store {
            n.at += ns as u32;
        }
    }
}
