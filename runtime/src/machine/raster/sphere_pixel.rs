//! A sphere's depth code and normal per pixel, as bit-serial routines of the pxpl backend
//! (`back::pxpl::serial`: QEE streams, sums with constant factors, `isqrt`, `div_floor`)
//! that the geometry pass runs after the sphere's coverage — the graphics processor's
//! per-sphere arithmetic (f64, once) making the constants, the renderer's microcode the
//! per-pixel part, charged to raster time.
//!
//! **Phase 1** (under the coverage): the refined radicand `R = max(0, Q·2^j + Q₂)` from two
//! QEE streams, its root `S = ⌊√R⌋`, the depth code `⌊(P + G·S)/2^m⌋` — the very integer
//! function the CPU reference evaluates (`crate::raster::sphere::SphereDepth`) — and, when
//! the material reads `N`, the numerator of `τ = t/R_eye`, `(−b − √disc)/R_eye`, which is
//! again a plane plus a gain times `S` ([`NormalPlan::num`]).
//!
//! **Phase 2** (under the final enable, after the depth test): `τ = ⌊num·2^e / a⌋` with
//! `a = d·d` (a second refined quadratic: the ray direction's squared length in shape
//! space), then `N = (τ·(sx, sy, −1) − C_eye/R_eye)`: two products with the eye-slope planes
//! and one sum, each rounded to the field's fraction bits (at most [`NORMAL_FRACTION_MAX`]
//! computed, the field's lower bits 0) and clamped to `[−1, 1]`. One divide per pixel, for a
//! uniformly scaled sphere; an ellipsoid's normal (a normalize per pixel) is refused.
//! [`NormalPlan::bound_lsb`] bounds each component's distance from the exact normal.

use ppsl_compiler::arch::isa::QeeLoad;
use ppsl_compiler::back::pxpl::serial::{Serial, Src, Term};
use ppsl_compiler::back::pxpl::vprog::{Role, VProgram};
use ppsl_compiler::ir::View;

use super::edges::signed_bits;
use super::emit::wrap;
use crate::geometry::SpherePrim;
use crate::geometry::bin::PixelRect;
use crate::raster::sphere::{
    REFINE_MAX, RayFrame, RootLinear, RootTerms, SphereDepth, SphereQuadratic, absolute, magnitude,
    monomials, radicand_rounding, refinement,
};

/// The most fraction bits of `N` computed per pixel: a wider field gets zeros below (its
/// bound grows by the factor).
pub const NORMAL_FRACTION_MAX: u32 = 18;

/// Bits of a non-negative integer.
fn bits(v: i128) -> u32 {
    128 - v.max(0).leading_zeros()
}

/// The QEE load of the centred plane `c + a·X + b·Y` (absolute pixel indices), with just the
/// bits its magnitude over `r` needs.
pub(super) fn plane_load(p: [i128; 3], reference: (i64, i64), r: &PixelRect) -> QeeLoad {
    plane_load_at_least(p, reference, r, 0)
}

/// [`plane_load`] over at least `min` bits.
pub(super) fn plane_load_at_least(
    p: [i128; 3],
    reference: (i64, i64),
    r: &PixelRect,
    min: u32,
) -> QeeLoad {
    let (xr, yr) = reference;
    let mono = monomials(r, xr, yr);
    let [a, b, c] = p;
    let v = a.abs() * mono[0] + b.abs() * mono[1] + c.abs();
    let w = signed_bits(-v, v).max(min);
    let c = c - a * i128::from(xr) - b * i128::from(yr);
    QeeLoad::linear(wrap(a, w), wrap(b, w), wrap(c, w), w as u8)
}

/// The QEE load of a quadratic (absolute and centred coefficients) over `r`.
fn quadratic_load(
    abs: &[i128; 6],
    centred: &[i128; 6],
    reference: (i64, i64),
    r: &PixelRect,
) -> QeeLoad {
    let m = magnitude(centred, &monomials(r, reference.0, reference.1));
    let w = signed_bits(-m, m);
    QeeLoad {
        coeffs: abs.map(|c| wrap(c, w)),
        bits: w as u8,
    }
}

/// A QEE stream into a fresh signed field.
pub(super) fn stream(s: &mut Serial, name: &str, load: QeeLoad) -> Src {
    let w = u16::from(load.bits);
    let f = s.field(name, w, true, Role::Value);
    s.from_qee(f, w, 0, load);
    Src::field(f, w, true)
}

/// A value known non-negative and below `2^w`, read as an unsigned `w`-bit field.
pub(super) fn unsigned(x: Src, w: u16) -> Src {
    match x {
        Src::Field {
            start,
            width,
            shift,
            ..
        } => Src::Field {
            start,
            width: width.min(w),
            signed: false,
            shift,
        },
        k => k,
    }
}

/// Copies `x` into a fresh output field (live to the routine's end); its index.
fn output(s: &mut Serial, name: &str, x: Src, w: u16, signed: bool) -> usize {
    let f = s.field(name, w, signed, Role::Output);
    let index = s.v.fields.len() - 1;
    s.copy(f, w, x);
    index
}

/// Emits a [`RootLinear`] with root `root`: the plane's slopes streamed, the rest constants.
fn root_linear(
    s: &mut Serial,
    name: &str,
    lin: &RootLinear,
    root: Src,
    reference: (i64, i64),
    r: &PixelRect,
    w: u16,
) -> Src {
    let [a, b, c] = lin.plane;
    let mut terms = vec![
        Term::prod(root, Src::Const(lin.gain), 0),
        Term::lin(Src::Const(c), 0),
    ];
    if a != 0 || b != 0 {
        let p = stream(
            s,
            &format!("{name} plane"),
            plane_load([a, b, 0], reference, r),
        );
        terms.insert(0, Term::lin(p, i64::from(lin.plane_shift)));
    }
    s.accumulate(name, &terms, i64::from(lin.drop), w, false, false)
}

/// Phase 1's routine and its outputs' fields.
pub struct Phase1 {
    pub v: VProgram,
    /// The depth code (24 bits).
    pub code: usize,
    /// `τ`'s numerator, when the normal is wanted.
    pub num: Option<usize>,
    /// The `depth` input's raw, when the material reads it.
    pub depth: Option<usize>,
}

/// The raw of a `depth` field with `frac < 22` fraction bits from the code, exactly the
/// CPU's `⌊code·2^F/(2^24 − 1) + ½⌋`: `code/(2^24 − 1) = code·(2^24 + 1)/2^48 + ε` with
/// `0 ≤ ε < 2^(F−47)` in field units, and `code·2^F/(2^24 − 1) + ½` (an odd numerator over
/// an even denominator) is never within `2^-25` of an integer, so dropping `ε` changes no
/// floor: `⌊(code·(2^24 + 1)·2^F + 2^47) / 2^48⌋`.
pub fn depth_raw(code: i128, frac: u32) -> i128 {
    ((code << (frac + 24)) + (code << frac) + (1 << 47)) >> 48
}

/// The most fraction bits of a sphere's `depth` field ([`depth_raw`] is exact below).
pub const DEPTH_FIELD_FRACTION_MAX: u32 = 21;

/// Phase 1 over `r` (the sphere's box within the array).
pub fn phase1(
    q: &SphereQuadratic,
    d: &SphereDepth,
    normal: Option<&NormalPlan>,
    depth_field: Option<(u32, u16)>,
    r: &PixelRect,
) -> Phase1 {
    let mut s = Serial::new();
    let reference = q.reference;
    let mono = monomials(r, reference.0, reference.1);
    let disc = stream(
        &mut s,
        "disc",
        quadratic_load(&q.coeffs, &q.centred, reference, r),
    );
    let refine = stream(
        &mut s,
        "disc refinement",
        quadratic_load(&d.refine, &d.refine_centred, reference, r),
    );
    let j = d.refine_shift;
    let wr = bits((magnitude(&q.centred, &mono) << j) + magnitude(&d.refine_centred, &mono)).max(1)
        as u16;
    let sum = s.accumulate(
        "radicand",
        &[Term::lin(disc, i64::from(j)), Term::lin(refine, 0)],
        0,
        wr + 1,
        true,
        false,
    );
    // max(0, ·): a negative sum (the silhouette, where rounding crosses 0) reads as 0 —
    // in place when the sum is a plain field (its sign above the bits cleared), else into a
    // fresh one.
    let sign = sum.bit(i64::from(wr) + 64);
    let rad = match sum {
        Src::Field {
            start,
            width,
            shift: 0,
            ..
        } if width > wr => start,
        _ => s.field("radicand ≥ 0", wr, false, Role::Value),
    };
    for k in 0..wr {
        s.op(sum.bit(i64::from(k)), sign, Some(rad + k), |a, n, c| {
            (a && !n, c)
        });
    }
    let root = s.isqrt("root", Src::field(rad, wr, false), wr);
    let code_src = root_linear(&mut s, "depth code", &d.linear(), root, reference, r, 24);
    let code = output(&mut s, "code", code_src, 24, false);
    let depth = depth_field.map(|(frac, w)| {
        let terms = [
            Term::lin(code_src, i64::from(frac + 24)),
            Term::lin(code_src, i64::from(frac)),
            Term::lin(Src::Const(1 << 47), 0),
        ];
        let x = s.accumulate("depth field", &terms, 48, w, false, false);
        output(&mut s, "depth field out", x, w, false)
    });
    let num = normal.map(|n| {
        let x = root_linear(
            &mut s,
            "τ numerator",
            &n.num,
            root,
            reference,
            r,
            n.num_bits,
        );
        output(&mut s, "τ numerator out", x, n.num_bits, false)
    });
    s.finish();
    Phase1 {
        v: s.v,
        code,
        num,
        depth,
    }
}

/// The graphics processor's constants for a sphere's normal per pixel (module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct NormalPlan {
    /// `(−b − √disc)/R_eye · 2^fnum`, floored.
    pub num: RootLinear,
    pub num_bits: u16,
    /// `a = d·d` as `⌊(A_hi·2^shift + A_lo) / 2^drop⌋` (absolute and centred coefficients).
    pub a_hi: [[i128; 6]; 2],
    pub a_lo: [[i128; 6]; 2],
    pub a_shift: u32,
    pub a_drop: u32,
    pub a_bits: u16,
    /// `τ = ⌊num·2^e / a⌋`, `tau_bits` wide, `tau_frac` fraction bits.
    pub tau_shift: u32,
    pub tau_bits: u16,
    pub tau_frac: u32,
    /// The eye slopes `sx = c + a·X`, `sy = c + b·Y` at `slope_frac[i]` fraction bits.
    pub slopes: [[i128; 3]; 2],
    pub slope_frac: [u32; 2],
    /// `−C_eye/R_eye` at the products' scales (x, y) and at `τ`'s (z).
    pub constants: [i128; 3],
    /// The fraction bits computed, and the bound on each component's distance from the
    /// exact normal in units of `2^-frac`.
    pub frac: u32,
    pub bound_lsb: f64,
}

/// The normal plan of a sphere with quadratic `q` and depth `d` at `frac` fraction bits;
/// `Err` says why not.
pub fn normal_plan(
    sphere: &SpherePrim,
    q: &SphereQuadratic,
    d: &SphereDepth,
    view: &View,
    frac: u32,
) -> Result<NormalPlan, String> {
    let model_view = sphere.eye_to_shape.inverse();
    let cols = [
        model_view.x_axis.truncate(),
        model_view.y_axis.truncate(),
        model_view.z_axis.truncate(),
    ];
    let lambda = cols[0].length();
    let tol = 1e-6 * lambda * lambda;
    let uniform = cols
        .iter()
        .all(|c| (c.length_squared() - lambda * lambda).abs() <= tol)
        && cols[0].dot(cols[1]).abs() <= tol
        && cols[1].dot(cols[2]).abs() <= tol
        && cols[0].dot(cols[2]).abs() <= tol;
    if !uniform || lambda.is_nan() || lambda <= 0.0 {
        return Err(
            "it is scaled non-uniformly (an ellipsoid): its normal needs a normalize per \
             pixel, not built"
                .into(),
        );
    }
    let centre = model_view.transform_point3(sphere.center);
    let radius = sphere.radius * lambda;
    let (xr, yr) = q.reference;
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
    let (ou, ov, ow) = (o.dot(u), o.dot(v), o.dot(w));
    let b = [ou * ax, ov * ay, ou * s0 + ov * t0 + ow];
    let tau_max = (centre.length() + radius) / radius * 1.001;
    let sx_max = s0.abs() + ax.abs() * mx;
    let sy_max = t0.abs() + ay.abs() * my;
    let inv_l2 = 1.0 / (lambda * lambda);
    let (a_min, a_max) = (
        inv_l2 * (1.0 - 1e-9),
        inv_l2 * (1.0 + sx_max * sx_max + sy_max * sy_max) * 1.001,
    );
    // a = |U·X + V·Y + W0|² (shape space), centred [X, Y, 1, X², XY, Y²].
    let (uu, vv) = (u * ax, v * ay);
    let w0 = u * s0 + v * t0 + w;
    let ac = [
        2.0 * uu.dot(w0),
        2.0 * vv.dot(w0),
        w0.dot(w0),
        uu.dot(uu),
        2.0 * uu.dot(vv),
        vv.dot(vv),
    ];
    let fmono = mono.map(|m| m as f64);
    let mag: f64 = ac.iter().zip(fmono).map(|(c, m)| c.abs() * m).sum();
    let rounding = 0.5 * fmono.iter().sum::<f64>();
    if !(mag.is_finite() && mag > 0.0) || rounding >= 2f64.powi(28) {
        return Err("its ray direction's length does not fit the QEE".into());
    }
    let sa = ((2f64.powi(30) - rounding) / mag).log2().floor() as i32;
    if !(-200..=200).contains(&sa) {
        return Err("its ray direction's length does not fit the QEE".into());
    }
    let scaled = ac.map(|c| c * 2f64.powi(sa));
    let hi = scaled.map(|c| c.round() as i128);
    let (ja, lo) = refinement(&scaled, &hi, &mono, REFINE_MAX, None, 31)
        .ok_or("its ray direction's length does not fit the QEE")?;
    let w_a = frac + 8;
    let a_fine_max = (magnitude(&hi, &mono) << ja) + magnitude(&lo, &mono);
    let a_drop = bits(a_fine_max).saturating_sub(w_a);
    let fa = sa + ja as i32 - a_drop as i32;
    let fnum = fa + 6;
    let root = RootTerms {
        h: d.root_shift,
        root_max: d.root_max,
        eps: radicand_rounding(&mono),
    };
    let num = RootLinear::new(
        [-b[0] / radius, -b[1] / radius, -b[2] / radius],
        -1.0 / radius,
        fnum,
        false,
        &root,
        &mono,
    )
    .ok_or("its normal's numbers do not fit")?;
    let num_max = tau_max * a_max * 2f64.powi(fnum) + num.error + 2.0;
    let num_bits = bits(num_max.ceil() as i128) as u16;
    let tau_frac = frac + 4;
    let tau_shift = (tau_frac as i32 + fa - fnum).max(0) as u32;
    let tau_frac = (tau_shift as i32 + fnum - fa) as u32;
    let tau_bits = bits((tau_max * 2f64.powi(tau_frac as i32)).ceil() as i128) as u16 + 1;
    let slope_frac =
        [sx_max, sy_max].map(|m| (29 - m.max(1e-3).log2().ceil() as i32).max(0) as u32);
    let slopes = [
        [
            (ax * 2f64.powi(slope_frac[0] as i32)).round() as i128,
            0,
            (s0 * 2f64.powi(slope_frac[0] as i32)).round() as i128,
        ],
        [
            0,
            (ay * 2f64.powi(slope_frac[1] as i32)).round() as i128,
            (t0 * 2f64.powi(slope_frac[1] as i32)).round() as i128,
        ],
    ];
    let k = |c: f64, e: u32| (-c / radius * 2f64.powi(e as i32)).round() as i128;
    let constants = [
        k(centre.x, tau_frac + slope_frac[0]),
        k(centre.y, tau_frac + slope_frac[1]),
        k(centre.z, tau_frac),
    ];
    // The bound, in units of 2^-frac: τ's error from the numerator's and `a`'s roundings
    // and the divide's floor; the slopes' roundings times τ; the constants' and the final
    // rounding.
    let d_num = (num.error + 1.0) * 2f64.powi(-fnum);
    let d_a = (radicand_rounding(&mono) * 2f64.powi(-(a_drop as i32)) + 1.0) * 2f64.powi(-fa);
    let d_tau = (d_num + tau_max * d_a) / a_min * 1.01 + 2f64.powi(-(tau_frac as i32));
    let unit = 2f64.powi(frac as i32);
    let d_slope = |i: usize, m: f64| (0.5 * (m + 1.0) + 0.5) * 2f64.powi(-(slope_frac[i] as i32));
    let bx = unit
        * (sx_max * d_tau
            + tau_max * d_slope(0, mx)
            + 2f64.powi(-((tau_frac + slope_frac[0]) as i32)));
    let by = unit
        * (sy_max * d_tau
            + tau_max * d_slope(1, my)
            + 2f64.powi(-((tau_frac + slope_frac[1]) as i32)));
    let bz = unit * (d_tau + 2f64.powi(-(tau_frac as i32)));
    let bound_lsb = 0.5 + bx.max(by).max(bz);
    if !bound_lsb.is_finite() || num_bits > 60 || tau_bits > 40 {
        return Err("its normal's numbers do not fit".into());
    }
    Ok(NormalPlan {
        num,
        num_bits,
        a_hi: [absolute(&hi, xr, yr), hi],
        a_lo: [absolute(&lo, xr, yr), lo],
        a_shift: ja,
        a_drop,
        a_bits: w_a as u16,
        tau_shift,
        tau_bits,
        tau_frac,
        slopes,
        slope_frac,
        constants,
        frac,
        bound_lsb,
    })
}

/// `x` clamped to `[−2^frac, 2^frac]` into a fresh `w`-bit output field; its index.
fn clamped_output(s: &mut Serial, name: &str, x: Src, frac: u32, w: u16) -> usize {
    let one = 1i128 << frac;
    clamp_output(s, name, x, (-one, one), (w, w), true).0
}

/// `x` clamped to `[lo, hi]` into a fresh `w`-bit field (an output, or a value) through a
/// signed `tw`-bit temporary (`tw` holds `hi` signed); its index and address.
pub(super) fn clamp_output(
    s: &mut Serial,
    name: &str,
    x: Src,
    (lo, hi): (i128, i128),
    (w, tw): (u16, u16),
    output: bool,
) -> (usize, u16) {
    let tmp = s.field(format!("{name} ≤ hi"), tw, true, Role::Value);
    s.less_into_carry(Src::Const(hi), x);
    s.select_by_carry(tmp, tw, Src::Const(hi), x);
    let t = Src::field(tmp, tw, true);
    let role = if output { Role::Output } else { Role::Value };
    let out = s.field(name, w, true, role);
    let index = s.v.fields.len() - 1;
    s.less_into_carry(t, Src::Const(lo));
    s.select_by_carry(out, w, Src::Const(lo), t);
    (index, out)
}

/// Phase 2's routine: its input (`τ`'s numerator), per normal component wanted its output
/// (`out_bits` wide), and per `uv` component wanted its output.
pub struct Phase2 {
    pub v: VProgram,
    pub input: usize,
    pub outputs: [Option<usize>; 3],
    pub uv_outputs: [Option<usize>; 2],
}

/// Phase 2 over `r` for the normal components in `wanted` (at `normal_frac ≤ n.frac`
/// fraction bits), then `more` from `τ` (the `uv` of `sphere_uv`: its output fields).
#[allow(clippy::too_many_arguments)]
pub fn phase2(
    n: &NormalPlan,
    reference: (i64, i64),
    r: &PixelRect,
    wanted: [bool; 3],
    out_bits: u16,
    normal_frac: u32,
    more: impl FnOnce(&mut Serial, Src) -> [Option<usize>; 2],
) -> Phase2 {
    let mut s = Serial::new();
    let num = s.field("τ numerator", n.num_bits, false, Role::Input);
    let input = s.v.fields.len() - 1;
    // The entry-mask bit of the products' masked rows is written unmasked: made first and
    // kept to the end, so that no output shares its bit (it is placed above the G-buffers).
    let fields_before = s.v.fields.len();
    s.entry_mask();
    if let Some(f) = s.v.fields.get_mut(fields_before) {
        f.role = Role::Output;
    }
    let hi = stream(
        &mut s,
        "a",
        quadratic_load(&n.a_hi[0], &n.a_hi[1], reference, r),
    );
    let lo = stream(
        &mut s,
        "a refinement",
        quadratic_load(&n.a_lo[0], &n.a_lo[1], reference, r),
    );
    let a = s.accumulate(
        "a",
        &[Term::lin(hi, i64::from(n.a_shift)), Term::lin(lo, 0)],
        i64::from(n.a_drop),
        n.a_bits,
        false,
        false,
    );
    let a = unsigned(a, n.a_bits);
    let numerator = Src::field(num, n.num_bits, false).shifted(n.tau_shift as i32);
    let tau = s.div_floor("τ", numerator, a, n.a_bits, n.tau_bits);
    let w = out_bits + 2;
    let mut outputs = [None; 3];
    for (c, name) in ["N.x", "N.y", "N.z"].into_iter().enumerate() {
        if !wanted[c] {
            continue;
        }
        let x = if c < 2 {
            let slope = stream(
                &mut s,
                &format!("s{}", ["x", "y"][c]),
                plane_load(n.slopes[c], reference, r),
            );
            s.accumulate(
                name,
                &[
                    Term::prod(tau, slope, 0),
                    Term::lin(Src::Const(n.constants[c]), 0),
                ],
                i64::from(n.tau_frac + n.slope_frac[c] - normal_frac),
                w,
                true,
                true,
            )
        } else {
            s.accumulate(
                name,
                &[
                    Term::lin(tau, 0).negated(),
                    Term::lin(Src::Const(n.constants[2]), 0),
                ],
                i64::from(n.tau_frac - normal_frac),
                w,
                true,
                true,
            )
        };
        outputs[c] = Some(clamped_output(&mut s, name, x, normal_frac, out_bits));
    }
    let uv_outputs = more(&mut s, tau);
    s.finish();
    Phase2 {
        v: s.v,
        input,
        outputs,
        uv_outputs,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raster::setup::{DEPTH_MAX, depth_of_code};
    use ppsl_compiler::analysis::Format;

    /// The integer `depth` raw is the CPU's quantized `code / (2^24 − 1)` at every fraction
    /// width up to the limit, over a spread of codes and both ends.
    #[test]
    fn the_depth_raw_is_the_cpus_quantized_depth() {
        for frac in 1..=DEPTH_FIELD_FRACTION_MAX {
            let format = Format {
                signed: false,
                int_bits: 1,
                frac_bits: frac as u8,
            };
            let codes = (0..DEPTH_MAX)
                .step_by(997)
                .chain([1, 2, DEPTH_MAX - 1, DEPTH_MAX]);
            for code in codes {
                let want = format.quantize(depth_of_code(code));
                let got = depth_raw(i128::from(code), frac);
                assert_eq!(got, i128::from(want), "code {code}, {frac} fraction bits");
            }
        }
    }
}
