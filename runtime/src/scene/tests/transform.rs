//! Unit tests of placements: the order scale → rotate → translate, Euler XYZ, and `fit`.

use std::sync::Arc;

use glam::{Mat4, Vec3};

use super::*;
use crate::scene::model::Mesh;

fn close(a: Vec3, b: Vec3) -> bool {
    (a - b).length() < 1e-5
}

fn sphere() -> Shape {
    Shape::Sphere {
        center: Vec3::ZERO,
        radius: 1.0,
    }
}

#[test]
fn scale_then_rotate_then_translate() {
    let p = Placement {
        translate: Vec3::new(10.0, 0.0, 0.0),
        rotate_deg: Vec3::new(0.0, 90.0, 0.0),
        scale: Vec3::new(2.0, 1.0, 1.0),
        fit: None,
    };
    let m = p.model(&sphere());
    // x scaled to 2, turned 90° about y (x → −z), then moved by +10 in x.
    assert!(close(
        m.transform_point3(Vec3::X),
        Vec3::new(10.0, 0.0, -2.0)
    ));
    assert!(close(
        m.transform_point3(Vec3::ZERO),
        Vec3::new(10.0, 0.0, 0.0)
    ));
}

#[test]
fn euler_angles_turn_about_x_first_then_y_then_z() {
    let p = Placement {
        rotate_deg: Vec3::new(90.0, 0.0, 90.0),
        ..Placement::default()
    };
    let m = p.model(&sphere());
    // y → (about x by 90°) z → (about z) z.
    assert!(close(m.transform_vector3(Vec3::Y), Vec3::Z));
    // x → (about x) x → (about z by 90°) y.
    assert!(close(m.transform_vector3(Vec3::X), Vec3::Y));
    let direct =
        Mat4::from_rotation_z(90f32.to_radians()) * Mat4::from_rotation_x(90f32.to_radians());
    assert!(m.abs_diff_eq(direct, 1e-6));
}

#[test]
fn fit_centers_the_bounds_and_scales_them_to_the_radius() {
    let mesh = Mesh {
        positions: vec![
            Vec3::new(2.0, 2.0, 2.0),
            Vec3::new(6.0, 2.0, 2.0),
            Vec3::new(2.0, 4.0, 2.0),
        ],
        normals: vec![Vec3::Z; 3],
        uvs: None,
        triangles: vec![[0, 1, 2]],
        degenerate_skipped: 0,
    };
    let shape = Shape::Mesh(Arc::new(mesh.clone()));
    let (center, radius) = bounds(&shape);
    assert!(close(center, Vec3::new(4.0, 3.0, 2.0)));
    assert!((radius - 5f32.sqrt()).abs() < 1e-6);
    let p = Placement {
        fit: Some(1.0),
        translate: Vec3::new(0.0, 5.0, 0.0),
        ..Placement::default()
    };
    let m = p.model(&shape);
    let farthest = mesh
        .positions
        .iter()
        .map(|q| (m.transform_point3(*q) - Vec3::new(0.0, 5.0, 0.0)).length())
        .fold(0.0, f32::max);
    assert!((farthest - 1.0).abs() < 1e-6, "{farthest}");
    assert!(close(m.transform_point3(center), Vec3::new(0.0, 5.0, 0.0)));
}
