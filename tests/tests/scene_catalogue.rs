//! The scene-error catalogue: every `tests/scenes/errors/<CODE>-<what>.toml` is loaded as
//! `ppsl render` loads a scene — read, then its materials bound to their shaders (helper
//! meshes, shaders and images live beside the cases). A first line `# --set NAME=VALUE` gives
//! the case `--set` overrides. Its first error — or, for a `W` case, its first diagnostic —
//! must have the code its name starts with, and the rendered diagnostics (plain text, scene
//! and shader files together) are recorded as one insta snapshot per case.

use std::path::{Path, PathBuf};

use glam::Mat4;
use ppsl_compiler::diag::{Diagnostics, render};
use ppsl_compiler::span::SourceMap;
use ppsl_runtime::scene::{Scene, bind_materials, load_scene, parse_overrides};

fn catalogue_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/errors")
}

fn cases() -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(catalogue_dir())
        .expect("the catalogue folder")
        .map(|e| e.expect("a directory entry").path())
        .filter(|p| p.is_file() && p.extension().is_some_and(|e| e == "toml"))
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// The eye transform of a camera that has a position and a target; the identity otherwise
/// (the catalogue's materials take no world-space values).
fn world_to_eye(scene: &Scene) -> Mat4 {
    match (scene.camera.position, scene.camera.look_at) {
        (Some(p), Some(l)) => glam::camera::rh::view::look_at_mat4(p, l, scene.camera.up),
        _ => Mat4::IDENTITY,
    }
}

/// Everything loading and binding `name` reports.
fn diagnose(name: &str) -> (SourceMap, Diagnostics, bool) {
    let mut sources = SourceMap::new();
    let text = std::fs::read_to_string(name).unwrap_or_default();
    let sets: Vec<String> = text
        .lines()
        .take_while(|l| l.starts_with('#'))
        .filter_map(|l| l.strip_prefix("# --set "))
        .map(str::to_string)
        .collect();
    let mut all = Diagnostics::new();
    let (scene, warnings) = match load_scene(Path::new(name), &mut sources) {
        Ok(ok) => ok,
        Err(errors) => return (sources, errors, false),
    };
    all.extend(warnings);
    let overrides = match parse_overrides(&sets, &mut sources) {
        Ok(o) => o,
        Err(errors) => {
            all.extend(errors);
            return (sources, all, false);
        }
    };
    match bind_materials(&scene, &mut sources, world_to_eye(&scene), &overrides) {
        Ok((_, warnings)) => {
            all.extend(warnings);
            (sources, all, true)
        }
        Err(errors) => {
            all.extend(errors);
            (sources, all, false)
        }
    }
}

#[test]
fn every_case_reports_its_code_first_and_renders_as_recorded() {
    // File names in diagnostics are relative to the catalogue, wherever the repository is.
    std::env::set_current_dir(catalogue_dir()).expect("the catalogue folder");
    let names = cases();
    assert!(names.len() >= 40, "only {} cases", names.len());
    for name in &names {
        let (sources, diags, bound) = diagnose(name);
        let stem = name.trim_end_matches(".toml");
        let code = stem.split('-').next().unwrap();
        let first = if code.starts_with('W') {
            assert!(
                bound && !diags.has_errors(),
                "{name}: a warning case has errors: {diags:?}"
            );
            diags.iter().next()
        } else {
            assert!(!bound, "{name}: an error case loaded and bound");
            diags.iter().find(|d| d.is_error())
        };
        let first = first.unwrap_or_else(|| panic!("{name}: no diagnostic"));
        assert_eq!(
            first.code.as_str(),
            code,
            "{name}: first is {:?}",
            first.message
        );
        for d in diags.iter() {
            let file = sources.get(d.span().file);
            assert!(d.span().range().end <= file.text.len(), "{name}: {d:?}");
        }
        let text: String = diags.iter().map(|d| render::to_text(&sources, d)).collect();
        insta::assert_snapshot!(format!("scene-{stem}"), text);
    }
}
