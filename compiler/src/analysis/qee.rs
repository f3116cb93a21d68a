//! Values the QEE delivers at shading time other than `screen`: the eye-ray slopes
//! `(sx, sy)` of [`View::eye_slope`], from which the microcode backend derives `P` and `I`.
//! One definition of the QEE expression and of the integer it yields, for the lowering (which
//! loads it) and the exact evaluator (which must agree with the simulator bit for bit).
//!
//! A slope is affine in the pixel's integer position, `sx = k·(X + ½) + c`, but `k` and `c`
//! are not dyadic, so the QEE gets them at `F + G` fraction bits (`G` guard bits), rounded,
//! plus a half unit at the guard position, and the lowering keeps bits `G ..` of the value:
//! `⌊(A·X + C) / 2^G⌋`. The coefficients' rounding moves `A·X + C` by at most
//! `½·(max X) + ½ ≤ 2^(G−1)` units when `2^G ≥` the screen's larger side, so the result is
//! within one unit of `F` fraction bits of the exact slope (½ for the rounding, ½ for the
//! coefficients) — the analysis's error for it.
//!
//! When `G + width` exceeds the QEE word, the expression is split exactly, `V = H·2^S + L`
//! with `A = A_hi·2^S + A_lo` (and so for `C`), `0 ≤ A_lo, C_lo < 2^S`, `S = word − G`: the
//! QEE delivers `L` (non-negative, below `2^(S+G)`: it fits the word) less its `G` low bits,
//! then `H`, and the machine adds `(H << (S − G)) + (L >> G)`, which is `V >> G` — so a slope
//! may have up to `2·word − 2·G` bits ([`eye_slope_width_limit`]).

use super::format::{Format, exp2};
use crate::arch::isa::QeeLoad;
use crate::ir::View;

/// Guard bits below a slope's kept bits: the smallest `G` with `2^G` at least the screen's
/// larger side.
pub fn eye_slope_guard_bits(view: &View) -> u8 {
    let side = view.width.max(view.height).max(1);
    side.next_power_of_two().trailing_zeros() as u8
}

/// The widest slope the QEE can deliver with a `word`-bit word (two loads, see the module
/// doc).
pub fn eye_slope_width_limit(view: &View, word: u8) -> u8 {
    let g = eye_slope_guard_bits(view);
    word.saturating_sub(g).saturating_mul(2)
}

/// How the QEE delivers one slope.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SlopeDelivery {
    /// One load; the field keeps its bits `skip ..`.
    One { load: QeeLoad, skip: u8 },
    /// Two loads: `low` (`L`, unsigned, its `skip` low bits dropped, `S = low.bits − skip`
    /// bits kept) and `high` (`H`); the slope is `(H << shift) + (L >> skip)`, `shift = S −
    /// skip`, modulo the slope's width.
    Two {
        low: QeeLoad,
        high: QeeLoad,
        skip: u8,
        shift: u8,
    },
}

/// How slope `axis` in `format` reaches the machine through a `word`-bit QEE word.
pub fn eye_slope_delivery(view: &View, axis: usize, format: Format, word: u8) -> SlopeDelivery {
    let (load, g) = eye_slope_load(view, axis, format);
    if u32::from(load.bits) <= u32::from(word) {
        return SlopeDelivery::One { load, skip: g };
    }
    let s = word.saturating_sub(g).max(g);
    let split = |x: i64| (x.div_euclid(1i64 << s), x.rem_euclid(1i64 << s));
    let (mut high, mut low) = (load, load);
    for (i, &c) in load.coeffs.iter().enumerate() {
        let (h, l) = split(c);
        high.coeffs[i] = h;
        low.coeffs[i] = l;
    }
    low.bits = s + g;
    let shift = s - g;
    high.bits = (format.width().saturating_sub(u32::from(shift))).clamp(1, 255) as u8;
    SlopeDelivery::Two {
        low,
        high,
        skip: g,
        shift,
    }
}

/// The QEE expression of slope `axis` (0: x, 1: y) in `format` as one (possibly wider than
/// the word) expression, and the guard bits the lowering skips before the kept ones.
pub fn eye_slope_load(view: &View, axis: usize, format: Format) -> (QeeLoad, u8) {
    let g = eye_slope_guard_bits(view);
    let scale = exp2(i32::from(format.frac_bits) + i32::from(g));
    let tan_half = (view.fov_y_deg.to_radians() * 0.5).tan();
    let aspect = f64::from(view.width) / f64::from(view.height);
    // sx = (2X + 1)·t·a/w − t·a; sy = t − (2Y + 1)·t/h (View::eye_slope at the center).
    let (k, c) = if axis == 0 {
        let k = 2.0 * tan_half * aspect / f64::from(view.width);
        (k, 0.5 * k - tan_half * aspect)
    } else {
        let k = -2.0 * tan_half / f64::from(view.height);
        (k, 0.5 * k + tan_half)
    };
    let a = (k * scale).round() as i64;
    let c = (c * scale).round() as i64 + (1i64 << (g.max(1) - 1));
    let coeffs = if axis == 0 {
        [a, 0, c, 0, 0, 0]
    } else {
        [0, a, c, 0, 0, 0]
    };
    let bits = g as u32 + format.width();
    (
        QeeLoad {
            coeffs,
            bits: bits.min(u32::from(u8::MAX)) as u8,
        },
        g,
    )
}

/// The raw integer the machine holds for slope `axis` at integer pixel position `(x, y)`:
/// bits `G ..` of the QEE's value, wrapped to the format's width as the field keeps them.
pub fn eye_slope_raw(view: &View, axis: usize, format: Format, x: i64, y: i64) -> i64 {
    let (load, g) = eye_slope_load(view, axis, format);
    let v = load.value(x, y) >> g;
    let w = format.width().min(62);
    let low = v & ((1i128 << w) - 1);
    let raw = if format.signed && w > 0 && (low >> (w - 1)) & 1 == 1 {
        low - (1i128 << w)
    } else {
        low
    };
    raw as i64
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every pixel of a small screen and the corners of the default one: within one unit of
    /// the exact slope at the format's fraction bits.
    #[test]
    fn slopes_are_within_one_unit() {
        for view in [
            View::default(),
            View {
                width: 37,
                height: 23,
                ..View::default()
            },
        ] {
            let format = Format {
                signed: true,
                int_bits: 0,
                frac_bits: 20,
            };
            let (w, h) = (i64::from(view.width), i64::from(view.height));
            let xs: Vec<i64> = if w < 64 {
                (0..w).collect()
            } else {
                vec![0, 1, 639, w - 1]
            };
            let ys: Vec<i64> = if h < 64 {
                (0..h).collect()
            } else {
                vec![0, 1, 511, h - 1]
            };
            for &x in &xs {
                for &y in &ys {
                    let exact = view.eye_slope([x as f64 + 0.5, y as f64 + 0.5]);
                    for (axis, exact) in exact.into_iter().enumerate() {
                        let raw = eye_slope_raw(&view, axis, format, x, y);
                        let err = (format.value(raw) - exact).abs();
                        assert!(err <= format.ulp(), "{x},{y} axis {axis}: {err}");
                    }
                }
            }
        }
    }

    /// The two-load split gives the same bits as the one wide expression at every pixel.
    #[test]
    fn split_delivery_is_exact() {
        let view = View::default();
        let format = Format {
            signed: true,
            int_bits: 0,
            frac_bits: 30,
        };
        let w = format.width();
        for axis in 0..2 {
            let SlopeDelivery::Two {
                low,
                high,
                skip,
                shift,
            } = eye_slope_delivery(&view, axis, format, 32)
            else {
                panic!("31 bits and 11 guard bits need two loads");
            };
            assert!(low.bits <= 32 && high.bits <= 32);
            for (x, y) in [(0, 0), (1, 1), (639, 511), (1279, 1023), (1000, 3)] {
                let l = low.value(x, y);
                assert!((0..1i128 << low.bits).contains(&l));
                let sum = (high.value(x, y) << shift) + (l >> skip);
                let wrap = |v: i128| {
                    let m = v & ((1i128 << w) - 1);
                    if m >> (w - 1) == 1 {
                        m - (1i128 << w)
                    } else {
                        m
                    }
                };
                let raw = eye_slope_raw(&view, axis, format, x, y);
                assert_eq!(wrap(sum) as i64, raw, "{x},{y} axis {axis}");
            }
        }
        assert_eq!(eye_slope_width_limit(&view, 32), 42);
    }

    #[test]
    fn guard_bits_cover_the_screen() {
        assert_eq!(eye_slope_guard_bits(&View::default()), 11);
        let v = View {
            width: 1024,
            height: 768,
            ..View::default()
        };
        assert_eq!(eye_slope_guard_bits(&v), 10);
    }
}
