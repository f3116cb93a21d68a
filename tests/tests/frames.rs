//! Whole frames: the JIT's picture equals the f64 interpreter shading the same G-buffer
//! within the JIT's f32 bound, on scenes built in code with the library's shaders, and
//! every shipped-model scene renders stably (a hash of its pixels, snapshotted).

use std::path::PathBuf;
use std::sync::Arc;

use glam::{Mat4, Vec3};
use ppsl_compiler::back::jit::f32_error_bound;
use ppsl_compiler::interp::{Interpreter, error_lsb};
use ppsl_runtime::api::{Renderer, SceneBuilder};
use ppsl_runtime::frame::material::FrameMaterial;
use ppsl_runtime::frame::{Frame, FrameOptions, prepare, render};
use ppsl_runtime::scene::obj::load_obj;
use ppsl_runtime::scene::{MaterialId, ParamValue, Scene, Shape};

fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Checks every `step`-th covered pixel of `frame` against the interpreter on the same
/// inputs; returns how many pixels were compared.
fn compare_with_interpreter(
    scene: &Scene,
    materials: &[FrameMaterial],
    frame: &Frame,
    step: usize,
) -> usize {
    let p = prepare(scene, materials, &FrameOptions::default()).unwrap();
    let view = p.geometry.camera.view;
    let interps: Vec<Interpreter> = materials
        .iter()
        .map(|m| Interpreter::new(&m.surface))
        .collect();
    let mut compared = 0;
    for k in 0..p.rasters.len() {
        let rect = p.geometry.regions.rect(k);
        for i in (0..p.rasters[k].primitive.len()).step_by(step) {
            let Some((m, data)) = p.pixel(k, i) else {
                continue;
            };
            let data = data.rounded_to_f32();
            let mat = &materials[m];
            let trace = interps[m].trace(&mat.binding, &data.inputs(view), &*mat.textures);
            let bound = f32_error_bound(&mat.surface, &trace);
            if bound.marginal {
                continue;
            }
            let (x, y) = (
                rect.x0 as usize + i % rect.width(),
                rect.y0 as usize + i / rect.width(),
            );
            let at = (y * frame.width as usize + x) * 3;
            for (c, (&want, &b)) in trace.output().iter().zip(&bound.output).enumerate() {
                let code = u32::from(frame.rgb[at + c]);
                let err = error_lsb(code, want, 8);
                assert!(
                    err <= 0.5 + 255.0 * 2.0 * b + 1e-9,
                    "{}: pixel ({x}, {y}) channel {c}: code {code}, exact {want} (bound {b})",
                    mat.name
                );
            }
            compared += 1;
        }
    }
    compared
}

#[test]
fn the_jit_frame_is_the_interpreter_within_its_bound() {
    let shaders = workspace().join("shaders");
    let mut b = SceneBuilder::new(320, 200);
    b.look_from([0.5, 1.2, 4.0], [0.0, 0.3, 0.0]);
    let phong = b.material_path(
        "phong",
        shaders.join("phong.ppsl"),
        &[("L", ParamValue::Direction([0.3, 0.6, 0.75]))],
    );
    let checker = b.material_path("checker", shaders.join("checker.ppsl"), &[]);
    let toon = b.material_path("toon", shaders.join("toon.ppsl"), &[]);
    let torus = load_obj(&shaders.join("models/torus.obj")).unwrap();
    b.object(
        Shape::Mesh(Arc::new(torus)),
        Mat4::from_scale(Vec3::splat(0.6)) * Mat4::from_translation(Vec3::new(-0.8, 0.5, 0.0)),
        phong,
    );
    b.sphere([1.0, 0.5, 0.0], 0.5, toon);
    b.plane([0.0, 0.0, 0.0], [0.0, 1.0, 0.0], 8.0, checker);
    let scene = b.build();
    let renderer = Renderer::new(scene.clone()).unwrap();
    let frame = render(&scene, renderer.materials(), &FrameOptions::default()).unwrap();
    let compared = compare_with_interpreter(&scene, renderer.materials(), &frame, 1);
    assert!(compared > 20_000, "{compared}");
    assert_eq!(frame.stats.passes.len(), 3);
    let _ = MaterialId(0);
}

/// FNV-1a, 64 bits: a stable hash of a frame's bytes.
fn fnv(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

#[test]
fn the_shipped_scenes_render_stably() {
    // Exact: the geometry pass is integer and the JIT's f32 code is deterministic on one
    // ISA. A change that moves a single output code shows here; review the pictures
    // (`ppsl render … --backend jit`) before re-blessing.
    let mut lines = Vec::new();
    for name in [
        "teapot",
        "torus_sphere_plane",
        "materials",
        "bunny",
        "lights",
        "bump_fog",
        "landscape",
        "textured",
        "showcase",
        "point_lights",
        "library",
    ] {
        let path = workspace().join(format!("shaders/scenes/{name}.toml"));
        let (renderer, _) = Renderer::load(&path, &[]).unwrap();
        let frame = render(
            renderer.scene(),
            renderer.materials(),
            &FrameOptions::default(),
        )
        .unwrap();
        let s = &frame.stats;
        lines.push(format!(
            "{name}: {}x{}, {} triangles, {} primitives, {} covered, {} passes, rgb {:016x}",
            s.width,
            s.height,
            s.triangles,
            s.primitives,
            s.covered_pixels,
            s.passes.len(),
            fnv(&frame.rgb)
        ));
    }
    insta::assert_snapshot!(lines.join("\n"));
}

#[test]
fn a_shipped_scene_with_textures_is_the_interpreter_within_the_bound() {
    let path = workspace().join("shaders/scenes/materials.toml");
    let (renderer, _) = Renderer::load(&path, &[]).unwrap();
    let frame = render(
        renderer.scene(),
        renderer.materials(),
        &FrameOptions::default(),
    )
    .unwrap();
    let compared = compare_with_interpreter(renderer.scene(), renderer.materials(), &frame, 41);
    assert!(compared > 3_000, "{compared}");
}
