//! The quadratic expression evaluator as the simulator computes it: the exact value of
//! `Ax + By + C + Dx² + Exy + Fy²` for 64 pixels at once, turned into bit planes (bit `k` of
//! every pixel's two's-complement value in one word) with a 64×64 bit-matrix transpose.
//!
//! Sample point: the integer screen coordinates of the pixel, `x = origin_x + column`,
//! `y = origin_y + row` (rows counted downward from the region's first row). That is the
//! pixel's corner; a compiler that wants the pixel center (x + ½, y + ½) folds the offsets
//! into the coefficients exactly (e.g. by evaluating 2x + 1 with doubled coefficients).

use ppsl_compiler::target::isa::QeeLoad;

/// The value's low 64 bits at (x, y): wrapping i64 arithmetic is exact modulo 2^64, and the
/// QEE never delivers more than 64 bits.
#[inline]
pub fn value_bits(load: &QeeLoad, x: i64, y: i64) -> u64 {
    let [a, b, c, d, e, f] = load.coeffs;
    a.wrapping_mul(x)
        .wrapping_add(b.wrapping_mul(y))
        .wrapping_add(c)
        .wrapping_add(d.wrapping_mul(x).wrapping_mul(x))
        .wrapping_add(e.wrapping_mul(x).wrapping_mul(y))
        .wrapping_add(f.wrapping_mul(y).wrapping_mul(y)) as u64
}

/// Transposes a 64×64 bit matrix in place: afterwards bit `i` of `rows[j]` is what bit `j`
/// of `rows[i]` was (block swaps of 32, 16, ..., 1; 6 × 32 swaps instead of 4,096 bit moves).
pub fn transpose64(rows: &mut [u64; 64]) {
    let mut j = 32usize;
    let mut m: u64 = 0x0000_0000_ffff_ffff;
    while j != 0 {
        let mut k = 0;
        while k < 64 {
            let t = ((rows[k] >> j) ^ rows[k + j]) & m;
            rows[k] ^= t << j;
            rows[k + j] ^= t;
            k = (k + j + 1) & !j;
        }
        j >>= 1;
        m ^= m << j;
    }
}

/// Fills `planes[bit]` (for `bit < load.bits`) with bit `bit` of the QEE value of the 64
/// pixels `first..first + 64` of a region `width` pixels wide with `pixels` pixels in all;
/// pixels past the region's end get 0.
pub fn word_planes(
    load: &QeeLoad,
    origin: (i64, i64),
    width: usize,
    pixels: usize,
    first: usize,
    out: &mut [u64; 64],
) {
    let mut col = first % width;
    let mut row = first / width;
    for (i, slot) in out.iter_mut().enumerate() {
        *slot = if first + i < pixels {
            value_bits(load, origin.0 + col as i64, origin.1 + row as i64)
        } else {
            0
        };
        col += 1;
        if col == width {
            col = 0;
            row += 1;
        }
    }
    transpose64(out);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transpose_matches_bit_by_bit() {
        let mut rows = [0u64; 64];
        let mut s = 0x9e37_79b9_7f4a_7c15u64;
        for r in rows.iter_mut() {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            *r = s;
        }
        let orig = rows;
        transpose64(&mut rows);
        for i in 0..64 {
            for j in 0..64 {
                assert_eq!((rows[j] >> i) & 1, (orig[i] >> j) & 1);
            }
        }
    }

    #[test]
    fn value_low_bits_are_exact() {
        let load = QeeLoad {
            coeffs: [i64::MAX, -3, i64::MIN, 7, -11, 13],
            bits: 64,
        };
        for (x, y) in [(0, 0), (1279, 1023), (5, 900)] {
            assert_eq!(value_bits(&load, x, y), load.value(x, y) as u64);
        }
    }
}
