//! A sphere's `uv` per pixel: longitude and latitude of the shape-space hit, computed by
//! the geometry pass's phase 2 (`sphere_pixel`) from the `τ = t/R_eye` it already divides
//! out for the normal, by two CORDIC vectorings (`back::pxpl::serial`'s `atan2`).
//!
//! For a uniformly scaled sphere the shape-space unit hit is `l = o/r + τ·λ·d` with the
//! shape-space ray `d = U·sx + V·sy + W` linear in the pixel: each component is `τ` times a
//! plane plus a constant (as each component of `N` is), made at [`UvPlan::local_frac`]
//! fraction bits and clamped to `[−1, 1]`; the product reads both factors floored to a few
//! bits below `l`'s (the plane through the QEE's guard bits, `τ` as a view of its upper
//! bits), so its accumulator — phase 2's peak — stays narrow. Then, as the CPU
//! (`geometry::SphereHit::uv`):
//!
//! - `u = ½ + atan2(l.x, l.z)/2π`: the first vectoring's angle in turns plus a half turn,
//!   rounded to the field's fraction bits and clamped to `[0, 1]`. A vector with `l.z < 0`
//!   is first turned by a half turn toward the sign of `l.x`, so the seam (`l.x = 0`,
//!   `l.z < 0`) falls where the CPU's does: `u` near 1 for `l.x ≥ 0`, near 0 below. Where the
//!   machine's `l.x` and the exact one differ in sign, `u` differs by about 1 (seam pixels:
//!   compare modulo 1).
//! - `v = acos(l.y)/π` as `atan2(ρ, K·l.y)/π`, where `ρ = K·√(l.x² + l.z²)` is the first
//!   vectoring's magnitude (`K` its gain): the second vectoring's angle in half turns. This
//!   is the latitude without the asin the brief named (`serial`'s `asin`, `atan2(y, √(1 −
//!   y²))`, loses accuracy toward the poles as `1/√(1 − y²)`; the vector `(ρ, K·l.y)` has
//!   length `K` everywhere, so its angle is as accurate at the poles as at the equator).
//!
//! The bound ([`UvPlan::bound`]): `|Δu| ≤ a_u + b_u/ρ₀` LSBs, `ρ₀ = √(l.x² + l.z²)` of the
//! exact hit (the longitude is ill-conditioned at the poles, where the CPU's is too), and
//! `|Δv| ≤ a_v` LSBs, from the normal plan's bound on `τ·(sx, sy, −1)` (the same error, turned
//! into shape space), the rounding of `l`, the CORDIC's residual and floors, and the
//! final rounding.

use ppsl_compiler::back::pxpl::serial::{Serial, Src, Term, cordic_gain};
use ppsl_compiler::ir::View;

use super::sphere_pixel::{NormalPlan, clamp_output, plane_load_at_least};
use crate::geometry::SpherePrim;
use crate::geometry::bin::PixelRect;
use crate::raster::sphere::{RayFrame, monomials};
use ppsl_compiler::back::pxpl::vprog::Role;

/// The most fraction bits of `uv` computed per pixel (a wider field gets zeros below).
pub const UV_FRACTION_MAX: u32 = 16;

/// Guard bits of the shape-space hit above the `uv` fraction bits.
const LOCAL_GUARD: u32 = 4;

/// Fraction bits each factor of `τ·plane` keeps below `l`'s.
const PRODUCT_GUARD: u32 = 4;

/// The gain constant's fraction bits.
const GAIN_FRAC: u32 = 16;

/// The graphics processor's constants for a sphere's `uv` per pixel.
#[derive(Debug, Clone, PartialEq)]
pub struct UvPlan {
    /// Per shape axis, the plane `λ·d_k` (centred `[a, b, c]`) at `plane_frac[k]` fraction
    /// bits, and `o_k/r` at `τ`'s plus the plane's fraction bits.
    pub planes: [[i128; 3]; 3],
    pub plane_frac: [u32; 3],
    /// The product reads the plane floored by `skip[k]` bits (the QEE's guard bits) and `τ`
    /// floored by `tau_skip` bits: `PRODUCT_GUARD` bits below `l`'s each, which keeps the
    /// product's accumulator — phase 2's peak — narrow.
    pub skip: [u32; 3],
    pub tau_skip: u32,
    pub constants: [i128; 3],
    /// Fraction bits of the shape-space hit.
    pub local_frac: u32,
    /// CORDIC steps and angle fraction bits (units of `2^-zf` turns).
    pub iters: u16,
    pub zf: u16,
    /// `K` (the CORDIC gain) at [`GAIN_FRAC`] fraction bits.
    pub gain: i128,
    /// The `uv` fraction bits computed, and which of `u`, `v` are wanted.
    pub frac: u32,
    pub wanted: [bool; 2],
    /// `(a_u, b_u, a_v)` of the module doc's bound, in LSBs of `2^-frac`.
    pub bound: (f64, f64, f64),
}

/// The `uv` plan of a uniformly scaled sphere whose normal plan is `n` (its `τ`), at `frac`
/// fraction bits; `Err` says why not.
pub fn uv_plan(
    sphere: &SpherePrim,
    n: &NormalPlan,
    view: &View,
    reference: (i64, i64),
    frac: u32,
    wanted: [bool; 2],
) -> Result<UvPlan, String> {
    let lambda = sphere.eye_to_shape.inverse().x_axis.truncate().length();
    let (xr, yr) = reference;
    let mono = monomials(&sphere.rect, xr, yr);
    let (mx, my) = (mono[0] as f64, mono[1] as f64);
    let RayFrame {
        s0,
        t0,
        ax,
        ay,
        u,
        v,
        w,
        o,
    } = RayFrame::new(view, &sphere.eye_to_shape, sphere.center, (xr, yr));
    let o = o / sphere.radius;
    let local_frac = frac + LOCAL_GUARD;
    // The planes need only so many fraction bits that τ times their rounding over the box
    // stays below a quarter of `l`'s LSB (narrower planes keep phase 2's peak down).
    let tau_max = 2f64.powi(i32::from(n.tau_bits) - n.tau_frac as i32);
    let need =
        (tau_max * (0.5 * (mx + my + 1.0) + 0.5)).log2().ceil() as i32 + local_frac as i32 + 2;
    let mut planes = [[0i128; 3]; 3];
    let mut plane_frac = [0u32; 3];
    let mut constants = [0i128; 3];
    let mut skip = [0u32; 3];
    let keep = local_frac + PRODUCT_GUARD;
    let tau_skip = n.tau_frac.saturating_sub(keep);
    for k in 0..3 {
        let p = [
            lambda * u[k] * ax,
            lambda * v[k] * ay,
            lambda * (u[k] * s0 + v[k] * t0 + w[k]),
        ];
        let m = p[0].abs() * mx + p[1].abs() * my + p[2].abs();
        if !m.is_finite() {
            return Err("its `uv` numbers do not fit".into());
        }
        let f = (29 - m.max(1e-3).log2().ceil() as i32).min(need).max(0) as u32;
        planes[k] = p.map(|c| (c * 2f64.powi(f as i32)).round() as i128);
        plane_frac[k] = f;
        skip[k] = f.saturating_sub(keep);
        let at = n.tau_frac - tau_skip + f - skip[k];
        constants[k] = (o[k] * 2f64.powi(at as i32)).round() as i128;
    }
    let iters = (frac + 6) as u16;
    let zf = (frac + 6) as u16;
    let gain_f = cordic_gain(u32::from(iters));
    let gain = (gain_f * 2f64.powi(GAIN_FRAC as i32)).round() as i128;
    // The bound. `l`'s error (real units): the normal plan's per-component bound on
    // `τ·(sx, sy, −1) − C/R` is the same vector's (a rotation of it), so √3 times it, plus
    // the planes' and constants' roundings times τ, plus `l`'s own rounding.
    let unit = 2f64.powi(-(n.frac as i32));
    // Per axis: the coefficients' roundings over the box and the plane's floor times τ,
    // τ's floor times the plane, the constant's rounding.
    let planes_err: f64 = (0..3)
        .map(|k| {
            let pmax = (planes[k][0].abs() as f64 * mx
                + planes[k][1].abs() as f64 * my
                + planes[k][2].abs() as f64)
                * 2f64.powi(-(plane_frac[k] as i32));
            tau_max
                * ((0.5 * (mx + my + 1.0) + 0.5) * 2f64.powi(-(plane_frac[k] as i32))
                    + 2f64.powi(skip[k] as i32 - plane_frac[k] as i32))
                + pmax * 2f64.powi(tau_skip as i32 - n.tau_frac as i32)
                + 2f64.powi(-((n.tau_frac - tau_skip + plane_frac[k] - skip[k]) as i32))
        })
        .fold(0.0, f64::max);
    let dl =
        3f64.sqrt() * (n.bound_lsb * unit + planes_err) + 2.0 * 2f64.powi(-(local_frac as i32));
    // The CORDIC (units of 2^-zf turns): residual, floors (2 units of l per step over the
    // length, in l's units), the constants' roundings.
    let nn = f64::from(iters);
    let turn = 2f64.powi(i32::from(zf));
    let lunits = 2f64.powi(local_frac as i32);
    let cordic_res =
        2f64.powi(1 - i32::from(iters)).atan() / std::f64::consts::TAU * turn + 0.5 * nn;
    let cordic_floor = 2.0 * nn / lunits / std::f64::consts::TAU * turn;
    let lsb = 2f64.powi(frac as i32 - i32::from(zf));
    // u: angle error (dl·√2)/ρ₀ rad from l's error, plus the CORDIC's; + ½ rounding.
    let a_u = cordic_res * lsb + 0.5;
    let b_u = (dl * 2f64.sqrt() / std::f64::consts::TAU * turn + cordic_floor) * lsb;
    // v: l's error (|Δl| ≤ √3·dl) moves the latitude by at most that (rad), ρ's floors and
    // the gain's rounding over the length K; in half turns (v = angle · 2).
    let gain_err = 2f64.powi(-(GAIN_FRAC as i32) - 1) + 2.0 * nn / lunits;
    let a_v = 2.0
        * ((3f64.sqrt() * dl + gain_err) / std::f64::consts::TAU * turn
            + cordic_res
            + cordic_floor)
        * lsb
        + 0.5;
    let bound = (a_u, b_u, a_v);
    if !(a_u.is_finite() && b_u.is_finite() && a_v.is_finite()) {
        return Err("its `uv` numbers do not fit".into());
    }
    Ok(UvPlan {
        planes,
        plane_frac,
        skip,
        tau_skip,
        constants,
        local_frac,
        iters,
        zf,
        gain,
        frac,
        wanted,
        bound,
    })
}

/// Emits `u` and `v` (those wanted) from `τ` into fresh `out_bits`-wide output fields; their
/// indices.
pub fn emit_uv(
    s: &mut Serial,
    plan: &UvPlan,
    n: &NormalPlan,
    tau: Src,
    reference: (i64, i64),
    r: &PixelRect,
    out_bits: u16,
) -> [Option<usize>; 2] {
    let lf = plan.local_frac;
    let lw = (lf + 2) as u16;
    let mut l = [Src::Const(0); 3];
    let need = [true, plan.wanted[1], true];
    for k in 0..3 {
        if !need[k] {
            continue;
        }
        let name = ["l.x", "l.y", "l.z"][k];
        let skip = plan.skip[k];
        let load = plane_load_at_least(plan.planes[k], reference, r, skip + 2);
        let pw = u16::from(load.bits) - skip as u16;
        let pf = s.field(format!("{name} plane"), pw, true, Role::Value);
        s.from_qee(pf, pw, skip as u8, load);
        let plane = Src::field(pf, pw, true);
        let t = tau.shifted(-(plan.tau_skip as i32));
        let x = s.accumulate(
            name,
            &[
                Term::prod(t, plane, 0),
                Term::lin(Src::Const(plan.constants[k]), 0),
            ],
            i64::from(n.tau_frac - plan.tau_skip + plan.plane_frac[k] - skip) - i64::from(lf),
            lw + 2,
            true,
            true,
        );
        let one = 1i128 << lf;
        let (_, f) = clamp_output(s, name, x, (-one, one), (lw, lw), false);
        l[k] = Src::field(f, lw, true);
    }
    let (iters, zf) = (plan.iters, plan.zf);
    let frac = plan.frac;
    let top = 1i128 << frac;
    let drop = i64::from(zf) - i64::from(frac);
    let long = s.atan2("longitude", l[0], l[2], lw, iters, zf);
    let mut out = [None; 2];
    if plan.wanted[0] {
        let x = s.accumulate(
            "u",
            &[
                Term::lin(long.angle, 0),
                Term::lin(Src::Const(1 << (zf - 1)), 0),
            ],
            drop,
            (frac + 3) as u16,
            true,
            true,
        );
        out[0] = Some(
            clamp_output(
                s,
                "u",
                x,
                (0, top),
                (out_bits, out_bits.max(frac as u16 + 2)),
                true,
            )
            .0,
        );
    }
    if plan.wanted[1] {
        let ky = s.accumulate(
            "K·l.y",
            &[Term::prod(l[1], Src::Const(plan.gain), 0)],
            i64::from(GAIN_FRAC),
            lw + 1,
            true,
            true,
        );
        let lat = s.atan2("latitude", long.magnitude, ky, lw + 2, iters, zf);
        let x = s.accumulate(
            "v",
            &[Term::lin(lat.angle, 0)],
            drop - 1,
            (frac + 3) as u16,
            true,
            true,
        );
        out[1] = Some(
            clamp_output(
                s,
                "v",
                x,
                (0, top),
                (out_bits, out_bits.max(frac as u16 + 2)),
                true,
            )
            .0,
        );
    }
    out
}
