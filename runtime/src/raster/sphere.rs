//! A sphere's coverage as one integer quadratic in pixel indices, shared by the CPU reference
//! and the machine's QEE so that both cover exactly the same pixels.
//!
//! The ray through the centre of pixel `(px, py)` has eye slopes `sx`, `sy` affine in `px`,
//! `py`; in the sphere's shape space its direction `d = M·(sx, sy, −1)` is affine in them
//! too, so the discriminant `(o·d)² − (d·d)(o·o − r²)` of the ray–sphere equation is a
//! quadratic in `(px, py)`. The graphics processor computes it once per sphere (f64) about a
//! reference pixel `(xr, yr)` (the centre of the sphere's pixel box), scales it by `2^s` so
//! that its magnitude over the box stays below `2^30` (one guard bit below the QEE word's
//! sign), rounds the six coefficients to integers and expands them exactly (i128) into
//! absolute pixel indices ([`SphereQuadratic::coeffs`], the QEE's `[A, B, C, D, E, F]`).
//! **Coverage is `Q(px, py) ≥ 0` for pixels inside the sphere's box**, on both backends.
//! Rounding the coefficients moves `Q` by at most `½·(X² + |XY| + Y² + |X| + |Y| + 1)`
//! units (`X`, `Y` from the reference): the integer disc differs in sign from the exact one
//! only in a thin band along the silhouette (tested).
//!
//! Only spheres wholly between the near and far planes get a quadratic: there `Q ≥ 0` means
//! the near root lies in `[near, far]`. Others keep the exact per-pixel ray test on the CPU
//! and are refused by the machine (E1213).

use glam::{DMat4, DVec3};
use ppsl_compiler::ir::View;

use crate::geometry::bin::PixelRect;

/// The magnitude the scaled discriminant keeps below over the sphere's box: one guard bit
/// under the sign of a 32-bit QEE word.
pub const SPHERE_MAGNITUDE_BITS: u32 = 30;

/// One sphere's integer coverage expression.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SphereQuadratic {
    /// `[A, B, C, D, E, F]` of `A·x + B·y + C + D·x² + E·x·y + F·y²`, absolute pixel indices.
    pub coeffs: [i128; 6],
    /// The same, about the reference pixel (`X = px − xr`, `Y = py − yr`).
    pub centred: [i128; 6],
    /// The reference pixel.
    pub reference: (i64, i64),
    /// The scale exponent `s` (the discriminant times `2^s`).
    pub scale_log2: i32,
}

impl SphereQuadratic {
    /// The integer discriminant at pixel `(px, py)`.
    pub fn at(&self, px: i64, py: i64) -> i128 {
        let [a, b, c, d, e, f] = self.coeffs;
        let (x, y) = (i128::from(px), i128::from(py));
        a * x + b * y + c + d * x * x + e * x * y + f * y * y
    }

    /// Whether pixel `(px, py)` is covered (inside `rect`, the sphere's box, and `Q ≥ 0`).
    pub fn covers(&self, rect: &PixelRect, px: i64, py: i64) -> bool {
        px >= rect.x0 && px < rect.x1 && py >= rect.y0 && py < rect.y1 && self.at(px, py) >= 0
    }

    /// A bound on `|Q|` over the pixels of `r` (relative to the reference pixel): the sum of
    /// each centred term's largest magnitude.
    pub fn magnitude_over(&self, r: &PixelRect) -> i128 {
        let (xr, yr) = self.reference;
        let mx = i128::from((r.x0 - xr).abs().max((r.x1 - 1 - xr).abs()));
        let my = i128::from((r.y0 - yr).abs().max((r.y1 - 1 - yr).abs()));
        let [a, b, c, d, e, f] = self.centred.map(i128::abs);
        a * mx + b * my + c + d * mx * mx + e * mx * my + f * my * my
    }
}

/// The quadratic of the sphere (`center`, `radius` in shape space, `eye_to_shape` its
/// inverse model-view) over its pixel box `rect`, or `None` when it does not lie wholly
/// within the near and far planes or has no usable scale.
pub fn sphere_quadratic(
    view: &View,
    eye_to_shape: &DMat4,
    model_view: &DMat4,
    center: DVec3,
    radius: f64,
    rect: &PixelRect,
) -> Option<SphereQuadratic> {
    // Eye depth range of the (possibly scaled) sphere: its centre's ∓ radius·|row z|.
    let row = DVec3::new(
        model_view.x_axis.z,
        model_view.y_axis.z,
        model_view.z_axis.z,
    );
    let zc = model_view.transform_point3(center).z;
    let reach = radius * row.length();
    let (nearest, farthest) = (-zc - reach, -zc + reach);
    if !(nearest > view.near && farthest < view.far) || rect.is_empty() {
        return None;
    }
    let (xr, yr) = ((rect.x0 + rect.x1 - 1) / 2, (rect.y0 + rect.y1 - 1) / 2);
    // Eye slopes at the reference pixel's centre and their steps per pixel.
    let [s0, t0] = view.eye_slope([xr as f64 + 0.5, yr as f64 + 0.5]);
    let [s1, t1] = view.eye_slope([xr as f64 + 1.5, yr as f64 + 1.5]);
    let (ax, ay) = (s1 - s0, t1 - t0);
    // d = u·sx + v·sy + w in shape space; o the eye in shape space, relative to the centre.
    let u = eye_to_shape.transform_vector3(DVec3::X);
    let v = eye_to_shape.transform_vector3(DVec3::Y);
    let w = eye_to_shape.transform_vector3(DVec3::NEG_Z);
    let o = eye_to_shape.transform_point3(DVec3::ZERO) - center;
    let c = o.dot(o) - radius * radius;
    let (ou, ov, ow) = (o.dot(u), o.dot(v), o.dot(w));
    // disc(sx, sy) = P sx² + Qc sx sy + R sy² + S sx + T sy + U.
    let p = ou * ou - c * u.dot(u);
    let q = 2.0 * (ou * ov - c * u.dot(v));
    let r = ov * ov - c * v.dot(v);
    let s = 2.0 * (ou * ow - c * u.dot(w));
    let t = 2.0 * (ov * ow - c * v.dot(w));
    let k = ow * ow - c * w.dot(w);
    // Substitute sx = s0 + ax·X, sy = t0 + ay·Y: [X, Y, 1, X², XY, Y²].
    let centred = [
        ax * (2.0 * p * s0 + q * t0 + s),
        ay * (2.0 * r * t0 + q * s0 + t),
        p * s0 * s0 + q * s0 * t0 + r * t0 * t0 + s * s0 + t * t0 + k,
        p * ax * ax,
        q * ax * ay,
        r * ay * ay,
    ];
    let mx = ((rect.x0 - xr).abs().max(rect.x1 - 1 - xr)) as f64;
    let my = ((rect.y0 - yr).abs().max(rect.y1 - 1 - yr)) as f64;
    let mono = [mx, my, 1.0, mx * mx, mx * my, my * my];
    let magnitude: f64 = centred.iter().zip(mono).map(|(c, m)| c.abs() * m).sum();
    let rounding: f64 = 0.5 * mono.iter().sum::<f64>();
    if !(magnitude.is_finite() && magnitude > 0.0) || rounding >= 2f64.powi(28) {
        return None;
    }
    // The largest s with magnitude·2^s + rounding < 2^30.
    let room = 2f64.powi(SPHERE_MAGNITUDE_BITS as i32) - rounding;
    let scale_log2 = (room / magnitude).log2().floor() as i32;
    if !(-1000..=1000).contains(&scale_log2) {
        return None;
    }
    let scale = 2f64.powi(scale_log2);
    let k = centred.map(|c| (c * scale).round() as i128);
    let (x, y) = (i128::from(xr), i128::from(yr));
    let [kx, ky, k1, kxx, kxy, kyy] = k;
    let coeffs = [
        kx - 2 * kxx * x - kxy * y,
        ky - 2 * kyy * y - kxy * x,
        k1 - kx * x - ky * y + kxx * x * x + kxy * x * y + kyy * y * y,
        kxx,
        kxy,
        kyy,
    ];
    Some(SphereQuadratic {
        coeffs,
        centred: k,
        reference: (xr, yr),
        scale_log2,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn view() -> View {
        View {
            width: 200,
            height: 160,
            fov_y_deg: 45.0,
            near: 0.5,
            far: 50.0,
        }
    }

    #[test]
    fn the_quadratic_is_the_discriminant_and_fits_its_bits() {
        let view = view();
        // A sphere 4 units ahead, a little off axis, seen without a model transform.
        let mv = DMat4::IDENTITY;
        let center = DVec3::new(0.4, -0.3, -4.0);
        let rect = PixelRect {
            x0: 90,
            y0: 80,
            x1: 170,
            y1: 150,
        };
        let q = sphere_quadratic(&view, &mv.inverse(), &mv, center, 0.8, &rect).unwrap();
        assert!(q.magnitude_over(&rect) < 1 << SPHERE_MAGNITUDE_BITS);
        let mut covered = 0;
        for py in rect.y0..rect.y1 {
            for px in rect.x0..rect.x1 {
                let [sx, sy] = view.eye_slope([px as f64 + 0.5, py as f64 + 0.5]);
                let d = DVec3::new(sx, sy, -1.0);
                let o = -center;
                let disc = o.dot(d).powi(2) - d.dot(d) * (o.dot(o) - 0.64);
                let got = q.at(px, py) as f64 * 2f64.powi(-q.scale_log2);
                // Equal up to the coefficients' rounding (in scaled units, ≤ ~½·(80² + ...)).
                let slack = 2f64.powi(-q.scale_log2) * 0.5 * (3.0 * 80.0 * 80.0 + 161.0);
                assert!((got - disc).abs() <= slack, "({px}, {py}): {got} vs {disc}");
                covered += usize::from(q.covers(&rect, px, py));
            }
        }
        assert!(covered > 500, "{covered}");
    }

    #[test]
    fn a_sphere_across_the_near_plane_has_no_quadratic() {
        let view = view();
        let mv = DMat4::IDENTITY;
        let rect = PixelRect {
            x0: 0,
            y0: 0,
            x1: 200,
            y1: 160,
        };
        let near = DVec3::new(0.0, 0.0, -0.8);
        assert!(sphere_quadratic(&view, &mv, &mv, near, 0.5, &rect).is_none());
    }
}
