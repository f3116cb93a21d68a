//! A sphere on the machine: its coverage through the QEE's quadratic terms, then its depth
//! code and normal per pixel (`sphere_pixel`), so that every shader serves spheres
//! unchanged.
//!
//! **Coverage.** The QEE's quadratic terms stream the shared integer discriminant
//! (`crate::raster::sphere`) and its sign goes into the enable bit, after the four sides of
//! the sphere's pixel box — so the machine covers exactly the pixels the CPU reference does.
//! Per region the graphics processor resolves each side of the box (a side beyond the array
//! emits nothing, a box missing the array culls the sphere) and streams just enough bits of
//! the quadratic for its magnitude over the box ∩ array (at most 31 bits: the quadratic is
//! scaled below `2^30` over the whole box). Coefficients are reduced modulo `2^bits` of what
//! they deliver, as for triangles. Where the box test fails the quadratic's wrapped sign is
//! irrelevant: `E` is already 0 there.
//!
//! **Depth and normal** ([`emit_sphere`]), per sphere and region, after the coverage:
//! phase 1 of `sphere_pixel` under the coverage (the root, the depth code — the CPU
//! reference's own integer function, so depth order agrees bit for bit — and `τ`'s
//! numerator); the z-buffer test and write from the code's bits (`depth`); phase 2 under
//! the narrowed enable (the normal into the material's `N` field, in its format, and a plain
//! `uv` from the same `τ`: `sphere_uv`); then the
//! per-object constants and the material id as for triangles. Phase 1 runs in the bits
//! above every material's G-buffer when they suffice; else the G-buffer `[0, G)` is stored
//! to backing-store blocks first and loaded back after the depth test (block moves are
//! ungated: pixels the sphere covers but does not win get their G-buffer back; `τ`'s
//! numerator waits at the top of the free bits, above the blocks). Phase 2 writes only
//! under the enable (its one unmasked bit, the entry mask of product rows, lies above the
//! G-buffers), so pixels the sphere does not win keep everything. Refused with E1213,
//! saying why: the derivative numerators of a `perspective` `uv` (not built), a
//! `perspective` `N`, a `depth` field wider than 21 fraction bits, an ellipsoid's normal, a
//! depth code whose range could leave the codes', a routine that does not fit the free bits.
//!
//! **Perspective terms.** A sphere's `uv` is exact per pixel, so its perspective
//! denominator is the constant [`SPHERE_DENOMINATOR`] (`q = 1`) and each numerator `u·q` is
//! the plain `u` the `uv` routine makes (same bound); the terms of a perspective varying the
//! sphere does not supply are constants of it (`value·q`, `q`, zero derivative numerators).

use ppsl_compiler::arch::Machine;
use ppsl_compiler::arch::isa::{Addr, Alu, Dst, Instr, Program, QeeLoad, SrcB, tt};
use ppsl_compiler::ir::View;

use super::FrameLayout;
use super::depth;
use super::edges::{range, signed_bits};
use super::emit;
use super::fields::{FieldPlan, FieldSource, PerspectiveTerm};
use super::place::{Pins, append, place, touched};
use super::sphere_pixel::{
    DEPTH_FIELD_FRACTION_MAX, NORMAL_FRACTION_MAX, normal_plan, phase1, phase2,
};
use super::sphere_uv::{UV_FRACTION_MAX, emit_uv, uv_plan};
use crate::geometry::SpherePrim;
use crate::geometry::bin::PixelRect;
use crate::raster::sphere::SphereQuadratic;
use crate::raster::varyings::Attribute;

/// The perspective denominator `q` of every pixel of a sphere. Its `uv` is exact per pixel
/// (no interpolation to correct), so `q = 1` and each numerator `u·q` is `u` itself, made by
/// the `uv` routine into the numerator's field; the derivative numerators, which would need
/// `q = 1/4` for the sphere's ±0.16 derivatives to fit ±0.01/q², are not built (E1213).
pub const SPHERE_DENOMINATOR: f64 = 1.0;

/// The value of perspective term `term` of a varying the sphere does not supply (the
/// material's constant `value`): `value·q`, `q`, or a zero derivative numerator.
pub fn perspective_constant(term: PerspectiveTerm, value: f64) -> f64 {
    match term {
        PerspectiveTerm::Numerator => value * SPHERE_DENOMINATOR,
        PerspectiveTerm::Denominator => SPHERE_DENOMINATOR,
        PerspectiveTerm::SlopeX | PerspectiveTerm::SlopeY => 0.0,
    }
}

/// What a sphere needs on one region.
#[derive(Debug, Clone, PartialEq)]
pub enum SphereCoverage {
    /// The sphere's box misses the array.
    Culled,
    /// The box sides to test (`a·x + b·y + c ≥ 0` over `bits` bits) and the quadratic's
    /// bits.
    Stream {
        sides: Vec<(i128, i128, i128, u32)>,
        quadratic_bits: u32,
    },
}

/// Classifies sphere coverage over `array`; `None` when the sphere has no quadratic (it
/// crosses the near or far plane).
pub fn classify(sphere: &SpherePrim, array: &PixelRect) -> Option<SphereCoverage> {
    let q = sphere.coverage.as_ref()?;
    let r = sphere.rect.intersect(array);
    if r.is_empty() {
        return Some(SphereCoverage::Culled);
    }
    let b = &sphere.rect;
    let mut sides = Vec::new();
    // x ≥ x0, x ≤ x1 − 1, y ≥ y0, y ≤ y1 − 1.
    for (a, bb, c) in [
        (1, 0, -i128::from(b.x0)),
        (-1, 0, i128::from(b.x1 - 1)),
        (0, 1, -i128::from(b.y0)),
        (0, -1, i128::from(b.y1 - 1)),
    ] {
        let (lo, hi) = range(a, bb, c, array);
        if lo < 0 && hi >= 0 {
            sides.push((a, bb, c, signed_bits(lo, hi)));
        }
    }
    let m = q.magnitude_over(&r);
    Some(SphereCoverage::Stream {
        sides,
        quadratic_bits: signed_bits(-m, m),
    })
}

/// Emits the coverage of a classified sphere (`E &=` each side, then `E &= Q ≥ 0`).
pub fn emit_coverage(
    p: &mut Program,
    q: &SphereQuadratic,
    sides: &[(i128, i128, i128, u32)],
    bits: u32,
) {
    for &(a, b, c, w) in sides {
        emit::load_linear(p, a, b, c, w);
        emit::sign_to_enable(p, w);
    }
    let [a, b, c, d, e, f] = q.coeffs.map(|v| emit::wrap(v, bits));
    p.load_qee(QeeLoad {
        coeffs: [a, b, c, d, e, f],
        bits: bits as u8,
    });
    emit::sign_to_enable(p, bits);
}

/// A program that marks in bit `bit` of every pixel of region `k` whether some sphere binned
/// there covers it (its coverage stream only): what the tests compare with the CPU's
/// coverage, and what the geometry pass will run before a sphere's depth and normal. Spheres
/// without a quadratic are refused (`Err` with the object).
pub fn coverage_program(
    geometry: &crate::geometry::Geometry,
    k: usize,
    machine: &ppsl_compiler::arch::Machine,
    bit: u16,
) -> Result<Program, u32> {
    let region = geometry.regions.rect(k);
    let array = PixelRect {
        x0: region.x0,
        y0: region.y0,
        x1: region.x0 + i64::from(machine.array_width),
        y1: region.y0 + i64::from(machine.array_height),
    };
    let mut p = Program::new();
    emit::const_to_field(&mut p, bit, 1, 0, true);
    for &id in geometry.bins.get(k).map_or(&[][..], |b| &b[..]) {
        let crate::geometry::Primitive::Sphere(s) = &geometry.primitives[id as usize] else {
            continue;
        };
        match classify(s, &array) {
            None => return Err(s.object),
            Some(SphereCoverage::Culled) => {}
            Some(SphereCoverage::Stream {
                sides,
                quadratic_bits,
            }) => {
                let Some(q) = &s.coverage else {
                    return Err(s.object);
                };
                p.comment(format!("sphere {id} (object {}): coverage", s.object));
                emit::enable_all(&mut p);
                emit_coverage(&mut p, q, &sides, quadratic_bits);
                emit::const_to_field(&mut p, bit, 1, 1, false);
            }
        }
    }
    emit::enable_all(&mut p);
    Ok(p)
}

/// What the per-pixel part of one sphere on one region cost and found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SphereStats {
    /// Whether the G-buffer went to the backing store around phase 1.
    pub stored: bool,
    /// The bound on the normal's components from the exact normal, in LSBs of their field
    /// (0 without a normal).
    pub normal_bound_lsb: f64,
    /// The bound on its `uv` from the CPU's, in LSBs of their field: `(a_u, b_u, a_v)`,
    /// `|Δu| ≤ a_u + b_u/ρ₀` (modulo 1: the seam) with `ρ₀ = √(l.x² + l.z²)` of the exact
    /// shape-space hit, `|Δv| ≤ a_v` (`sphere_uv`); `None` without `uv`.
    pub uv_bound_lsb: Option<(f64, f64, f64)>,
    /// Clocks of its depth test and write and per-pixel routines (block moves included;
    /// the coverage, constants and material id not).
    pub clocks: u64,
}

/// Emits a covered sphere's depth test and write and its fields (`plans`, its material's
/// per-primitive fields): the coverage must be in `E` already. `gbuffer_end` is the first
/// bit above every material's G-buffer; a G-buffer stored around the routine goes to blocks
/// `scratch_block` and up. `Err` is the reason for E1213.
#[allow(clippy::too_many_arguments)]
pub fn emit_sphere(
    p: &mut Program,
    sphere: &SpherePrim,
    q: &SphereQuadratic,
    r: &PixelRect,
    view: &View,
    plans: &[FieldPlan],
    layout: &FrameLayout,
    gbuffer_end: u16,
    scratch_block: u16,
    machine: &Machine,
) -> Result<SphereStats, String> {
    let first = p.instrs.len();
    let d = q.depth.as_ref().ok_or(
        "its depth codes could come within their rounding of the near or far plane \
         (the integer depth is not made)",
    )?;
    // The material's fields: N from the normal routine, constants from the instruction.
    let mut normal: [Option<&FieldPlan>; 3] = [None; 3];
    let mut depth_field: Option<&FieldPlan> = None;
    let mut uv: [Option<&FieldPlan>; 2] = [None; 2];
    // Perspective terms that are constants of the sphere, with their values.
    let mut constants: Vec<(&FieldPlan, f64)> = Vec::new();
    for f in plans {
        match &f.source {
            FieldSource::Constant(_) => {}
            FieldSource::Plane {
                attribute: Attribute::Normal,
                component,
                lo,
                hi,
            } => {
                if *lo > -1.0 || *hi < 1.0 {
                    return Err(format!(
                        "field `{}` declares a range narrower than [-1, 1] for the normal",
                        f.name
                    ));
                }
                normal[(*component).min(2)] = Some(f);
            }
            FieldSource::Unit {
                attribute: Attribute::Normal,
                component,
                ..
            } => normal[(*component).min(2)] = Some(f),
            // q = 1: a perspective numerator `u·q` is the sphere's exact `u`, made as a plain one.
            FieldSource::Plane {
                attribute: Attribute::Uv,
                component,
                lo,
                hi,
            }
            | FieldSource::Perspective {
                term: PerspectiveTerm::Numerator,
                attribute: Some(Attribute::Uv),
                component,
                lo,
                hi,
                ..
            } => {
                if *lo > 0.0 || *hi < 1.0 || *component > 1 {
                    return Err(format!(
                        "field `{}` declares a range narrower than [0, 1] for a sphere's `uv`",
                        f.name
                    ));
                }
                uv[*component] = Some(f);
            }
            FieldSource::Unit {
                attribute: Attribute::Uv,
                ..
            } => {
                return Err(format!(
                    "field `{}` is a sphere's `uv` declared `unit`, which is not built",
                    f.name
                ));
            }
            FieldSource::Perspective {
                term: PerspectiveTerm::SlopeX | PerspectiveTerm::SlopeY,
                attribute: Some(Attribute::Uv),
                ..
            } => {
                return Err(format!(
                    "field `{}` is a derivative numerator of a sphere's `perspective` `uv` \
                     (its screen-space derivatives per pixel), which is not built",
                    f.name
                ));
            }
            FieldSource::Perspective {
                term,
                attribute: None,
                value,
                component,
                ..
            } => constants.push((f, perspective_constant(*term, value[(*component).min(2)]))),
            FieldSource::Perspective {
                term: PerspectiveTerm::Denominator,
                ..
            } => constants.push((f, SPHERE_DENOMINATOR)),
            // Made per region from the final z-buffer (`super::position`).
            FieldSource::Position { .. } => {}
            FieldSource::Depth => {
                let frac = u32::from(f.format.frac_bits);
                if f.format.signed
                    || frac > DEPTH_FIELD_FRACTION_MAX
                    || u32::from(f.width) < frac + 1
                {
                    return Err(format!(
                        "field `{}` is `depth` in a format the sphere's exact `depth` is not \
                         built for (unsigned, at most {DEPTH_FIELD_FRACTION_MAX} fraction bits)",
                        f.name
                    ));
                }
                depth_field = Some(f);
            }
            FieldSource::Perspective { .. } => {
                return Err(format!(
                    "field `{}` is a perspective term, which on a sphere is not built",
                    f.name
                ));
            }
        }
    }
    let wanted = normal.map(|f| f.is_some());
    let frac_field = one_fraction(&normal, "its normal's components have different formats")?;
    let frac = frac_field.min(NORMAL_FRACTION_MAX);
    // `uv`: both components in one format.
    let uv_wanted = uv.map(|f| f.is_some());
    let uv_field_frac = one_fraction(&uv, "its `uv` components have different formats")?;
    let uv_frac = uv_field_frac.min(UV_FRACTION_MAX);
    let uv_lower = uv_field_frac - uv_frac;
    let uv_out_bits = uv
        .iter()
        .flatten()
        .map(|f| u32::from(f.width) - uv_lower)
        .min()
        .unwrap_or(0);
    let any_uv = uv_wanted.iter().any(|&w| w);
    if any_uv && uv_out_bits < uv_frac + 1 {
        return Err("its `uv` field is narrower than [0, 1] needs".into());
    }
    // τ at the normal's fraction bits, or at the bits the shape-space hit needs for `uv`.
    let any_normal = wanted.iter().any(|&w| w);
    let plan_frac = if any_uv {
        frac.max(uv_frac + 4).min(NORMAL_FRACTION_MAX + 2)
    } else {
        frac
    };
    let plan = if any_normal || any_uv {
        Some(normal_plan(sphere, q, d, view, plan_frac)?)
    } else {
        None
    };
    let uv_plan = match &plan {
        Some(n) if any_uv => Some(uv_plan(sphere, n, view, q.reference, uv_frac, uv_wanted)?),
        _ => None,
    };
    let lower = frac_field - frac;
    let out_bits = normal
        .iter()
        .flatten()
        .map(|f| u32::from(f.width) - lower)
        .min()
        .unwrap_or(0);
    if any_normal && out_bits < frac + 2 {
        return Err("its normal's field is narrower than [-1, 1] needs".into());
    }
    let top = layout.depth_start;
    let depth_spec = depth_field.map(|f| (u32::from(f.format.frac_bits), f.width));
    let one = phase1(q, d, plan.as_ref(), depth_spec, r);
    // What phase 1 leaves for after the depth test waits at the top of the free bits.
    let num_bits = plan.as_ref().map_or(0, |n| n.num_bits);
    let depth_bits = depth_field.map_or(0, |f| f.width);
    if u32::from(gbuffer_end) + u32::from(num_bits) + u32::from(depth_bits) > u32::from(top) {
        return Err("its per-pixel routine has no room above the G-buffers".into());
    }
    let num_loc: Vec<Addr> = (top - num_bits..top).collect();
    let depth_loc: Vec<Addr> = (top - num_bits - depth_bits..top - num_bits).collect();
    let mut outputs1: Vec<(usize, Vec<Addr>)> = Vec::new();
    if let Some(f) = one.num {
        outputs1.push((f, num_loc.clone()));
    }
    if let Some(f) = one.depth {
        outputs1.push((f, depth_loc.clone()));
    }
    let pins1 = Pins {
        outputs: &outputs1,
        inputs: &[],
    };
    let scratch: Vec<Addr> = (gbuffer_end..top).collect();
    let all: Vec<Addr> = (0..top).collect();
    let bb = machine.block_bits as u16;
    let (placed1, blocks) = match place(&one.v, machine, &scratch, &pins1, &|_| true) {
        Ok(placed) => (placed, Vec::new()),
        Err(_) => {
            // The G-buffer to the backing store around phase 1: the bits above it first, then
            // the G-buffer's from its bottom, so only the blocks the routine reaches move.
            let pool: Vec<Addr> = (gbuffer_end..top).chain(0..gbuffer_end).collect();
            let placed = place(&one.v, machine, &pool, &pins1, &|_| true)
                .map_err(|e| format!("{e} (with the G-buffer stored)"))?;
            let reach = touched(&placed.program)
                .filter(|&a| a < gbuffer_end)
                .max()
                .map_or(0, |a| a + 1);
            let n = reach.div_ceil(bb.max(1));
            if bb == 0 || u32::from(scratch_block + n) > machine.store_blocks() || bb > top {
                return Err(
                    "its per-pixel routine does not fit and the G-buffer cannot be stored".into(),
                );
            }
            let bases: Vec<(Addr, u16)> = (0..n)
                .map(|i| {
                    (
                        (i * bb).min(gbuffer_end.saturating_sub(bb)),
                        scratch_block + i,
                    )
                })
                .collect();
            (placed, bases)
        }
    };
    for &(base, block) in &blocks {
        p.instrs.push(Instr::StoreBlock { base, block });
    }
    p.comment("the sphere's root and depth code per pixel");
    append(p, &placed1.program);
    depth::test_and_write_bits(p, &placed1.fields[one.code], layout);
    for &(base, block) in &blocks {
        p.instrs.push(Instr::LoadBlock { base, block });
    }
    // The `depth` field from its raw (under the narrowed enable).
    let depth_bits_of: Vec<Addr> = depth_field
        .map(|f| (f.start..f.start + f.width).collect())
        .unwrap_or_default();
    for (&from, &to) in depth_loc.iter().zip(&depth_bits_of) {
        p.alu(Alu::new(
            tt::A,
            tt::C,
            Dst::Mem(to),
            from,
            SrcB::Const(false),
        ));
    }
    // After the routines, which may use these bits as scratch.
    let write_constants = |p: &mut Program| {
        for &(f, v) in &constants {
            emit::const_to_field(p, f.start, u32::from(f.width), f.format.quantize(v), false);
        }
    };
    let clocks = |p: &Program| -> u64 {
        p.instrs[first..]
            .iter()
            .map(|i| machine.instr_clocks(i))
            .sum()
    };
    let mut stats = SphereStats {
        stored: !blocks.is_empty(),
        normal_bound_lsb: 0.0,
        uv_bound_lsb: None,
        clocks: 0,
    };
    let Some(plan) = plan else {
        write_constants(p);
        stats.clocks = clocks(p);
        return Ok(stats);
    };
    let two = phase2(
        &plan,
        q.reference,
        r,
        wanted,
        out_bits as u16,
        frac,
        |s, tau| match &uv_plan {
            Some(u) => emit_uv(s, u, &plan, tau, q.reference, r, uv_out_bits as u16),
            None => [None; 2],
        },
    );
    let mut outputs2 = Vec::new();
    for (c, f) in normal.iter().enumerate() {
        if let (Some(f), Some(o)) = (f, two.outputs[c]) {
            let start = f.start + lower as u16;
            outputs2.push((o, (start..start + out_bits as u16).collect()));
        }
    }
    for (c, f) in uv.iter().enumerate() {
        if let (Some(f), Some(o)) = (f, two.uv_outputs[c]) {
            let start = f.start + uv_lower as u16;
            outputs2.push((o, (start..start + uv_out_bits as u16).collect()));
        }
    }
    let inputs2 = vec![(two.input, num_loc.clone())];
    let pins2 = Pins {
        outputs: &outputs2,
        inputs: &inputs2,
    };
    // Phase 2 leaves the `depth` field alone.
    let pool2: Vec<Addr> = all
        .iter()
        .copied()
        .filter(|b| !depth_bits_of.contains(b))
        .collect();
    let placed2 = place(&two.v, machine, &pool2, &pins2, &|b| b >= gbuffer_end)?;
    p.comment("the sphere's normal per pixel");
    for &(from, to) in &placed2.copies {
        p.alu(Alu::new(
            tt::A,
            tt::C,
            Dst::Mem(to),
            from,
            SrcB::Const(false),
        ));
    }
    append(p, &placed2.program);
    for f in normal.iter().flatten() {
        emit::const_to_field(p, f.start, lower, 0, false);
    }
    for f in uv.iter().flatten() {
        emit::const_to_field(p, f.start, uv_lower, 0, false);
    }
    if any_normal {
        // At `frac` of the plan's `plan_frac` bits: its bound scaled, plus the rounding.
        let extra = if plan_frac > frac { 0.5 } else { 0.0 };
        stats.normal_bound_lsb = (plan.bound_lsb * 2f64.powi(frac as i32 - plan_frac as i32)
            + extra)
            * 2f64.powi(lower as i32)
            + 0.5;
    }
    if let Some(u) = &uv_plan {
        let k = 2f64.powi(uv_lower as i32);
        stats.uv_bound_lsb = Some((u.bound.0 * k + 0.5, u.bound.1 * k, u.bound.2 * k + 0.5));
    }
    write_constants(p);
    stats.clocks = clocks(p);
    Ok(stats)
}

/// The fraction bits the present components of a vector field share (0 when none is
/// present), or `differ` when they have different formats.
fn one_fraction(components: &[Option<&FieldPlan>], differ: &str) -> Result<u32, String> {
    let mut fracs = components
        .iter()
        .flatten()
        .map(|f| u32::from(f.format.frac_bits));
    let first = fracs.next().unwrap_or(0);
    if fracs.any(|f| f != first) {
        return Err(differ.into());
    }
    Ok(first)
}
