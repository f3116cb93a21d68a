//! Every example program runs to completion with no arguments and writes its picture under
//! `target/` (`cargo test` only builds them; this runs them). The benchmark is left out: it
//! measures, in release builds.

use std::path::PathBuf;
use std::process::Command;

fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn run_example(name: &str, writes: &str) {
    let out = Command::new(env!("CARGO"))
        .current_dir(workspace())
        .args(["run", "-q", "-p", "ppsl-examples", "--example", name])
        .output()
        .expect("cargo runs");
    assert!(
        out.status.success(),
        "{name}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let png = workspace().join("target/examples-out").join(writes);
    let image = image::open(&png).unwrap_or_else(|e| panic!("{}: {e}", png.display()));
    assert!(image.width() > 0);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains(writes),
        "{name} says where it wrote: {stdout}"
    );
}

#[test]
fn render_scene_runs() {
    run_example("render_scene", "render_scene.png");
}

#[test]
fn custom_shader_runs() {
    run_example("custom_shader", "custom_shader.png");
}

#[test]
fn gbuffer_shader_runs() {
    run_example("gbuffer_shader", "gbuffer_shader.png");
}
