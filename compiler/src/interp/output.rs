//! The output conversion, defined once: a result component is clamped to [0, 1] and stored as
//! `round((2^bits − 1) · v)`; its error against an exact value is measured in output LSBs
//! (docs/design.md, "Fixed point": error in output LSBs).

/// The stored `bits`-bit code of the result component `v` (NaN is stored as 0).
pub fn quantize(v: f64, bits: u32) -> u32 {
    if v.is_nan() {
        return 0;
    }
    (full_scale(bits) * v.clamp(0.0, 1.0)).round() as u32
}

/// `|q − (2^bits − 1) · clamp(v, 0, 1)|`: the error of stored code `q` against the oracle's
/// exact value `v`, in LSBs (rounding alone contributes up to 0.5).
pub fn error_lsb(q: u32, v: f64, bits: u32) -> f64 {
    let exact = if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) };
    (q as f64 - full_scale(bits) * exact).abs()
}

fn full_scale(bits: u32) -> f64 {
    ((1u64 << bits.min(63)) - 1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantizes_with_clamping_and_rounding() {
        assert_eq!(quantize(0.0, 8), 0);
        assert_eq!(quantize(1.0, 8), 255);
        assert_eq!(quantize(1.7, 8), 255);
        assert_eq!(quantize(-0.2, 8), 0);
        assert_eq!(quantize(0.5, 8), 128); // 127.5 rounds away from zero
        assert_eq!(quantize(0.5, 1), 1);
        assert_eq!(quantize(f64::NAN, 8), 0);
        assert_eq!(quantize(1.0, 12), 4095);
    }

    #[test]
    fn error_is_in_lsbs() {
        assert_eq!(error_lsb(128, 0.5, 8), 0.5);
        assert_eq!(error_lsb(255, 2.0, 8), 0.0);
        assert!((error_lsb(100, 100.4 / 255.0, 8) - 0.4).abs() < 1e-9);
    }
}
