//! `ppsl check` and `ppsl build --emit ir` end to end: the summary line, diagnostics on
//! stderr (human and JSON), and the exit codes of docs/cli.md (1 for errors in the input, 2 for a
//! file on the command line that cannot be read).

mod common;
use common::ppsl;

#[test]
fn check_summarizes_and_sets_the_exit_code() {
    let (code, out, err) = ppsl(&[
        "check",
        "shaders/phong.ppsl",
        "tests/errors/W0003-unused-local.ppsl",
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        out.trim(),
        "checked 2 files: 2 surfaces, 0 errors, 1 warning (the language only; --compile also compiles for the machine)"
    );
    assert!(err.contains("warning[W0003]"), "{err}");

    let (code, out, err) = ppsl(&["check", "tests/errors/E0207-assign-to-let.ppsl"]);
    assert_eq!(code, 1);
    assert!(out.contains("1 error"), "{out}");
    assert!(err.contains("E0207-assign-to-let.ppsl:5:9"), "{err}");

    let (code, out, err) = ppsl(&["check", "shaders/phong.ppsl", "no/such/file.ppsl"]);
    assert_eq!(code, 2);
    assert!(err.contains("no/such/file.ppsl"), "{err}");
    assert_eq!(
        out.trim(),
        "checked 1 file (1 file could not be read): 1 surface, 0 errors, 0 warnings (the language only; --compile also compiles for the machine)"
    );
}

#[test]
fn check_writes_one_json_object_per_diagnostic() {
    let (code, _, err) = ppsl(&[
        "check",
        "--error-format",
        "json",
        "tests/errors/E0303-constructor-size.ppsl",
    ]);
    assert_eq!(code, 1);
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "{err}");
    assert!(
        lines[0].contains("\"code\":\"E0303\"") && lines[0].contains("\"line\":3"),
        "{err}"
    );
}

#[test]
fn build_emits_the_ir_of_the_chosen_surface() {
    let (code, out, err) = ppsl(&["build", "shaders/phong.ppsl", "--emit", "ir"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.starts_with("surface phong -> float"), "{out}");
    assert!(out.contains("pow."), "{out}");
    let (code, _, err) = ppsl(&[
        "build",
        "shaders/phong.ppsl",
        "--surface",
        "nope",
        "--emit",
        "ir",
    ]);
    assert_eq!(code, 1);
    assert!(err.contains("E0208"), "{err}");
}

#[test]
fn build_emits_stats_gbuffer_and_microcode_of_the_machine_program() {
    let (code, out, err) = ppsl(&[
        "build",
        "shaders/phong.ppsl",
        "--emit",
        "stats",
        "--format",
        "json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).expect("one JSON document");
    assert_eq!(v["surface"], "phong");
    assert_eq!(v["memory_bits"], 208);
    assert!(v["peak_bits"].as_u64().unwrap() <= 208, "{v}");
    assert!(v["gbuffer_bits"].as_u64().unwrap() <= 100, "{v}");
    assert!(v["clocks"].as_u64().unwrap() <= 18_480, "{v}");
    assert_eq!(v["spill_blocks"], 0);
    assert!(
        v["outputs"][0]["error_bound_lsb"].as_f64().unwrap() <= 1.0,
        "{v}"
    );
    assert!(err.contains("warning[W0800]"), "{err}");

    // --set and the machine flags apply: another binding, and too little memory.
    let (code, other, err) = ppsl(&[
        "build",
        "shaders/phong.ppsl",
        "--emit",
        "stats",
        "--format",
        "json",
        "--set",
        "spec=32",
        "--set",
        "L=0,0.6,0.8",
    ]);
    assert_eq!(code, 0, "{err}");
    assert_ne!(other, out);
    let (code, _, err) = ppsl(&[
        "build",
        "shaders/phong.ppsl",
        "--emit",
        "stats",
        "--bits",
        "64",
    ]);
    assert_eq!(code, 1);
    assert!(err.contains("error[E0900]"), "{err}");
    let (code, _, err) = ppsl(&[
        "build",
        "shaders/phong.ppsl",
        "--emit",
        "stats",
        "--set",
        "spec=1.5",
    ]);
    assert_eq!(code, 1, "{err}");

    let (code, out, err) = ppsl(&["build", "shaders/phong.ppsl", "--emit", "gbuffer,microcode"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("N.x"), "{out}");
    assert!(
        out.contains("; shaders/phong.ppsl:12: let n = normalize(N);"),
        "{out}"
    );
}

#[test]
fn build_draws_the_memory_map_as_a_png() {
    let path = std::env::temp_dir().join(format!("ppsl-memmap-{}.png", std::process::id()));
    let out = path.to_str().unwrap();
    let (code, _, err) = ppsl(&["build", "shaders/phong.ppsl", "--emit", "memmap", "-o", out]);
    assert_eq!(code, 0, "{err}");
    let img = image::open(&path).unwrap().to_rgb8();
    // 208 memory bits, three rows each, with the axes, strips and key around them; clocks
    // across.
    let layout = ppsl_runtime::memmap::Layout::new(208, 1);
    assert_eq!(layout.plot.h, 208 * 3);
    assert_eq!(img.height(), layout.height);
    assert!(img.width() > 600);
    let colors: std::collections::HashSet<_> = img.pixels().map(|p| p.0).collect();
    assert!(colors.len() > 10, "one color per value: {}", colors.len());
    std::fs::remove_file(&path).unwrap();
    // A PNG needs a file of its own.
    let (code, _, err) = ppsl(&["build", "shaders/phong.ppsl", "--emit", "memmap"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("-o FILE.png"), "{err}");
    let (code, _, _) = ppsl(&[
        "build",
        "shaders/phong.ppsl",
        "--emit",
        "memmap,stats",
        "-o",
        out,
    ]);
    assert_eq!(code, 2);
}
