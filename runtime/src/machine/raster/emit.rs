//! The few instruction shapes the geometry pass is made of, appended straight to the
//! program's vectors (no allocation per instruction): the unmasked re-enable, an
//! expression's sign into the enable bit, an expression's bits into a field, a constant into
//! a field, and the QEE loads with their coefficients reduced modulo the bits delivered.

use ppsl_compiler::arch::isa::{Addr, Alu, Dst, Program, QeeLoad, SrcB, tt};

/// `r = ¬B`.
const NOT_B: u8 = 0x33;

/// `v` modulo `2^bits`, as a signed `bits`-bit integer. The QEE delivers its value modulo
/// `2^bits`, so reducing a coefficient this way changes no delivered bit (and keeps every
/// coefficient within the machine's coefficient width).
pub fn wrap(v: i128, bits: u32) -> i64 {
    let m = 1i128 << bits;
    let r = v.rem_euclid(m);
    (if r >= m / 2 { r - m } else { r }) as i64
}

/// Loads the QEE with `a·x + b·y + c` (absolute screen coordinates), delivering `bits` bits.
pub fn load_linear(p: &mut Program, a: i128, b: i128, c: i128, bits: u32) {
    p.load_qee(QeeLoad::linear(
        wrap(a, bits),
        wrap(b, bits),
        wrap(c, bits),
        bits as u8,
    ));
}

/// `E = 1` in every pixel.
pub fn enable_all(p: &mut Program) {
    p.alu(Alu::new(tt::ONE, tt::C, Dst::Enable, 0, SrcB::Const(true)).unmasked());
}

/// `M[bit] = E` in every pixel: unmasked 0, then a masked 1 (2 clocks). `bit` must be one no
/// pixel's kept data uses.
pub fn save_enable(p: &mut Program, bit: Addr) {
    p.alu(Alu::new(tt::ZERO, tt::C, Dst::Mem(bit), 0, SrcB::Const(false)).unmasked());
    p.alu(Alu::new(
        tt::ONE,
        tt::C,
        Dst::Mem(bit),
        0,
        SrcB::Const(true),
    ));
}

/// `E = M[bit]` in every pixel (one unmasked clock): the enable [`save_enable`] kept.
pub fn restore_enable(p: &mut Program, bit: Addr) {
    p.alu(Alu::new(tt::A, tt::C, Dst::Enable, bit, SrcB::Const(false)).unmasked());
}

/// Consumes `n` QEE bits without writing anything (the low bits below what is kept).
pub fn skip(p: &mut Program, n: u32) {
    for _ in 0..n {
        p.alu(Alu::new(tt::ZERO, tt::C, Dst::None, 0, SrcB::Qee));
    }
}

/// `E &= (value ≥ 0)` for a QEE expression loaded with `bits` bits whose value is exact in
/// them: the low bits only pass by, the last (the sign) is tested.
pub fn sign_to_enable(p: &mut Program, bits: u32) {
    skip(p, bits - 1);
    p.alu(Alu::new(NOT_B, tt::C, Dst::Enable, 0, SrcB::Qee));
}

/// The next `width` QEE bits into `M[start..start + width)`, masked.
pub fn stream_to_field(p: &mut Program, start: Addr, width: u32) {
    for i in 0..width {
        p.alu(Alu::new(
            tt::B,
            tt::C,
            Dst::Mem(start + i as Addr),
            0,
            SrcB::Qee,
        ));
    }
}

/// The low `width` bits of `value` into `M[start..start + width)`, masked, or unmasked.
pub fn const_to_field(p: &mut Program, start: Addr, width: u32, value: i64, unmasked: bool) {
    for i in 0..width {
        let bit = i < 64 && (value >> i) & 1 == 1;
        let alu = Alu::new(
            tt::B,
            tt::C,
            Dst::Mem(start + i as Addr),
            0,
            SrcB::Const(bit),
        );
        p.alu(if unmasked { alu.unmasked() } else { alu });
    }
}

/// `E = (M[start..start + width) == value)` in every pixel: unmasked `E = 1`, then one masked
/// `E &= bit` (or `¬bit`) per bit.
pub fn select_value(p: &mut Program, start: Addr, width: u32, value: i64) {
    enable_all(p);
    for i in 0..width {
        let f = if (value >> i) & 1 == 1 {
            tt::A
        } else {
            tt::NOT_A
        };
        p.alu(Alu::new(
            f,
            tt::C,
            Dst::Enable,
            start + i as Addr,
            SrcB::Const(false),
        ));
    }
}

/// `C = (q < M[start..start + width))` for the next `code_bits` QEE bits `q` (unsigned,
/// zero-extended to `width ≥ code_bits`), then `E &= C`: the bit-serial borrow chain of
/// `M − q − 1`, whose carry out is set exactly when `M − q − 1 ≥ 0`.
pub fn less_than_field_to_enable(p: &mut Program, start: Addr, width: u32, code_bits: u32) {
    for i in 0..width {
        let b = if i < code_bits {
            SrcB::Qee
        } else {
            SrcB::Const(false)
        };
        // The first bit's carry in is 0: g = A ∧ ¬B ignores the stale carry.
        let g = if i == 0 { tt::ANDN } else { tt::NO_BORROW };
        p.alu(Alu::new(tt::ZERO, g, Dst::None, start + i as Addr, b));
    }
    p.alu(Alu::new(tt::C, tt::C, Dst::Enable, 0, SrcB::Const(false)));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_is_the_residue_in_the_signed_range() {
        assert_eq!(wrap(5, 4), 5);
        assert_eq!(wrap(8, 4), -8);
        assert_eq!(wrap(-9, 4), 7);
        assert_eq!(wrap((1 << 40) + 3, 32), 3);
        assert_eq!(wrap(-(1 << 31), 32), -(1 << 31));
    }
}
