//! Frames on the modeled machine (docs/frames.md): every shipped scene's machine frame
//! against its JIT frame (coverage and material identical, every pixel within 1 LSB but the
//! counted marginal and out-of-domain ones, PSNR ≥ 35 dB) and its pixels judged against the
//! oracles; the passes' programs are `ppsl build --reserve R`'s; a region's passes give the
//! same frame in every order; the timing model reproduces the paper's arithmetic.
//!
//! The geometry source: the tests run with the reference source (the CPU G-buffer written
//! into pixel memory), and where they name the microcode source they assert on it when
//! `machine::raster::geometry_program` makes a program, and otherwise on its coded error
//! (E1206): they flip to the microcode when the geometry pass lands.

use std::path::{Path, PathBuf};

use ppsl_compiler::analysis::Accuracy;
use ppsl_compiler::arch::Machine;
use ppsl_compiler::back::pxpl::compile_machine_textured;
use ppsl_compiler::diag::Code;
use ppsl_compiler::ir::View;
use ppsl_runtime::api::{Backend, Renderer, SceneBuilder, ShaderFile, machine_program_reserved};
use ppsl_runtime::frame::machine::{GeometrySource, MachineOptions};
use ppsl_runtime::machine::raster::FrameLayout;
use ppsl_runtime::scene::ParamValue;
use ppsl_runtime::validate::scene::{SceneReport, compare_frames};

fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn scene_renderer(path: &Path) -> Renderer {
    Renderer::load(path, &[]).unwrap().0
}

/// The machine frame of `renderer` from `source`, judged, against its JIT frame.
fn validate(renderer: Renderer, source: GeometrySource) -> ppsl_runtime::Result<SceneReport> {
    let jit = renderer.render(Backend::Jit)?;
    let renderer = renderer.machine_options(MachineOptions {
        geometry: source,
        judge: true,
        ..MachineOptions::default()
    });
    let machine = renderer.render_machine()?;
    Ok(compare_frames(&jit.frame, &machine))
}

#[test]
fn every_shipped_scene_matches_its_jit_frame_on_the_reference_geometry() {
    let mut scenes: Vec<PathBuf> = std::fs::read_dir(workspace().join("shaders/scenes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    scenes.sort();
    assert!(scenes.len() >= 4);
    for path in scenes {
        let report = validate(scene_renderer(&path), GeometrySource::Reference).unwrap();
        let name = path.file_name().unwrap().to_string_lossy();
        eprintln!("{name}: {}", report.summary());
        assert_eq!(report.coverage_differs, Vec::new(), "{name}");
        assert_eq!(report.material_differs, Vec::new(), "{name}");
        assert_eq!(report.beyond_1_lsb_unexplained, 0, "{name}");
        assert!(report.psnr_db >= 35.0, "{name}: {} dB", report.psnr_db);
        assert_eq!(report.inexact, 0, "{name}: simulator vs exact evaluator");
        assert_eq!(
            report.violations, 0,
            "{name}: beyond the interpreter's bound"
        );
        assert_eq!(
            report.gbuffer_differs, 0,
            "{name}: the reference G-buffer decodes exactly"
        );
        assert!(report.passed(), "{name}");
    }
}
