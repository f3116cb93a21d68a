//! A sphere's coverage on the machine: the QEE's quadratic terms stream the shared integer
//! discriminant (`crate::raster::sphere`) and its sign goes into the enable bit, after the
//! four sides of the sphere's pixel box — so the machine covers exactly the pixels the CPU
//! reference does.
//!
//! Per region the graphics processor resolves each side of the box (a side beyond the array
//! emits nothing, a box missing the array culls the sphere) and streams just enough bits of
//! the quadratic for its magnitude over the box ∩ array (at most 31 bits: the quadratic is
//! scaled below `2^30` over the whole box). Coefficients are reduced modulo `2^bits` of what
//! they deliver, as for triangles. Where the box test fails the quadratic's wrapped sign is
//! irrelevant: `E` is already 0 there.
//!
//! Depth and normal are not built: they need `t = (−b − √disc)/a` per pixel (a square root
//! and a divide per pixel, charged to raster time), refused with E1213.

use ppsl_compiler::arch::isa::{Program, QeeLoad};

use super::edges::{range, signed_bits};
use super::emit;
use crate::geometry::SpherePrim;
use crate::geometry::bin::PixelRect;
use crate::raster::sphere::SphereQuadratic;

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
