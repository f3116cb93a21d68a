//! A scene built in code with a shader given as a string: a striped sphere on a floor, lit
//! by a direction given in world space.
//!
//! `cargo run --release -p ppsl-examples --example custom_shader` (writes
//! `target/examples-out/custom_shader.png`)

use ppsl_examples::output;
use ppsl_runtime::api::{Backend, Renderer, SceneBuilder};
use ppsl_runtime::scene::ParamValue;

const STRIPES: &str = "
surface stripes(
    varying N: vec3 in [-1, 1],
    varying uv: vec2 in [0, 1],
    uniform L: vec3 unit = vec3(0.0, 0.0, 1.0),
    uniform a: vec3 in [0, 1] = vec3(0.9, 0.2, 0.1),
    uniform b: vec3 in [0, 1] = vec3(0.95, 0.9, 0.8),
    uniform bands: float in [1, 64] = 12.0,
) -> vec3 {
    let n = normalize(N);
    let light = 0.15 + 0.85 * max(dot(n, L), 0.0);
    let t = step(0.5, fract(uv.y * bands));
    return light * (a + (b - a) * t);
}
";

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut scene = SceneBuilder::new(640, 480);
    scene
        .look_from([0.0, 1.2, 4.0], [0.0, 0.5, 0.0])
        .background([0.1, 0.12, 0.2]);
    let light = ParamValue::Direction([0.4, 0.8, 0.5]);
    let ball = scene.material_source("ball", STRIPES, &[("L", light.clone())]);
    let floor = scene.material_source(
        "floor",
        STRIPES,
        &[
            ("L", light),
            ("a", ParamValue::Vec3([0.2, 0.3, 0.2])),
            ("bands", ParamValue::Number(8.0)),
        ],
    );
    scene
        .sphere([0.0, 0.7, 0.0], 0.7, ball)
        .plane([0.0, 0.0, 0.0], [0.0, 1.0, 0.0], 6.0, floor);
    let frame = Renderer::new(scene.build())?.render(Backend::Jit)?;
    let path = output("custom_shader.png");
    frame.save_png(&path)?;
    let s = frame.stats();
    println!(
        "{} × {}: {} pixels shaded in {} passes → {}",
        s.width,
        s.height,
        s.covered_pixels,
        s.passes.len(),
        path.display()
    );
    Ok(())
}
