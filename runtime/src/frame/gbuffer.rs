//! The G-buffer of one region and shading group: for each visible pixel of the group, what
//! every input plane of the compiled surface holds, filled through
//! `InputPlane::value` (the one filler the JIT's tests and validation share) from the
//! pixel's [`PixelData`].
//!
//! Where each varying comes from: a `vec3` parameter named `N` from the geometry's normal, a
//! `vec2` named `uv` from the geometry's texture coordinates when the object has them;
//! every other varying is the material's per-object constant. Declared ranges are promises
//! the geometry keeps: a `unit` varying is normalized per pixel and an `in [lo, hi]` one
//! clamped (`length in [a, b]` is checked per triangle, see [`super::length_violations`]).

use glam::DVec3;
use ppsl_compiler::back::jit::JitLayout;
use ppsl_compiler::interp::{InputLayout, PixelInputs};
use ppsl_compiler::ir::{ParamKind, ParamRange, Surface, Type, View};

use super::material::FrameMaterial;
use crate::geometry::{Geometry, Primitive};
use crate::raster::setup::depth_of_code;
use crate::raster::varyings::{Attribute, interpolate};

/// Which attribute of the geometry feeds a varying parameter of `surface` on an object, if
/// any.
pub fn supplied(surface: &Surface, param: usize, object_has_uv: bool) -> Option<Attribute> {
    let p = &surface.params[param];
    if p.kind != ParamKind::Varying {
        return None;
    }
    match (p.name.as_str(), p.ty) {
        ("N", Type::Vec3) => Some(Attribute::Normal),
        ("uv", Type::Vec2) if object_has_uv => Some(Attribute::Uv),
        _ => None,
    }
}

/// One visible pixel's inputs in f64, laid out by [`InputLayout`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PixelData {
    pub varyings: Vec<f64>,
    pub derivatives: Vec<f64>,
    pub screen: [f64; 2],
    pub depth: f64,
}

impl PixelData {
    /// Every stored value rounded to f32, as the planes hold them: the JIT reads these, and
    /// the interpreter compared with it reads the same.
    pub fn rounded_to_f32(&self) -> PixelData {
        let round = |v: &f64| f64::from(*v as f32);
        PixelData {
            varyings: self.varyings.iter().map(round).collect(),
            derivatives: self.derivatives.iter().map(round).collect(),
            screen: self.screen.map(|v| round(&v)),
            depth: round(&self.depth),
        }
    }

    /// [`PixelData::rounded_to_f32`] in place.
    pub fn round_to_f32(&mut self) {
        let round = |v: &mut f64| *v = f64::from(*v as f32);
        self.varyings.iter_mut().for_each(round);
        self.derivatives.iter_mut().for_each(round);
        self.screen.iter_mut().for_each(round);
        round(&mut self.depth);
    }

    /// The inputs as the interpreter reads them.
    pub fn inputs(&self, view: View) -> PixelInputs<'_> {
        PixelInputs {
            varyings: &self.varyings,
            screen: self.screen,
            depth: self.depth,
            view,
            derivatives: &self.derivatives,
        }
    }
}

/// The inputs of the pixel `(px, py)` where `primitive` is visible at depth code `code`,
/// shaded by `material`.
pub fn pixel_data(
    geometry: &Geometry,
    primitive: &Primitive,
    material: &FrameMaterial,
    layout: &InputLayout,
    px: i64,
    py: i64,
    code: u32,
) -> PixelData {
    let mut out = PixelData {
        varyings: Vec::new(),
        derivatives: Vec::new(),
        screen: [0.0; 2],
        depth: 0.0,
    };
    pixel_data_into(
        &mut out, geometry, primitive, material, layout, px, py, code,
    );
    out
}

/// [`pixel_data`] into `out`, reusing its buffers.
#[allow(clippy::too_many_arguments)]
pub fn pixel_data_into(
    out: &mut PixelData,
    geometry: &Geometry,
    primitive: &Primitive,
    material: &FrameMaterial,
    layout: &InputLayout,
    px: i64,
    py: i64,
    code: u32,
) {
    let surface = &material.surface;
    let has_uv = geometry
        .has_uv
        .get(primitive.object() as usize)
        .copied()
        .unwrap_or(false);
    out.varyings.clear();
    out.varyings.resize(layout.varying_len, 0.0);
    out.derivatives.clear();
    out.derivatives.resize(layout.derivative_len, 0.0);
    for (p, param) in surface.params.iter().enumerate() {
        let Some(offset) = layout.varying_offsets[p] else {
            continue;
        };
        let n = param.ty.components();
        let mut value = [0.0; 3];
        let (mut ddx, mut ddy) = ([0.0; 3], [0.0; 3]);
        match supplied(surface, p, has_uv) {
            Some(attr) => {
                let i = interpolate(geometry, primitive, px, py, attr, param.perspective);
                (value, ddx, ddy) = (i.value, i.ddx, i.ddy);
            }
            None => {
                if let Some(Some(c)) = material.constants.get(p) {
                    for (v, c) in value.iter_mut().zip(c) {
                        *v = *c;
                    }
                }
            }
        }
        keep_range(param.range, &mut value[..n]);
        out.varyings[offset..offset + n].copy_from_slice(&value[..n]);
        if let Some(d) = layout.derivative_offsets[p] {
            out.derivatives[d..d + n].copy_from_slice(&ddx[..n]);
            out.derivatives[d + n..d + 2 * n].copy_from_slice(&ddy[..n]);
        }
    }
    out.screen = [px as f64 + 0.5, py as f64 + 0.5];
    out.depth = depth_of_code(code);
}

/// Keeps a declared range's promise on one pixel's value: `unit` normalized (a zero vector
/// stays zero), `in [lo, hi]` clamped per component. The machine's geometry pass keeps the
/// same promise on per-object constants (`machine::raster::fields`).
pub(crate) fn keep_range(range: Option<ParamRange>, value: &mut [f64]) {
    match range {
        Some(ParamRange::Unit) => {
            let len = value.iter().map(|v| v * v).sum::<f64>().sqrt();
            if len > 0.0 {
                value.iter_mut().for_each(|v| *v /= len);
            }
        }
        Some(ParamRange::Interval { lo, hi }) => {
            value.iter_mut().for_each(|v| *v = v.clamp(lo, hi));
        }
        Some(ParamRange::Length { .. }) | None => {}
    }
}

/// Appends one pixel to `planes` (one per input of `layout`): its stored values rounded to
/// f32 first, so that `P` and `I` derive from the `screen` and `depth` the planes hold (as
/// validation fills them), then every plane's value by [`InputPlane::value`].
///
/// [`InputPlane::value`]: ppsl_compiler::back::jit::InputPlane::value
pub fn push_pixel(
    surface: &Surface,
    layout: &JitLayout,
    interp_layout: &InputLayout,
    view: View,
    pixel: &mut PixelData,
    planes: &mut [Vec<f32>],
) {
    pixel.round_to_f32();
    let inputs = pixel.inputs(view);
    for (plane, out) in layout.inputs.iter().zip(planes) {
        out.push(plane.value(surface, interp_layout, &inputs) as f32);
    }
}

/// The smallest length of a point of the triangle spanned by `a`, `b`, `c` (the distance
/// from the origin to it): linear and perspective interpolation both stay inside it.
pub fn min_length_on_triangle(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    // The nearest point is on an edge, or inside where the origin projects into the
    // triangle (a degenerate triangle has only its edges).
    let segment = |p: DVec3, q: DVec3| {
        let d = q - p;
        let len2 = d.length_squared();
        let t = if len2 > 0.0 {
            (-p.dot(d) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (p + d * t).length()
    };
    let mut best = segment(a, b).min(segment(b, c)).min(segment(c, a));
    let n = (b - a).cross(c - a);
    let n2 = n.length_squared();
    if n2 > 0.0 {
        let p = n * (a.dot(n) / n2);
        let inside = [(a, b), (b, c), (c, a)]
            .iter()
            .all(|&(u, v)| (v - u).cross(p - u).dot(n) >= 0.0);
        if inside {
            best = best.min(p.length());
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_length_is_the_distance_to_the_triangle() {
        let (a, b, c) = (DVec3::X, DVec3::Y, DVec3::Z);
        assert!((min_length_on_triangle(a, b, c) - 1.0 / 3f64.sqrt()).abs() < 1e-12);
        // Normals 120° apart around z: the triangle passes through the origin.
        let r = |deg: f64| DVec3::new(deg.to_radians().cos(), deg.to_radians().sin(), 0.0);
        assert!(min_length_on_triangle(r(0.0), r(120.0), r(240.0)) < 1e-12);
        // Two equal normals and a third: the closest is an edge point or a vertex.
        let m = min_length_on_triangle(DVec3::X, DVec3::X, DVec3::new(0.0, 1.0, 0.0));
        assert!((m - 0.5f64.sqrt()).abs() < 1e-12, "{m}");
    }

    #[test]
    fn ranges_are_kept() {
        let mut v = [3.0, 4.0, 0.0];
        keep_range(Some(ParamRange::Unit), &mut v);
        assert_eq!(v, [0.6, 0.8, 0.0]);
        let mut w = [-2.0, 0.5];
        keep_range(Some(ParamRange::Interval { lo: -1.0, hi: 1.0 }), &mut w);
        assert_eq!(w, [-1.0, 0.5]);
    }
}
