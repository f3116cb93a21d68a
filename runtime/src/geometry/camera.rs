//! The camera in eye space: the world → eye matrix of a scene's camera (with the defaults the
//! scene format leaves open), the [`View`] every program of the scene is compiled for, and
//! the one projection from eye space to the screen that inverts [`View::eye_position`].
//!
//! Defaults: a missing `look_at` is the center of the scene's bounds; a missing `position`
//! sits on the +z side of `look_at` (the camera looks down −z, as eye space does) at the
//! distance that fits the bounding sphere of the scene into the narrower field of view with
//! 10 % to spare. A scene with no objects is bounded by the unit sphere at the origin.

use glam::{DMat4, DVec3, DVec4};
use ppsl_compiler::ir::View;

use crate::scene::{Scene, Shape};

/// Why a camera cannot be placed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CameraError {
    #[error("the camera's `look_at` is its `position`: it looks nowhere")]
    LookAtIsPosition,
    #[error("the camera's `up` is parallel to its view direction")]
    UpParallel,
    #[error("the camera's `near` ({near}) must be positive and below `far` ({far})")]
    NearFar { near: f64, far: f64 },
    #[error("the camera's field of view ({0}°) must lie strictly between 0° and 180°")]
    FieldOfView(f64),
    #[error("the screen is {width} × {height}: both sides must be at least 1 pixel")]
    ScreenSize { width: u32, height: u32 },
    #[error("a number of the camera or the scene's bounds is not finite")]
    NotFinite,
}

/// A placed camera: world → eye space and the view that defines `P`, `I` and `depth`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EyeCamera {
    /// World → eye space: the camera at the origin looking down −z, y up.
    pub world_to_eye: DMat4,
    /// Screen size, near, far and field of view: what every program is compiled for.
    pub view: View,
    /// Where the camera is, in world space (after defaults).
    pub position: DVec3,
    /// What it looks at, in world space (after defaults).
    pub look_at: DVec3,
}

impl EyeCamera {
    /// Places the scene's camera, filling in `position` and `look_at` from the bounds when
    /// they are omitted.
    pub fn of_scene(scene: &Scene) -> Result<EyeCamera, CameraError> {
        let cam = &scene.camera;
        let (width, height) = (scene.screen.width, scene.screen.height);
        if width == 0 || height == 0 {
            return Err(CameraError::ScreenSize { width, height });
        }
        let (near, far, fov) = (
            f64::from(cam.near),
            f64::from(cam.far),
            f64::from(cam.fov_y_deg),
        );
        if !(near.is_finite() && far.is_finite() && fov.is_finite()) {
            return Err(CameraError::NotFinite);
        }
        if near <= 0.0 || near >= far {
            return Err(CameraError::NearFar { near, far });
        }
        if fov <= 0.0 || fov >= 180.0 {
            return Err(CameraError::FieldOfView(fov));
        }
        let view = View {
            width,
            height,
            near,
            far,
            fov_y_deg: fov,
        };
        let (center, radius) = bounds(scene);
        let look_at = cam.look_at.map_or(center, |p| p.as_dvec3());
        let position = match cam.position {
            Some(p) => p.as_dvec3(),
            None => {
                let reach = radius + (center - look_at).length();
                look_at + DVec3::Z * framing_distance(&view, reach)
            }
        };
        let up = cam.up.as_dvec3();
        if !(position.is_finite() && look_at.is_finite() && up.is_finite()) {
            return Err(CameraError::NotFinite);
        }
        let forward = look_at - position;
        if forward.length() <= 1e-12 * position.length().max(1.0) {
            return Err(CameraError::LookAtIsPosition);
        }
        if forward.normalize().cross(up).length() <= 1e-9 * up.length() || up.length() == 0.0 {
            return Err(CameraError::UpParallel);
        }
        Ok(EyeCamera {
            world_to_eye: look_at_matrix(position, look_at, up),
            view,
            position,
            look_at,
        })
    }
}

/// The right-handed view matrix of a camera at `eye` looking at `target` with `up` (which
/// must not be parallel to the view direction): `target` lands on the −z axis.
fn look_at_matrix(eye: DVec3, target: DVec3, up: DVec3) -> DMat4 {
    let f = (target - eye).normalize();
    let s = f.cross(up).normalize();
    let u = s.cross(f);
    DMat4::from_cols(
        DVec4::new(s.x, u.x, -f.x, 0.0),
        DVec4::new(s.y, u.y, -f.y, 0.0),
        DVec4::new(s.z, u.z, -f.z, 0.0),
        DVec4::new(-s.dot(eye), -u.dot(eye), f.dot(eye), 1.0),
    )
}

/// The distance at which a sphere of `radius` fills the narrower field of view with 10 % to
/// spare.
fn framing_distance(view: &View, radius: f64) -> f64 {
    let half_y = (view.fov_y_deg.to_radians() * 0.5).tan();
    let half_x = half_y * view.width as f64 / view.height as f64;
    let half = half_y.min(half_x).atan();
    (1.1 * radius / half.sin()).max(view.near * 2.0)
}

/// The center and radius of a sphere around every object (world space): the center of the
/// axis-aligned box of the objects' points, the radius the farthest point.
pub fn bounds(scene: &Scene) -> (DVec3, f64) {
    let mut points = Vec::new();
    for object in &scene.objects {
        let model = object.model.as_dmat4();
        match &object.shape {
            Shape::Mesh(mesh) => points.extend(
                mesh.positions
                    .iter()
                    .map(|p| model.transform_point3(p.as_dvec3())),
            ),
            Shape::Sphere { center, radius } => {
                let c = center.as_dvec3();
                let r = f64::from(*radius);
                for corner in 0..8 {
                    let s = |bit: u32| if corner & (1 << bit) == 0 { -r } else { r };
                    points.push(model.transform_point3(c + DVec3::new(s(0), s(1), s(2))));
                }
            }
            Shape::Plane {
                point,
                normal,
                size,
            } => {
                let (t, b) = tangent_basis(normal.as_dvec3());
                let h = f64::from(*size) * 0.5;
                for (su, sv) in [(-h, -h), (h, -h), (h, h), (-h, h)] {
                    points.push(model.transform_point3(point.as_dvec3() + t * su + b * sv));
                }
            }
        }
    }
    points.retain(|p| p.is_finite());
    if points.is_empty() {
        return (DVec3::ZERO, 1.0);
    }
    let lo = points
        .iter()
        .fold(DVec3::splat(f64::INFINITY), |a, p| a.min(*p));
    let hi = points
        .iter()
        .fold(DVec3::splat(f64::NEG_INFINITY), |a, p| a.max(*p));
    let center = (lo + hi) * 0.5;
    let radius = points
        .iter()
        .map(|p| (*p - center).length())
        .fold(0.0, f64::max);
    (center, radius.max(1e-6))
}

/// A right-handed basis `(t, b)` of the plane with unit normal `n`, with `t × b = n`: `t`
/// follows world x where it can (a floor's `u` runs along x, its `v` along −z), world y for
/// planes facing along x.
pub fn tangent_basis(n: DVec3) -> (DVec3, DVec3) {
    let n = n.normalize_or(DVec3::Y);
    let helper = if n.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
    let t = (helper - n * n.dot(helper)).normalize();
    let b = n.cross(t);
    (t, b)
}

/// The eye → screen projection of a view in homogeneous form: an eye-space point maps to
/// `(X, Y, W)` with `W` its distance along −z and `(X/W, Y/W)` its screen position in pixels
/// (x right, y down) — the inverse of [`View::eye_position`]. Linear in the eye-space point,
/// so clipping may interpolate in either.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection {
    sx: f64,
    sy: f64,
    half_w: f64,
    half_h: f64,
}

impl Projection {
    pub fn new(view: &View) -> Projection {
        let tan_half = (view.fov_y_deg.to_radians() * 0.5).tan();
        let aspect = view.width as f64 / view.height as f64;
        Projection {
            sx: 1.0 / (tan_half * aspect),
            sy: 1.0 / tan_half,
            half_w: view.width as f64 * 0.5,
            half_h: view.height as f64 * 0.5,
        }
    }

    /// `(X, Y, W)` of an eye-space point.
    pub fn homogeneous(&self, eye: DVec3) -> DVec3 {
        let w = -eye.z;
        DVec3::new(
            (eye.x * self.sx + w) * self.half_w,
            (w - eye.y * self.sy) * self.half_h,
            w,
        )
    }

    /// The eye-space point at homogeneous `(X, Y, W)` (the inverse of
    /// [`Projection::homogeneous`]).
    pub fn eye(&self, h: DVec3) -> DVec3 {
        let w = h.z;
        DVec3::new(
            (h.x / self.half_w - w) / self.sx,
            (w - h.y / self.half_h) / self.sy,
            -w,
        )
    }
}

/// Transforms a normal by the inverse transpose of `model_view` (so that a non-uniform scale
/// keeps it perpendicular to the surface), normalized.
pub fn transform_normal(normal_matrix: &DMat4, n: DVec3) -> DVec3 {
    let v = *normal_matrix * DVec4::new(n.x, n.y, n.z, 0.0);
    v.truncate().normalize_or_zero()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Camera, Screen};

    fn empty_scene(camera: Camera) -> Scene {
        Scene {
            screen: Screen::default(),
            camera,
            background: [0.0; 3],
            objects: Vec::new(),
            materials: Vec::new(),
        }
    }

    #[test]
    fn projection_inverts_the_views_eye_position() {
        let view = View::default();
        let proj = Projection::new(&view);
        for (screen, depth) in [
            ([0.5, 0.5], 0.3),
            ([640.0, 512.0], 0.9),
            ([1279.5, 3.5], 0.99),
        ] {
            let p = view.eye_position(screen, depth);
            let h = proj.homogeneous(DVec3::from(p));
            assert!((h.x / h.z - screen[0]).abs() < 1e-9, "{h}");
            assert!((h.y / h.z - screen[1]).abs() < 1e-9, "{h}");
            assert!((view.depth_of_distance(h.z) - depth).abs() < 1e-12);
            assert!((proj.eye(h) - DVec3::from(p)).length() < 1e-9);
        }
    }

    #[test]
    fn omitted_position_frames_the_bounds_from_plus_z() {
        let cam = EyeCamera::of_scene(&empty_scene(Camera::default())).unwrap();
        assert_eq!(cam.look_at, DVec3::ZERO);
        assert!(cam.position.x == 0.0 && cam.position.y == 0.0 && cam.position.z > 1.0);
        // The unit sphere seen from there fits the vertical field of view.
        let half = (cam.position.z.recip()).asin().to_degrees();
        assert!(half < 20.0, "{half}");
    }

    #[test]
    fn degenerate_cameras_are_errors() {
        let mut c = Camera {
            position: Some(glam::Vec3::ONE),
            look_at: Some(glam::Vec3::ONE),
            ..Camera::default()
        };
        assert_eq!(
            EyeCamera::of_scene(&empty_scene(c)),
            Err(CameraError::LookAtIsPosition)
        );
        c.look_at = Some(glam::Vec3::new(1.0, 5.0, 1.0));
        assert_eq!(
            EyeCamera::of_scene(&empty_scene(c)),
            Err(CameraError::UpParallel)
        );
        c.look_at = None;
        c.near = 5.0;
        c.far = 1.0;
        assert!(matches!(
            EyeCamera::of_scene(&empty_scene(c)),
            Err(CameraError::NearFar { .. })
        ));
    }

    #[test]
    fn the_look_at_point_lands_on_the_minus_z_axis() {
        let m = look_at_matrix(
            DVec3::new(1.0, 2.0, 5.0),
            DVec3::new(0.0, 0.5, 0.0),
            DVec3::Y,
        );
        let t = m.transform_point3(DVec3::new(0.0, 0.5, 0.0));
        assert!(t.x.abs() < 1e-12 && t.y.abs() < 1e-12 && t.z < 0.0, "{t}");
        let eye = m.transform_point3(DVec3::new(1.0, 2.0, 5.0));
        assert!(eye.length() < 1e-12);
        // World up stays up on screen.
        let above = m.transform_point3(DVec3::new(0.0, 1.5, 0.0));
        assert!(above.y > t.y);
    }

    #[test]
    fn tangent_basis_is_right_handed_and_orthonormal() {
        for n in [DVec3::Y, DVec3::X, DVec3::new(0.3, -0.2, 0.9).normalize()] {
            let (t, b) = tangent_basis(n);
            assert!((t.cross(b) - n).length() < 1e-12);
            assert!(t.dot(n).abs() < 1e-12 && (t.length() - 1.0).abs() < 1e-12);
        }
    }
}
