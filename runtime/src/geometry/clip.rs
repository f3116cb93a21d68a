//! Clipping in homogeneous screen coordinates `(X, Y, W)` (see
//! [`super::camera::Projection`]): against the near and far planes, and against a guard band
//! far outside the screen so that every vertex that reaches the integer setup has bounded
//! screen coordinates (no wrap, no precision loss, however large the primitive).
//!
//! An edge shared by two triangles is cut at the same point for both: the intersection is
//! computed from the edge's endpoints in one canonical order, whichever way round each
//! triangle lists them, so the new vertices snap identically and the edge stays watertight.

use glam::{DVec2, DVec3};

/// How far outside the screen the guard band lies, in pixels on every side. Triangles are
/// cut only where they reach past it: far off screen, so the cut never shows.
pub const GUARD_BAND_PX: f64 = 65_536.0;

/// A vertex during clipping: its homogeneous screen position and the attributes that are
/// linear in eye space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClipVertex {
    /// `(X, Y, W)`: screen position `(X/W, Y/W)`, eye distance `W`.
    pub h: DVec3,
    /// Eye-space unit normal (interpolated linearly; renormalized after clipping).
    pub normal: DVec3,
    pub uv: DVec2,
}

impl ClipVertex {
    fn lerp(a: &ClipVertex, b: &ClipVertex, t: f64) -> ClipVertex {
        ClipVertex {
            h: a.h + (b.h - a.h) * t,
            normal: (a.normal + (b.normal - a.normal) * t).normalize_or(a.normal),
            uv: a.uv + (b.uv - a.uv) * t,
        }
    }

    fn key(&self) -> [f64; 3] {
        self.h.to_array()
    }
}

/// The clip planes of a screen: each a linear function of `(X, Y, W)`, inside where ≥ 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClipPlanes {
    planes: [[f64; 4]; 6],
}

impl ClipPlanes {
    pub fn new(width: u32, height: u32, near: f64, far: f64) -> ClipPlanes {
        let g = GUARD_BAND_PX;
        let (w, h) = (f64::from(width), f64::from(height));
        ClipPlanes {
            planes: [
                [0.0, 0.0, 1.0, -near],  // W ≥ near
                [0.0, 0.0, -1.0, far],   // W ≤ far
                [1.0, 0.0, g, 0.0],      // X/W ≥ −g
                [-1.0, 0.0, w + g, 0.0], // X/W ≤ width + g
                [0.0, 1.0, g, 0.0],      // Y/W ≥ −g
                [0.0, -1.0, h + g, 0.0], // Y/W ≤ height + g
            ],
        }
    }

    fn distance(plane: &[f64; 4], v: &ClipVertex) -> f64 {
        plane[0] * v.h.x + plane[1] * v.h.y + plane[2] * v.h.z + plane[3]
    }

    /// Whether every vertex is inside every plane (the common case: nothing to cut).
    pub fn all_inside(&self, vertices: &[ClipVertex]) -> bool {
        self.planes
            .iter()
            .all(|p| vertices.iter().all(|v| Self::distance(p, v) >= 0.0))
    }

    /// The triangle clipped to the planes, as a convex polygon (empty when nothing is left).
    pub fn clip(&self, triangle: [ClipVertex; 3]) -> Vec<ClipVertex> {
        let mut poly = triangle.to_vec();
        for plane in &self.planes {
            if poly.is_empty() {
                break;
            }
            let mut out = Vec::with_capacity(poly.len() + 1);
            for i in 0..poly.len() {
                let a = &poly[i];
                let b = &poly[(i + 1) % poly.len()];
                let (da, db) = (Self::distance(plane, a), Self::distance(plane, b));
                if da >= 0.0 {
                    out.push(*a);
                }
                if (da >= 0.0) != (db >= 0.0) {
                    out.push(cut(plane, a, b));
                }
            }
            poly = out;
        }
        poly
    }
}

/// Where edge `a`–`b` crosses `plane`, computed from the endpoints in a canonical order.
fn cut(plane: &[f64; 4], a: &ClipVertex, b: &ClipVertex) -> ClipVertex {
    let (p, q) = if a.key() <= b.key() { (a, b) } else { (b, a) };
    let (dp, dq) = (
        ClipPlanes::distance(plane, p),
        ClipPlanes::distance(plane, q),
    );
    ClipVertex::lerp(p, q, dp / (dp - dq))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64, w: f64) -> ClipVertex {
        ClipVertex {
            h: DVec3::new(x * w, y * w, w),
            normal: DVec3::Z,
            uv: DVec2::ZERO,
        }
    }

    #[test]
    fn a_triangle_crossing_the_near_plane_keeps_its_far_part() {
        let planes = ClipPlanes::new(100, 100, 1.0, 10.0);
        let poly = planes.clip([v(10.0, 10.0, 0.5), v(50.0, 10.0, 2.0), v(10.0, 50.0, 2.0)]);
        assert_eq!(poly.len(), 4);
        assert!(poly.iter().all(|p| p.h.z >= 1.0 - 1e-12));
    }

    #[test]
    fn a_shared_edge_is_cut_at_one_point_from_both_sides() {
        let planes = ClipPlanes::new(100, 100, 1.0, 10.0);
        let (a, b) = (v(10.0, 10.0, 0.3), v(60.0, 70.0, 3.7));
        let left = planes.clip([a, b, v(0.0, 90.0, 2.0)]);
        let right = planes.clip([b, a, v(90.0, 0.0, 2.0)]);
        let on_near = |p: &Vec<ClipVertex>| {
            p.iter()
                .filter(|v| (v.h.z - 1.0).abs() < 1e-9)
                .map(|v| v.h)
                .collect::<Vec<_>>()
        };
        let shared: Vec<_> = on_near(&left)
            .into_iter()
            .filter(|h| on_near(&right).contains(h))
            .collect();
        assert_eq!(shared.len(), 1, "{left:?} {right:?}");
    }

    #[test]
    fn far_outside_the_guard_band_is_cut_to_it() {
        let planes = ClipPlanes::new(100, 100, 0.1, 10.0);
        let poly = planes.clip([v(-1e7, -1e7, 1.0), v(1e7, -1e7, 1.0), v(0.0, 1e7, 1.0)]);
        assert!(!poly.is_empty());
        for p in &poly {
            let (x, y) = (p.h.x / p.h.z, p.h.y / p.h.z);
            assert!(x.abs() <= GUARD_BAND_PX + 100.0 + 1e-6, "{x}");
            assert!(y.abs() <= GUARD_BAND_PX + 100.0 + 1e-6, "{y}");
        }
    }
}
