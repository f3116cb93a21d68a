//! The G-buffer fields of one triangle on the machine, under its final enable: each entry of
//! its material's layout either a QEE plane equation in the field's own fixed-point format or
//! a constant, then the material id.
//!
//! **Plane equations.** An ordinary varying is linear in screen space: `V = Σ lᵢ·vᵢ` with the
//! setup's barycentric weights (the CPU's `raster::varyings`), and the CPU stores
//! `⌊V·2^F + ½⌋` (`Format::quantize`, F the field's fraction bits). The machine streams
//! `P = A·X + B·Y + C` with `k` guard fraction bits below the field — `A = round(∂V/∂x·2^(F+k))`,
//! likewise `B`, and `C = round((V·2^F + ½)·2^k)` at a reference pixel (the centre of the
//! triangle's pixel box within the array; `X`, `Y` are offsets from it, folded back into the
//! absolute coordinates the QEE samples) — drops the `k` guard bits and keeps the next `w`.
//! The three roundings put `P` within `Δ = ½·(|X| + |Y| + 1)` units of the exact value, so the
//! decoded raw is within `⌈Δ/2^k⌉` of the CPU's, and within **1 LSB** whenever `2^k > Δ`.
//! `k` is the least with `2^k > Δ` (at most 8 for a box across the whole array), but no more
//! than `qee_word_bits − w`: a 26-bit field on the 32-bit QEE gets at most 6 guard bits, so
//! its bound is 1 LSB for boxes with `|X| + |Y| < 127` and at most 2 LSB beyond
//! ([`bound_lsb`] is the bound of each field, the tests decode and check it). Where the
//! centred roundings could leave the format (a plane's `uv` of exactly 0 in an unsigned
//! field would wrap to all ones), `C` is raised by `⌈Δ⌉` so the error is one-sided, in
//! `[0, 2Δ + 1)` guard units: the decoded raw is the CPU's or above it, one guard bit more
//! for the same bound ([`biased_guard_and_bound`], [`worst_bound_lsb`]).
//!
//! **Constants** (a varying the object does not supply) are the CPU's own value — its declared
//! range kept, then quantized — written bit by bit from the instruction (`SrcB::Const`):
//! exact. **`depth`** (read as an input) is a plane of the depth plane itself in the field's
//! format: the CPU's `⌊code·2^F/(2^24 − 1) + ½⌋` or one above ([`depth_guard_and_bound`]).
//! **`unit` varyings** on a triangle whose three vertex values are equal (a plane, a flat
//! face): the normalized value is a per-primitive constant, written from the instruction;
//! within 1 LSB of the CPU's per-pixel normalize ([`flat_unit`]).
//! **`perspective` varyings** on a triangle within one band of the denominator (every
//! vertex's `q = w_near/w > 1/4`) and whose derivative numerators stay inside their ±0.01
//! clamp: `q`, the numerators `u·q` and the derivative numerators are planes
//! ([`perspective_plane`]), written like any plane field. On other triangles
//! [`emit_triangle`] leaves them to `super::bands` (per-pixel bands and clamp), which the
//! geometry pass runs after the material id.
//! **The loaded `P`** is planned here and skipped per primitive: `super::position` makes it
//! per pixel once per region, from the final z-buffer.
//! **Refused with E1210**, naming the field: interpolated `unit` varyings (vertex values that
//! differ: normalized per pixel, not built), and a varying whose vertex
//! values leave its declared range (the CPU clamps per pixel); `super::bands` refuses what
//! it cannot build.
//! **Fields kept in the backing store** are planned like the others, marked with their block
//! ([`FieldPlan::block`]); the geometry pass writes them into the block's window
//! (`super::window`).

use ppsl_compiler::analysis::Format;
use ppsl_compiler::arch::isa::Program;
use ppsl_compiler::back::pxpl::perspective::{SLOPE_SCALE, Source};
use ppsl_compiler::back::pxpl::{GBufferEntry, MachineProgram};
use ppsl_compiler::ir::{Axis, Expr, Input, Param, ParamRange};

use super::emit;
use crate::frame::gbuffer::{keep_range, supplied};
use crate::frame::material::FrameMaterial;
use crate::geometry::TrianglePrim;
use crate::geometry::bin::PixelRect;
use crate::raster::setup::{DEPTH_FRACTION_BITS, DEPTH_MAX};
use crate::raster::varyings::{Attribute, BAND_RATIO, DERIVATIVE_NUMERATOR_LIMIT};

/// Where one G-buffer field's value comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum FieldSource {
    /// Component `component` of a geometry attribute, interpolated linearly; its vertex
    /// values must lie in `[lo, hi]` (the declared interval, or unbounded).
    Plane {
        attribute: Attribute,
        component: usize,
        lo: f64,
        hi: f64,
    },
    /// The field's raw value.
    Constant(i64),
    /// `depth`, `code / (2^24 − 1)` in the field's format, from the depth plane.
    Depth,
    /// Component `component` of a `unit` varying fed by `attribute` (`components` wide):
    /// written only on a triangle whose three vertex values are equal, where the normalized
    /// value is one constant of the primitive.
    Unit {
        attribute: Attribute,
        component: usize,
        components: usize,
    },
    /// A term of a `perspective` varying (`None` attribute: the object does not supply it,
    /// the vertex values are the constant `value`), component `component`.
    Perspective {
        term: PerspectiveTerm,
        attribute: Option<Attribute>,
        value: [f64; 3],
        component: usize,
        lo: f64,
        hi: f64,
    },
    /// Component `component` of the loaded `P`: a function of the pixel and its visible
    /// depth code, made once per region after every primitive (`super::position`), not per
    /// primitive.
    Position { component: usize },
}

/// Which perspective term a field holds (`back/pxpl/perspective.rs`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PerspectiveTerm {
    /// `u·q`.
    Numerator,
    /// `q`.
    Denominator,
    /// `∂u/∂x·q² / SLOPE_SCALE`.
    SlopeX,
    /// `∂u/∂y·q² / SLOPE_SCALE`.
    SlopeY,
}

/// One field as the geometry pass writes it.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldPlan {
    pub name: String,
    /// Its first bit: in pixel memory, or (with `block`) in its backing-store block until
    /// the geometry pass relocates it into the block's window (`super::window`).
    pub start: u16,
    pub width: u16,
    pub format: Format,
    pub source: FieldSource,
    /// The backing-store block the layout keeps the field in (`None`: pixel memory).
    pub block: Option<u16>,
}

/// Why a field cannot be written: its name and the reason.
pub type Refusal = (String, String);

/// The fields of `program`'s G-buffer for an object that does (`has_uv`) or does not supply
/// `uv`, in layout order.
pub fn plan(
    program: &MachineProgram,
    material: &FrameMaterial,
    has_uv: bool,
) -> Result<Vec<FieldPlan>, Refusal> {
    let surface = &material.surface;
    let mut out = Vec::with_capacity(program.gbuffer.entries.len());
    for e in &program.gbuffer.entries {
        let refuse = |why: &str| Err((e.name.clone(), why.to_string()));
        if e.builtin {
            out.push(field_plan(
                e,
                FieldSource::Position {
                    component: e.component,
                },
            ));
            continue;
        }
        let id = match &program.plan.surface.values[e.value].expr {
            Expr::Param(p) => match program.perspective.sources.get(*p) {
                None | Some(Source::Same(_)) => *p,
                Some(&src) => {
                    let (term, id) = match src {
                        Source::Numerator(id) => (PerspectiveTerm::Numerator, Some(id)),
                        Source::Denominator => (PerspectiveTerm::Denominator, None),
                        Source::Slope(id, Axis::X) => (PerspectiveTerm::SlopeX, Some(id)),
                        Source::Slope(id, _) => (PerspectiveTerm::SlopeY, Some(id)),
                        Source::Same(_) => unreachable!("matched above"),
                    };
                    let (mut attribute, mut value, mut lo, mut hi) =
                        (None, [0.0; 3], f64::NEG_INFINITY, f64::INFINITY);
                    if let Some(id) = id {
                        let Some(param) = surface.params.get(id) else {
                            return refuse("the material's surface has no such parameter");
                        };
                        attribute = supplied(surface, id, has_uv);
                        if let Some(ParamRange::Interval { lo: a, hi: b }) = param.range {
                            (lo, hi) = (a, b);
                        } else if param.range.is_some() {
                            return refuse(
                                "a perspective varying with a range other than an interval",
                            );
                        }
                        let v = constant_of(material, id, param);
                        for (o, x) in value.iter_mut().zip(&v) {
                            *o = *x;
                        }
                    }
                    out.push(field_plan(
                        e,
                        FieldSource::Perspective {
                            term,
                            attribute,
                            value,
                            component: e.component,
                            lo,
                            hi,
                        },
                    ));
                    continue;
                }
            },
            Expr::Input(Input::Depth) => {
                out.push(field_plan(e, FieldSource::Depth));
                continue;
            }
            _ => return refuse("only varyings and `depth` are built in the geometry pass"),
        };
        let Some(param) = surface.params.get(id) else {
            return refuse("the material's surface has no such parameter");
        };
        let source = match supplied(surface, id, has_uv) {
            Some(attribute) => {
                if param.perspective {
                    return refuse("a perspective varying is not a plane equation");
                }
                let (lo, hi) = match param.range {
                    Some(ParamRange::Unit) => {
                        out.push(field_plan(
                            e,
                            FieldSource::Unit {
                                attribute,
                                component: e.component,
                                components: param.ty.components(),
                            },
                        ));
                        continue;
                    }
                    Some(ParamRange::Interval { lo, hi }) => (lo, hi),
                    _ => (f64::NEG_INFINITY, f64::INFINITY),
                };
                FieldSource::Plane {
                    attribute,
                    component: e.component,
                    lo,
                    hi,
                }
            }
            None => {
                let value = constant_of(material, id, param);
                FieldSource::Constant(e.format.quantize(value[e.component.min(value.len() - 1)]))
            }
        };
        out.push(field_plan(e, source));
    }
    Ok(out)
}

/// The plan of layout entry `e` written from `source`.
fn field_plan(e: &GBufferEntry, source: FieldSource) -> FieldPlan {
    FieldPlan {
        name: e.name.clone(),
        start: e.start,
        width: e.width,
        format: e.format,
        block: e.block,
        source,
    }
}

/// The per-object value of varying `id` (0 where the material gives none), with its
/// declared range's promise kept as the CPU keeps it.
fn constant_of(material: &FrameMaterial, id: usize, param: &Param) -> Vec<f64> {
    let mut value = material
        .constants
        .get(id)
        .cloned()
        .flatten()
        .unwrap_or_default();
    value.resize(param.ty.components(), 0.0);
    keep_range(param.range, &mut value);
    value
}

/// The guard bits and the bound (in LSBs of the field) of a plane equation of a `width`-bit
/// field over a box reaching `reach` = `|X| + |Y|` pixels from its reference pixel.
pub fn guard_and_bound(width: u32, reach: i64, word_bits: u32) -> (u32, u32) {
    guard(width, delta(reach), 0.0, word_bits)
}

/// The guard bits and bound of a plane whose constant is raised by `⌈Δ⌉` so that it is
/// never below the exact value: the decoded raw is the CPU's or up to `bound − 1` above it
/// (spread `2Δ + 1`: one guard bit more than a centred plane for the same bound).
pub fn biased_guard_and_bound(width: u32, reach: i64, word_bits: u32) -> (u32, u32) {
    guard(width, 2.0 * delta(reach) + 1.0, 0.0, word_bits)
}

/// The bound in LSBs of a `width`-bit field over the worst box of an array, whichever
/// rounding (centred or raised) the field needs.
pub fn worst_bound_lsb(width: u32, array_width: u32, array_height: u32, word_bits: u32) -> u32 {
    let reach = i64::from(array_width / 2 + array_height / 2);
    guard_and_bound(width, reach, word_bits)
        .1
        .max(biased_guard_and_bound(width, reach, word_bits).1)
}

/// `Δ`: the three roundings' reach in units of the guard LSB, with a margin for the f64
/// arithmetic of the coefficients (relative 2^-50).
pub(super) fn delta(reach: i64) -> f64 {
    0.5 * (reach as f64 + 1.0) + 1e-3
}

/// The least `k ≤ word_bits − width` with `spread/2^k + e0 < 1`, and the bound
/// `max(1, ⌈spread/2^k + e0⌉)` in LSBs.
fn guard(width: u32, spread: f64, e0: f64, word_bits: u32) -> (u32, u32) {
    let max_k = word_bits.saturating_sub(width);
    let err = |k: u32| spread / 2f64.powi(k as i32) + e0;
    let mut k = 0;
    while k < max_k && err(k) >= 1.0 {
        k += 1;
    }
    (k, (err(k).ceil() as u32).max(1))
}

/// The guard bits and bound of a `depth` field with `frac` fraction bits: the plane of
/// `Z·2^F/(2^8·(2^24 − 1)) + ½` is the CPU's `code·2^F/(2^24 − 1) + ½` plus less than
/// `e0 = 2^F/(2^24 − 1)` LSB (`Z/2^8` is the code plus its fraction), and the constant is
/// raised by `Δ` so the roundings only add: the decoded value is the CPU's or one above it
/// (never below: at code 0 it cannot wrap under 0).
pub fn depth_guard_and_bound(width: u32, frac: u8, reach: i64, word_bits: u32) -> (u32, u32) {
    let e0 = 2f64.powi(i32::from(frac)) / f64::from(DEPTH_MAX);
    guard(width, 2.0 * delta(reach) + 1.0, e0, word_bits)
}

/// The bound in LSBs of a `width`-bit field written over a whole `array_width` ×
/// `array_height` array (the worst box): what `docs/rasterization.md` states.
pub fn bound_lsb(width: u32, array_width: u32, array_height: u32, word_bits: u32) -> u32 {
    let reach = i64::from(array_width / 2 + array_height / 2);
    guard_and_bound(width, reach, word_bits).1
}

/// What went wrong with a plane on one triangle.
pub enum PlaneError {
    /// A vertex value outside the declared range (the CPU clamps per pixel).
    OutOfRange,
    /// The decoded value could leave the field's format.
    Wraps,
    /// The field is wider than the QEE word.
    TooWide,
    /// A `unit` varying whose vertex values differ: normalized per pixel, not built.
    NotConstant,
    /// A triangle whose depth ratio puts it in more than one band of the denominator.
    Bands,
    /// A derivative numerator that reaches its clamp on the triangle.
    Clamped,
    /// A clamp that needs a scratch bit to save the enable and finds none free.
    NoScratch,
}

/// The value of a `unit` varying on a triangle whose vertex values `v` are equal (`None`
/// when they differ): the CPU interpolates `Σ lᵢ·v` per pixel and normalizes it, which is
/// `v/|v|` up to a few f64 ulps (the weights sum to 1 within rounding), so its quantized
/// value is this one, or one LSB away when `v/|v|` lies within those ulps of a rounding
/// boundary: the field's bound is **1 LSB** ([`UNIT_BOUND_LSB`]).
pub fn flat_unit(v: &[[f64; 3]; 3], components: usize) -> Option<[f64; 3]> {
    let n = components.min(3);
    if v[1][..n] != v[0][..n] || v[2][..n] != v[0][..n] {
        return None;
    }
    let mut value = v[0];
    keep_range(Some(ParamRange::Unit), &mut value[..n]);
    Some(value)
}

/// The bound in LSBs of a flat triangle's `unit` field against the CPU's per-pixel value.
pub const UNIT_BOUND_LSB: u32 = 1;

/// Emits the fields of `plans` for triangle `t` whose pixel box within the array is `rr`.
/// `true`: its `perspective` fields are not one plane on `t` (deeper than one band, or a
/// derivative numerator reaching its clamp) and were left out, for `super::bands` to write
/// after everything else under the final enable (it narrows the enable band by band).
pub fn emit_triangle(
    p: &mut Program,
    t: &TrianglePrim,
    rr: &PixelRect,
    plans: &[FieldPlan],
    word_bits: u32,
) -> Result<bool, (usize, PlaneError)> {
    let at = PlaneAt::new(t, rr, (rr.x0 + rr.x1 - 1) / 2, (rr.y0 + rr.y1 - 1) / 2);
    let banded = needs_bands(t, plans, &at)?;
    let (s, xr, yr, reach) = (&t.setup, at.xr, at.yr, at.reach);
    for (n, f) in plans.iter().enumerate() {
        match f.source {
            FieldSource::Constant(raw) => {
                emit::const_to_field(p, f.start, u32::from(f.width), raw, false);
            }
            FieldSource::Depth => {
                let w = u32::from(f.width);
                if w > word_bits || f.format.signed {
                    return Err((n, PlaneError::TooWide));
                }
                let (k, bound) = depth_guard_and_bound(w, f.format.frac_bits, reach, word_bits);
                if 2f64.powi(i32::from(f.format.frac_bits)) + f64::from(bound)
                    > f.format.max_raw() as f64
                {
                    return Err((n, PlaneError::Wraps));
                }
                let z = &s.depth;
                // Z code units · 2^8 → field LSBs · 2^k.
                let unit = 2f64
                    .powi(i32::from(f.format.frac_bits) + k as i32 - DEPTH_FRACTION_BITS as i32)
                    / f64::from(DEPTH_MAX);
                let a = (z.a as f64 * unit).round() as i128;
                let b = (z.b as f64 * unit).round() as i128;
                let at_ref = z.at(xr, yr) as f64 * unit + 2f64.powi(k as i32 - 1);
                let c_ref = (at_ref + delta(reach)).ceil() as i128;
                let c = c_ref - a * i128::from(xr) - b * i128::from(yr);
                emit::load_linear(p, a, b, c, w + k);
                emit::skip(p, k);
                emit::stream_to_field(p, f.start, w);
            }
            FieldSource::Unit {
                attribute,
                component,
                components,
            } => {
                let v: [[f64; 3]; 3] = match attribute {
                    Attribute::Normal => t.normal.map(|n| n.to_array()),
                    Attribute::Uv => t.uv.map(|uv| [uv.x, uv.y, 0.0]),
                };
                let value = flat_unit(&v, components).ok_or((n, PlaneError::NotConstant))?;
                let raw = f.format.quantize(value[component.min(2)]);
                emit::const_to_field(p, f.start, u32::from(f.width), raw, false);
            }
            FieldSource::Perspective { .. } if banded => {}
            // Made per region from the final z-buffer (`super::position`).
            FieldSource::Position { .. } => {}
            FieldSource::Perspective {
                term,
                attribute,
                value,
                component,
                lo,
                hi,
            } => {
                let vals = vertex_values(t, attribute, value);
                let v = perspective_plane(t, &vals, term, component.min(2), lo, hi, &at)
                    .map_err(|e| (n, e))?;
                emit_plane(p, f, &v, &at, word_bits).map_err(|e| (n, e))?;
            }
            FieldSource::Plane {
                attribute,
                component,
                lo,
                hi,
            } => {
                let v: [f64; 3] = match attribute {
                    Attribute::Normal => t.normal.map(|n| n.to_array()[component]),
                    Attribute::Uv => t.uv.map(|uv| uv.to_array()[component.min(1)]),
                };
                let tol = 1e-9;
                if v.iter().any(|&x| !(x >= lo - tol && x <= hi + tol)) {
                    return Err((n, PlaneError::OutOfRange));
                }
                emit_plane(p, f, &v, &at, word_bits).map_err(|e| (n, e))?;
            }
        }
    }
    Ok(banded)
}

/// Whether `t`'s `perspective` fields need [`super::bands`]: some term is not one plane
/// (a vertex beyond the first band, or a derivative numerator reaching its clamp). Other
/// refusals (a vertex value out of its range) are returned as they are.
fn needs_bands(
    t: &TrianglePrim,
    plans: &[FieldPlan],
    at: &PlaneAt,
) -> Result<bool, (usize, PlaneError)> {
    for (n, f) in plans.iter().enumerate() {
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
        match perspective_plane(
            t,
            &vertex_values(t, attribute, value),
            term,
            component.min(2),
            lo,
            hi,
            at,
        ) {
            Ok(_) => {}
            Err(PlaneError::Bands | PlaneError::Clamped) => return Ok(true),
            Err(e) => return Err((n, e)),
        }
    }
    Ok(false)
}

/// The vertex values of a perspective varying fed by `attribute` (or the constant `value`).
pub(super) fn vertex_values(
    t: &TrianglePrim,
    attribute: Option<Attribute>,
    value: [f64; 3],
) -> [[f64; 3]; 3] {
    match attribute {
        Some(Attribute::Normal) => t.normal.map(|n| n.to_array()),
        Some(Attribute::Uv) => t.uv.map(|uv| [uv.x, uv.y, 0.0]),
        None => [value; 3],
    }
}

/// The vertex values of a perspective term's plane on triangle `t` (vertex values `vals`),
/// when it is one: every vertex's `q = w_near/w` above the first band's limit `1/4` (so the
/// CPU's band scale is 1 at every pixel: `q`, `u·q` and the derivative numerators
/// `∂n·q − n·∂q` are then linear in screen space, the last through its vertex values
/// `qᵢ·(∂n − vᵢ·∂q)`), and no derivative numerator reaching the ±0.01 clamp.
pub(super) fn perspective_plane(
    t: &TrianglePrim,
    vals: &[[f64; 3]; 3],
    term: PerspectiveTerm,
    c: usize,
    lo: f64,
    hi: f64,
    at: &PlaneAt,
) -> Result<[f64; 3], PlaneError> {
    let w_near = t.w.iter().copied().fold(f64::INFINITY, f64::min);
    let qv = t.w.map(|w| w_near / w);
    // Margin for the weights of a covered pixel, ≥ 0 only up to f64 rounding.
    if qv
        .iter()
        .any(|&q| q.is_nan() || q <= 1.0 / BAND_RATIO + 1e-6)
    {
        return Err(PlaneError::Bands);
    }
    let tol = 1e-9;
    if vals.iter().any(|v| !(v[c] >= lo - tol && v[c] <= hi + tol)) {
        return Err(PlaneError::OutOfRange);
    }
    let slope = |w: &[f64; 3]| -> Result<[f64; 3], PlaneError> {
        let nx: f64 = (0..3).map(|i| w[i] * qv[i] * vals[i][c]).sum();
        let qx: f64 = (0..3).map(|i| w[i] * qv[i]).sum();
        let d = [0, 1, 2].map(|i| qv[i] * (nx - vals[i][c] * qx));
        if d.iter()
            .any(|x| x.is_nan() || x.abs() >= DERIVATIVE_NUMERATOR_LIMIT * (1.0 - 1e-9))
        {
            return Err(PlaneError::Clamped);
        }
        Ok(d.map(|x| x / SLOPE_SCALE))
    };
    match term {
        PerspectiveTerm::Denominator => Ok(qv),
        PerspectiveTerm::Numerator => Ok([0, 1, 2].map(|i| qv[i] * vals[i][c])),
        PerspectiveTerm::SlopeX => slope(&at.lx),
        PerspectiveTerm::SlopeY => slope(&at.ly),
    }
}

/// Where a triangle's planes are referred: the barycentric weights at the reference pixel
/// `(xr, yr)` and their steps, and the box's reach from it.
pub struct PlaneAt {
    pub l: [f64; 3],
    pub lx: [f64; 3],
    pub ly: [f64; 3],
    pub xr: i64,
    pub yr: i64,
    pub reach: i64,
}

impl PlaneAt {
    /// Planes of `t` referred to pixel `(xr, yr)`, over its box `rr`.
    pub fn new(t: &TrianglePrim, rr: &PixelRect, xr: i64, yr: i64) -> PlaneAt {
        let s = &t.setup;
        let inv = 1.0 / s.area as f64;
        let reach = (xr - rr.x0).abs().max((rr.x1 - 1 - xr).abs())
            + (yr - rr.y0).abs().max((rr.y1 - 1 - yr).abs());
        PlaneAt {
            l: [0, 1, 2].map(|i| (s.edges[i].at(xr, yr) + s.bias[i]) as f64 * inv),
            lx: [0, 1, 2].map(|i| s.edges[i].a as f64 * inv),
            ly: [0, 1, 2].map(|i| s.edges[i].b as f64 * inv),
            xr,
            yr,
            reach,
        }
    }
}

/// Emits the plane through vertex values `v` into field `f`, in its format, with its guard
/// bits (centred roundings, or a raised constant where they could leave the format).
fn emit_plane(
    p: &mut Program,
    f: &FieldPlan,
    v: &[f64; 3],
    at: &PlaneAt,
    word_bits: u32,
) -> Result<(), PlaneError> {
    let vmin = v.iter().copied().fold(f64::INFINITY, f64::min);
    let vmax = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    emit_plane_over(p, f, v, at, (vmin, vmax), 0.0, word_bits).map(|_| ())
}

/// [`emit_plane`] for a plane whose values on the pixels it is written to lie in `range`
/// (values elsewhere may wrap: a later write covers them) and whose f64 coefficients may be
/// `e0` LSBs off beyond the margin `delta` allows; the bound it keeps, in LSBs.
pub(super) fn emit_plane_over(
    p: &mut Program,
    f: &FieldPlan,
    v: &[f64; 3],
    at: &PlaneAt,
    range: (f64, f64),
    e0: f64,
    word_bits: u32,
) -> Result<u32, PlaneError> {
    let w = u32::from(f.width);
    if w > word_bits {
        return Err(PlaneError::TooWide);
    }
    let scale = f.format.ulp().recip();
    let (vmin, vmax) = (range.0 * scale, range.1 * scale);
    let (min_raw, max_raw) = (f.format.min_raw() as f64, f.format.max_raw() as f64);
    // Centred roundings reach `bound` LSBs either side; where that could leave
    // the format below (a `uv` of exactly 0 in an unsigned field), the constant
    // is raised so the roundings only add ([`biased_guard_and_bound`]).
    let (k, bound) = guard(w, delta(at.reach), e0, word_bits);
    let centred = (vmin.floor() - f64::from(bound) - 1.0) >= min_raw
        && (vmax.ceil() + f64::from(bound) + 1.0) <= max_raw;
    let (k, bias, bound) = if centred {
        (k, 0.0, bound)
    } else {
        let (k, bound) = guard(w, 2.0 * delta(at.reach) + 1.0, 2.0 * e0, word_bits);
        // Decoded ≥ ⌊min exact + ½⌋ (the weights of a covered pixel are ≥ 0 up
        // to f64 rounding) and ≤ the CPU's + bound.
        let lo = (vmin + 0.5 - 1e-6).floor();
        if lo < min_raw || vmax.ceil() + f64::from(bound) + 1.0 > max_raw {
            return Err(PlaneError::Wraps);
        }
        (
            k,
            (delta(at.reach) + e0 * 2f64.powi(k as i32)).ceil(),
            bound,
        )
    };
    let unit = 2f64.powi(i32::from(f.format.frac_bits) + k as i32);
    let dot = |w: &[f64; 3]| w[0] * v[0] + w[1] * v[1] + w[2] * v[2];
    let a = (dot(&at.lx) * unit).round() as i128;
    let b = (dot(&at.ly) * unit).round() as i128;
    let c_ref = ((dot(&at.l) * scale + 0.5) * 2f64.powi(k as i32)).round() as i128 + bias as i128;
    if a == 0 && b == 0 {
        // A flat plane (a constant normal): the same bits, from the instruction.
        let raw = emit::wrap(c_ref >> k, w);
        emit::const_to_field(p, f.start, w, raw, false);
        return Ok(bound);
    }
    let c = c_ref - a * i128::from(at.xr) - b * i128::from(at.yr);
    emit::load_linear(p, a, b, c, w + k);
    emit::skip(p, k);
    emit::stream_to_field(p, f.start, w);
    Ok(bound)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn guard_bits_and_bounds() {
        // A small box: 2 guard bits keep the bound at 1 LSB.
        assert_eq!(guard_and_bound(23, 4, 32), (2, 1));
        // The worst box of a 128 × 128 array: 7 guard bits for a 23-bit field.
        assert_eq!(guard_and_bound(23, 128, 32), (7, 1));
        // A 26-bit field: at most 6 guard bits; 1 LSB below a reach of 127, 2 beyond.
        assert_eq!(guard_and_bound(26, 126, 32), (6, 1));
        assert_eq!(guard_and_bound(26, 128, 32), (6, 2));
        assert_eq!(bound_lsb(26, 128, 128, 32), 2);
        assert_eq!(bound_lsb(24, 128, 128, 32), 1);
        // A 32-bit field has no guard bit: the rounding of its slopes alone is the bound.
        assert_eq!(guard_and_bound(32, 128, 32), (0, 65));
        // Raised planes: one guard bit more for the same bound.
        assert_eq!(biased_guard_and_bound(23, 128, 32), (8, 1));
        assert_eq!(worst_bound_lsb(24, 128, 128, 32), 1);
        assert_eq!(worst_bound_lsb(26, 128, 128, 32), 3);
    }
}
