//! Liveness of a virtual-bit program: when each field is born and each of its bits dies, and
//! how many bits are live at each instruction. Allocation places fields by it; the spiller
//! chooses what to move to the backing store by it and keeps it current as it inserts code.
//!
//! Lifetimes come from the straight-line program itself. A field is *born* at its first
//! access (G-buffer inputs before the first instruction) and reserves its whole width from
//! then; each of its bits *dies* after its own last access (outputs at the end), so an
//! accumulator's low bits, or an input whose last read has passed, give their bits back at
//! once. The live bits at an instruction are the bits reserved there; the most of them is the
//! program's `peak_bits`.

use super::vprog::{Access, Role, VProgram};
use crate::arch::isa::Addr;

/// Per virtual bit: first and last access (instruction indices), `None` if never touched.
pub(super) fn bit_lifetimes(v: &VProgram) -> Vec<Option<(usize, usize)>> {
    let mut life: Vec<Option<(usize, usize)>> = vec![None; v.virtual_bits() as usize];
    let mut touch = |addr: Addr, t: usize| {
        if let Some(slot) = life.get_mut(addr as usize) {
            *slot = Some(match *slot {
                None => (t, t),
                Some((a, _)) => (a, t),
            });
        }
    };
    for (t, instr) in v.program.instrs.iter().enumerate() {
        let acc = Access::of(instr);
        for r in acc.reads.into_iter().flatten() {
            touch(r, t);
        }
        if let Some(w) = acc.write {
            touch(w, t);
        }
    }
    life
}

/// The lifetime of each field and of each of its bits, as allocation reserves them.
pub struct Lifetimes {
    /// Per field: birth instruction (`None` for a field never used). Inputs are born at 0.
    pub birth: Vec<Option<usize>>,
    /// Per virtual bit: the last instruction it is reserved at (inclusive).
    pub death: Vec<usize>,
}

/// Computes [`Lifetimes`].
pub fn lifetimes(v: &VProgram) -> Lifetimes {
    lifetimes_from(v, &bit_lifetimes(v))
}

/// [`Lifetimes`] from each virtual bit's first and last access (what [`bit_lifetimes`]
/// computes; the spiller keeps them up to date itself as it inserts code).
pub(super) fn lifetimes_from(v: &VProgram, life: &[Option<(usize, usize)>]) -> Lifetimes {
    let n = v.program.instrs.len();
    let last = n.saturating_sub(1);
    let mut birth = Vec::with_capacity(v.fields.len());
    let mut death = vec![0usize; v.virtual_bits() as usize];
    for f in &v.fields {
        let bits = f.start as usize..f.end() as usize;
        let first = bits.clone().filter_map(|b| life[b].map(|l| l.0)).min();
        let born = match f.role {
            Role::Input => Some(0),
            // A window is pinned; one only a block move touches still has its place.
            Role::Window => Some(first.unwrap_or(0)),
            _ => first,
        };
        birth.push(born);
        if let Some(b) = born {
            for bit in bits {
                death[bit] = match f.role {
                    Role::Output => last,
                    _ => life[bit].map_or(b, |l| l.1),
                };
            }
        }
    }
    Lifetimes { birth, death }
}

/// Bits reserved per instruction outside the window (windows are pinned apart): a
/// difference array over each field bit's reserved interval, summed.
pub(super) fn pressure(v: &VProgram, lt: &Lifetimes) -> Vec<u32> {
    let n = v.program.instrs.len();
    let mut diff = vec![0i64; n + 1];
    for (f, field) in v.fields.iter().enumerate() {
        if field.role == Role::Window || v.pinned(f).is_some() {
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
