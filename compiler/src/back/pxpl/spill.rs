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
//! copied out into a fresh field that later instructions read instead. A value narrower than
//! a block takes a partner that fits beside it (`partner`): both are copied into the window
//! before one store and out after one reload, stored once both are final and reloaded before
//! the earlier next use. Window fields have
//! role [`Role::Window`] and are pinned to the window by allocation; a store or a load and its
//! copies form one sequence that no other spill is inserted into, so window contents never
//! overlap. Transfers cost `block_transfer_clocks` each in the clocks like any instruction;
//! on a machine that overlaps them with ALU work, [`super::transfers`] places them after
//! allocation.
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
//!
//! Speed: a shader may take a few hundred spills, so the loop must not rescan the program
//! after each. A `Tracker` keeps each field's accesses and each bit's first and last access
//! and updates them where a spill changes them (the renamed instructions, the inserted
//! copies, the positions past the insertion); debug builds check it against a rescan before
//! the first eight choices, every 32nd one and the end. The choices, and so the programs, are
//! those the rescan would give.

use super::vprog::{Access, Role, VField, VProgram};
use crate::arch::Machine;
use crate::arch::isa::{Addr, Alu, Dst, Instr, SrcB, tt};

/// The rewritten program, or `None` when spilling cannot make it fit.
pub fn spill(v: &VProgram, machine: &Machine) -> Option<VProgram> {
    let block = machine.block_bits as usize;
    let mem = machine.memory_bits as usize;
    if mem <= block {
        return None;
    }
    let budget = (mem - block) as u32;
    let mut v = v.clone();
    let mut tr = Tracker::new(&v);
    let mut blocks = 0u32;
    // Spills are inserted after this position (past the start's store of pinned inputs).
    let first = pin_inputs(&mut v, &mut tr, &mut blocks, budget, machine)?;
    loop {
        tr.sync(&v);
        // The rescan is the whole program's cost: on every spill it made a debug compile of
        // a shader with hundreds of spills quadratic (one random shader took 18 s, nearly
        // all of it here). The first spills and then every 32nd are checked, and the last.
        #[cfg(debug_assertions)]
        if blocks < 8 || blocks.is_multiple_of(32) {
            tr.assert_matches(&v);
        }
        let lt = super::liveness::lifetimes_from(&v, &tr.life);
        let live = super::liveness::pressure(&v, &lt);
        let Some(t) = live.iter().position(|&b| b > budget) else {
            #[cfg(debug_assertions)]
            tr.assert_matches(&v);
            return number_blocks(&mut v, machine).then_some(v);
        };
        if blocks >= MAX_SPILLS {
            return None;
        }
        let uses = &tr.uses;
        let seq = &tr.seq;
        // Candidates: (next use, bits, field, store position, load position).
        let mut candidates: Vec<(usize, usize, usize, usize, usize)> = Vec::new();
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
            candidates.push((key, bits, f, store, load));
        }
        // The first of the farthest (the order a scan keeping the largest gives).
        let best = candidates
            .iter()
            .copied()
            .reduce(|b, c| if c.0 > b.0 { c } else { b });
        let (_, width, f, store, load) = best?;
        let partner = partner(&candidates, (width, f, load), t, block);
        let spilled_bits = |f: usize| -> Vec<Addr> {
            let field = &v.fields[f];
            (field.start..field.start + field.width)
                .filter(|&b| lt.death[b as usize] > t)
                .take(block)
                .collect()
        };
        let bits = spilled_bits(f);
        let partner_bits = partner.map(|p| (p, spilled_bits(p.2)));
        if !has_room(&v, machine) {
            return None;
        }
        blocks += 1;
        // Stored together once both are final and neither is read again before `t`;
        // reloaded together before the first next use.
        let (store, load) = match partner {
            Some(p) => (store.max(p.3), load.min(p.4)),
            None => (store, load),
        };
        let joined = tr.insert_spill_at(
            &mut v,
            f,
            &bits,
            Some(store),
            load,
            blocks,
            0,
            None,
            machine,
        );
        if let Some((p, pbits)) = partner_bits {
            tr.sync(&v);
            tr.insert_spill_at(
                &mut v,
                p.2,
                &pbits,
                Some(joined.store_end - 1),
                joined.load_end,
                blocks,
                bits.len() as u16,
                Some(joined),
                machine,
            );
        }
    }
}

/// The value that shares the block of the spill of `chosen` = (its bits, field, reload
/// position) at the over-full instruction `t`: a candidate whose bits fit beside it, reloaded
/// with it at the earlier of the two reloads — the one freeing the most bits until then, as
/// long as that does not bring the chosen value back in less than half its time out (a
/// value used again soon is not worth dragging a far one back for).
fn partner(
    candidates: &[(usize, usize, usize, usize, usize)],
    chosen: (usize, usize, usize),
    t: usize,
    block: usize,
) -> Option<(usize, usize, usize, usize, usize)> {
    let (width, f, load) = chosen;
    if !PACK {
        return None;
    }
    candidates
        .iter()
        .copied()
        .filter(|c| c.2 != f && c.1 + width <= block)
        .filter(|c| 4 * (c.4.min(load) - t) >= 3 * (c.4.max(load) - t))
        .map(|c| ((c.4.min(load) - t) * c.1, c))
        .reduce(|b, c| if c.0 > b.0 { c } else { b })
        .map(|(_, c)| c)
}

/// Whether spilled values narrower than a block share one.
const PACK: bool = true;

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
#[cfg(debug_assertions)]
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

/// Every memory address an ALU instruction names — operands it does not read included, since
/// renaming a spilled bit rewrites those too.
fn named(instr: &Instr) -> impl Iterator<Item = Addr> {
    let (a, b, d) = match instr {
        Instr::Alu(alu) => (
            Some(alu.a),
            match alu.b {
                SrcB::Mem(b) => Some(b),
                _ => None,
            },
            match alu.d {
                Dst::Mem(d) => Some(d),
                _ => None,
            },
        ),
        _ => (None, None, None),
    };
    [a, b, d].into_iter().flatten()
}

/// Inserts `p` into the sorted, duplicate-free `list`.
fn insert_sorted(list: &mut Vec<usize>, p: usize) {
    // Mostly appended: the first scan records instructions in order.
    match list.last() {
        None => list.push(p),
        Some(&l) if l < p => list.push(p),
        Some(&l) if l == p => {}
        Some(_) => {
            if let Err(i) = list.binary_search(&p) {
                list.insert(i, p);
            }
        }
    }
}

/// What the spill loop asks of the program after every spill — each field's accesses, each
/// bit's first and last access, the spill sequences — kept up to date as spills are
/// inserted instead of recomputed from the whole program each time (that rescan was most of
/// the compile time of a shader with many spills). A spill changes these only locally: the
/// spilled bits' later accesses move to the reloaded field, the inserted copies add a few
/// accesses, and positions from the store on shift by the inserted lengths.
struct Tracker {
    /// Per virtual bit: its field (`u32::MAX`: none).
    owner: Vec<u32>,
    /// Per virtual bit: first and last access ([`super::liveness::bit_lifetimes`]).
    life: Vec<Option<(usize, usize)>>,
    /// Per field: the sorted instructions that access it ([`Access`]).
    uses: Vec<Vec<usize>>,
    /// Per field: the sorted instructions that name one of its bits in any operand.
    named: Vec<Vec<usize>>,
    /// Per instruction: the spill sequence it belongs to (0: none).
    seq: Vec<u32>,
    /// The highest sequence number given.
    seq_max: u32,
}

impl Tracker {
    fn new(v: &VProgram) -> Tracker {
        let mut tr = Tracker {
            owner: Vec::new(),
            life: Vec::new(),
            uses: Vec::new(),
            named: Vec::new(),
            seq: vec![0; v.program.instrs.len()],
            seq_max: 0,
        };
        tr.sync(v);
        for t in 0..v.program.instrs.len() {
            tr.record(v, t);
        }
        tr
    }

    /// Takes in fields added since (fresh ones, not accessed yet).
    fn sync(&mut self, v: &VProgram) {
        let bits = v.virtual_bits() as usize;
        self.owner.resize(bits, u32::MAX);
        self.life.resize(bits, None);
        for f in self.uses.len()..v.fields.len() {
            let field = &v.fields[f];
            for a in field.start as usize..field.end() as usize {
                self.owner[a] = f as u32;
            }
            self.uses.push(Vec::new());
            self.named.push(Vec::new());
        }
    }

    /// Adds instruction `t`'s accesses (positions of other instructions already final).
    fn record(&mut self, v: &VProgram, t: usize) {
        let instr = &v.program.instrs[t];
        let acc = Access::of(instr);
        for a in acc.reads.into_iter().flatten().chain(acc.write) {
            if let Some(slot) = self.life.get_mut(a as usize) {
                *slot = Some(match *slot {
                    None => (t, t),
                    Some((first, last)) => (first.min(t), last.max(t)),
                });
            }
            if let Some(&f) = self.owner.get(a as usize)
                && f != u32::MAX
            {
                insert_sorted(&mut self.uses[f as usize], t);
            }
        }
        for a in named(instr) {
            if let Some(&f) = self.owner.get(a as usize)
                && f != u32::MAX
            {
                insert_sorted(&mut self.named[f as usize], t);
            }
        }
    }

    /// Checks the kept state against a recomputation from the program (debug builds).
    #[cfg(debug_assertions)]
    fn assert_matches(&self, v: &VProgram) {
        assert_eq!(self.uses, accesses(v), "spill tracker: accesses");
        assert_eq!(
            self.life,
            super::liveness::bit_lifetimes(v),
            "spill tracker: lifetimes"
        );
        assert_eq!(self.seq.len(), v.program.instrs.len());
    }

    /// A spill of field `f`'s `bits` (stored at `store`, when given, from window bit `at` on)
    /// reloaded at `load` from window bits `at..`. With `join`, the bits share the block of a
    /// spill already inserted: its copies go into that spill's window before its store (at
    /// `store`, the store's position) and out of its reload window after its copies (at
    /// `load`), no transfer of their own.
    #[allow(clippy::too_many_arguments)]
    fn insert_spill_at(
        &mut self,
        v: &mut VProgram,
        f: usize,
        bits: &[Addr],
        store: Option<usize>,
        load: usize,
        block: u32,
        at: u16,
        join: Option<Joined>,
        machine: &Machine,
    ) -> Joined {
        self.sync(v);
        let field = v.fields[f].clone();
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
        let out = match (join, store) {
            (Some(j), _) => j.out,
            (None, Some(_)) => new_field(v, format!("spill {}", field.name), wb, Role::Window),
            (None, None) => 0,
        };
        let inw = match join {
            Some(j) => j.inw,
            None => new_field(v, format!("reload {}", field.name), wb, Role::Window),
        };
        let reloaded = new_field(v, field.name.clone(), bits.len() as u16, Role::Value);
        let rf = v.fields.len() - 1;
        self.sync(v);
        let block = (block - 1) as u16;
        // Only bits that hold a value at the store are stored and reloaded: a field written
        // from its top bit down (a quotient) is live across a spill point before its low
        // bits are written, and copying those would read memory nothing wrote (the
        // allocation check refused such programs as an internal error). They are renamed
        // like the others; their first access after the reload is their first write.
        // (An input holds its G-buffer value from the start.)
        let holds: Vec<bool> = match store {
            Some(st) => bits
                .iter()
                .map(|&b| {
                    field.role == Role::Input || self.life[b as usize].is_some_and(|l| l.0 < st)
                })
                .collect(),
            // A pinned input: the geometry pass stored every bit.
            None => vec![true; bits.len()],
        };
        let mut store_seq: Vec<Instr> = bits
            .iter()
            .enumerate()
            .filter(|&(i, _)| holds[i])
            .map(|(i, &b)| copy(b, out + at + i as Addr))
            .collect();
        let mut load_seq = Vec::new();
        if join.is_none() {
            store_seq.push(Instr::StoreBlock { base: out, block });
            load_seq.push(Instr::LoadBlock { base: inw, block });
        }
        load_seq.extend(
            (0..bits.len())
                .filter(|&i| holds[i])
                .map(|i| copy(inw + at + i as Addr, reloaded + i as Addr)),
        );

        // Later accesses of the spilled bits read the reloaded field. Only instructions that
        // name a bit of `f` can change. `bits` ascend (a field's bits, filtered), so a binary
        // search finds an address's slot.
        let rename = |a: Addr| match bits.binary_search(&a) {
            Ok(i) => reloaded + i as Addr,
            Err(_) => a,
        };
        let from = self.named[f].partition_point(|&p| p < load);
        let renamed = self.named[f].split_off(from);
        for &p in &renamed {
            if let Instr::Alu(alu) = &mut v.program.instrs[p] {
                alu.a = rename(alu.a);
                if let SrcB::Mem(b) = alu.b {
                    alu.b = SrcB::Mem(rename(b));
                }
                if let Dst::Mem(d) = alu.d {
                    alu.d = Dst::Mem(rename(d));
                }
            }
        }
        // Those instructions' accesses and names, split between `f` and the reloaded field
        // (still in the positions before insertion).
        let ufrom = self.uses[f].partition_point(|&p| p < load);
        self.uses[f].truncate(ufrom);
        let owner = &self.owner;
        let of = |a: Addr, g: usize| owner.get(a as usize) == Some(&(g as u32));
        for &p in &renamed {
            let instr = &v.program.instrs[p];
            let acc = Access::of(instr);
            let accessed = |g: usize| {
                acc.reads
                    .into_iter()
                    .flatten()
                    .chain(acc.write)
                    .any(|a| of(a, g))
            };
            if accessed(f) {
                self.uses[f].push(p);
            }
            if accessed(rf) {
                self.uses[rf].push(p);
            }
            if named(instr).any(|a| of(a, f)) {
                self.named[f].push(p);
            }
            if named(instr).any(|a| of(a, rf)) {
                self.named[rf].push(p);
            }
        }
        // A spilled bit's accesses from `load` on are its reloaded bit's now; its last
        // access before is found among the field's (none lie between store and load).
        for (i, &b) in bits.iter().enumerate() {
            let old = self.life[b as usize];
            let r = reloaded as usize + i;
            // A reloaded bit's first access is its reload copy (recorded below), or for a
            // bit that held nothing, its own first access.
            self.life[r] = if holds[i] {
                old.filter(|l| l.1 >= load).map(|l| (l.1, l.1))
            } else {
                old
            };
            self.life[b as usize] = match old {
                Some((first, _)) if first < load => {
                    let last = self.uses[f][..ufrom].iter().rev().copied().find(|&p| {
                        let acc = Access::of(&v.program.instrs[p]);
                        acc.reads
                            .into_iter()
                            .flatten()
                            .chain(acc.write)
                            .any(|a| a == b)
                    });
                    last.map(|last| (first, last))
                }
                _ => None,
            };
        }

        // Positions from the store on move past the inserted code.
        let ns = if store.is_some() { store_seq.len() } else { 0 };
        let nl = load_seq.len();
        let s = store.unwrap_or(load);
        // Branch-free: this runs over every later position after every spill.
        let moved = |p: usize| p + usize::from(p >= s) * ns + usize::from(p >= load) * nl;
        for list in self.uses.iter_mut().chain(self.named.iter_mut()) {
            // Most fields are done before the store: skip them without a search.
            if list.last().is_none_or(|&l| l < s) {
                continue;
            }
            let k = list.partition_point(|&p| p < s);
            for p in &mut list[k..] {
                *p = moved(*p);
            }
        }
        for (first, last) in self.life.iter_mut().flatten() {
            *first = moved(*first);
            *last = moved(*last);
        }

        let (store_id, load_id) = match join {
            Some(j) => (j.store_seq, j.load_seq),
            None => (self.seq_max + 1, self.seq_max + 2),
        };
        // Load first (the later position), so the store position stays valid.
        v.program.instrs.splice(load..load, load_seq);
        self.seq
            .splice(load..load, std::iter::repeat_n(load_id, nl));
        shift(v, load, nl);
        if let Some(store) = store {
            v.program.instrs.splice(store..store, store_seq);
            self.seq
                .splice(store..store, std::iter::repeat_n(store_id, ns));
            shift(v, store, ns);
        }
        self.seq_max = self.seq_max.max(load_id);
        // The inserted code's own accesses.
        let load_at = load + ns;
        for t in (s..s + ns).chain(load_at..load_at + nl) {
            self.record(v, t);
        }
        Joined {
            out,
            inw,
            store_seq: store_id,
            load_seq: load_id,
            store_end: store.map_or(0, |st| st + ns),
            load_end: load_at + nl,
        }
    }
}

/// A spill's block as another value joins it: its windows, its sequences, and where its
/// store sequence and its reload copies end.
#[derive(Debug, Clone, Copy)]
struct Joined {
    out: Addr,
    inw: Addr,
    store_seq: u32,
    load_seq: u32,
    /// One past the store sequence (the `StoreBlock`'s position + 1).
    store_end: usize,
    /// One past the reload's copies.
    load_end: usize,
}

/// A copy of bit `from` to `to` in every PE, carry untouched.
fn copy(from: Addr, to: Addr) -> Instr {
    Instr::Alu(Alu::new(tt::A, tt::C, Dst::Mem(to), from, SrcB::Const(false)).unmasked())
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
    tr: &mut Tracker,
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
    let uses = &tr.uses;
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
        let first = tr.uses[f][0];
        let (block, at) = v.pinned(f)?;
        if !has_room(v, machine) {
            return None;
        }
        insert_reload_of_pinned(v, tr, f, block, at, first, machine);
    }
    Some(0)
}

/// The reload half of a spill, for input field `f` that the geometry pass stored in `block`
/// at `at`.
fn insert_reload_of_pinned(
    v: &mut VProgram,
    tr: &mut Tracker,
    f: usize,
    block: u16,
    at: u16,
    load: usize,
    machine: &Machine,
) {
    // The block's bits `at..at + width` are the input's: the reload copies those out.
    let field = &v.fields[f];
    let bits: Vec<Addr> = (field.start..field.start + field.width).collect();
    tr.insert_spill_at(
        v,
        f,
        &bits,
        None,
        load,
        u32::from(block) + 1,
        at,
        None,
        machine,
    );
}
