//! Renders a shipped scene — the torus, sphere and plane — with the JIT backend, in the few
//! lines the common case takes, and prints the frame's statistics.
//!
//! `cargo run --release -p ppsl-examples --example render_scene` (writes
//! `target/examples-out/render_scene.png`)

use ppsl_examples::{output, workspace};
use ppsl_runtime::api::{Backend, Renderer};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let scene = workspace().join("shaders/scenes/torus_sphere_plane.toml");
    let (renderer, _warnings) = Renderer::load(&scene, &[])?;
    let frame = renderer.render(Backend::Jit)?;
    let path = output("render_scene.png");
    let write_ms = frame.save_png(&path)?;
    let s = frame.stats();
    println!(
        "{}: {} × {}, {} triangles, {} regions, {} passes; load {:.1} ms, geometry {:.1} ms, \
         shading {:.1} ms, write {write_ms:.1} ms → {}",
        scene.display(),
        s.width,
        s.height,
        s.triangles,
        s.regions,
        s.passes.len(),
        renderer.load_ms(),
        s.geometry_ms,
        s.shading_ms,
        path.display()
    );
    Ok(())
}
