//! The CPU reference rasterizer on scenes built in code: coverage (closed meshes, fans sharing
//! edges, no cracks or double hits), depth order and its tie-break, the near plane, primitives
//! far outside the screen, screens that are not a multiple of the region size, a sphere's
//! normals and perspective-correct varyings against exact values.

use glam::{DVec3, Mat4, Vec3};
use ppsl_runtime::api::SceneBuilder;
use ppsl_runtime::frame::material::FrameMaterial;
use ppsl_runtime::frame::{FrameOptions, Prepared, prepare};
use ppsl_runtime::geometry::{Geometry, Primitive};
use ppsl_runtime::raster::NONE;
use ppsl_runtime::scene::{Camera, MaterialId, Scene, Shape};

const FLAT: &str = "surface flat(varying N: vec3 in [-1, 1]) -> float { return 0.5 + 0.5 * N.z; }";
const UV: &str = "surface tex(varying uv: vec2 in [0, 1] perspective) -> vec3 {
    return vec3(uv.x, uv.y, fwidth(uv.x));
}";

/// A material with defaults for the only surface of `text`.
fn material(name: &str, text: &str) -> FrameMaterial {
    let c = ppsl_compiler::compile_source(name, text);
    let module = c.module.expect("the test shader compiles");
    FrameMaterial::with_defaults(name, &module.surfaces[0]).expect("defaults bind")
}

/// A scene on a `w × h` screen looking from `eye` at `at`, with one material.
fn scene(w: u32, h: u32, eye: [f32; 3], at: [f32; 3]) -> SceneBuilder {
    let mut b = SceneBuilder::new(w, h);
    b.look_from(eye, at);
    b
}

/// Per screen pixel: how many triangles of `geometry` cover its centre.
fn coverage_counts(geometry: &Geometry) -> Vec<u32> {
    let (w, h) = (
        geometry.regions.width as i64,
        geometry.regions.height as i64,
    );
    let mut counts = vec![0u32; (w * h) as usize];
    for p in &geometry.primitives {
        let Primitive::Triangle(t) = p else { continue };
        let r = t.setup.rect;
        for y in r.y0.max(0)..r.y1.min(h) {
            for x in r.x0.max(0)..r.x1.min(w) {
                if t.setup.covers(x, y) {
                    counts[(y * w + x) as usize] += 1;
                }
            }
        }
    }
    counts
}

/// An icosphere-like closed mesh: a UV sphere with shared poles and seam.
fn closed_sphere(rings: u32, segments: u32) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let mut v = vec![[0.0, 1.0, 0.0]];
    for r in 1..rings {
        let th = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..segments {
            let ph = 2.0 * std::f32::consts::PI * s as f32 / segments as f32 + 0.37 * r as f32;
            v.push([th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin()]);
        }
    }
    v.push([0.0, -1.0, 0.0]);
    let bottom = v.len() as u32 - 1;
    let at = |r: u32, s: u32| 1 + (r - 1) * segments + s % segments;
    let mut t = Vec::new();
    for s in 0..segments {
        t.push([0, at(1, s + 1), at(1, s)]);
        t.push([bottom, at(rings - 1, s), at(rings - 1, s + 1)]);
    }
    for r in 1..rings - 1 {
        for s in 0..segments {
            t.push([at(r, s), at(r, s + 1), at(r + 1, s)]);
            t.push([at(r, s + 1), at(r + 1, s + 1), at(r + 1, s)]);
        }
    }
    (v, t)
}

/// Per screen pixel: the winding of `geometry`'s triangles there — +1 for each covering
/// triangle whose snapped vertices run one way, −1 the other way.
fn winding(geometry: &Geometry) -> Vec<i32> {
    let (w, h) = (
        geometry.regions.width as i64,
        geometry.regions.height as i64,
    );
    let mut out = vec![0i32; (w * h) as usize];
    for p in &geometry.primitives {
        let Primitive::Triangle(t) = p else { continue };
        let sign = if t.setup.order == [0, 1, 2] { 1 } else { -1 };
        let r = t.setup.rect;
        for y in r.y0.max(0)..r.y1.min(h) {
            for x in r.x0.max(0)..r.x1.min(w) {
                if t.setup.covers(x, y) {
                    out[(y * w + x) as usize] += sign;
                }
            }
        }
    }
    out
}

#[test]
fn a_closed_mesh_is_watertight() {
    // Projected, a closed surface winds zero times around every point: each front-facing
    // cover is matched by a back-facing one. A crack or a double hit on a shared edge
    // breaks that (slivers turned over by snapping do not: they count with their sign).
    for (rings, segments, eye) in [(17, 23, [0.3, 0.4, 3.1]), (40, 61, [2.0, -1.0, 1.6])] {
        let (v, t) = closed_sphere(rings, segments);
        let mut b = scene(203, 157, eye, [0.0, 0.0, 0.0]);
        b.mesh(&v, &t, MaterialId(0));
        let g = Geometry::build(&b.build(), 128, 128).unwrap();
        let wind = winding(&g);
        assert!(wind.iter().all(|&w| w == 0), "a crack or a double hit");
        let counts = coverage_counts(&g);
        let twice = counts.iter().filter(|&&c| c == 2).count();
        let other = counts.iter().filter(|&&c| c != 0 && c != 2).count();
        assert!(twice > 5_000, "{twice}");
        // Only silhouette slivers cover a pixel more than twice.
        assert!(other * 20 < twice, "{other} of {twice}");
    }
}

/// A tiny deterministic generator (xorshift), so the fans are the same every run.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
}

#[test]
fn random_fans_sharing_edges_cover_their_inside_exactly_once() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    for round in 0..20 {
        // A star-shaped polygon around a random centre, fanned from it, in the z = 0 plane
        // facing the camera; vertices at arbitrary (non-grid) positions.
        let n = 3 + (rng.next() * 14.0) as u32;
        let c = [rng.next() - 0.5, rng.next() - 0.5, 0.0];
        let mut v = vec![c];
        for k in 0..n {
            let a = 2.0 * std::f32::consts::PI * (k as f32 + 0.8 * rng.next()) / n as f32;
            let r = 0.2 + 0.8 * rng.next();
            v.push([c[0] + r * a.cos(), c[1] + r * a.sin(), 0.0]);
        }
        let t: Vec<[u32; 3]> = (0..n).map(|k| [0, 1 + k, 1 + (k + 1) % n]).collect();
        let mut b = scene(161, 133, [0.0, 0.0, 2.5 + rng.next()], [0.0, 0.0, 0.0]);
        b.mesh(&v, &t, MaterialId(0));
        let g = Geometry::build(&b.build(), 64, 64).unwrap();
        let counts = coverage_counts(&g);
        assert!(
            counts.iter().all(|&c| c <= 1),
            "round {round}: a pixel covered twice"
        );
        // No cracks: every covered pixel's 4-neighbours inside the fan's hull are covered
        // unless they lie outside the polygon; check via the fan's own edge functions: a
        // pixel is inside the polygon iff some triangle covers it, and the union of the
        // triangles is the polygon, so compare with a winding test of the polygon itself.
        let w = g.regions.width as i64;
        let setups: Vec<_> = g
            .primitives
            .iter()
            .map(|p| match p {
                Primitive::Triangle(t) => t.setup,
                Primitive::Sphere(_) => unreachable!(),
            })
            .collect();
        for (i, &count) in counts.iter().enumerate() {
            let (x, y) = (i as i64 % w, i as i64 / w);
            // Strictly inside some triangle (no edge exactly at the centre) means covered.
            let strictly = setups
                .iter()
                .any(|s| (0..3).all(|e| s.edges[e].at(x, y) + s.bias[e] > 0));
            if strictly {
                assert_eq!(count, 1, "round {round}: pixel ({x}, {y}) is a crack");
            }
            // On a shared edge's centre: exactly one of the two triangles takes it.
            let touching = setups
                .iter()
                .filter(|s| (0..3).all(|e| s.edges[e].at(x, y) + s.bias[e] >= 0))
                .count();
            if touching >= 2 {
                assert_eq!(count, 1, "round {round}: pixel ({x}, {y}) on a shared edge");
            }
        }
    }
}

#[test]
fn the_nearer_surface_wins_and_equal_depths_keep_the_first_drawn() {
    let quad = |z: f32| {
        (
            vec![
                [-1.0, -1.0, z],
                [1.0, -1.0, z],
                [1.0, 1.0, z],
                [-1.0, 1.0, z],
            ],
            vec![[0u32, 1, 2], [0, 2, 3]],
        )
    };
    let mats = [material("a", FLAT), material("b", FLAT)];
    for (first, second, want) in [(0.0, 0.5, 1), (0.5, 0.0, 0), (0.2, 0.2, 0)] {
        let mut b = scene(64, 64, [0.0, 0.0, 4.0], [0.0, 0.0, 0.0]);
        let (v, t) = quad(first);
        b.mesh(&v, &t, MaterialId(0));
        let (v, t) = quad(second);
        b.mesh(&v, &t, MaterialId(1));
        let s = b.build();
        let p = prepare(&s, &mats, &FrameOptions::default()).unwrap();
        let centre = 32 * 64 + 32;
        let prim = p.rasters[0].primitive[centre];
        assert_ne!(prim, NONE);
        let object = p.geometry.primitives[prim as usize].object();
        assert_eq!(object, want, "z {first} then {second}");
    }
}

fn covered(p: &Prepared) -> Vec<bool> {
    let (w, h) = (p.geometry.regions.width, p.geometry.regions.height);
    let mut out = vec![false; (w * h) as usize];
    for (k, r) in p.rasters.iter().enumerate() {
        let rect = p.geometry.regions.rect(k);
        for (i, &prim) in r.primitive.iter().enumerate() {
            let (x, y) = (
                rect.x0 as usize + i % rect.width(),
                rect.y0 as usize + i / rect.width(),
            );
            out[y * w as usize + x] = prim != NONE;
        }
    }
    out
}

#[test]
fn a_ground_plane_through_the_near_plane_covers_what_the_rays_hit() {
    // The camera stands on a huge ground square: it reaches behind the eye and far off
    // screen. A pixel is covered iff its ray hits y = 0 between near and far.
    let mut b = scene(160, 120, [0.0, 1.0, 0.0], [0.0, 0.5, -3.0]);
    b.plane([0.0, 0.0, 0.0], [0.0, 1.0, 0.0], 150.0, MaterialId(0));
    let mats = [material("ground", FLAT)];
    let s = b.build();
    let p = prepare(&s, &mats, &FrameOptions::default()).unwrap();
    let cov = covered(&p);
    let cam = p.geometry.camera;
    let eye_to_world = cam.world_to_eye.inverse();
    let view = cam.view;
    let mut wrong = 0;
    for (i, &c) in cov.iter().enumerate() {
        let (x, y) = ((i % 160) as f64 + 0.5, (i / 160) as f64 + 0.5);
        let [sx, sy] = view.eye_slope([x, y]);
        let dir = eye_to_world.transform_vector3(DVec3::new(sx, sy, -1.0));
        let o = eye_to_world.transform_point3(DVec3::ZERO);
        let t = -o.y / dir.y; // eye distance, since dir has unit depth
        let hit = o + dir * t;
        let want = dir.y < 0.0
            && t >= view.near
            && t <= view.far
            && hit.x.abs() <= 75.0
            && hit.z.abs() <= 75.0;
        if want != c {
            wrong += 1;
        }
    }
    // Only pixels whose centre lies within the snapping of the far edge may differ.
    assert!(wrong <= 160, "{wrong} pixels disagree");
    assert!(cov.iter().filter(|&&c| c).count() > 160 * 50);
}

#[test]
fn a_plane_spanning_a_hundred_thousand_pixels_covers_the_screen_once() {
    // A square 2000 units wide at distance 1: about ±140,000 pixels on a 100-pixel screen.
    let mut b = scene(100, 100, [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]);
    b.plane([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], 2000.0, MaterialId(0));
    let g = Geometry::build(&b.build(), 128, 128).unwrap();
    let counts = coverage_counts(&g);
    assert!(counts.iter().all(|&c| c == 1), "{:?}", &counts[..10]);
}

#[test]
fn regions_of_any_size_give_the_same_coverage_and_depth() {
    let (v, t) = closed_sphere(9, 13);
    let mut b = scene(300, 130, [1.0, 0.5, 3.0], [0.0, 0.0, 0.0]);
    b.mesh(&v, &t, MaterialId(0));
    b.sphere([1.2, 0.0, 0.0], 0.5, MaterialId(0));
    let s = b.build();
    let mats = [material("m", FLAT)];
    let frame = |rw, rh| {
        let options = FrameOptions {
            region_width: rw,
            region_height: rh,
            output_bits: 8,
        };
        ppsl_runtime::frame::render(&s, &mats, &options).unwrap()
    };
    let whole = frame(512, 512);
    let tiled = frame(128, 128);
    assert_eq!(tiled.stats.regions, 3 * 2);
    assert_eq!(whole.depth, tiled.depth);
    assert_eq!(whole.rgb, tiled.rgb);
    assert!(whole.stats.covered_pixels > 5_000);
}

#[test]
fn a_spheres_normals_are_the_analytic_ones() {
    let mut b = scene(120, 90, [0.5, 0.3, 4.0], [0.0, 0.0, 0.0]);
    b.object(
        Shape::Sphere {
            center: Vec3::new(0.2, -0.1, 0.0),
            radius: 0.6,
        },
        Mat4::from_translation(Vec3::new(0.1, 0.0, 0.0)),
        MaterialId(0),
    );
    let s = b.build();
    let mats = [material("m", FLAT)];
    let p = prepare(&s, &mats, &FrameOptions::default()).unwrap();
    let view = p.geometry.camera.view;
    let centre = p
        .geometry
        .camera
        .world_to_eye
        .transform_point3(DVec3::new(0.3, -0.1, 0.0));
    let mut checked = 0;
    for k in 0..p.rasters.len() {
        for i in 0..p.rasters[k].primitive.len() {
            let Some((_, px)) = p.pixel(k, i) else {
                continue;
            };
            let n = DVec3::new(px.varyings[0], px.varyings[1], px.varyings[2]);
            // The analytic normal at the point the G-buffer's depth puts on the ray.
            let pos = DVec3::from(view.eye_position(px.screen, px.depth));
            let want = (pos - centre).normalize();
            assert!(
                (n - want).length() < 2e-3,
                "{n} vs {want} at {:?}",
                px.screen
            );
            assert!((n.length() - 1.0).abs() < 1e-9);
            checked += 1;
        }
    }
    assert!(checked > 1000, "{checked}");
}

#[test]
fn perspective_varyings_are_exact_and_their_derivatives_bounded() {
    // A long textured floor seen at a grazing angle: eye depth varies far more than 4×
    // across each triangle, so several bands are in use.
    let mut b = scene(128, 96, [0.0, 0.4, 4.0], [0.0, 0.0, -10.0]);
    b.plane([0.0, 0.0, -10.0], [0.0, 1.0, 0.0], 28.0, MaterialId(0));
    let s: Scene = b.build();
    let mats = [material("floor", UV)];
    let p = prepare(&s, &mats, &FrameOptions::default()).unwrap();
    let cam = p.geometry.camera;
    let view = cam.view;
    let eye_to_world = cam.world_to_eye.inverse();
    let exact_uv = |x: f64, y: f64| {
        let [sx, sy] = view.eye_slope([x, y]);
        let dir = eye_to_world.transform_vector3(DVec3::new(sx, sy, -1.0));
        let o = eye_to_world.transform_point3(DVec3::ZERO);
        let hit = o + dir * (-o.y / dir.y);
        // The floor's basis: u along +x, v along −z (tangent_basis of +y), over its square.
        let local = hit - DVec3::new(0.0, 0.0, -10.0);
        (local.x / 28.0 + 0.5, -local.z / 28.0 + 0.5)
    };
    let (mut checked, mut clamped) = (0, 0);
    for k in 0..p.rasters.len() {
        for i in 0..p.rasters[k].primitive.len() {
            let Some((_, px)) = p.pixel(k, i) else {
                continue;
            };
            let [x, y] = px.screen;
            let (u, v) = exact_uv(x, y);
            // Derivatives: the exact ones, unless the clamp |∂u| ≤ 0.01/q² (q ≥ 1/4, so
            // never above 0.16) cut them.
            let h = 1e-3;
            let du_dx = (exact_uv(x + h, y).0 - exact_uv(x - h, y).0) / (2.0 * h);
            let du_dy = (exact_uv(x, y + h).0 - exact_uv(x, y - h).0) / (2.0 * h);
            let dv_dx = (exact_uv(x + h, y).1 - exact_uv(x - h, y).1) / (2.0 * h);
            let dv_dy = (exact_uv(x, y + h).1 - exact_uv(x, y - h).1) / (2.0 * h);
            // Values: exact up to the vertices' snapping (at most 1/32 pixel each way, so
            // the gradient times 1/16 covers it) and f64 rounding.
            let tol_u = 1e-9 + (du_dx.abs() + du_dy.abs()) / 16.0;
            let tol_v = 1e-9 + (dv_dx.abs() + dv_dy.abs()) / 16.0;
            assert!(
                (px.varyings[0] - u).abs() < tol_u,
                "u {} vs {u} at {x},{y}",
                px.varyings[0]
            );
            assert!(
                (px.varyings[1] - v).abs() < tol_v,
                "v {} vs {v} at {x},{y}",
                px.varyings[1]
            );
            let (gx, gy) = (px.derivatives[0], px.derivatives[3]);
            assert!(gx.abs() <= 0.16 + 1e-12 && gy.abs() <= 0.16 + 1e-12);
            if (gx - du_dx).abs() > 1e-2 * du_dx.abs().max(1e-4)
                || (gy - dv_dy).abs() > 1e-2 * dv_dy.abs().max(1e-4)
            {
                assert!(
                    gx.abs() < du_dx.abs() + 1e-12 || gy.abs() < dv_dy.abs() + 1e-12,
                    "at {x},{y}: ({gx}, {gy}) vs ({du_dx}, {dv_dy}), q-limit {:?}",
                    (px.derivatives[1], px.derivatives[2])
                );
                clamped += 1;
            }
            checked += 1;
        }
    }
    assert!(checked > 3000, "{checked}");
    // Near the horizon `v` changes by more than 0.16 a pixel: the clamp must have cut there.
    assert!(
        clamped > 0 && clamped < checked / 2,
        "{clamped} of {checked} clamped"
    );
}

#[test]
fn two_materials_of_one_shader_and_uniforms_are_one_pass() {
    let text = "surface k(varying N: vec3 in [-1, 1], varying kd: float in [0, 1] = 0.5,
                         uniform a: float in [0, 1] = 0.2) -> float { return a + kd * N.z; }";
    let mut b = scene(64, 64, [0.0, 0.0, 5.0], [0.0, 0.0, 0.0]);
    b.sphere([-1.0, 0.0, 0.0], 0.8, MaterialId(0));
    b.sphere([1.0, 0.0, 0.0], 0.8, MaterialId(1));
    b.sphere([0.0, 1.2, 0.0], 0.5, MaterialId(2));
    let s = b.build();
    let mut m0 = material("dim", text);
    let mut m1 = material("bright", text);
    m0.constants[1] = Some(vec![0.2]);
    m1.constants[1] = Some(vec![0.9]);
    let mut m2 = material("other", text);
    m2.binding = ppsl_compiler::ir::binding::Binding::new(
        &m2.surface,
        &[("a".into(), ppsl_compiler::ir::ConstValue::Float(0.7))],
    )
    .unwrap();
    let f = ppsl_runtime::frame::render(&s, &[m0, m1, m2], &FrameOptions::default()).unwrap();
    let passes: Vec<Vec<String>> = f.stats.passes.iter().map(|p| p.materials.clone()).collect();
    assert_eq!(
        passes,
        vec![
            vec!["dim".to_string(), "bright".into()],
            vec!["other".into()]
        ]
    );
    // The per-object constants still differ: the right sphere is brighter at its centre.
    let at = |x: usize, y: usize| f.rgb[(y * 64 + x) * 3];
    assert!(
        at(45, 32) > at(19, 32) + 50,
        "{} {}",
        at(45, 32),
        at(19, 32)
    );
}

#[test]
fn the_default_camera_frames_the_scene() {
    let mut b = SceneBuilder::new(80, 60);
    b.camera(Camera::default());
    b.sphere([10.0, 5.0, -3.0], 2.0, MaterialId(0));
    let s = b.build();
    let mats = [material("m", FLAT)];
    let p = prepare(&s, &mats, &FrameOptions::default()).unwrap();
    let cov = covered(&p);
    // The sphere is in view, not touching the border.
    assert!(cov.iter().filter(|&&c| c).count() > 500);
    for x in 0..80 {
        assert!(!cov[x] && !cov[59 * 80 + x]);
    }
}
