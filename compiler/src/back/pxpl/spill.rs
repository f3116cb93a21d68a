//! Spilling to the backing store, only when the program's peak exceeds memory: a rewrite of
//! the [`VProgram`] that inserts block moves, before allocation.
//!
//! When spilling is needed, the top `block_bits` (32) of memory become the *window*, reserved
//! for block moves, and the other bits must hold everything else. While some instruction has
//! more live bits than that, the first such instruction `t` picks, among the fields live
//! across `t` but not touched there, the one whose next use is farthest (Belady, weighed by
//! the bits freed), and spills
//! up to 32 of its live bits: after their last use before `t` they are copied into the window
//! (one unmasked clock per bit, carry untouched) and stored as one block; before their next
//! use the block is loaded back into the window (a `LoadBlock` writes all 32 window bits) and
//! copied out into a fresh field that later instructions read instead. Window fields have
//! role [`Role::Window`] and are pinned to the window by allocation; a store or a load and its
//! copies form one sequence that no other spill is inserted into, so window contents never
//! overlap. Transfers cost `block_transfer_clocks` each in the clocks like any instruction.
//!
//! A G-buffer larger than the budget does not fit in memory before the program starts: the
//! inputs used last are then packed into 32-bit blocks that the geometry pass stores in the
//! backing store ([`VProgram::prestored`]; the G-buffer layout says which block and bit), and
//! each is reloaded before its first use like a spilled value.
//!
//! A program that cannot be brought under the budget (every live field is used at the peak,
//! or the store runs out of blocks) is the allocator's E0900 for the original peak. Spills are
//! numbered in the order they are made; [`number_blocks`] then gives each the lowest block
//! free at its store, so blocks are reused once reloaded.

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
    // Spills are inserted after this position (past the start's store of pinned inputs).
    let first = pin_inputs(&mut v, &mut seq, &mut blocks, budget, machine)?;
    loop {
        let lt = super::alloc::lifetimes(&v);
        let live = super::alloc::pressure(&v, &lt);
        let Some(t) = live.iter().position(|&b| b > budget) else {
            return number_blocks(&mut v, machine).then_some(v);
        };
        if blocks >= MAX_SPILLS {
            return None;
        }
        let uses = accesses(&v);
        // Candidates: (next use, bits, field, store position, load position).
        let mut best: Option<(usize, usize, usize, usize, usize)> = None;
        for (f, field) in v.fields.iter().enumerate() {
            if matches!(field.role, Role::Output | Role::Window) || v.pinned(f).is_some() {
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
            let mut store = if after == 0 { first } else { u[after - 1] + 1 };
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
            // Belady's farthest next use, weighed by the bits it frees (a one-bit flag used
            // at the end is not worth a block transfer while a wide value waits nearer).
            let key = (next - t) * bits;
            if best.is_none_or(|b| key > b.0) {
                best = Some((key, bits, f, store, load));
            }
        }
        let (_, _, f, store, load) = best?;
        let field = v.fields[f].clone();
        let bits: Vec<Addr> = (field.start..field.start + field.width)
            .filter(|&b| lt.death[b as usize] > t)
            .take(block)
            .collect();
        if !has_room(&v, machine) {
            return None;
        }
        blocks += 1;
        insert_spill_at(
            &mut v,
            &mut seq,
            &field,
            &bits,
            Some(store),
            load,
            blocks,
            0,
            machine,
        );
    }
}

/// Whether one more spill's fields (two windows and the reloaded field, at most one block
/// each) fit in the virtual address space: a program spilled that far does not fit.
fn has_room(v: &VProgram, machine: &Machine) -> bool {
    v.virtual_bits() as usize + 3 * machine.block_bits as usize <= Addr::MAX as usize
}

/// A bound on the spills of one program, so a hopeless one ends (each spill moves at least
/// one bit out of the over-full instruction).
const MAX_SPILLS: u32 = 4096;

/// Gives each spill a backing-store block: the lowest one free at its store (a block is free
/// again after its load). `false` when the store has too few blocks.
fn number_blocks(v: &mut VProgram, machine: &Machine) -> bool {
    let mut last_load: std::collections::HashMap<u16, usize> = std::collections::HashMap::new();
    for (i, instr) in v.program.instrs.iter().enumerate() {
        if let Instr::LoadBlock { block, .. } = instr {
            last_load.insert(*block, i);
        }
    }
    let mut free: Vec<bool> = vec![true; machine.store_blocks() as usize];
    let mut given: std::collections::HashMap<u16, u16> = std::collections::HashMap::new();
    // The geometry pass's blocks first: they are in the store from the start.
    for (_, block) in &mut v.prestored {
        let Some(k) = free.iter().position(|&f| f) else {
            return false;
        };
        free[k] = false;
        given.insert(*block, k as u16);
        *block = k as u16;
    }
    for (i, instr) in v.program.instrs.iter_mut().enumerate() {
        match instr {
            Instr::StoreBlock { block, .. } => {
                let Some(k) = free.iter().position(|&f| f) else {
                    return false;
                };
                free[k] = false;
                given.insert(*block, k as u16);
                *block = k as u16;
            }
            Instr::LoadBlock { block, .. } => {
                let Some(&k) = given.get(block) else {
                    return false;
                };
                if last_load.get(block) == Some(&i) {
                    free[k as usize] = true;
                }
                *block = k;
            }
            _ => {}
        }
    }
    true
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

/// A spill of `bits` (stored at `store`, when given, from window bit 0 on) reloaded at
/// `load` from window bits `at..`.
#[allow(clippy::too_many_arguments)]
fn insert_spill_at(
    v: &mut VProgram,
    seq: &mut Vec<u32>,
    field: &VField,
    bits: &[Addr],
    store: Option<usize>,
    load: usize,
    block: u32,
    at: u16,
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
    let out = match store {
        Some(_) => new_field(v, format!("spill {}", field.name), wb, Role::Window),
        None => 0,
    };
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
    load_seq.extend((0..bits.len()).map(|i| copy(inw + at + i as Addr, reloaded + i as Addr)));
    // Later accesses of the spilled bits read the reloaded field.
    // `bits` ascend (a field's bits, filtered), so a binary search finds an address's slot.
    let rename = |a: Addr| match bits.binary_search(&a) {
        Ok(i) => reloaded + i as Addr,
        Err(_) => a,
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
    let nl = load_seq.len();
    // Load first (the later position), so the store position stays valid.
    v.program.instrs.splice(load..load, load_seq);
    seq.splice(load..load, std::iter::repeat_n(id + 1, nl));
    shift(v, load, nl);
    if let Some(store) = store {
        let ns = store_seq.len();
        v.program.instrs.splice(store..store, store_seq);
        seq.splice(store..store, std::iter::repeat_n(id, ns));
        shift(v, store, ns);
    }
}

/// Keeps origins and notes in step with `count` instructions inserted at `at` (they belong to
/// the code before them).
fn shift(v: &mut VProgram, at: usize, count: usize) {
    for o in &mut v.origins {
        let start = o.0 as usize;
        if start > at || (start == at && at > 0) {
            o.0 += count as u32;
        }
    }
    for n in &mut v.program.notes {
        if n.at as usize > at {
            n.at += count as u32;
        }
    }
}

/// When the G-buffer alone exceeds the budget: the inputs used last (Belady) go to the
/// backing store instead of memory — the geometry pass stores them there, packed into
/// 32-bit blocks — and each is reloaded before its first use. Returns the first position
/// later spills may use.
fn pin_inputs(
    v: &mut VProgram,
    seq: &mut Vec<u32>,
    blocks: &mut u32,
    budget: u32,
    machine: &Machine,
) -> Option<usize> {
    let total: u32 = v
        .fields
        .iter()
        .filter(|f| f.role == Role::Input)
        .map(|f| u32::from(f.width))
        .sum();
    if total <= budget {
        return Some(0);
    }
    let uses = accesses(v);
    let mut inputs: Vec<usize> = (0..v.fields.len())
        .filter(|&f| v.fields[f].role == Role::Input && !uses[f].is_empty())
        .collect();
    inputs.sort_by_key(|&f| std::cmp::Reverse(uses[f][0]));
    let wb = machine.block_bits as u16;
    let mut over = total - budget;
    // Per block: (window field, bits used); first fit.
    let mut packed: Vec<(usize, u16)> = Vec::new();
    for f in inputs {
        if over == 0 {
            break;
        }
        let w = v.fields[f].width;
        if w > wb {
            continue;
        }
        let k = match packed.iter().position(|&(_, used)| used + w <= wb) {
            Some(k) => k,
            None => {
                let start = v.virtual_bits() as Addr;
                let window = v.fields.len();
                v.fields.push(VField {
                    name: format!("G-buffer block {}", packed.len()),
                    start,
                    width: wb,
                    signed: false,
                    role: Role::Window,
                    span: v.fields[f].span,
                });
                *blocks += 1;
                v.prestored.push((window, (*blocks - 1) as u16));
                packed.push((window, 0));
                packed.len() - 1
            }
        };
        v.pins.push((packed[k].0, f, packed[k].1));
        packed[k].1 += w;
        over = over.saturating_sub(u32::from(w));
    }
    if over > 0 {
        return None;
    }
    // Reload each before its first use (later inputs first, so earlier positions hold).
    let mut order: Vec<(usize, u16)> = v.pins.iter().map(|p| (p.1, 0)).collect();
    // Nothing was inserted since `uses` was taken (the pins only add window fields).
    order.sort_by_key(|&(f, _)| std::cmp::Reverse(uses[f][0]));
    for (f, _) in order {
        let field = v.fields[f].clone();
        let first = accesses(v)[f][0];
        let (block, at) = v.pinned(f)?;
        if !has_room(v, machine) {
            return None;
        }
        insert_reload_of_pinned(v, seq, &field, block, at, first, machine);
    }
    Some(0)
}

/// The reload half of a spill, for an input the geometry pass stored in `block` at `at`.
fn insert_reload_of_pinned(
    v: &mut VProgram,
    seq: &mut Vec<u32>,
    field: &VField,
    block: u16,
    at: u16,
    load: usize,
    machine: &Machine,
) {
    // The block's bits `at..at + width` are the input's: the reload copies those out.
    let bits: Vec<Addr> = (field.start..field.start + field.width).collect();
    insert_spill_at(
        v,
        seq,
        field,
        &bits,
        None,
        load,
        u32::from(block) + 1,
        at,
        machine,
    );
}
