//! Placing backing-store transfers for a machine whose transfers overlap ALU work
//! (`overlap_transfers`): a reordering of the allocated program that changes neither its
//! meaning nor its clocks on the serial machine (there a transfer costs its clocks wherever
//! it stands), and hides the channel behind independent work on the overlapped one.
//!
//! The timing model ([`Timing`]) interlocks: an ALU instruction on the block a transfer still
//! moves waits for it, and a transfer waits for the one before. So each transfer is moved up,
//! past instructions that do not touch its block (and, for a store, do not write the bits
//! its copies read), to the earliest place where the channel is free by then:
//!
//! * a reload (`LoadBlock`) is issued long before the copies out of the window that follow
//!   it, so the block has arrived when they run;
//! * a store goes up with the copies into the window before it (plain unmasked copies that
//!   keep the carry: independent of carry, enable and the QEE) to just after the last write of
//!   what they copy, so the channel is free earlier for the next transfer.
//!
//! No transfer passes another (one channel, and a reload must follow its block's store), and
//! the rest of the program keeps its order.

use crate::arch::Machine;
use crate::arch::isa::{Alu, Dst, Instr, Program, SrcB, Timing, tt};

/// A reorder of a program.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Schedule {
    /// Position → index in the original program.
    pub order: Vec<usize>,
    /// Per original index: whether it moved (a transfer or a copy that went with its store);
    /// the others keep their relative order.
    pub moved: Vec<bool>,
}

impl Schedule {
    /// `items` (one per instruction) in the new order.
    pub fn permute<T: Clone>(&self, items: &[T]) -> Vec<T> {
        self.order.iter().map(|&k| items[k].clone()).collect()
    }

    /// Per original index: its position in the new order.
    pub fn new_positions(&self) -> Vec<usize> {
        let mut at = vec![0usize; self.order.len()];
        for (p, &k) in self.order.iter().enumerate() {
            at[k] = p;
        }
        at
    }
}

/// The new order of `program`'s instructions with each transfer moved up as far as its
/// dependences allow and the channel makes worth it, timed on `machine` with overlapped
/// transfers.
pub fn schedule(program: &Program, machine: &Machine) -> Schedule {
    let m = Machine {
        overlap_transfers: true,
        ..machine.clone()
    };
    let instrs = &program.instrs;
    let block = m.block_bits;
    let mut out: Vec<usize> = Vec::with_capacity(instrs.len());
    // The timing state before each placed instruction, and after the last.
    let mut before: Vec<Timing> = Vec::with_capacity(instrs.len());
    let mut timing = Timing::default();
    // Nothing moves above the last transfer placed.
    let mut floor = 0usize;
    let mut moved = vec![false; instrs.len()];
    for (i, instr) in instrs.iter().enumerate() {
        let (base, store) = match *instr {
            Instr::StoreBlock { base, .. } => (u32::from(base), true),
            Instr::LoadBlock { base, .. } => (u32::from(base), false),
            _ => {
                before.push(timing.clone());
                timing.step(&m, instr);
                out.push(i);
                continue;
            }
        };
        let range = base..base + block;
        // A store takes along the copies into its block just before it.
        let copies = if store {
            out[floor..]
                .iter()
                .rev()
                .take_while(|&&k| is_copy_into(&instrs[k], &range))
                .count()
        } else {
            0
        };
        let start = out.len() - copies;
        let sources: Vec<u32> = out[start..]
            .iter()
            .filter_map(|&k| match instrs[k] {
                Instr::Alu(alu) => Some(u32::from(alu.a)),
                _ => None,
            })
            .collect();
        let passable = |x: &Instr| match x {
            Instr::Alu(alu) => !alu.touches(range.clone()) && !writes_any(alu, &sources),
            Instr::LoadQee(_) => true,
            Instr::StoreBlock { .. } | Instr::LoadBlock { .. } => false,
        };
        let mut earliest = start;
        while earliest > floor && passable(&instrs[out[earliest - 1]]) {
            earliest -= 1;
        }
        // The earliest place where the channel is free (earlier only waits there instead).
        let clock_at = |p: usize| before.get(p).map_or(timing.clock, |t| t.clock);
        let free = timing.channel_free_at;
        let at = (earliest..=start)
            .find(|&p| clock_at(p) >= free)
            .unwrap_or(start);
        let group: Vec<usize> = out[start..].iter().copied().chain([i]).collect();
        if at < start {
            for &k in &group {
                moved[k] = true;
            }
        }
        moved[i] = true;
        out.truncate(start);
        let passed: Vec<usize> = out.drain(at..).collect();
        out.extend(group.iter().copied());
        out.extend(passed);
        // Re-time from the move on.
        timing = before.get(at).cloned().unwrap_or(timing);
        before.truncate(at);
        for &k in &out[at..] {
            before.push(timing.clone());
            timing.step(&m, &instrs[k]);
        }
        floor = at + group.len();
    }
    Schedule { order: out, moved }
}

/// Whether `instr` is a plain copy (unmasked, carry kept, from memory or a constant) into a
/// bit of `range`: it can move wherever its source holds the same value.
fn is_copy_into(instr: &Instr, range: &std::ops::Range<u32>) -> bool {
    matches!(instr, Instr::Alu(Alu { f: tt::A, g: tt::C, b: SrcB::Const(_), d: Dst::Mem(d), unmasked: true, .. })
        if range.contains(&u32::from(*d)))
}

/// Whether `alu` writes one of the bits `bits`.
fn writes_any(alu: &Alu, bits: &[u32]) -> bool {
    matches!(alu.d, Dst::Mem(d) if bits.contains(&u32::from(d)))
}

/// Origins (first instruction of each source span's code, ascending) after a reorder: each
/// starts where the first instruction of its code that kept its place went (the moved
/// transfers and copies then count for the span they landed in).
pub fn remap_origins(
    origins: &[(u32, crate::span::Span)],
    schedule: &Schedule,
) -> Vec<(u32, crate::span::Span)> {
    let n = schedule.order.len();
    let new_pos = schedule.new_positions();
    // The first instruction at or after each old index that kept its place.
    let mut next_stay = vec![n; n + 1];
    for k in (0..n).rev() {
        next_stay[k] = if schedule.moved[k] {
            next_stay[k + 1]
        } else {
            k
        };
    }
    origins
        .iter()
        .map(|&(at, span)| {
            let k = next_stay[(at as usize).min(n)];
            let p = if k == n { n } else { new_pos[k] };
            (p as u32, span)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arch::isa::Addr;

    fn copy(from: Addr, to: Addr) -> Instr {
        Instr::Alu(Alu::new(tt::A, tt::C, Dst::Mem(to), from, SrcB::Const(false)).unmasked())
    }

    fn add(d: Addr, a: Addr) -> Instr {
        Instr::Alu(Alu::new(
            tt::SUM,
            tt::CARRY,
            Dst::Mem(d),
            a,
            SrcB::Mem(a + 1),
        ))
    }

    fn machine() -> Machine {
        Machine {
            overlap_transfers: true,
            ..Machine::default()
        }
    }

    #[test]
    fn a_reload_is_issued_early_and_a_store_leaves_after_its_last_write() {
        let m = machine();
        let mut p = Program::new();
        // x (bits 0, 1) final; 100 clocks of other work that reads it; store x; 100 more;
        // reload; copy out and use.
        p.instrs.push(add(0, 10));
        p.instrs.push(add(1, 10));
        for k in 0..100 {
            p.instrs.push(add(20 + (k % 50), 0));
        }
        p.instrs.push(copy(0, 176));
        p.instrs.push(copy(1, 177));
        p.instrs.push(Instr::StoreBlock {
            base: 176,
            block: 0,
        });
        for k in 0..100 {
            p.instrs.push(add(20 + (k % 50), 30));
        }
        p.instrs.push(Instr::LoadBlock {
            base: 176,
            block: 0,
        });
        p.instrs.push(copy(176, 2));
        p.instrs.push(copy(177, 3));
        p.instrs.push(add(4, 2));
        let serial = Machine::default();
        let naive = m.program_clocks(&p);
        let s = schedule(&p, &m);
        let order = s.order.clone();
        let mut sorted = order.clone();
        sorted.sort_unstable();
        assert_eq!(
            sorted,
            (0..p.instrs.len()).collect::<Vec<_>>(),
            "a permutation"
        );
        let q = Program {
            instrs: s.permute(&p.instrs),
            ..p.clone()
        };
        // The store group right after bits 0 and 1 are final; the reload 65 clocks after it.
        assert_eq!(&order[..5], &[0, 1, 102, 103, 104]);
        let load = order.iter().position(|&k| k == 205).unwrap();
        assert_eq!(load, 5 + 64);
        assert_eq!(serial.program_clocks(&q), serial.program_clocks(&p));
        // Unscheduled: the reload's 64 clocks stall the copies. Scheduled: both hidden.
        assert_eq!(naive, 205 + 1 + 64 + 3);
        assert_eq!(m.program_clocks(&q), 2 + 2 + 1 + 200 + 1 + 3);
    }

    #[test]
    fn transfers_keep_their_order_and_their_block_dependences() {
        let m = machine();
        let mut p = Program::new();
        p.instrs.push(Instr::StoreBlock {
            base: 176,
            block: 0,
        });
        p.instrs.push(add(5, 176));
        p.instrs.push(add(6, 7));
        p.instrs.push(Instr::LoadBlock {
            base: 176,
            block: 1,
        });
        let order = schedule(&p, &m).order;
        // The read of the store's block waits for it (clock 66); the reload passes the
        // independent add (the channel is free by then) but not that read, nor the store.
        assert_eq!(order, vec![0, 1, 3, 2]);
        // A store's copies do not pass the write of their source.
        let mut p = Program::new();
        p.instrs.push(add(0, 10));
        p.instrs.push(add(30, 31));
        p.instrs.push(copy(0, 176));
        p.instrs.push(Instr::StoreBlock {
            base: 176,
            block: 0,
        });
        assert_eq!(schedule(&p, &m).order, vec![0, 2, 3, 1]);
    }
}
