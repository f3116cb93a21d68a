//! The frame benchmark: the bunny (69,630 triangles, 1280 × 1024, Phong) and the teapot
//! rendered with the JIT backend, wall time per stage (load, geometry, shading, write) on 1
//! and 2 threads, best of five runs.
//!
//! `cargo run --release -p ppsl-examples --example bench_render`

use std::time::Instant;

use glam::{Mat4, Vec3};
use ppsl_examples::{output, workspace};
use ppsl_runtime::api::{Backend, Renderer};
use ppsl_runtime::scene::obj::load_obj;
use ppsl_runtime::scene::{
    Camera, Material, MaterialId, MaterialParam, Object, ParamValue, Scene, Screen, ShaderSource,
    Shape,
};

fn scene(mesh: &str, fit_scale: f32) -> (Scene, f64) {
    let start = Instant::now();
    let mesh = load_obj(&workspace().join("shaders/models").join(mesh)).expect("the mesh loads");
    let load_ms = start.elapsed().as_secs_f64() * 1e3;
    let (lo, hi) = mesh.positions.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    let centre = (lo + hi) * 0.5;
    let radius = (hi - lo).length() * 0.5;
    let model = Mat4::from_scale(Vec3::splat(fit_scale / radius)) * Mat4::from_translation(-centre);
    let scene = Scene {
        screen: Screen::default(),
        camera: Camera {
            position: Some(Vec3::new(0.0, 0.3, 2.6)),
            look_at: Some(Vec3::ZERO),
            ..Camera::default()
        },
        background: [0.05, 0.05, 0.1],
        objects: vec![Object {
            shape: Shape::Mesh(std::sync::Arc::new(mesh)),
            model,
            material: MaterialId(0),
            span: None,
        }],
        materials: vec![Material {
            name: "phong".into(),
            shader: ShaderSource::Path(workspace().join("shaders/phong.ppsl")),
            surface: None,
            params: vec![MaterialParam {
                name: "L".into(),
                value: ParamValue::Direction([0.4, 0.6, 0.7]),
                span: None,
            }],
            span: None,
        }],
    };
    (scene, load_ms)
}

fn main() {
    for (name, file) in [("bunny", "bunny.obj"), ("teapot", "teapot.obj")] {
        let (scene, obj_ms) = scene(file, 1.0);
        let compile = Instant::now();
        let renderer = Renderer::new(scene).expect("the scene binds");
        let load_ms = obj_ms + compile.elapsed().as_secs_f64() * 1e3;
        let triangles = renderer.scene().objects.iter().map(|o| match &o.shape {
            Shape::Mesh(m) => m.triangles.len(),
            _ => 0,
        });
        println!(
            "{name}: {} triangles, 1280×1024, load {load_ms:.1} ms (OBJ {obj_ms:.1} ms + shader)",
            triangles.sum::<usize>()
        );
        let mut sums = Vec::new();
        for threads in [1, 2] {
            let r =
                Renderer::with_materials(renderer.scene().clone(), renderer.materials().to_vec())
                    .threads(threads);
            let mut best: Option<(f64, f64, f64, f64)> = None;
            for _ in 0..5 {
                let frame = r.render(Backend::Jit).expect("the frame renders");
                let write = frame
                    .save_png(&output(&format!("bench-{name}.png")))
                    .expect("the PNG writes");
                let s = frame.stats();
                let run = (s.geometry_ms, s.shading_ms, write, s.jit_compile_ms);
                if best.is_none_or(|b| run.0 + run.1 < b.0 + b.1) {
                    best = Some(run);
                }
            }
            let (g, sh, w, jit) = best.unwrap_or_default();
            println!(
                "  {threads} thread(s): geometry {g:.1} ms, shading {sh:.1} ms (JIT compile {jit:.1}), write {w:.1} ms, \
                 whole {:.1} ms",
                load_ms + g + sh + w
            );
            sums.push(g + sh - jit);
        }
        println!(
            "  2-thread speed-up on geometry + shading (without JIT compile): {:.2}×",
            sums[0] / sums[1]
        );
    }
}
