//! Where each bit of an operand comes from, position by position: a memory bit or a constant,
//! infinitely extended. Every routine describes its inputs this way, so sign extension
//! (re-reading a field's top bit), zero extension and alignment shifts (constant zeros below
//! the field) are just different source lists, and no routine ever reads memory outside a
//! field.

use super::{Loc, Operand};
use crate::target::isa::Addr;

/// The source of one bit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) enum Bit {
    /// A memory bit of the PE.
    Mem(Addr),
    /// A constant, sent with the instruction.
    Const(bool),
}

pub(crate) const ZERO: Bit = Bit::Const(false);
pub(crate) const ONE: Bit = Bit::Const(true);

/// The bits of an integer by position: `low[p]` for `p < low.len()`, `high` for every higher
/// position (the extension). Kept canonical: `low` never ends with `high`, so
/// [`Bits::extent`] is the first position from which every source is the same.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Bits {
    low: Vec<Bit>,
    high: Bit,
}

impl Bits {
    pub fn new(mut low: Vec<Bit>, high: Bit) -> Bits {
        while low.last() == Some(&high) {
            low.pop();
        }
        Bits { low, high }
    }

    /// The value 0.
    pub fn zero() -> Bits {
        Bits::new(Vec::new(), ZERO)
    }

    /// The same bit at every position (0 or −1 when that bit is a 1-bit flag).
    pub fn splat(bit: Bit) -> Bits {
        Bits::new(Vec::new(), bit)
    }

    /// A field, sign- or zero-extended.
    pub fn of_loc(loc: Loc) -> Bits {
        let low = (0..loc.width).map(|i| Bit::Mem(loc.start + i)).collect();
        Bits::new(low, loc.ext_bit())
    }

    /// A two's-complement constant.
    pub fn of_int(k: i128) -> Bits {
        let mut low = Vec::new();
        let mut v = k;
        while v != 0 && v != -1 {
            low.push(Bit::Const(v & 1 == 1));
            v >>= 1;
        }
        Bits::new(low, Bit::Const(v == -1))
    }

    pub fn of_operand(op: Operand) -> Bits {
        match op {
            Operand::Field { loc, shift } => Bits::of_loc(loc).shifted(i64::from(shift)),
            Operand::Const(k) => Bits::of_int(k),
        }
    }

    /// The value times 2^s; for negative `s`, floor(value / 2^−s).
    pub fn shifted(&self, s: i64) -> Bits {
        if s >= 0 {
            let mut low = vec![ZERO; s as usize];
            low.extend_from_slice(&self.low);
            Bits::new(low, self.high)
        } else {
            let d = s.unsigned_abs() as usize;
            Bits::new(
                self.low.get(d..).map_or(Vec::new(), <[Bit]>::to_vec),
                self.high,
            )
        }
    }

    /// Positions `lo..lo + len` as an unsigned value (the bits above are zero).
    pub fn window(&self, lo: usize, len: usize) -> Bits {
        Bits::new((lo..lo + len).map(|p| self.at(p)).collect(), ZERO)
    }

    pub fn at(&self, p: usize) -> Bit {
        self.low.get(p).copied().unwrap_or(self.high)
    }

    /// The first position from which every bit has the same source as every higher one.
    pub fn extent(&self) -> usize {
        self.low.len()
    }

    /// The source of every position at or above [`Bits::extent`].
    pub fn high(&self) -> Bit {
        self.high
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn canonical_forms() {
        let s = Bits::of_loc(Loc::signed(10, 4));
        assert_eq!(s.extent(), 3);
        assert_eq!(s.at(3), Bit::Mem(13));
        assert_eq!(s.at(99), Bit::Mem(13));
        let u = Bits::of_loc(Loc::unsigned(10, 4));
        assert_eq!(u.extent(), 4);
        assert_eq!(u.at(4), ZERO);
        assert_eq!(Bits::of_int(5).extent(), 3);
        assert_eq!(Bits::of_int(-1).extent(), 0);
        assert_eq!(Bits::of_int(-2).at(0), ZERO);
        assert_eq!(Bits::of_int(-2).at(7), ONE);
        let sh = s.shifted(2);
        assert_eq!(sh.at(1), ZERO);
        assert_eq!(sh.at(2), Bit::Mem(10));
        let r = s.shifted(-5);
        assert_eq!(r.extent(), 0);
        assert_eq!(r.at(0), Bit::Mem(13));
    }
}
