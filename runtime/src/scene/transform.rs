//! An object's placement: `fit`, `scale`, `rotate_deg` and `translate` folded into one model
//! matrix, applied in that order (fit → scale → rotate → translate). Rotations are XYZ Euler
//! angles in degrees: about the x axis first, then y, then z, all about the shape's fixed
//! axes (so the matrix is `Rz · Ry · Rx`).

use glam::{Mat4, Vec3};

use super::model::Shape;

/// The parts of a placement, as a scene file gives them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    pub translate: Vec3,
    pub rotate_deg: Vec3,
    pub scale: Vec3,
    /// Scale and center the shape to this bounding radius first.
    pub fit: Option<f32>,
}

impl Default for Placement {
    fn default() -> Self {
        Placement {
            translate: Vec3::ZERO,
            rotate_deg: Vec3::ZERO,
            scale: Vec3::ONE,
            fit: None,
        }
    }
}

impl Placement {
    /// The model matrix of `shape` placed so: shape coordinates → world.
    pub fn model(&self, shape: &Shape) -> Mat4 {
        let fit = match self.fit {
            Some(radius) => fit_matrix(shape, radius),
            None => Mat4::IDENTITY,
        };
        let r = self.rotate_deg * (std::f32::consts::PI / 180.0);
        let rotate =
            Mat4::from_rotation_z(r.z) * Mat4::from_rotation_y(r.y) * Mat4::from_rotation_x(r.x);
        Mat4::from_translation(self.translate) * rotate * Mat4::from_scale(self.scale) * fit
    }
}

/// The center and radius of a shape's bounding sphere in its own coordinates: a mesh's
/// bounding-box center and the farthest vertex from it; a sphere itself; a plane's square
/// (half its diagonal).
pub fn bounds(shape: &Shape) -> (Vec3, f32) {
    match shape {
        Shape::Mesh(mesh) => {
            let (lo, hi) = mesh.positions.iter().fold(
                (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
                |(lo, hi), p| (lo.min(*p), hi.max(*p)),
            );
            if mesh.positions.is_empty() {
                return (Vec3::ZERO, 0.0);
            }
            let center = (lo + hi) * 0.5;
            let radius = mesh
                .positions
                .iter()
                .map(|p| p.distance(center))
                .fold(0.0, f32::max);
            (center, radius)
        }
        Shape::Sphere { center, radius } => (*center, *radius),
        Shape::Plane { point, size, .. } => (*point, size * std::f32::consts::FRAC_1_SQRT_2),
    }
}

/// Moves the shape's bounding center to the origin and scales its bounding radius to
/// `radius` (nothing for a shape of zero extent).
pub fn fit_matrix(shape: &Shape, radius: f32) -> Mat4 {
    let (center, r) = bounds(shape);
    if r > 0.0 {
        Mat4::from_scale(Vec3::splat(radius / r)) * Mat4::from_translation(-center)
    } else {
        Mat4::from_translation(-center)
    }
}

#[cfg(test)]
#[path = "tests/transform.rs"]
mod tests;
