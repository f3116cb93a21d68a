//! The lowest level: one shader compiled once and run by the JIT over a G-buffer this
//! program fills itself — a 256 × 256 hemisphere of normals — then stored as the machine's
//! 8-bit codes.
//!
//! `cargo run --release -p ppsl-examples --example gbuffer_shader` (writes
//! `target/examples-out/gbuffer_shader.png`)

use ppsl_compiler::ir::ConstValue;
use ppsl_examples::output;
use ppsl_runtime::api::Shader;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let phong = std::fs::read_to_string(ppsl_examples::workspace().join("shaders/phong.ppsl"))?;
    let shader = Shader::from_source(
        "phong.ppsl",
        &phong,
        &[
            ("L", ConstValue::Vec3([0.48, 0.6, 0.64])),
            ("spec", ConstValue::Int(32)),
        ],
    )?;
    println!("planes: {}", shader.input_names().join(", "));
    let size = 256usize;
    let names = shader.input_names();
    let mut planes = vec![Vec::with_capacity(size * size); names.len()];
    for y in 0..size {
        for x in 0..size {
            let (u, v) = (
                (x as f32 + 0.5) / size as f32 * 2.0 - 1.0,
                1.0 - (y as f32 + 0.5) / size as f32 * 2.0,
            );
            let z = (1.0 - u * u - v * v).max(0.0).sqrt();
            for (plane, name) in planes.iter_mut().zip(&names) {
                plane.push(match name.as_str() {
                    "N.x" => u,
                    "N.y" => v,
                    "N.z" => z,
                    "kd" => 0.8,
                    "ks" => 0.5,
                    _ => 0.0,
                });
            }
        }
    }
    let inputs: Vec<&[f32]> = planes.iter().map(Vec::as_slice).collect();
    let out = shader.shade(&inputs)?;
    let codes = shader.codes(&out, 8);
    let gray: Vec<u8> = codes[0].iter().map(|&c| c as u8).collect();
    let path = output("gbuffer_shader.png");
    image::GrayImage::from_raw(size as u32, size as u32, gray)
        .ok_or("the image has the wrong size")?
        .save(&path)?;
    println!("{} pixels shaded → {}", size * size, path.display());
    Ok(())
}
