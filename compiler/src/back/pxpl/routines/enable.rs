//! Enable-mask management for conditionals on varying values (both sides run, each under its
//! mask). The enable register cannot be read, so saving it takes two writes to a scratch bit
//! (clear it everywhere, then set it where enabled); narrowing is one masked write (a masked
//! write to E computes `E & r`); the else-mask and the restore are one unmasked write each.
//!
//! ```text
//! let s = push_enable(c);          // E = E0 & c      (3 clocks)
//! ... then-side ...
//! invert_enable_within(&s, c);     // E = E0 & !c     (1 clock)
//! ... else-side ...
//! pop_enable(s);                   // E = E0          (1 clock)
//! ```
//!
//! Nesting works because each level saves the mask it narrows.

use super::{Emitter, Loc};
use crate::target::isa::{Addr, Alu, Dst, SrcB, tt};

/// The enable mask saved by [`Emitter::push_enable`]: a scratch bit, released by
/// [`Emitter::pop_enable`].
#[derive(Debug, PartialEq, Eq)]
#[must_use = "the saved mask must be popped"]
pub struct Saved(Loc);

impl Saved {
    /// The scratch bit holding the saved mask.
    pub fn loc(&self) -> Loc {
        self.0
    }
}

impl Emitter<'_> {
    /// Saves E into a fresh scratch bit (2 clocks).
    pub(crate) fn save_enable(&mut self) -> Addr {
        let s = self.take(1, false).start;
        self.push(Alu::new(tt::B, tt::C, Dst::Mem(s), 0, SrcB::Const(false)).unmasked());
        self.push(Alu::new(tt::B, tt::C, Dst::Mem(s), 0, SrcB::Const(true)));
        s
    }

    /// Unmasked `E = M[s]` (1 clock).
    pub(crate) fn restore_enable(&mut self, s: Addr) {
        self.push(Alu::new(tt::A, tt::C, Dst::Enable, s, SrcB::Const(false)).unmasked());
    }

    /// Saves the enable mask and narrows it: `E = E & flag` (bit 0 of `flag`). Clocks: 3.
    pub fn push_enable(&mut self, flag: Loc) -> Saved {
        let m = self.begin(|| format!("if {flag}"));
        let s = self.save_enable();
        self.push(Alu::new(
            tt::A,
            tt::C,
            Dst::Enable,
            flag.start,
            SrcB::Const(false),
        ));
        self.end(m);
        Saved(Loc::unsigned(s, 1))
    }

    /// Like [`Emitter::push_enable`] with the flag inverted: `E = E & !flag`. Clocks: 3.
    pub fn push_enable_not(&mut self, flag: Loc) -> Saved {
        let m = self.begin(|| format!("if !{flag}"));
        let s = self.save_enable();
        self.push(Alu::new(
            tt::NOT_A,
            tt::C,
            Dst::Enable,
            flag.start,
            SrcB::Const(false),
        ));
        self.end(m);
        Saved(Loc::unsigned(s, 1))
    }

    /// For the else side: `E = saved & !flag`. Clocks: 1.
    pub fn invert_enable_within(&mut self, saved: &Saved, flag: Loc) -> u64 {
        let m = self.begin(|| format!("else {flag}"));
        self.push(
            Alu::new(
                tt::ANDN,
                tt::C,
                Dst::Enable,
                saved.0.start,
                SrcB::Mem(flag.start),
            )
            .unmasked(),
        );
        self.end(m)
    }

    /// Restores the saved mask and releases its bit. Clocks: 1.
    pub fn pop_enable(&mut self, saved: Saved) -> u64 {
        let m = self.begin(|| "end if".to_string());
        self.restore_enable(saved.0.start);
        self.give(saved.0);
        self.end(m)
    }

    /// Enables every PE. Clocks: 1.
    pub fn enable_all(&mut self) -> u64 {
        let m = self.begin(|| "enable all".to_string());
        self.push(Alu::new(tt::B, tt::C, Dst::Enable, 0, SrcB::Const(true)).unmasked());
        self.end(m)
    }
}
