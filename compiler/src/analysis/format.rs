//! Fixed-point formats: how one value is stored on the machine. A [`Format`] is a two's-
//! complement (or unsigned) integer `raw` read as `raw · 2^-frac_bits`; its width in pixel
//! memory is `sign + int_bits + frac_bits` bits. Every component of a vector value has the
//! value's one format.

use std::fmt;

/// A fixed-point format: value = `raw × 2^-frac_bits`, width = sign + int + frac bits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Format {
    /// Two's complement (one sign bit) or unsigned.
    pub signed: bool,
    /// Bits left of the binary point, excluding the sign bit.
    pub int_bits: u8,
    /// Bits right of the binary point.
    pub frac_bits: u8,
}

impl Format {
    /// A bool: one bit, 0 or 1.
    pub const BOOL: Format = Format {
        signed: false,
        int_bits: 1,
        frac_bits: 0,
    };

    /// Bits of pixel memory one component takes.
    pub fn width(self) -> u32 {
        self.signed as u32 + self.int_bits as u32 + self.frac_bits as u32
    }

    /// The value of one unit in the last place, `2^-frac_bits`.
    pub fn ulp(self) -> f64 {
        exp2(-(self.frac_bits as i32))
    }

    /// The smallest raw integer the format holds.
    pub fn min_raw(self) -> i64 {
        if self.signed {
            -(1i64 << (self.int_bits as u32 + self.frac_bits as u32).min(62))
        } else {
            0
        }
    }

    /// The largest raw integer the format holds.
    pub fn max_raw(self) -> i64 {
        (1i64 << (self.int_bits as u32 + self.frac_bits as u32).min(62)) - 1
    }

    /// The smallest value the format holds.
    pub fn min_value(self) -> f64 {
        self.value(self.min_raw())
    }

    /// The largest value the format holds.
    pub fn max_value(self) -> f64 {
        self.value(self.max_raw())
    }

    /// Whether `raw` is representable (no overflow).
    pub fn holds(self, raw: i64) -> bool {
        (self.min_raw()..=self.max_raw()).contains(&raw)
    }

    /// The value a raw integer stands for.
    pub fn value(self, raw: i64) -> f64 {
        raw as f64 * self.ulp()
    }

    /// `x` rounded to the nearest representable value (ties toward +∞, i.e.
    /// `floor(x·2^frac + 1/2)`), saturating at the format's ends. This is how literals and
    /// per-pixel inputs are quantized.
    pub fn quantize(self, x: f64) -> i64 {
        if x.is_nan() {
            return 0;
        }
        let scaled = (x * exp2(self.frac_bits as i32) + 0.5).floor();
        if scaled <= self.min_raw() as f64 {
            self.min_raw()
        } else if scaled >= self.max_raw() as f64 {
            self.max_raw()
        } else {
            scaled as i64
        }
    }

    /// The narrowest format with `frac_bits` fraction bits that holds every value in
    /// `[lo, hi]`: signed exactly when `lo < 0`, and the fewest integer bits such that
    /// `-2^int ≤ lo` and `hi ≤ 2^int − 2^-frac`.
    pub fn for_bounds(lo: f64, hi: f64, frac_bits: u8) -> Format {
        let signed = lo < 0.0;
        let ulp = exp2(-(frac_bits as i32));
        let mut int_bits = 0u8;
        while int_bits < 64 {
            let top = exp2(int_bits as i32);
            let fits_hi = hi <= top - ulp;
            let fits_lo = !signed || lo >= -top;
            if fits_hi && fits_lo {
                break;
            }
            int_bits += 1;
        }
        Format {
            signed,
            int_bits,
            frac_bits,
        }
    }
}

impl fmt::Display for Format {
    /// `s3.12`: signed, 3 integer bits, 12 fraction bits (16 bits); `u1.8`: unsigned.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let sign = if self.signed { 's' } else { 'u' };
        write!(f, "{sign}{}.{}", self.int_bits, self.frac_bits)
    }
}

/// `2^e` for small integer `e`, exactly.
pub fn exp2(e: i32) -> f64 {
    2f64.powi(e)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_choose_sign_and_integer_bits() {
        let unit = Format::for_bounds(-1.0, 1.0, 8);
        assert_eq!(
            unit,
            Format {
                signed: true,
                int_bits: 1,
                frac_bits: 8
            }
        );
        assert_eq!(unit.width(), 10);
        // [0, 1 − ulp] needs no integer bit.
        assert_eq!(Format::for_bounds(0.0, 1.0 - 1.0 / 256.0, 8).int_bits, 0);
        assert_eq!(Format::for_bounds(0.0, 1.0, 8).int_bits, 1);
        // -2 fits in s1 exactly.
        assert_eq!(Format::for_bounds(-2.0, 0.5, 4).int_bits, 1);
        assert_eq!(Format::for_bounds(-2.1, 0.5, 4).int_bits, 2);
        assert_eq!(Format::for_bounds(0.5, 1279.5, 1).int_bits, 11);
    }

    #[test]
    fn quantize_rounds_half_up_and_saturates() {
        let f = Format {
            signed: true,
            int_bits: 1,
            frac_bits: 2,
        };
        assert_eq!(f.quantize(0.125), 1); // 0.5 raw → 1
        assert_eq!(f.quantize(-0.125), 0); // -0.5 raw → 0
        assert_eq!(f.quantize(0.3), 1);
        assert_eq!(f.quantize(10.0), f.max_raw());
        assert_eq!(f.quantize(-10.0), -8);
        assert_eq!(f.value(f.quantize(1.25)), 1.25);
        assert!(f.holds(7) && !f.holds(8) && f.holds(-8) && !f.holds(-9));
    }
}
