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
//! and are refused by the machine (E1211).
//!
//! **Depth** ([`SphereDepth`]): with the eye ray `o + t·d` in shape space, the near hit's
//! `1/t = (−b + √disc)/c` (`b = o·d` affine in the pixel, `c = o·o − r² > 0`), and the
//! depth `K·(1 − near/t)` is affine in `1/t`: **a plane plus a constant times `√disc`**. The
//! root comes from a finer radicand `R = max(0, Q·2^j + Q₂)`, where the refinement `Q₂` is a
//! second integer quadratic holding what rounding `Q`'s coefficients dropped (the pair is
//! the discriminant scaled by `2^(s+j)` with each coefficient rounded once); then
//! `S = ⌊√R⌋` and the code is `⌊(P(X, Y) + G·S) / 2^m⌋` with an integer plane `P` (about
//! the reference pixel) and integer gain `G`. The CPU reference evaluates exactly this
//! integer function; the machine computes it bit-serially, so both give the same code at
//! every pixel. Its distance from `DEPTH_MAX · depth` of the exact hit is at most
//! [`SphereDepth::bound`] codes (the roundings of `P` and `G`, the root's floor and the
//! radicand's rounding, `√ε` at the silhouette where `√` is steepest), tested.

use glam::{DMat4, DVec3};
use ppsl_compiler::ir::View;

use crate::geometry::bin::PixelRect;
use crate::raster::setup::DEPTH_MAX;

/// The magnitude the scaled discriminant keeps below over the sphere's box: one guard bit
/// under the sign of a 32-bit QEE word.
pub const SPHERE_MAGNITUDE_BITS: u32 = 30;

/// One sphere's integer coverage expression.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SphereQuadratic {
    /// `[A, B, C, D, E, F]` of `A·x + B·y + C + D·x² + E·x·y + F·y²`, absolute pixel indices.
    pub coeffs: [i128; 6],
    /// The same, about the reference pixel (`X = px − xr`, `Y = py − yr`).
    pub centred: [i128; 6],
    /// The reference pixel.
    pub reference: (i64, i64),
    /// The scale exponent `s` (the discriminant times `2^s`).
    pub scale_log2: i32,
    /// The integer depth code; `None` when its range could leave the codes' (the CPU then
    /// keeps the exact hit's code and the machine refuses the sphere, E1213).
    pub depth: Option<SphereDepth>,
}

/// The largest refinement shift `j`: the radicand `Q·2^j + Q₂` stays below `2^49`, a root of
/// 25 bits.
pub const REFINE_MAX: u32 = 18;

/// A sphere's depth code as an exact integer function of the pixel (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SphereDepth {
    /// The refinement quadratic `Q₂`: absolute (`[A, B, C, D, E, F]` as the QEE's) and
    /// about the reference pixel.
    pub refine: [i128; 6],
    pub refine_centred: [i128; 6],
    /// `j`: the radicand is `R = max(0, Q·2^j + Q₂)`.
    pub refine_shift: u32,
    /// `h`: `S = ⌊√R⌋ ≈ √disc · 2^h` (disc in the ray's own units).
    pub root_shift: i32,
    /// `[A, B, C]` of the plane `P = C + (A·X + B·Y)·2^plane_shift` about the reference
    /// pixel (its slopes coarser than its constant: the slopes' variation over the box is
    /// one QEE stream).
    pub plane: [i128; 3],
    pub plane_shift: u32,
    /// `G` (≤ 0: a larger root is nearer).
    pub gain: i128,
    /// `m`: the code is `⌊(P + G·S) / 2^m⌋` (the constant holds the half for rounding).
    pub drop: u32,
    /// A bound on the root `S` over the sphere's box.
    pub root_max: i128,
    /// The bound on `|code − DEPTH_MAX·depth|` of the exact hit, in codes.
    pub bound: f64,
}

impl SphereDepth {
    /// The radicand `R = max(0, Q·2^j + Q₂)` at pixel `(px, py)`.
    pub fn radicand(&self, q: &SphereQuadratic, px: i64, py: i64) -> i128 {
        let fine = (q.at(px, py) << self.refine_shift) + quadratic_at(&self.refine, px, py);
        fine.max(0)
    }

    /// The root `S = ⌊√R⌋` at pixel `(px, py)`.
    pub fn root(&self, q: &SphereQuadratic, px: i64, py: i64) -> i128 {
        self.radicand(q, px, py).isqrt()
    }

    /// The depth code at a covered pixel `(px, py)`: `⌊(P + G·S) / 2^m⌋`, within the codes'
    /// range wherever `R`'s root is within [`SphereDepth::root_max`] (the graphics processor
    /// checked it; the clamp only keeps the function total).
    pub fn code_at(&self, q: &SphereQuadratic, px: i64, py: i64) -> u32 {
        let (x, y) = (
            i128::from(px - q.reference.0),
            i128::from(py - q.reference.1),
        );
        let v = self.linear().at(x, y, self.root(q, px, py));
        v.clamp(0, i128::from(DEPTH_MAX)) as u32
    }

    /// The code as a [`RootLinear`].
    pub fn linear(&self) -> RootLinear {
        RootLinear {
            plane: self.plane,
            plane_shift: self.plane_shift,
            gain: self.gain,
            drop: self.drop,
            error: self.bound,
        }
    }
}

/// `A·x + B·y + C + D·x² + E·x·y + F·y²`.
pub fn quadratic_at(k: &[i128; 6], px: i64, py: i64) -> i128 {
    let [a, b, c, d, e, f] = *k;
    let (x, y) = (i128::from(px), i128::from(py));
    a * x + b * y + c + d * x * x + e * x * y + f * y * y
}

/// The centred coefficients `[X, Y, 1, X², XY, Y²]` about `(xr, yr)` expanded exactly into
/// absolute pixel indices.
pub fn absolute(k: &[i128; 6], xr: i64, yr: i64) -> [i128; 6] {
    let (x, y) = (i128::from(xr), i128::from(yr));
    let [kx, ky, k1, kxx, kxy, kyy] = *k;
    [
        kx - 2 * kxx * x - kxy * y,
        ky - 2 * kyy * y - kxy * x,
        k1 - kx * x - ky * y + kxx * x * x + kxy * x * y + kyy * y * y,
        kxx,
        kxy,
        kyy,
    ]
}

/// `Σ |k_i|·mono_i`: a bound on a centred quadratic's magnitude over a box whose monomials'
/// largest magnitudes are `mono`.
pub fn magnitude(k: &[i128; 6], mono: &[i128; 6]) -> i128 {
    k.iter().zip(mono).map(|(k, m)| k.abs() * m).sum()
}

/// The largest magnitudes of `[X, Y, 1, X², XY, Y²]` over `r` about `(xr, yr)`.
pub fn monomials(r: &PixelRect, xr: i64, yr: i64) -> [i128; 6] {
    let mx = i128::from((r.x0 - xr).abs().max((r.x1 - 1 - xr).abs()));
    let my = i128::from((r.y0 - yr).abs().max((r.y1 - 1 - yr).abs()));
    [mx, my, 1, mx * mx, mx * my, my * my]
}

/// A quadratic known in f64 (`exact`, centred, already in its integer units) split into the
/// rounded coarse part `coarse` and a refinement at the largest shift `j ≤ max_shift` (of
/// parity `parity` when given) whose magnitude over the box (`mono`) stays below
/// `2^limit_bits`: `(j, refinement)` with `coarse·2^j + refinement = round(exact·2^j)`.
pub fn refinement(
    exact: &[f64; 6],
    coarse: &[i128; 6],
    mono: &[i128; 6],
    max_shift: u32,
    parity: Option<u32>,
    limit_bits: u32,
) -> Option<(u32, [i128; 6])> {
    (0..=max_shift).rev().find_map(|j| {
        if parity.is_some_and(|p| j % 2 != p % 2) {
            return None;
        }
        let scale = 2f64.powi(j as i32);
        let mut r = [0i128; 6];
        for i in 0..6 {
            let fine = (exact[i] * scale).round();
            if !fine.is_finite() || fine.abs() >= 2f64.powi(80) {
                return None;
            }
            r[i] = fine as i128 - (coarse[i] << j);
        }
        (magnitude(&r, mono) < 1i128 << limit_bits).then_some((j, r))
    })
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

/// The eye rays of a sphere's pixels about a reference pixel, in the sphere's shape space:
/// the ray through pixel `(xr + X, yr + Y)`'s centre has eye slopes `(s0 + ax·X, t0 + ay·Y)`
/// and shape-space direction `d = u·sx + v·sy + w`; `o` is the eye relative to the centre.
/// What the coverage quadratic, the depth code and the per-pixel normal and `uv` are all
/// expanded from.
#[derive(Debug, Clone, Copy)]
pub struct RayFrame {
    pub s0: f64,
    pub t0: f64,
    pub ax: f64,
    pub ay: f64,
    pub u: DVec3,
    pub v: DVec3,
    pub w: DVec3,
    pub o: DVec3,
}

impl RayFrame {
    pub fn new(view: &View, eye_to_shape: &DMat4, center: DVec3, (xr, yr): (i64, i64)) -> Self {
        let [s0, t0] = view.eye_slope([xr as f64 + 0.5, yr as f64 + 0.5]);
        let [s1, t1] = view.eye_slope([xr as f64 + 1.5, yr as f64 + 1.5]);
        RayFrame {
            s0,
            t0,
            ax: s1 - s0,
            ay: t1 - t0,
            u: eye_to_shape.transform_vector3(DVec3::X),
            v: eye_to_shape.transform_vector3(DVec3::Y),
            w: eye_to_shape.transform_vector3(DVec3::NEG_Z),
            o: eye_to_shape.transform_point3(DVec3::ZERO) - center,
        }
    }
}

/// The screen-space derivatives of a sphere's `uv` at the hit `t` (eye distance along the
/// ray through `screen`), analytic: `[[∂u/∂x, ∂v/∂x], [∂u/∂y, ∂v/∂y]]` per pixel, before any
/// clamp. With the shape-space unit hit `l = o' + (t/r)·d` (`o'` the eye over the radius, `d`
/// the ray's direction) and `E = ∂d` the ray's constant step per pixel along a screen axis,
/// the hit stays on the sphere (`l·∂l = 0`), so `∂l = (t/r)·(E − (l·E)/(l·d)·d)` — with
/// `h = l·o' − 1` (the grazing factor, 0 at the silhouette) that is
/// `(t/r)·(E + (l·E)/h·(l − o'))`. Then `u = ½ + atan2(l.x, l.z)/2π` and `v = acos(l.y)/π`
/// give `∂u = (l.z·∂l.x − l.x·∂l.z)/(2π·ρ²)` and `∂v = −∂l.y/(π·ρ)`, `ρ² = l.x² + l.z²`. They
/// grow without bound toward the silhouette (`h → 0`) and, for `u`, the poles (`ρ → 0`): a
/// non-finite value is returned as ±∞ by its sign (0 where both parts vanish), for the
/// caller's clamp. This is what the machine's geometry pass computes per pixel too
/// (`machine::raster::sphere_uv`), rather than differences of the exact `uv` (which cost
/// four more hits per pixel).
pub fn uv_derivatives(
    view: &View,
    eye_to_shape: &DMat4,
    center: DVec3,
    radius: f64,
    screen: [f64; 2],
    t: f64,
) -> [[f64; 2]; 2] {
    let [s0, t0] = view.eye_slope(screen);
    let [s1, t1] = view.eye_slope([screen[0] + 1.0, screen[1] + 1.0]);
    let d = eye_to_shape.transform_vector3(DVec3::new(s0, t0, -1.0));
    let o = (eye_to_shape.transform_point3(DVec3::ZERO) - center) / radius;
    let l = (o + d * (t / radius)).normalize_or(DVec3::Y);
    let rho2 = l.x * l.x + l.z * l.z;
    let finite = |x: f64| {
        if x.is_nan() { 0.0 } else { x }
    };
    [
        eye_to_shape.transform_vector3(DVec3::new(s1 - s0, 0.0, 0.0)),
        eye_to_shape.transform_vector3(DVec3::new(0.0, t1 - t0, 0.0)),
    ]
    .map(|e| {
        let dl = (e - d * (l.dot(e) / l.dot(d))) * (t / radius);
        [
            finite((l.z * dl.x - l.x * dl.z) / (std::f64::consts::TAU * rho2)),
            finite(-dl.y / (std::f64::consts::PI * rho2.sqrt())),
        ]
    })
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
    let RayFrame {
        s0,
        t0,
        ax,
        ay,
        u,
        v,
        w,
        o,
    } = RayFrame::new(view, eye_to_shape, center, (xr, yr));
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
    let scaled = centred.map(|c| c * scale);
    let k = scaled.map(|c| c.round() as i128);
    let coeffs = absolute(&k, xr, yr);
    let mut q = SphereQuadratic {
        coeffs,
        centred: k,
        reference: (xr, yr),
        scale_log2,
        depth: None,
    };
    let ray = RayTerms {
        b: [ou * ax, ov * ay, ou * s0 + ov * t0 + ow],
        c,
    };
    q.depth = sphere_depth(view, &q, &scaled, &ray, rect);
    Some(q)
}

/// The ray terms the depth needs: `b = o·d = b[2] + b[0]·X + b[1]·Y` about the reference
/// pixel, and `c = o·o − r²`.
#[derive(Debug, Clone, Copy)]
pub struct RayTerms {
    pub b: [f64; 3],
    pub c: f64,
}

/// The integer depth of a sphere (module doc), or `None` when its codes could leave
/// `[0, DEPTH_MAX]`. `scaled` is the discriminant's centred f64 coefficients times `2^s`.
fn sphere_depth(
    view: &View,
    q: &SphereQuadratic,
    scaled: &[f64; 6],
    ray: &RayTerms,
    rect: &PixelRect,
) -> Option<SphereDepth> {
    let (xr, yr) = q.reference;
    let mono = monomials(rect, xr, yr);
    let s = q.scale_log2;
    // s + j even, so that √(disc·2^(s+j)) = √disc·2^h with an integer h.
    let parity = s.rem_euclid(2) as u32;
    let (j, refine_centred) = refinement(scaled, &q.centred, &mono, REFINE_MAX, Some(parity), 31)?;
    let h = (s + j as i32) / 2;
    let radicand_max = (magnitude(&q.centred, &mono) << j) + magnitude(&refine_centred, &mono);
    let root_max = radicand_max.isqrt() + 1;
    // depth·DEPTH_MAX = κ0 + κ·b − κ·√disc.
    let dmax = f64::from(DEPTH_MAX);
    let k = view.far / (view.far - view.near);
    let kappa = dmax * k * view.near / ray.c;
    let k0 = dmax * k;
    if !(kappa.is_finite() && kappa > 0.0) {
        return None;
    }
    let eps = radicand_rounding(&mono);
    let code = RootLinear::new(
        [kappa * ray.b[0], kappa * ray.b[1], k0 + kappa * ray.b[2]],
        -kappa,
        0,
        true,
        &RootTerms { h, root_max, eps },
        &mono,
    )?;
    let [a, b, c] = code.plane;
    let v = (a.abs() * mono[0] + b.abs() * mono[1]) << code.plane_shift;
    let g = code.gain;
    let lo = (c - v + g.min(0) * root_max) >> code.drop;
    let hi = (c + v + g.max(0) * root_max) >> code.drop;
    if lo < 0 || hi > i128::from(DEPTH_MAX) {
        return None;
    }
    // The final floor of `value + ½` against the exact code, and a margin for the f64 terms.
    let bound = 0.5 + code.error + 1e-9 * k0;
    Some(SphereDepth {
        refine: absolute(&refine_centred, xr, yr),
        refine_centred,
        refine_shift: j,
        root_shift: h,
        plane: code.plane,
        plane_shift: code.plane_shift,
        gain: code.gain,
        drop: code.drop,
        root_max,
        bound,
    })
}

/// `ε`: how far the refined radicand may be from the exact discriminant (in its units): ½
/// per rounded coefficient over the box, and 1 for the f64 terms.
pub fn radicand_rounding(mono: &[i128; 6]) -> f64 {
    0.5 * mono.iter().map(|&v| v as f64).sum::<f64>() + 1.0
}

/// What a [`RootLinear`] knows of the root `S = ⌊√R⌋`: `S ≈ √disc·2^h`, `S ≤ root_max`, and
/// the radicand within `eps` of `disc·2^(2h)`.
#[derive(Debug, Clone, Copy)]
pub struct RootTerms {
    pub h: i32,
    pub root_max: i128,
    pub eps: f64,
}

/// An integer `⌊(C + (A·X + B·Y)·2^shift + G·S) / 2^drop⌋` standing for the real
/// `p₀ + p_x·X + p_y·Y + γ·√disc` in units of `2^-out` (`X`, `Y` about the reference pixel):
/// the constant and gain carry `drop` guard bits (the gain's rounding, ½ per unit of `S`,
/// stays below ¼ unit), the slopes as many as keep their variation over the box below
/// `2^29` (one QEE stream).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RootLinear {
    pub plane: [i128; 3],
    pub plane_shift: u32,
    pub gain: i128,
    pub drop: u32,
    /// A bound on `|value·2^drop/2^drop − real·2^out|` before the final floor, in output
    /// units: the roundings of the plane and the gain, the root's floor and the radicand's
    /// rounding (`√ε` where the radicand is near 0).
    pub error: f64,
}

impl RootLinear {
    /// `p = [p_x, p_y, p₀]`; with `round`, half an output unit is added (the floor then
    /// rounds to nearest). `None` when the numbers do not fit.
    pub fn new(
        p: [f64; 3],
        gamma: f64,
        out: i32,
        round: bool,
        root: &RootTerms,
        mono: &[i128; 6],
    ) -> Option<RootLinear> {
        let m = (128 - root.root_max.leading_zeros()) as i32 + 1;
        let l = out + m;
        let (mx, my) = (mono[0] as f64, mono[1] as f64);
        let variation = p[0].abs() * mx.max(1.0) + p[1].abs() * my.max(1.0);
        let lp = if variation > 0.0 {
            ((2f64.powi(29) / variation).log2().floor() as i32).min(l)
        } else {
            l
        };
        if !(p.iter().all(|v| v.is_finite()) && gamma.is_finite()) || l - lp > 64 || l > 100 {
            return None;
        }
        let a = (p[0] * 2f64.powi(lp)).round();
        let b = (p[1] * 2f64.powi(lp)).round();
        let half = if round { 0.5 } else { 0.0 };
        let c = ((p[2] * 2f64.powi(out) + half) * 2f64.powi(m)).round();
        let gain = (gamma * 2f64.powi(l - root.h)).round();
        // Integers the exact evaluation (i128, with `X`, `Y` and `S` below 2^30) keeps.
        let small = |v: f64, bits: i32| v.is_finite() && v.abs() < 2f64.powi(bits);
        if !(small(a, 30) && small(b, 30) && small(c, 100) && small(gain, 64)) {
            return None;
        }
        let (a, b, c, gain) = (a as i128, b as i128, c as i128, gain as i128);
        let error = 0.5 * (mx + my) * 2f64.powi(out - lp)
            + 0.5 * 2f64.powi(-m)
            + 0.5 * root.root_max as f64 * 2f64.powi(-m)
            + gamma.abs() * 2f64.powi(out - root.h) * (1.0 + root.eps.sqrt());
        Some(RootLinear {
            plane: [a, b, c],
            plane_shift: (l - lp) as u32,
            gain,
            drop: m as u32,
            error,
        })
    }

    /// The integer at `(X, Y)` about the reference pixel with root `s`.
    pub fn at(&self, x: i128, y: i128, s: i128) -> i128 {
        let [a, b, c] = self.plane;
        (c + ((a * x + b * y) << self.plane_shift) + self.gain * s) >> self.drop
    }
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

    /// The integer depth code against the exact hit's depth (f64), over the covered pixels
    /// of spheres near and far, large and small: within the stated bound everywhere.
    #[test]
    fn the_integer_depth_is_within_its_bound_of_the_exact_depth() {
        let view = view();
        let mv = DMat4::IDENTITY;
        let mut worst_ratio = 0.0f64;
        let mut checked = 0;
        for (center, radius) in [
            (DVec3::new(0.4, -0.3, -4.0), 0.8),
            (DVec3::new(-0.2, 0.1, -2.0), 0.9),
            (DVec3::new(1.0, 0.5, -12.0), 0.5),
            (DVec3::new(0.0, 0.0, -30.0), 4.0),
        ] {
            let rect = PixelRect {
                x0: 0,
                y0: 0,
                x1: 200,
                y1: 160,
            };
            let q = sphere_quadratic(&view, &mv, &mv, center, radius, &rect).unwrap();
            let d = q.depth.expect("an integer depth");
            assert!(d.bound < 40.0, "{}", d.bound);
            println!(
                "bound {:.2} codes (j = {}, m = {})",
                d.bound, d.refine_shift, d.drop
            );
            let o = -center;
            for py in rect.y0..rect.y1 {
                for px in rect.x0..rect.x1 {
                    if !q.covers(&rect, px, py) {
                        continue;
                    }
                    let [sx, sy] = view.eye_slope([px as f64 + 0.5, py as f64 + 0.5]);
                    let dir = DVec3::new(sx, sy, -1.0);
                    let (a, b) = (dir.dot(dir), o.dot(dir));
                    let disc = (b * b - a * (o.dot(o) - radius * radius)).max(0.0);
                    let t = (-b - disc.sqrt()) / a;
                    let exact = view.depth_of_distance(t) * f64::from(DEPTH_MAX);
                    let err = (f64::from(d.code_at(&q, px, py)) - exact).abs();
                    assert!(err <= d.bound, "({px}, {py}): {err} > {}", d.bound);
                    worst_ratio = worst_ratio.max(err / d.bound);
                    checked += 1;
                }
            }
        }
        assert!(checked > 5000, "{checked}");
        println!("{checked} pixels, worst error {worst_ratio:.3} of the bound");
    }

    /// The analytic `uv` derivatives are the limit of the exact `uv`'s differences: against
    /// central differences over a hundredth of a pixel (the seam of `u` unwrapped), away from
    /// the silhouette and the poles where both grow without bound, on a rotated, scaled and
    /// moved sphere.
    #[test]
    fn the_uv_derivatives_are_the_limit_of_the_uvs_differences() {
        let view = view();
        let model = DMat4::from_translation(DVec3::new(0.3, -0.2, -5.0))
            * DMat4::from_rotation_x(0.7)
            * DMat4::from_rotation_y(-0.4)
            * DMat4::from_scale(DVec3::splat(1.3));
        let eye_to_shape = model.inverse();
        let (center, radius) = (DVec3::new(0.1, 0.0, 0.2), 1.0);
        let hit = |screen: [f64; 2]| -> Option<(f64, [f64; 2], DVec3)> {
            let [sx, sy] = view.eye_slope(screen);
            let d = eye_to_shape.transform_vector3(DVec3::new(sx, sy, -1.0));
            let o = eye_to_shape.transform_point3(DVec3::ZERO) - center;
            let (a, b, c) = (d.dot(d), o.dot(d), o.dot(o) - radius * radius);
            let disc = b * b - a * c;
            (disc >= 0.0).then(|| {
                let t = (-b - disc.sqrt()) / a;
                let l = (o + d * t) / radius;
                let u = 0.5 + l.x.atan2(l.z) / std::f64::consts::TAU;
                (
                    t,
                    [u, l.y.clamp(-1.0, 1.0).acos() / std::f64::consts::PI],
                    l,
                )
            })
        };
        let mut checked = 0;
        for py in (0..160).step_by(3) {
            for px in (0..200).step_by(3) {
                let screen = [px as f64 + 0.5, py as f64 + 0.5];
                let Some((t, _, l)) = hit(screen) else {
                    continue;
                };
                let o = (eye_to_shape.transform_point3(DVec3::ZERO) - center) / radius;
                let (h, rho) = (l.dot(o) - 1.0, (l.x * l.x + l.z * l.z).sqrt());
                if h < 0.2 || rho < 0.2 {
                    continue;
                }
                let got = uv_derivatives(&view, &eye_to_shape, center, radius, screen, t);
                let step = 0.01;
                for (axis, (dx, dy)) in [(step, 0.0), (0.0, step)].into_iter().enumerate() {
                    let (Some((_, lo, _)), Some((_, hi, _))) = (
                        hit([screen[0] - dx, screen[1] - dy]),
                        hit([screen[0] + dx, screen[1] + dy]),
                    ) else {
                        continue;
                    };
                    let mut du = hi[0] - lo[0];
                    du -= du.round();
                    let want = [du / (2.0 * step), (hi[1] - lo[1]) / (2.0 * step)];
                    for c in 0..2 {
                        let err = (got[axis][c] - want[c]).abs();
                        assert!(
                            err <= 1e-6 + 1e-3 * want[c].abs(),
                            "({px}, {py}) axis {axis} component {c}: {} vs {}",
                            got[axis][c],
                            want[c]
                        );
                    }
                    checked += 1;
                }
            }
        }
        assert!(checked > 400, "{checked}");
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
