//! The quadratic expression evaluator as the simulator computes it: the exact value of
//! `Ax + By + C + Dx² + Exy + Fy²` for 64 pixels at once, turned into bit planes (bit `k` of
//! every pixel's two's-complement value in one word) with a 64×64 bit-matrix transpose.
//!
//! Sample point: the integer screen coordinates of the pixel, `x = origin_x + column`,
//! `y = origin_y + row` (rows counted downward from the region's first row). That is the
//! pixel's corner; a compiler that wants the pixel center (x + ½, y + ½) folds the offsets
//! into the coefficients exactly (e.g. by evaluating 2x + 1 with doubled coefficients).

use ppsl_compiler::arch::isa::QeeLoad;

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
/// The inner loops run over contiguous rows, so they vectorize.
#[inline]
pub fn transpose64(rows: &mut [u64; 64]) {
    let mut j = 32usize;
    let mut m: u64 = 0x0000_0000_ffff_ffff;
    while j != 0 {
        for base in (0..64).step_by(2 * j) {
            let (lo, hi) = rows[base..base + 2 * j].split_at_mut(j);
            for (x, y) in lo.iter_mut().zip(hi.iter_mut()) {
                let t = ((*x >> j) ^ *y) & m;
                *x ^= t << j;
                *y ^= t;
            }
        }
        j >>= 1;
        m ^= m << j;
    }
}

/// Transposes the first `w` rows (`w` = 8, 16, 32 or 64) as `64 / w` independent `w`×`w` bit
/// matrices side by side in lanes of `w` bits: afterwards bit `i` of lane `l` of `rows[j]` is
/// what bit `j` of lane `l` of `rows[i]` was. With `64 / w` values of at most `w` bits packed
/// per row, this turns 64 values into their bit planes in `log2(w)` stages of `w / 2` swaps.
fn transpose_lanes(rows: &mut [u64; 64], w: usize) {
    const MASKS: [u64; 6] = [
        0x5555_5555_5555_5555,
        0x3333_3333_3333_3333,
        0x0f0f_0f0f_0f0f_0f0f,
        0x00ff_00ff_00ff_00ff,
        0x0000_ffff_0000_ffff,
        0x0000_0000_ffff_ffff,
    ];
    let mut j = w / 2;
    while j != 0 {
        let m = MASKS[j.trailing_zeros() as usize];
        let mut k = 0;
        while k < w {
            let t = ((rows[k] >> j) ^ rows[k + j]) & m;
            rows[k] ^= t << j;
            rows[k + j] ^= t;
            k = (k + j + 1) & !j;
        }
        j >>= 1;
    }
}

/// Fills `out[bit]` (for `bit < load.bits`) with bit `bit` of the QEE value of the 64 pixels
/// `first..first + 64` of a region `width` pixels wide with `pixels` pixels in all (pixels
/// past the region's end get 0). Other entries of `out` are left unspecified.
pub fn word_planes(
    load: &QeeLoad,
    origin: (i64, i64),
    width: usize,
    pixels: usize,
    first: usize,
    out: &mut [u64; 64],
) {
    let mut values = [0u64; 64];
    let [a, _, _, d, e, _] = load.coeffs;
    // Forward differences along each row segment: v(x+1) - v(x) = A + D(2x + 1) + E·y, whose
    // own difference is 2D; exact modulo 2^64 like the direct formula.
    let n = pixels.saturating_sub(first).min(64);
    let dd = (d as u64).wrapping_mul(2);
    let mut i = 0;
    while i < n {
        let p = first + i;
        let (col, row) = (p % width, p / width);
        let run = (width - col).min(n - i);
        let (x, y) = (origin.0 + col as i64, origin.1 + row as i64);
        let mut v = value_bits(load, x, y);
        let mut dv = a
            .wrapping_add(d.wrapping_mul(x.wrapping_mul(2).wrapping_add(1)))
            .wrapping_add(e.wrapping_mul(y)) as u64;
        for slot in &mut values[i..i + run] {
            *slot = v;
            v = v.wrapping_add(dv);
            dv = dv.wrapping_add(dd);
        }
        i += run;
    }
    let w = match load.bits {
        0..=8 => 8,
        9..=16 => 16,
        17..=32 => 32,
        _ => 64,
    };
    let lanes = 64 / w;
    let lane_mask = if w == 64 { !0 } else { (1u64 << w) - 1 };
    for (i, row) in out.iter_mut().enumerate().take(w) {
        let mut packed = 0;
        for l in 0..lanes {
            packed |= (values[i + l * w] & lane_mask) << (l * w);
        }
        *row = packed;
    }
    transpose_lanes(out, w);
}
/// Whether an expression takes the fast path of [`row_word_planes`]: without `Dx²` and `Exy`
/// terms the value along a row is `base(y) + A·i`.
pub fn is_linear_in_x(load: &QeeLoad) -> bool {
    load.coeffs[3] == 0 && load.coeffs[4] == 0
}

/// Bit planes of `A·i` for `i = 0..64` (bit `i` of entry `k` is bit `k` of `A·i`): the same
/// for every word of a row, so computed once per expression.
pub fn row_table(a: i64) -> [u64; 64] {
    let mut t = [0u64; 64];
    for (i, slot) in t.iter_mut().enumerate() {
        *slot = (a as u64).wrapping_mul(i as u64);
    }
    transpose64(&mut t);
    t
}

/// The planes of 64 pixels of one row starting at (x, y), for an expression that is linear in
/// x: `base + A·i` with `base` the value at (x, y), added bit-serially to the row table the
/// way the machine's own adder would (a constant bit per plane, the carry in a word).
pub fn row_word_planes(load: &QeeLoad, table: &[u64; 64], x: i64, y: i64, out: &mut [u64]) {
    let base = value_bits(load, x, y);
    let mut carry = 0u64;
    for (k, slot) in out.iter_mut().enumerate().take(load.bits as usize) {
        let b = 0u64.wrapping_sub(base >> k & 1);
        let t = table[k];
        *slot = t ^ b ^ carry;
        carry = (t & b) | (carry & (t ^ b));
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // bit-matrix tests index rows and columns
mod tests {
    use super::*;

    #[test]
    fn transpose_matches_bit_by_bit() {
        let mut rows = [0u64; 64];
        let mut rng = ppsl_compiler::interp::Rng::new(1);
        for r in rows.iter_mut() {
            *r = rng.next_u64();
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
    fn word_planes_match_the_formula() {
        for bits in [1u8, 7, 8, 9, 16, 20, 32, 33, 64] {
            let load = QeeLoad {
                coeffs: [3, -7, 11, 5, -2, 1],
                bits,
            };
            for (width, first) in [(128, 64), (100, 3536), (7, 0), (200, 128)] {
                let pixels = 3600;
                let mut out = [0u64; 64];
                word_planes(&load, (-50, 9), width, pixels, first, &mut out);
                for i in 0..64 {
                    let p = first + i;
                    let want = if p < pixels {
                        load.value(-50 + (p % width) as i64, 9 + (p / width) as i64) as u64
                    } else {
                        0
                    };
                    for bit in 0..bits as usize {
                        assert_eq!(
                            (out[bit] >> i) & 1,
                            (want >> bit) & 1,
                            "bits {bits} width {width} pixel {p} bit {bit}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn row_planes_match_the_formula() {
        for coeffs in [
            [3, -7, 11, 0, 0, 1],
            [i64::MAX, 5, -9, 0, 0, -3],
            [-1, 0, 0, 0, 0, 0],
        ] {
            let load = QeeLoad { coeffs, bits: 64 };
            let table = row_table(coeffs[0]);
            let mut out = [0u64; 64];
            row_word_planes(&load, &table, -70, 33, &mut out);
            for i in 0..64 {
                let want = load.value(-70 + i, 33) as u64;
                for bit in 0..64 {
                    assert_eq!((out[bit] >> i) & 1, (want >> bit) & 1);
                }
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
