//! What the geometry supplies to a visible pixel: the eye-space normal `N` and the texture
//! coordinates `uv`, interpolated linearly in screen space (as the QEE computes ordinary
//! varyings) or perspective-correct with their screen-space derivatives (for `perspective`
//! varyings) under the machine's rules (`docs/language.md`):
//!
//! - the denominator `q` (the vertices' `near_w / w`, linear in screen space) is scaled so
//!   that it lies in `(1/4, 1]`: by 1 over the part of a triangle whose eye depth is within
//!   4× of its nearest vertex, by 4 over the next band (4× to 16×), and so on — bands whose
//!   edges are lines of constant depth, chosen per pixel by comparing `q` with the band
//!   limits, never by cutting the triangle;
//! - the derivative numerators `∂u·q²` (linear in screen space) are clamped to
//!   ±[`DERIVATIVE_NUMERATOR_LIMIT`], so `|∂u| ≤ 0.01/q²`.
//!
//! Spheres supply exact values; their `uv` derivatives are analytic (`raster::sphere::
//! uv_derivatives`: the hit's motion along the sphere per pixel, the formula the machine's
//! geometry pass evaluates per pixel too), clamped to ±0.16, the widest the triangle rule
//! allows.

use glam::DVec3;

use crate::geometry::{Geometry, Primitive, TrianglePrim};

/// The bound on a derivative numerator `∂u·q²`.
pub const DERIVATIVE_NUMERATOR_LIMIT: f64 = 0.01;
/// The largest far-to-near ratio of `q` within one band.
pub const BAND_RATIO: f64 = 4.0;
/// The clamp of a sphere's `uv` derivatives: 0.01 / (1/4)².
pub const SPHERE_DERIVATIVE_LIMIT: f64 = DERIVATIVE_NUMERATOR_LIMIT * BAND_RATIO * BAND_RATIO;

/// An attribute the geometry supplies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Attribute {
    /// `N`: the eye-space surface normal (vec3).
    Normal,
    /// `uv`: texture coordinates (vec2).
    Uv,
}

/// One attribute at one pixel: value and screen-space derivatives (zero for a linear one),
/// up to three components.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Interpolated {
    pub value: [f64; 3],
    pub ddx: [f64; 3],
    pub ddy: [f64; 3],
}

/// A perspective varying's terms at one pixel of a triangle, as the machine's G-buffer holds
/// them: the band-scaled denominator `q ∈ (1/4, 1]`, the numerators `scale·n` (`n = Σ lᵢ·qᵢ·vᵢ`)
/// and the derivative numerators `scale²·(∂n·q_raw − n·∂q)` before their clamp to
/// ±[`DERIVATIVE_NUMERATOR_LIMIT`] (the value is `num/q`, the derivative `clamp(dnum)/q²`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PerspectiveTerms {
    pub q: f64,
    pub num: [f64; 3],
    pub ddx_num: [f64; 3],
    pub ddy_num: [f64; 3],
}

/// The [`PerspectiveTerms`] of vertex values `values` at pixel `(px, py)` of `t`.
pub fn perspective_terms(
    t: &TrianglePrim,
    values: &[[f64; 3]; 3],
    px: i64,
    py: i64,
) -> PerspectiveTerms {
    let l = t.setup.barycentrics(px, py);
    let (lx, ly) = t.setup.barycentric_steps();
    let w_near = t.w.iter().copied().fold(f64::INFINITY, f64::min);
    let qv = t.w.map(|w| w_near / w);
    let dot = |weights: &[f64; 3], f: &dyn Fn(usize) -> f64| -> f64 {
        (0..3).map(|i| weights[i] * f(i)).sum()
    };
    let q_raw = dot(&l, &|i| qv[i]);
    let (qx, qy) = (dot(&lx, &|i| qv[i]), dot(&ly, &|i| qv[i]));
    let mut scale = 1.0;
    while q_raw * scale <= 1.0 / BAND_RATIO && scale < 1e30 {
        scale *= BAND_RATIO;
    }
    let mut out = PerspectiveTerms {
        q: q_raw * scale,
        num: [0.0; 3],
        ddx_num: [0.0; 3],
        ddy_num: [0.0; 3],
    };
    #[allow(clippy::needless_range_loop)] // c picks a component of each vertex value
    for c in 0..3 {
        let n = dot(&l, &|i| qv[i] * values[i][c]);
        let (nx, ny) = (
            dot(&lx, &|i| qv[i] * values[i][c]),
            dot(&ly, &|i| qv[i] * values[i][c]),
        );
        out.num[c] = scale * n;
        out.ddx_num[c] = scale * scale * (nx * q_raw - n * qx);
        out.ddy_num[c] = scale * scale * (ny * q_raw - n * qy);
    }
    out
}

/// `attribute` of the primitive visible at pixel `(px, py)`.
pub fn interpolate(
    geometry: &Geometry,
    primitive: &Primitive,
    px: i64,
    py: i64,
    attribute: Attribute,
    perspective: bool,
) -> Interpolated {
    match primitive {
        Primitive::Triangle(t) => {
            let values: [[f64; 3]; 3] = match attribute {
                Attribute::Normal => t.normal.map(|n: DVec3| n.to_array()),
                Attribute::Uv => t.uv.map(|uv| [uv.x, uv.y, 0.0]),
            };
            let l = t.setup.barycentrics(px, py);
            if !perspective {
                let mut value = [0.0; 3];
                for (c, v) in value.iter_mut().enumerate() {
                    *v = (0..3).map(|i| l[i] * values[i][c]).sum();
                }
                return Interpolated {
                    value,
                    ..Interpolated::default()
                };
            }
            let terms = perspective_terms(t, &values, px, py);
            let q = terms.q;
            let mut out = Interpolated::default();
            for c in 0..3 {
                let limit = DERIVATIVE_NUMERATOR_LIMIT;
                out.value[c] = terms.num[c] / q;
                out.ddx[c] = terms.ddx_num[c].clamp(-limit, limit) / (q * q);
                out.ddy[c] = terms.ddy_num[c].clamp(-limit, limit) / (q * q);
            }
            out
        }
        Primitive::Sphere(s) => {
            let view = &geometry.camera.view;
            let centre = [px as f64 + 0.5, py as f64 + 0.5];
            let Some(hit) = s.covered_hit(view, px, py) else {
                return Interpolated::default();
            };
            match attribute {
                Attribute::Normal => Interpolated {
                    value: hit.normal.to_array(),
                    ..Interpolated::default()
                },
                Attribute::Uv => {
                    let mut out = Interpolated {
                        value: [hit.uv.x, hit.uv.y, 0.0],
                        ..Interpolated::default()
                    };
                    if perspective {
                        let lim = SPHERE_DERIVATIVE_LIMIT;
                        let [dx, dy] = crate::raster::sphere::uv_derivatives(
                            view,
                            &s.eye_to_shape,
                            s.center,
                            s.radius,
                            centre,
                            hit.distance,
                        )
                        .map(|d| d.map(|x| x.clamp(-lim, lim)));
                        out.ddx = [dx[0], dx[1], 0.0];
                        out.ddy = [dy[0], dy[1], 0.0];
                    }
                    out
                }
            }
        }
    }
}

/// The shared perspective denominator `q` a triangle's perspective varyings are divided by at
/// pixel `(px, py)`, scaled into its band `(1/4, 1]` as [`interpolate`] scales it (what the
/// machine's geometry pass stores for `persp.q`); `None` for a sphere, whose values are exact.
pub fn perspective_denominator(primitive: &Primitive, px: i64, py: i64) -> Option<f64> {
    let Primitive::Triangle(t) = primitive else {
        return None;
    };
    let l = t.setup.barycentrics(px, py);
    let w_near = t.w.iter().copied().fold(f64::INFINITY, f64::min);
    let q_raw: f64 = (0..3).map(|i| l[i] * (w_near / t.w[i])).sum();
    let mut scale = 1.0;
    while q_raw * scale <= 1.0 / BAND_RATIO && scale < 1e30 {
        scale *= BAND_RATIO;
    }
    Some(q_raw * scale)
}
