//! The shipped scenes (`shaders/scenes/`): each loads and binds without a diagnostic, with the
//! objects, meshes and material groupings it is written to have.

use std::path::{Path, PathBuf};

use ppsl_compiler::diag::{Diagnostics, render};
use ppsl_compiler::span::SourceMap;
use ppsl_runtime::scene::{BoundMaterial, Scene, Shape, bind_materials, load_scene};

fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../shaders/scenes")
}

fn load(name: &str) -> (Scene, Vec<BoundMaterial>) {
    let mut sources = SourceMap::new();
    let show = |sources: &SourceMap, d: &Diagnostics| -> String {
        d.iter().map(|d| render::to_text(sources, d)).collect()
    };
    let (scene, warnings) = load_scene(&scenes_dir().join(name), &mut sources)
        .unwrap_or_else(|e| panic!("{name}:\n{}", show(&sources, &e)));
    assert!(
        warnings.is_empty(),
        "{name}:\n{}",
        show(&sources, &warnings)
    );
    let c = scene.camera;
    let world_to_eye = glam::camera::rh::view::look_at_mat4(
        c.position.expect("shipped scenes place their cameras"),
        c.look_at.expect("and aim them"),
        c.up,
    );
    let (bound, warnings) = bind_materials(&scene, &mut sources, world_to_eye, &[])
        .unwrap_or_else(|e| panic!("{name}:\n{}", show(&sources, &e)));
    assert!(
        warnings.is_empty(),
        "{name}:\n{}",
        show(&sources, &warnings)
    );
    assert_eq!(bound.len(), scene.materials.len());
    (scene, bound)
}

fn triangles(scene: &Scene) -> usize {
    scene
        .objects
        .iter()
        .map(|o| match &o.shape {
            Shape::Mesh(m) => m.triangles.len() + m.degenerate_skipped,
            _ => 0,
        })
        .sum()
}

#[test]
fn every_shipped_scene_loads_and_binds() {
    let mut names: Vec<String> = std::fs::read_dir(scenes_dir())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "bump_fog.toml",
            "bunny.toml",
            "landscape.toml",
            "library.toml",
            "lights.toml",
            "materials.toml",
            "point_lights.toml",
            "showcase.toml",
            "teapot.toml",
            "textured.toml",
            "torus_sphere_plane.toml"
        ]
    );
    // Every surface of the library is some shipped scene's material.
    let mut used = std::collections::BTreeSet::new();
    for name in &names {
        let (scene, bound) = load(name);
        assert!(!scene.objects.is_empty(), "{name}");
        used.extend(bound.into_iter().map(|b| b.surface.name.clone()));
    }
    let library = scenes_dir().join("..");
    for entry in std::fs::read_dir(&library).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "ppsl") {
            let c = ppsl_compiler::compile_path(&path);
            for surface in &c.module.as_ref().expect("the library compiles").surfaces {
                assert!(
                    used.contains(&surface.name),
                    "{} is in no shipped scene",
                    surface.name
                );
            }
        }
    }
}

#[test]
fn the_teapot_and_the_bunny() {
    let (teapot, bound) = load("teapot.toml");
    assert_eq!(triangles(&teapot), 6320);
    assert_eq!(bound[0].surface.name, "phong");
    let (bunny, bound) = load("bunny.toml");
    assert_eq!((bunny.screen.width, bunny.screen.height), (1280, 1024));
    assert_eq!(triangles(&bunny), 69_630);
    assert_eq!(bound[0].surface.name, "phong");
}

#[test]
fn materials_that_differ_only_in_varyings_share_a_pass() {
    let (scene, bound) = load("torus_sphere_plane.toml");
    let kinds: Vec<&str> = scene
        .objects
        .iter()
        .map(|o| match o.shape {
            Shape::Mesh(_) => "mesh",
            Shape::Sphere { .. } => "sphere",
            Shape::Plane { .. } => "plane",
        })
        .collect();
    assert_eq!(kinds, ["mesh", "sphere", "plane"]);
    let by = |n: &str| bound.iter().find(|b| b.name == n).unwrap();
    assert_eq!(by("red").key, by("blue").key);
    assert_ne!(by("red").key, by("ground").key);
    assert_ne!(by("red").varying_constants, by("blue").varying_constants);
}

#[test]
fn the_several_materials_scene_uses_six_shaders() {
    let (_, bound) = load("materials.toml");
    let mut surfaces: Vec<&str> = bound.iter().map(|b| b.surface.name.as_str()).collect();
    surfaces.sort();
    surfaces.dedup();
    assert_eq!(surfaces.len(), 6, "{surfaces:?}");
    let tiles = bound.iter().find(|b| b.name == "tiles").unwrap();
    assert_eq!(tiles.textures.textures.len(), 1);
    assert!(tiles.uv.is_some());
}

#[test]
fn the_sky_and_the_terrain_are_one_pass_and_the_two_eye_vectors_two() {
    // landscape.toml: Gardner's texture parameters are varyings, loaded per object, so the
    // sky and the terrain share one program (the paper's one pass).
    let (_, bound) = load("landscape.toml");
    let by = |n: &str| bound.iter().find(|b| b.name == n).unwrap();
    assert_eq!(by("sky").key, by("terrain").key);
    assert_ne!(by("sky").varying_constants, by("terrain").varying_constants);
    // lights.toml: the red torus shares the constant-eye sphere's pass (another color is
    // another varying); the true eye vector is another uniform, another pass.
    let (_, bound) = load("lights.toml");
    let by = |n: &str| bound.iter().find(|b| b.name == n).unwrap();
    assert_eq!(by("constant_eye").key, by("red").key);
    assert_ne!(
        by("constant_eye").varying_constants,
        by("red").varying_constants
    );
    assert_ne!(by("constant_eye").key, by("true_eye").key);
    // showcase.toml: four shaders, five materials, the two `lights` colors in one pass.
    let (_, bound) = load("showcase.toml");
    let mut surfaces: Vec<&str> = bound.iter().map(|b| b.surface.name.as_str()).collect();
    surfaces.sort();
    surfaces.dedup();
    assert_eq!(surfaces, ["bump", "landscape", "lights", "toon"]);
    let by = |n: &str| bound.iter().find(|b| b.name == n).unwrap();
    assert_eq!(by("blue").key, by("gold").key);
}

/// scripts/make_assets.py's outputs are what they stand for: the UV sphere's every vertex
/// on the unit sphere with its `vn` the position and its `vt` its longitude and latitude, and
/// the PNG the renderer's default test texture exactly.
#[test]
fn the_generated_assets_are_a_uv_sphere_and_the_default_test_texture() {
    let (scene, bound) = load("textured.toml");
    let Shape::Mesh(mesh) = &scene.objects[1].shape else {
        panic!("textured.toml's second object is the UV sphere")
    };
    let uvs = mesh.uvs.as_ref().expect("uv_sphere.obj has vt");
    assert_eq!(mesh.triangles.len(), 24 * 12 * 2 - 2 * 24);
    assert_eq!(uvs.len(), mesh.positions.len());
    for ((p, n), uv) in mesh.positions.iter().zip(&mesh.normals).zip(uvs) {
        assert!((p.length() - 1.0).abs() < 1e-5, "{p}");
        assert!((*p - *n).length() < 1e-5, "{p} {n}");
        let latitude = (-p.y).acos() / std::f32::consts::PI;
        assert!((uv.y - latitude).abs() < 1e-4, "{p} {uv}");
        if p.y.abs() < 0.999 {
            // Longitude from +x towards −z; the seam's column is doubled (u = 0 and u = 1).
            let longitude =
                (-p.z).atan2(p.x).rem_euclid(std::f32::consts::TAU) / std::f32::consts::TAU;
            let gap = (uv.x - longitude).abs();
            assert!(gap < 1e-4 || (gap - 1.0).abs() < 1e-4, "{p} {uv}");
        }
    }
    let globe = bound.iter().find(|b| b.name == "globe").unwrap();
    assert!(globe.uv.is_some(), "textured reads the mesh's uv");
    let png = ppsl_runtime::textures::load_png(&scenes_dir().join("test_pattern64.png")).unwrap();
    assert_eq!(png, ppsl_compiler::interp::MipTexture::test_pattern(64, 64));
}

/// The bunny's load time (a measurement, not a timed test: run it in release with
/// `cargo test --release -p ppsl-tests --test scene_files -- --ignored --nocapture`).
#[test]
#[ignore]
fn bunny_load_time() {
    let path = scenes_dir().join("../models/bunny.obj");
    let mut best = f64::INFINITY;
    for _ in 0..7 {
        let start = std::time::Instant::now();
        let mesh = ppsl_runtime::scene::obj::load_obj(&path).expect("the bunny");
        best = best.min(start.elapsed().as_secs_f64());
        assert_eq!(mesh.triangles.len() + mesh.degenerate_skipped, 69_630);
    }
    // tobj alone, with the loader's options, on bytes already read: the floor.
    let bytes = std::fs::read(&path).unwrap();
    let options = tobj::LoadOptions {
        single_index: true,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
    };
    let mut tobj_best = f64::INFINITY;
    for _ in 0..7 {
        let start = std::time::Instant::now();
        let loaded = tobj::load_obj_buf(&mut std::io::Cursor::new(&bytes), &options, |_| {
            Err(tobj::LoadError::OpenFileFailed)
        });
        tobj_best = tobj_best.min(start.elapsed().as_secs_f64());
        assert!(loaded.is_ok());
    }
    let start = std::time::Instant::now();
    let _ = load("bunny.toml");
    let scene = start.elapsed().as_secs_f64();
    println!(
        "bunny.obj: best of 7 loads {:.1} ms (tobj alone {:.1} ms); bunny.toml loaded and bound (phong compiled) {:.1} ms",
        best * 1e3,
        tobj_best * 1e3,
        scene * 1e3
    );
}
