//! The frame benchmark: the shipped bunny scene (69,630 triangles, 1280 × 1024, Phong) and
//! the teapot rendered with the JIT backend; wall time per stage (load, geometry, shading,
//! write) on 1 and 2 threads, best of five frames (load once per scene).
//!
//! `cargo run --release -p ppsl-examples --example bench_render`

use ppsl_examples::{output, workspace};
use ppsl_runtime::api::{Backend, Renderer};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    for name in ["bunny", "teapot"] {
        let path = workspace().join(format!("shaders/scenes/{name}.toml"));
        let (renderer, _) = Renderer::load(&path, &[])?;
        let load_ms = renderer.load_ms();
        let (w, h) = (
            renderer.scene().screen.width,
            renderer.scene().screen.height,
        );
        let mut sums = Vec::new();
        for threads in [1, 2] {
            let r =
                Renderer::with_materials(renderer.scene().clone(), renderer.materials().to_vec())
                    .threads(threads);
            let mut best: Option<(f64, f64, f64, f64, usize)> = None;
            let mut parts = (0.0, 0.0, 0.0);
            for _ in 0..5 {
                let frame = r.render(Backend::Jit)?;
                let write = frame.save_png(&output(&format!("bench-{name}.png")))?;
                let s = frame.stats();
                let run = (
                    s.geometry_ms,
                    s.shading_ms,
                    write,
                    s.jit_compile_ms,
                    s.triangles,
                );
                if best.is_none_or(|b| run.0 + run.1 < b.0 + b.1) {
                    best = Some(run);
                    parts = (s.setup_ms, s.raster_ms, s.gbuffer_ms);
                }
            }
            let (g, sh, wr, jit, triangles) = best.unwrap_or_default();
            if threads == 1 {
                println!(
                    "{name}: {triangles} triangles, {w}×{h}, load {load_ms:.1} ms (OBJ, scene, shader compile)"
                );
            }
            println!(
                "  {threads} thread(s): geometry {g:.1} ms, shading {sh:.1} ms (of which JIT compile {jit:.1}), \
                 write {wr:.1} ms; whole {:.1} ms",
                load_ms + g + sh + wr
            );
            println!(
                "    geometry = setup {:.1} + raster {:.1} + G-buffer {:.1} ms",
                parts.0, parts.1, parts.2
            );
            sums.push(g + sh - jit);
        }
        println!(
            "  2-thread speed-up on geometry + shading (JIT compile excluded): {:.2}×",
            sums[0] / sums[1]
        );
    }
    Ok(())
}
