//! The `perspective` fields of a triangle that are not one plane: per-pixel microcode the
//! geometry pass runs after the material id, charged to raster time.
//!
//! **Bands.** The CPU scales the denominator per pixel into `(1/4, 1]`: band `k` holds the
//! pixels with `q_raw·4^k ∈ (1/4, 1]` (`raster::varyings::perspective_terms`), and there the
//! terms are `4^k·q_raw`, `4^k·n` and `16^k·(∂n·q_raw − n·∂q)` — each one plane per band. The
//! bands are nested half-planes of the triangle (`q_raw` is linear), so no enable needs
//! saving to select them: under the final enable `E₀`, band 0's planes are written to every
//! pixel; then `E &= (q_raw·4 ≤ 1)` leaves `E₁` (bands ≥ 1), whose planes overwrite theirs;
//! and so on, each pixel keeping the planes of its own band. The test of band `k` is the
//! sign of the plane `(1 − 4^(k+1)·q_raw)·2^(word − 3)`, which over `E_k` (`q_raw·4^k ≤ 1`)
//! lies in `[−3, 1]·2^(word − 3)`: it never wraps where it is read, and it is within
//! `Δ = ½(reach + 1)` units of the exact value, so the machine's band is the CPU's except
//! where `|q_raw·4^(k+1) − 1| < ` [`BAND_MARGIN`] (there it may be the neighbouring band: `q`,
//! the numerators ×4^±1 and the derivative numerators ×16^±1 — the same value and
//! derivative after the shading pass's divide).
//!
//! Only the bands the box's pixels of the triangle can take are written ([`clipped_extremes`]
//! of `q` over the box clipped by the triangle). Each band's planes are referred to a pixel
//! of that band (the box pixel nearest the line `q_raw·4^k = ½`), so their values there are in
//! the field's range; their reach from that pixel is at most the box's width plus its
//! height, and the f64 rounding of their coefficients (`f64_error`, at most ¼ LSB) joins
//! the rounding in the guard computation (`fields::emit_plane_over`). A triangle deeper than
//! [`MAX_BANDS`] bands, or whose band planes need more precision, is refused with E1210.
//!
//! **The ±0.01 clamp.** Where a derivative numerator's plane can reach `±L` over `E_k` (its
//! extremes over the box clipped by the triangle and by `q_raw ≤ 4^-k`), `E_k` is saved to a scratch bit above the G-buffers, and per
//! side `E &= (dnum − L ≥ 0)` (a plane in the field's units with as many guard bits as the
//! word leaves) writes the CPU's clamped value `quantize(±L/SLOPE_SCALE)` from the instruction;
//! then `E = E_k` again. Where the test's rounding (`t` LSBs) decides otherwise than the CPU,
//! both values are within `t` of `L`, so a clamped field's bound is the plane's plus
//! `⌈t⌉ + 1` ([`BandStats::bound_lsb`] is the largest bound a triangle used).

use ppsl_compiler::arch::isa::{Addr, Program};
use ppsl_compiler::back::pxpl::perspective::SLOPE_SCALE;

use super::emit;
use super::fields::{
    FieldPlan, FieldSource, PerspectiveTerm, PlaneAt, PlaneError, delta, emit_plane_over,
    vertex_values,
};
use crate::geometry::TrianglePrim;
use crate::geometry::bin::PixelRect;
use crate::raster::varyings::{BAND_RATIO, DERIVATIVE_NUMERATOR_LIMIT};

/// The most bands of the denominator a triangle may span (a depth ratio of `4^MAX_BANDS`).
pub const MAX_BANDS: u32 = 10;

/// How close to a band limit (`|q_raw·4^(k+1) − 1|`) the machine's band may differ from the
/// CPU's (the test plane's `Δ` in units of `2^-(word − 3)`, with room for the CPU's f64).
pub const BAND_MARGIN: f64 = 1e-6;

/// What the banded fields of one triangle did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BandStats {
    /// Bands of the denominator written (those the triangle's pixels in the box can take).
    pub bands: u32,
    /// The deepest band written (0: the nearest, `q_raw ∈ (1/4, 1]`).
    pub deepest: u32,
    /// Clamp tests emitted (one per side, band and derivative numerator that reaches it).
    pub clamp_tests: u32,
    /// The largest bound (LSBs) of a field it wrote, against the CPU's value in the same band.
    pub bound_lsb: u32,
}

impl BandStats {
    /// Adds the stats of another group of the same triangle's banded fields.
    pub fn merge(&mut self, s: &BandStats) {
        self.bands = self.bands.max(s.bands);
        self.deepest = self.deepest.max(s.deepest);
        self.clamp_tests += s.clamp_tests;
        self.bound_lsb = self.bound_lsb.max(s.bound_lsb);
    }
}

/// What the banded fields of a region's triangles did, summed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BandTotals {
    /// Triangles whose perspective fields were written by bands.
    pub triangles: usize,
    /// The clocks of their banded part (raster time).
    pub clocks: u64,
    /// The most bands one triangle took in one region.
    pub bands: u32,
    /// The deepest band written.
    pub deepest: u32,
    /// Clamp tests emitted.
    pub clamp_tests: u32,
    /// The largest bound (LSBs) stated for one of their fields.
    pub bound_lsb: u32,
}

impl BandTotals {
    /// Adds one triangle's statistics and the clocks its banded part took.
    pub fn add(&mut self, s: &BandStats, clocks: u64) {
        self.triangles += 1;
        self.clocks += clocks;
        self.bands = self.bands.max(s.bands);
        self.deepest = self.deepest.max(s.deepest);
        self.clamp_tests += s.clamp_tests;
        self.bound_lsb = self.bound_lsb.max(s.bound_lsb);
    }
}

/// The band of a denominator `q_raw > 0`: the least `k` with `q_raw·4^k > 1/4`.
pub fn band_of(q_raw: f64) -> u32 {
    let mut k = 0;
    let mut scale = 1.0;
    while q_raw * scale <= 1.0 / BAND_RATIO && k < 64 {
        scale *= BAND_RATIO;
        k += 1;
    }
    k
}

/// Writes the perspective fields of `plans` for triangle `t` (box `rr`) band by band, under
/// the final enable; `scratch` is a bit free in every pixel for the clamps' saved enable.
/// Leaves `E` narrowed to the deepest band.
pub fn emit_banded(
    p: &mut Program,
    t: &TrianglePrim,
    rr: &PixelRect,
    plans: &[FieldPlan],
    word_bits: u32,
    scratch: Option<Addr>,
) -> Result<BandStats, (usize, PlaneError)> {
    let persp: Vec<usize> = (0..plans.len())
        .filter(|&n| matches!(plans[n].source, FieldSource::Perspective { .. }))
        .collect();
    let first = persp.first().copied().unwrap_or(0);
    let w_near = t.w.iter().copied().fold(f64::INFINITY, f64::min);
    let qv = t.w.map(|w| w_near / w);
    let q_min = qv.iter().copied().fold(f64::INFINITY, f64::min);
    // NaN (a vertex at no depth) is refused too.
    if q_min.is_nan() || q_min <= 0.0 {
        return Err((first, PlaneError::Bands));
    }
    // The deepest band a pixel may take: the farthest vertex's, one more near its limit.
    let mut deepest = band_of(q_min);
    if q_min * BAND_RATIO.powi(deepest as i32) * BAND_RATIO < 1.0 + BAND_MARGIN {
        deepest += 1;
    }
    if deepest + 1 > MAX_BANDS {
        return Err((first, PlaneError::Bands));
    }
    // The bands this box's pixels of the triangle can take (`q` linear: between its extremes
    // there): the shallower ones need neither planes nor tests, the deeper ones nothing.
    let centre = PlaneAt::new(t, rr, (rr.x0 + rr.x1 - 1) / 2, (rr.y0 + rr.y1 - 1) / 2);
    let (q_lo, q_hi) = clipped_extremes(&centre, rr, &qv, &qv, f64::INFINITY);
    if q_lo > q_hi {
        // No pixel of the box is inside the triangle.
        return Ok(BandStats::default());
    }
    let shallowest = band_of(q_hi * (1.0 + BAND_MARGIN)).min(deepest);
    let deepest = band_of(q_lo / (1.0 + BAND_MARGIN)).min(deepest);
    let limit = DERIVATIVE_NUMERATOR_LIMIT;
    let mut stats = BandStats {
        bands: deepest + 1 - shallowest,
        deepest,
        ..BandStats::default()
    };
    for k in shallowest..=deepest {
        let scale = BAND_RATIO.powi(k as i32);
        let at = band_reference(t, rr, &qv, 0.5 / scale);
        let mut clamps = Vec::new();
        for &n in &persp {
            let f = &plans[n];
            let FieldSource::Perspective {
                term,
                attribute,
                value,
                component,
                lo,
                hi,
            } = f.source
            else {
                continue;
            };
            let vals = vertex_values(t, attribute, value);
            let c = component.min(2);
            let tol = 1e-9;
            if vals.iter().any(|v| !(v[c] >= lo - tol && v[c] <= hi + tol)) {
                return Err((n, PlaneError::OutOfRange));
            }
            let (umin, umax) = vals
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |m, v| {
                    (m.0.min(v[c]), m.1.max(v[c]))
                });
            // A band's q: (1/4, 1], widened by the band test's margin.
            let (qlo, qhi) = (0.25 * (1.0 - BAND_MARGIN), 1.0 + BAND_MARGIN);
            let (v, range) = match term {
                PerspectiveTerm::Denominator => (qv.map(|q| scale * q), (qlo, qhi)),
                PerspectiveTerm::Numerator => (
                    [0, 1, 2].map(|i| scale * qv[i] * vals[i][c]),
                    ((umin * qlo).min(umin * qhi), (umax * qlo).max(umax * qhi)),
                ),
                PerspectiveTerm::SlopeX | PerspectiveTerm::SlopeY => {
                    let w = if term == PerspectiveTerm::SlopeX {
                        &at.lx
                    } else {
                        &at.ly
                    };
                    let nx: f64 = (0..3).map(|i| w[i] * qv[i] * vals[i][c]).sum();
                    let qx: f64 = (0..3).map(|i| w[i] * qv[i]).sum();
                    let d = [0, 1, 2].map(|i| scale * scale * qv[i] * (nx - vals[i][c] * qx));
                    if d.iter().any(|x| !x.is_finite()) {
                        return Err((n, PlaneError::Bands));
                    }
                    // The numerator is linear: over `E_k` (the triangle where
                    // `q_raw ≤ 4^-k`) its extremes are at the corners of that polygon. The
                    // sides it can reach get a test.
                    let (lo, hi) = clipped_extremes(&at, rr, &qv, &d, (1.0 + BAND_MARGIN) / scale);
                    let most = lo.abs().max(hi.abs());
                    let reach = limit * (1.0 - 1e-9);
                    if hi >= reach {
                        clamps.push((n, d, 1.0, most, 0));
                    }
                    if lo <= -reach {
                        clamps.push((n, d, -1.0, most, 0));
                    }
                    (
                        d.map(|x| x / SLOPE_SCALE),
                        (-limit / SLOPE_SCALE, limit / SLOPE_SCALE),
                    )
                }
            };
            let e0 = f64_error(&v, &at, rr, f.format.ulp().recip());
            if e0 > 0.25 {
                return Err((n, PlaneError::Bands));
            }
            let bound = emit_plane_over(p, f, &v, &at, range, e0, word_bits).map_err(|e| (n, e))?;
            stats.bound_lsb = stats.bound_lsb.max(bound);
            for clamp in clamps.iter_mut().filter(|c| c.0 == n) {
                clamp.4 = bound;
            }
        }
        if !clamps.is_empty() {
            let Some(bit) = scratch else {
                return Err((clamps[0].0, PlaneError::NoScratch));
            };
            emit::save_enable(p, bit);
            for (j, &(n, d, side, most, plane)) in clamps.iter().enumerate() {
                if j > 0 {
                    emit::restore_enable(p, bit);
                }
                let f = &plans[n];
                let extra =
                    clamp_test(p, f, &d, side, most, &at, rr, word_bits).map_err(|e| (n, e))?;
                let raw = f.format.quantize(side * limit / SLOPE_SCALE);
                emit::const_to_field(p, f.start, u32::from(f.width), raw, false);
                stats.bound_lsb = stats.bound_lsb.max(plane + extra);
                stats.clamp_tests += 1;
            }
            emit::restore_enable(p, bit);
        }
        if k < deepest {
            // E &= (1 − 4^(k+1)·q_raw ≥ 0): the pixels of the deeper bands.
            let e = word_bits as i32 - 3;
            let next = BAND_RATIO * scale;
            let v = qv.map(|q| 1.0 - next * q);
            // Its rounding and f64 error, in units of 2^-e, within the stated margin.
            let err = delta(at.reach) + f64_error(&v, &at, rr, 2f64.powi(e));
            if err.is_nan() || err >= 0.5 * BAND_MARGIN * 2f64.powi(e) {
                return Err((first, PlaneError::Bands));
            }
            sign_test(p, &v, &at, 2f64.powi(e), word_bits);
        }
    }
    Ok(stats)
}

/// `E &= (side·(dnum − side·L) ≥ 0)` for the derivative numerator with vertex values `d`
/// (unscaled by `SLOPE_SCALE`) and at most `most` in magnitude over the enabled pixels, in
/// the units of field `f` with the guard bits the word leaves over that range; the test's
/// rounding in LSBs of `f`, rounded up, plus 1.
#[allow(clippy::too_many_arguments)]
fn clamp_test(
    p: &mut Program,
    f: &FieldPlan,
    d: &[f64; 3],
    side: f64,
    most: f64,
    at: &PlaneAt,
    rr: &PixelRect,
    word_bits: u32,
) -> Result<u32, PlaneError> {
    let limit = DERIVATIVE_NUMERATOR_LIMIT;
    let v = d.map(|x| side * (x - side * limit) / SLOPE_SCALE);
    let lsb = f.format.ulp().recip();
    let most = v
        .iter()
        .fold(0.0f64, |m, x| m.max(x.abs()))
        .min((most + limit) / SLOPE_SCALE)
        * lsb;
    let dl = delta(at.reach);
    let top = 2f64.powi(word_bits as i32 - 1);
    // The most guard bits (up to 16) whose values over the triangle cannot wrap.
    let mut g = 16i32;
    while g > -40 && most * 2f64.powi(g) + dl + 2.0 >= top {
        g -= 1;
    }
    let unit = lsb * 2f64.powi(g);
    let err = dl + f64_error(&v, at, rr, unit);
    if !err.is_finite() {
        return Err(PlaneError::Bands);
    }
    sign_test(p, &v, at, unit, word_bits);
    Ok((err * 2f64.powi(-g)).ceil() as u32 + 1)
}

/// `E &= (V ≥ 0)` for the plane through vertex values `v`, in units of `1/unit`, referred to
/// `at` (its sign read over `word_bits` bits).
fn sign_test(p: &mut Program, v: &[f64; 3], at: &PlaneAt, unit: f64, word_bits: u32) {
    let dot = |w: &[f64; 3]| w[0] * v[0] + w[1] * v[1] + w[2] * v[2];
    let a = (dot(&at.lx) * unit).round() as i128;
    let b = (dot(&at.ly) * unit).round() as i128;
    let c_ref = (dot(&at.l) * unit).round() as i128;
    let c = c_ref - a * i128::from(at.xr) - b * i128::from(at.yr);
    emit::load_linear(p, a, b, c, word_bits);
    emit::sign_to_enable(p, word_bits);
}

/// How far the f64 arithmetic of the plane through `v` (in units of `1/unit`, referred to
/// `at`) may put its coefficients' values over the box `rr`, in those units: its terms' size
/// there times 2^-50 (a few roundings of relative 2^-53 each).
fn f64_error(v: &[f64; 3], at: &PlaneAt, rr: &PixelRect, unit: f64) -> f64 {
    let dx = (at.xr - rr.x0).abs().max((rr.x1 - 1 - at.xr).abs()) as f64;
    let dy = (at.yr - rr.y0).abs().max((rr.y1 - 1 - at.yr).abs()) as f64;
    let size: f64 = (0..3)
        .map(|i| (at.lx[i].abs() * dx + at.ly[i].abs() * dy + at.l[i].abs()) * v[i].abs())
        .sum();
    let e = size * unit * 2f64.powi(-50);
    if e.is_finite() { e } else { f64::INFINITY }
}

/// The least and largest value of the linear function with vertex values `d` over the
/// pixels of the box `rr` inside the triangle where the linear `q` (vertex values `qv`) is at
/// most `limit`: at the corners of that convex polygon (the box clipped by the triangle's
/// three edges and by `q ≤ limit`; empty: `(∞, −∞)`).
pub fn clipped_extremes(
    at: &PlaneAt,
    rr: &PixelRect,
    qv: &[f64; 3],
    d: &[f64; 3],
    limit: f64,
) -> (f64, f64) {
    // A linear function of the pixel as (value at the reference, ∂x, ∂y).
    let of = |v: &[f64; 3]| -> [f64; 3] {
        let dot = |w: &[f64; 3]| w[0] * v[0] + w[1] * v[1] + w[2] * v[2];
        [dot(&at.l), dot(&at.lx), dot(&at.ly)]
    };
    let eval = |f: &[f64; 3], p: (f64, f64)| {
        f[0] + f[1] * (p.0 - at.xr as f64) + f[2] * (p.1 - at.yr as f64)
    };
    let (x0, y0, x1, y1) = (
        rr.x0 as f64,
        rr.y0 as f64,
        (rr.x1 - 1) as f64,
        (rr.y1 - 1) as f64,
    );
    let mut poly = vec![(x0, y0), (x1, y0), (x1, y1), (x0, y1)];
    let mut halves: Vec<[f64; 3]> = (0..3)
        .map(|i| {
            let mut e = [0.0; 3];
            e[i] = 1.0;
            // l_i ≥ 0, with room for the f64 weights of a covered pixel.
            let mut f = of(&e);
            f[0] += 1e-9;
            f
        })
        .collect();
    let q = of(qv);
    halves.push([limit - q[0], -q[1], -q[2]]);
    for h in &halves {
        let mut next = Vec::with_capacity(poly.len() + 1);
        for (n, &p) in poly.iter().enumerate() {
            let r = poly[(n + 1) % poly.len()];
            let (fp, fr) = (eval(h, p), eval(h, r));
            if fp >= 0.0 {
                next.push(p);
            }
            if (fp >= 0.0) != (fr >= 0.0) {
                let t = fp / (fp - fr);
                next.push((p.0 + t * (r.0 - p.0), p.1 + t * (r.1 - p.1)));
            }
        }
        poly = next;
        if poly.is_empty() {
            break;
        }
    }
    let f = of(d);
    poly.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |m, &p| {
            let v = eval(&f, p);
            (m.0.min(v), m.1.max(v))
        })
}

/// The reference of a band's planes: the pixel of the box nearest the line `q_raw = target`
/// (clamped into the box), from the box's centre.
fn band_reference(t: &TrianglePrim, rr: &PixelRect, qv: &[f64; 3], target: f64) -> PlaneAt {
    let (xc, yc) = ((rr.x0 + rr.x1 - 1) / 2, (rr.y0 + rr.y1 - 1) / 2);
    let centre = PlaneAt::new(t, rr, xc, yc);
    let q = (0..3).map(|i| centre.l[i] * qv[i]).sum::<f64>();
    let qx = (0..3).map(|i| centre.lx[i] * qv[i]).sum::<f64>();
    let qy = (0..3).map(|i| centre.ly[i] * qv[i]).sum::<f64>();
    let g2 = qx * qx + qy * qy;
    if g2.is_nan() || g2 <= 0.0 {
        return centre;
    }
    let s = (target - q) / g2;
    let x = (xc as f64 + s * qx).round();
    let y = (yc as f64 + s * qy).round();
    let clamp = |v: f64, lo: i64, hi: i64| {
        if v.is_finite() {
            (v as i64).clamp(lo, hi)
        } else {
            lo
        }
    };
    PlaneAt::new(
        t,
        rr,
        clamp(x, rr.x0, rr.x1 - 1),
        clamp(y, rr.y0, rr.y1 - 1),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bands_of_the_denominator() {
        assert_eq!(band_of(1.0), 0);
        assert_eq!(band_of(0.2500001), 0);
        assert_eq!(band_of(0.25), 1);
        assert_eq!(band_of(1.0 / 16.0 + 1e-9), 1);
        assert_eq!(band_of(1.0 / 16.0), 2);
        assert_eq!(band_of(1e-3), 4);
    }
}
