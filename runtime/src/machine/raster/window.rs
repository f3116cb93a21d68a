//! G-buffer fields kept in the backing store, written by the geometry pass: per region, each
//! backing-store block some material present there keeps fields in gets a *window* — 32
//! bits of pixel memory that stand in for the block for the whole pass. Every primitive
//! writes its block fields into the window like any field (masked, under its final enable),
//! and at the end of the pass each window is stored to its block once.
//!
//! Why this shape: `StoreBlock` is not gated by the enable bit, so a block cannot take one
//! primitive's pixels alone. Load–modify–store per primitive (load the block into a window,
//! masked writes, store it back) costs `2 × block_transfer_clocks` per block per primitive;
//! a second raster pass per block re-streams every primitive's edges and depth (an equality
//! test against the z-buffer) before the same masked writes, and still needs a window to
//! store from. Keeping the window loaded across the region's primitives costs one store per
//! block per region and nothing per primitive, the least any scheme can pay (the field writes
//! are the same in all three). The store starts the region zeroed, so no initial load is
//! needed: a pixel's window bits are the visible primitive's where its material keeps fields
//! there, and unspecified elsewhere, like the G-buffer bits of another material.
//!
//! **Where the windows are, and why they are free.** `[G, G + 32·n)`, G the first bit above
//! every material's on-chip G-buffer (`[0, G)`, shared: a pixel holds one material) and below
//! the frame's reserve `[memory_bits − R, memory_bits)` (the z-buffer and material id). The
//! geometry pass writes nothing else there: edges and depth tests use the QEE and the enable
//! bit, the depth write goes to the reserve, fields to `[0, G)`. The one exception is a
//! sphere's per-pixel routine, which works in the bits above the G-buffer: for it the windows
//! count as G-buffer (its routine gets `G + 32·n` as the G-buffer's end); where that leaves
//! it no room, the windows' bits are saved to scratch blocks at the top of the store around it
//! (blocks the frame's saved G-buffer fills only after the geometry pass; 32-bit spans, the
//! last pulled down to end at the reserve, since a load writes all 32), which a sphere whose
//! own per-pixel fields (normal, `depth`) live in a block cannot do: E1213.
//!
//! **Where they do not fit side by side**, every block shares one *transient* window, the 32
//! bits at G ([`Windows::transient`]): a primitive whose material keeps block fields loads
//! each such block into it, writes that block's fields, and stores it back
//! ([`Windows::around`]) — the load–modify–store above, paid only in those regions. Nothing
//! lives in it between primitives, so its load (all 32 bits of every pixel) clobbers nothing
//! and a sphere's routine has the bits above G (what it makes per pixel must be on chip:
//! E1213). A frame whose G-buffer leaves not even those 32 bits below the reserve is refused
//! with E1210 naming the field.

use ppsl_compiler::arch::Machine;
use ppsl_compiler::arch::isa::{Addr, Instr, Program};

use super::fields::FieldPlan;

/// The windows of one region's geometry pass.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Windows {
    /// (store block, the window's first memory bit), by block.
    pub windows: Vec<(u16, Addr)>,
    /// The first bit above the windows' used bits (G when there are none).
    pub end: Addr,
    /// The first bit above the last window's whole 32 bits.
    pub span_end: u32,
    /// Whether every block shares one window loaded, written and stored back per primitive
    /// ([`Windows::transient`]) instead of a window of its own for the whole pass.
    pub transient: bool,
}

impl Windows {
    /// Windows for `blocks` — (block, the bits `[0, used)` of it some field uses), sorted,
    /// unique — from bit `gbuffer_end` up, their used bits below `limit` (the reserve's first
    /// bit) and one after another: a window's unused top may overlap the next window or the
    /// reserve, since a store only reads it (those bits of the block are no field's).
    /// `Err(block)` names the first block that has no room.
    pub fn new(
        blocks: &[(u16, u16)],
        gbuffer_end: Addr,
        limit: Addr,
        machine: &Machine,
    ) -> Result<Windows, u16> {
        let bb = machine.block_bits;
        let mut windows = Vec::with_capacity(blocks.len());
        let mut at = u32::from(gbuffer_end);
        let mut span_end = at;
        for &(b, used) in blocks {
            let used = u32::from(used).min(bb);
            if at + used > u32::from(limit) || at + bb > machine.memory_bits {
                return Err(b);
            }
            windows.push((b, at as Addr));
            span_end = at + bb;
            at += used;
        }
        Ok(Windows {
            windows,
            end: at as Addr,
            span_end,
            transient: false,
        })
    }

    /// One window for every block, `[gbuffer_end, gbuffer_end + 32)`, that a primitive
    /// writing block fields takes in turn per block — loaded from the block, written under
    /// the primitive's enable, stored back ([`Windows::around`]): the load–modify–store of
    /// the module doc, for regions whose blocks' used bits do not fit side by side. Nothing
    /// stays there between primitives (`end` is `gbuffer_end`), so the load, which writes
    /// all 32 bits of every pixel, clobbers nothing; the window must end at `limit` (the
    /// reserve) at most. `None` when it does not.
    pub fn transient(
        blocks: &[(u16, u16)],
        gbuffer_end: Addr,
        limit: Addr,
        machine: &Machine,
    ) -> Option<Windows> {
        let (at, bb) = (u32::from(gbuffer_end), machine.block_bits);
        if bb == 0 || at + bb > u32::from(limit) || at + bb > machine.memory_bits {
            return None;
        }
        Some(Windows {
            windows: blocks.iter().map(|&(b, _)| (b, gbuffer_end)).collect(),
            end: gbuffer_end,
            span_end: at + bb,
            transient: true,
        })
    }

    /// `emit` (which writes fields of `block` into its window) as the window needs it: a
    /// transient window is loaded from the block first and stored back after; a pass-long
    /// one needs nothing.
    pub fn around<R>(
        &self,
        p: &mut Program,
        block: u16,
        emit: impl FnOnce(&mut Program) -> R,
    ) -> R {
        let base = self.base(block).filter(|_| self.transient);
        if let Some(base) = base {
            p.instrs.push(Instr::LoadBlock { base, block });
        }
        let r = emit(p);
        if let Some(base) = base {
            p.instrs.push(Instr::StoreBlock { base, block });
        }
        r
    }

    /// Whether there are any.
    pub fn is_empty(&self) -> bool {
        self.windows.is_empty()
    }

    /// The window of `block`.
    pub fn base(&self, block: u16) -> Option<Addr> {
        self.windows
            .iter()
            .find(|(b, _)| *b == block)
            .map(|&(_, base)| base)
    }

    /// Moves every block field of `plans` to its window (`start` becomes a memory bit).
    /// Every block a plan names has a window (they were made from the same layouts).
    pub fn relocate(&self, plans: &mut [FieldPlan]) {
        for f in plans {
            if let Some(base) = f.block.and_then(|b| self.base(b)) {
                f.start += base;
            }
        }
    }

    /// Stores each window to its block: the end of the pass (transient windows were stored
    /// by each primitive).
    pub fn store(&self, p: &mut Program) {
        if self.transient {
            return;
        }
        for &(block, base) in &self.windows {
            p.instrs.push(Instr::StoreBlock { base, block });
        }
    }

    /// Saves the windows' used bits `[first window, end)` to scratch blocks at the top of the
    /// store (`save`), or loads them back: 32-bit spans from the first window up, the last
    /// pulled down to end at `limit` (the reserve's first bit) so that a load never writes
    /// the reserve; spans saved at one moment may overlap (each load then writes the same
    /// saved values), and none reaches below the windows (a load would undo a sphere's
    /// G-buffer writes). `None` when the windows' bits are not within one span of `limit`
    /// or the store has too few blocks above `low` (the blocks a sphere's routine may store
    /// the G-buffer to).
    pub fn scratch(
        &self,
        p: &mut Program,
        machine: &Machine,
        low: u32,
        limit: Addr,
        save: bool,
    ) -> Option<()> {
        let bb = machine.block_bits;
        let Some(&(_, first)) = self.windows.first() else {
            return Some(());
        };
        let (first, end, limit) = (u32::from(first), u32::from(self.end), u32::from(limit));
        if first + bb > limit {
            return None;
        }
        let spans: Vec<u32> = (0..)
            .map(|i| first + i * bb)
            .take_while(|&b| b < end)
            .map(|b| b.min(limit - bb))
            .collect();
        let top = machine.store_blocks();
        if top < low + spans.len() as u32 {
            return None;
        }
        for (i, &base) in spans.iter().enumerate() {
            let (base, block) = (base as Addr, (top - 1 - i as u32) as u16);
            p.instrs.push(if save {
                Instr::StoreBlock { base, block }
            } else {
                Instr::LoadBlock { base, block }
            });
        }
        Some(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_sit_above_the_g_buffer_and_below_the_reserve() {
        let m = Machine::default();
        let w = Windows::new(&[(0, 32), (1, 17)], 100, 180, &m).unwrap();
        assert_eq!(w.windows, vec![(0, 100), (1, 132)]);
        assert_eq!(w.end, 149);
        assert_eq!(w.span_end, 164);
        assert_eq!(w.base(1), Some(132));
        assert_eq!(w.base(2), None);
        // A third block's used bits would reach 181 > 180: no room, named.
        assert_eq!(
            Windows::new(&[(0, 32), (1, 17), (2, 32)], 100, 180, &m),
            Err(2)
        );
        // Used bits exactly up to the limit fit; the window's top may reach into the reserve
        // (stored, never loaded): no scratch save around a sphere then.
        let two = Windows::new(&[(0, 17), (1, 17)], 145, 180, &m).unwrap();
        assert_eq!(two.windows, vec![(0, 145), (1, 162)]);
        assert_eq!(two.span_end, 194);
        // Saved around a sphere as two spans, the second pulled down to end at the reserve.
        let mut p = Program::new();
        two.scratch(&mut p, &m, 5, 180, false).unwrap();
        assert_eq!(
            p.instrs,
            vec![
                Instr::LoadBlock {
                    base: 145,
                    block: 127
                },
                Instr::LoadBlock {
                    base: 148,
                    block: 126
                }
            ]
        );
        // Windows starting within 32 bits of the reserve cannot be.
        let high = Windows::new(&[(0, 8)], 150, 180, &m).unwrap();
        assert!(
            high.scratch(&mut Program::new(), &m, 5, 180, true)
                .is_none()
        );
        // Blocks whose used bits do not fit side by side share one transient window at the
        // G-buffer's end, loaded and stored back around each primitive's writes.
        let blocks = [(0, 23), (1, 23), (2, 23), (3, 23)];
        assert_eq!(Windows::new(&blocks, 141, 180, &m), Err(1));
        let t = Windows::transient(&blocks, 141, 180, &m).unwrap();
        assert_eq!(t.windows, vec![(0, 141), (1, 141), (2, 141), (3, 141)]);
        assert_eq!((t.end, t.span_end, t.transient), (141, 173, true));
        let mut p = Program::new();
        t.around(&mut p, 2, |p| p.instrs.push(Instr::LoadQee(0)));
        t.store(&mut p);
        assert_eq!(
            p.instrs,
            vec![
                Instr::LoadBlock {
                    base: 141,
                    block: 2
                },
                Instr::LoadQee(0),
                Instr::StoreBlock {
                    base: 141,
                    block: 2
                }
            ]
        );
        // Its load writes 32 bits: it must end at the reserve at most.
        assert!(Windows::transient(&blocks, 149, 180, &m).is_none());
        let mut p = Program::new();
        w.around(&mut p, 1, |p| p.instrs.push(Instr::LoadQee(0)));
        assert_eq!(
            p.instrs,
            vec![Instr::LoadQee(0)],
            "a pass-long window needs no moves"
        );
        // A window past memory's top cannot be stored.
        assert_eq!(Windows::new(&[(4, 8)], 190, 200, &m), Err(4));
        let mut p = Program::new();
        w.store(&mut p);
        assert_eq!(
            p.instrs,
            vec![
                Instr::StoreBlock {
                    base: 100,
                    block: 0
                },
                Instr::StoreBlock {
                    base: 132,
                    block: 1
                }
            ]
        );
    }
}
