//! A triangle's coverage on the machine: the graphics processor's side of the edge tests.
//!
//! An edge of the shared setup is `16·(a·px + b·py) + c ≥ 0` at pixel indices (`a`, `b` in
//! subpixel units, the half-pixel centre and the top-left bias folded into `c`). Its first
//! two terms are multiples of 16, so the test equals `a·px + b·py + ⌊c/16⌋ ≥ 0` exactly: four
//! bits fewer to stream. Over a region the graphics processor finds the expression's range at
//! the array's four corner pixels (it is linear): never negative — the edge is resolved and
//! emits nothing; always negative — the triangle is culled; otherwise the QEE streams just
//! enough bits for the range to hold without wrapping, and the sign goes into the enable bit.
//! With vertices in the guard band (±2^17 pixels, `|a|, |b| ≤ 2^22`) and an edge that crosses
//! a 128 × 128 array, `|value| < 2^31`: 32 bits always suffice.

use crate::geometry::bin::PixelRect;
use crate::raster::setup::{Linear, SUBPIXEL_BITS};

/// What one edge needs on one region.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EdgeTest {
    /// Non-negative at every pixel of the array: nothing to emit.
    Inside,
    /// Negative at every pixel of the array: the triangle is culled.
    Outside,
    /// The sign of `a·x + b·y + c` (absolute pixel indices) over `bits` bits.
    Stream {
        a: i128,
        b: i128,
        c: i128,
        bits: u32,
    },
}

/// The smallest two's-complement width holding every integer in `[lo, hi]`.
pub fn signed_bits(lo: i128, hi: i128) -> u32 {
    let mut w = 1;
    while w < 127 && !(lo >= -(1i128 << (w - 1)) && hi < (1i128 << (w - 1))) {
        w += 1;
    }
    w
}

/// The range of `a·x + b·y + c` over the pixels of `array` (a linear function: its corners).
pub fn range(a: i128, b: i128, c: i128, array: &PixelRect) -> (i128, i128) {
    let (x0, x1) = (i128::from(array.x0), i128::from(array.x1 - 1));
    let (y0, y1) = (i128::from(array.y0), i128::from(array.y1 - 1));
    let corners = [(x0, y0), (x1, y0), (x0, y1), (x1, y1)].map(|(x, y)| a * x + b * y + c);
    (
        *corners.iter().min().unwrap_or(&0),
        *corners.iter().max().unwrap_or(&0),
    )
}

/// Classifies one biased setup edge over the pixels of `array`.
pub fn classify(edge: &Linear<i64>, array: &PixelRect) -> EdgeTest {
    let sub = 1i64 << SUBPIXEL_BITS;
    let (a, b) = (i128::from(edge.a / sub), i128::from(edge.b / sub));
    let c = i128::from(edge.c.div_euclid(sub));
    let (lo, hi) = range(a, b, c, array);
    if lo >= 0 {
        EdgeTest::Inside
    } else if hi < 0 {
        EdgeTest::Outside
    } else {
        EdgeTest::Stream {
            a,
            b,
            c,
            bits: signed_bits(lo, hi),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reduced_edge_has_the_sign_of_the_setup_edge() {
        let mut rng = ppsl_compiler::interp::Rng::new(7);
        for _ in 0..2000 {
            let r = |rng: &mut ppsl_compiler::interp::Rng, m: u64| {
                (rng.next_u64() % (2 * m + 1)) as i64 - m as i64
            };
            let e = Linear {
                a: r(&mut rng, 5000) * 16,
                b: r(&mut rng, 5000) * 16,
                c: r(&mut rng, 1 << 30),
            };
            let (x, y) = (r(&mut rng, 3000), r(&mut rng, 3000));
            let reduced = (e.a / 16) * x + (e.b / 16) * y + e.c.div_euclid(16);
            assert_eq!(e.at(x, y) >= 0, reduced >= 0, "{e:?} at ({x}, {y})");
        }
    }

    #[test]
    fn widths() {
        assert_eq!(signed_bits(0, 0), 1);
        assert_eq!(signed_bits(-1, 0), 1);
        assert_eq!(signed_bits(-1, 1), 2);
        assert_eq!(signed_bits(-128, 127), 8);
        assert_eq!(signed_bits(-129, 127), 9);
        assert_eq!(signed_bits(-(1 << 31), (1 << 31) - 1), 32);
    }
}
