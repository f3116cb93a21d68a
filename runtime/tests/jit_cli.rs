//! `ppsl build --emit clif` end to end, the report of `ppsl bench jit` (run as a library
//! call on a small G-buffer: the command itself times 1280×1024 pixels, too slow for a debug
//! test run), and the rows of `ppsl bench compile`.

mod common;
use common::{ppsl, root};

use ppsl_compiler::analysis::Accuracy;
use ppsl_compiler::arch::Machine;
use ppsl_compiler::back::pxpl::compile_machine;
use ppsl_compiler::ir::View;
use ppsl_compiler::ir::binding::Binding;
use ppsl_runtime::bench::{compile as bench_compile, jit as bench_jit};

#[test]
fn build_emits_the_clif_of_the_jit_function() {
    let (code, out, err) = ppsl(&["build", "shaders/phong.ppsl", "--emit", "clif"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.starts_with("; surface phong\n"), "{out}");
    for plane in ["N.x", "N.y", "N.z", "kd", "ks"] {
        assert!(
            out.contains(&format!(": {plane}\n")),
            "no plane {plane}:\n{out}"
        );
    }
    assert!(out.contains("; uniform words: 9"), "{out}");
    // The vector loop and the scalar tail are both there.
    assert!(out.contains("function "), "{out}");
    assert!(out.contains("f32x4") && out.contains("sqrt"), "{out}");
    assert!(out.contains("load.f32 "), "no scalar tail:\n{out}");

    // With the IR too, to one file each under a prefix.
    let dir = std::env::temp_dir().join(format!("ppsl-clif-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("toon");
    let (code, _, err) = ppsl(&[
        "build",
        "shaders/toon.ppsl",
        "--emit",
        "ir,clif",
        "-o",
        path.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let ir = std::fs::read_to_string(dir.join("toon.ir")).unwrap();
    let clif = std::fs::read_to_string(dir.join("toon.clif")).unwrap();
    assert!(ir.starts_with("surface toon"), "{ir}");
    assert!(clif.contains("; surface toon"), "{clif}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn emit_clif_of_a_file_with_errors_reports_them() {
    let (code, out, err) = ppsl(&[
        "build",
        "tests/errors/E0207-assign-to-let.ppsl",
        "--emit",
        "clif",
    ]);
    assert_eq!(code, 1);
    assert!(out.is_empty(), "{out}");
    assert!(err.contains("E0207"), "{err}");
}

#[test]
fn bench_jit_reports_the_fields_of_cli_md() {
    let library = root().join("shaders");
    let r = bench_jit::report(Some(&library), 1000, 2).unwrap();
    assert_eq!(r.shader, "phong");
    assert_eq!(r.pixels, 1000);
    assert!(r.jit_mpix_s > 0.0 && r.native_rust_mpix_s > 0.0 && r.interp_mpix_s > 0.0);
    assert!((r.ratio_jit_native - r.jit_mpix_s / r.native_rust_mpix_s).abs() < 1e-9);
    // The JIT and the hand-written Rust compute the same bits.
    assert_eq!(r.details.max_abs_difference, 0.0);
    // The source-built Phong and the hand-built fixture agree exactly.
    assert_eq!(r.details.fixture_difference, Some((0.0, 0.0)));
    // Every library surface was compiled and timed.
    let files = std::fs::read_dir(&library)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "ppsl")
        })
        .count();
    assert!(r.details.failures.is_empty(), "{:?}", r.details.failures);
    assert_eq!(r.library_compile_ms.len(), files);
    assert!(r.library_compile_ms.iter().all(|c| c.ms > 0.0));

    let json = serde_json::to_value(&r).unwrap();
    let keys: Vec<&str> = json
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .collect();
    let mut want = vec![
        "shader",
        "pixels",
        "jit_mpix_s",
        "native_rust_mpix_s",
        "interp_mpix_s",
        "ratio_jit_native",
        "compile_ms",
        "library_compile_ms",
    ];
    want.sort();
    let mut keys = keys;
    keys.sort();
    assert_eq!(keys, want);
    let entry = json["library_compile_ms"][0].as_object().unwrap();
    let mut entry_keys: Vec<&str> = entry.keys().map(String::as_str).collect();
    entry_keys.sort();
    assert_eq!(entry_keys, ["ms", "shader", "surface"]);
}

#[test]
fn bench_jit_without_a_library_times_the_built_in_phong() {
    let r = bench_jit::report(None, 100, 1).unwrap();
    assert_eq!(r.shader, "phong");
    assert!(r.library_compile_ms.is_empty());
    assert!(r.details.source.is_none());
}

#[test]
fn bench_compile_times_every_library_surface_and_names_refusals() {
    let library = root().join("shaders");
    let rows = bench_compile::rows(&library, &Machine::default(), 1).unwrap();
    assert!(rows.len() >= 9, "{rows:?}");
    // Phong's row carries the clocks of the program `ppsl build` makes at the defaults.
    let c = ppsl_compiler::compile_path(library.join("phong.ppsl"));
    let surface = &c.module.unwrap().surfaces[0];
    let mp = compile_machine(
        surface,
        &Binding::new(surface, &[]).unwrap(),
        &Machine::default(),
        &View::default(),
        Accuracy::default(),
    )
    .unwrap();
    let phong = rows.iter().find(|r| r.surface == "phong").unwrap();
    assert_eq!(phong.clocks, Some(mp.stats.clocks));
    assert_eq!(phong.search_evaluations, Some(mp.plan.search_evaluations));
    assert!(mp.plan.search_evaluations > 0);
    assert!(phong.machine_ms.is_some_and(|ms| ms > 0.0));
    // `textured` compiles at the default 64×64 test texture, like `ppsl build`.
    let textured = rows.iter().find(|r| r.surface == "textured").unwrap();
    assert_eq!(textured.refused, None);
    assert!(textured.machine_ms.is_some() && textured.clocks.is_some_and(|c| c > 0));
    assert!(rows.iter().all(|r| r.front_end_ms > 0.0));
}
