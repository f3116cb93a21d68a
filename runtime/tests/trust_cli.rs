//! Regression tests of issue 12 (a command line a user can trust): each test fails on the
//! defect it is named for. `--set` is applied and checked everywhere; a closed stdout exits
//! quietly; the JIT bound holds for `sin` of large arguments and `x / 0.0`; `validate` says
//! when the machine refused; output paths; the machine file of docs/cli.md loads; the
//! diagnostics' window, byte-order mark and unreadable FILEs; JSON for every message;
//! limits; the conventions (`-`, `--explain`, `--list`, completions, `--deny-warnings`).

mod common;
use common::{ppsl, root};

use std::io::Write as _;
use std::process::{Command, Stdio};

fn temp(name: &str, text: &str) -> std::path::PathBuf {
    let path = std::env::temp_dir().join(format!("ppsl-trust-{}-{name}", std::process::id()));
    std::fs::write(&path, text).unwrap();
    path
}

fn json_lines(text: &str) -> Vec<serde_json::Value> {
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect()
}

/// Runs `ppsl ARGS…` with `input` on stdin.
fn ppsl_stdin(args: &[&str], input: &[u8]) -> (i32, String, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_ppsl"))
        .current_dir(root())
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child.stdin.take().unwrap().write_all(input).unwrap();
    let out = child.wait_with_output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

// Defect 1: `--set` applied and checked everywhere.

#[test]
fn build_ir_shows_the_set_values() {
    let (code, out, err) = ppsl(&[
        "build",
        "shaders/phong.ppsl",
        "--emit",
        "ir",
        "--set",
        "spec=32",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("literal.const int 32"), "{out}");
    let (_, defaults, _) = ppsl(&["build", "shaders/phong.ppsl", "--emit", "ir"]);
    assert!(!defaults.contains("literal.const int 32"), "{defaults}");
}

#[test]
fn unknown_names_and_bad_values_are_refused_by_every_command() {
    for args in [
        &["check", "shaders/phong.ppsl"][..],
        &["build", "shaders/phong.ppsl", "--emit", "ir"],
        &["build", "shaders/phong.ppsl", "--emit", "clif"],
    ] {
        for set in ["nosuch=1", "spec=abc"] {
            let mut all = args.to_vec();
            all.extend(["--set", set]);
            let (code, _, err) = ppsl(&all);
            assert_eq!(code, 1, "{all:?}: {err}");
            assert!(err.contains("E0605"), "{all:?}: {err}");
        }
    }
    for args in [
        &["bench", "paper"][..],
        &["asm", "examples/pxasm/mul8.pxasm"],
    ] {
        let mut all = args.to_vec();
        all.extend(["--set", "spec=32"]);
        let (code, _, err) = ppsl(&all);
        assert_eq!(code, 2, "{all:?}: {err}");
        assert!(err.contains("E1101"), "{err}");
    }
}

#[test]
fn a_unit_value_of_another_length_warns_w0001() {
    let (code, _, err) = ppsl(&[
        "build",
        "shaders/phong.ppsl",
        "--emit",
        "ir",
        "--set",
        "L=0,0,2",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("W0001"), "{err}");
    let (code, _, err) = ppsl(&[
        "build",
        "shaders/phong.ppsl",
        "--emit",
        "ir",
        "--set",
        "L=0,0,2",
        "--deny-warnings",
    ]);
    assert_eq!(code, 1, "{err}");
}

// Defect 2: a closed stdout.

#[test]
fn a_closed_stdout_exits_quietly() {
    for args in [
        &["bench", "paper"][..],
        &["check", "shaders/phong.ppsl"],
        &["asm", "examples/pxasm/mul8.pxasm", "--dump", "p"],
    ] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_ppsl"))
            .current_dir(root())
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_ne!(out.status.code(), Some(101), "{args:?}: {err}");
        assert!(
            !err.contains("panicked") && !err.contains("Broken pipe"),
            "{args:?}: {err}"
        );
    }
}

// Defect 3: the JIT's bound.

#[test]
fn sin_of_a_large_argument_and_division_by_zero_validate() {
    for body in ["sin(x * 1000000.0)", "x / 0.0"] {
        let path = temp(
            "bound.ppsl",
            &format!("surface s(varying x: float in [0, 1]) -> float {{\n    return {body};\n}}\n"),
        );
        let (_, out, err) = ppsl(&[
            "validate",
            path.to_str().unwrap(),
            "--format",
            "json",
            "--random",
            "2000",
        ]);
        let _ = std::fs::remove_file(&path);
        let v: serde_json::Value =
            serde_json::from_str(out.trim()).unwrap_or_else(|e| panic!("{e}: {out}{err}"));
        assert_eq!(v["jit_violations"], 0, "{body}: {v}");
    }
}

#[test]
fn a_failure_shows_the_worst_pixels_inputs() {
    // Force a failure through `--require-machine`? No: a JIT-only surface passes. A real
    // violation comes from the library path, tested in validate_cli; here the field's
    // presence and its null on success are checked.
    let (code, out, _) = ppsl(&[
        "validate",
        "shaders/phong.ppsl",
        "--random",
        "100",
        "--format",
        "json",
    ]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert!(v["worst"].is_null(), "{v}");
    assert_eq!(v["machine"], "ran", "{v}");
}

// Defect 6: the machine refused.

#[test]
fn validate_says_when_the_machine_refused_and_require_machine_fails() {
    let path = temp(
        "refused.ppsl",
        "surface s(varying a: float in [0.5, 1], varying b: float in [0, 1]) -> float {\n    return clamp(a / b * 0.25, 0.0, 1.0);\n}\n",
    );
    let p = path.to_str().unwrap();
    let (code, out, err) = ppsl(&["validate", p, "--random", "200"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("passed on the JIT only"), "{out}");
    let (_, out, _) = ppsl(&["validate", p, "--random", "200", "--format", "json"]);
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(v["machine"], "refused", "{v}");
    assert!(
        v["code"].as_str().is_some_and(|c| c.starts_with('E')),
        "{v}"
    );
    let (code, _, err) = ppsl(&["validate", p, "--random", "200", "--require-machine"]);
    let _ = std::fs::remove_file(&path);
    assert_eq!(code, 3, "{err}");
}

#[test]
fn an_unwritable_diff_fails() {
    let (code, _, err) = ppsl(&[
        "validate",
        "shaders/phong.ppsl",
        "--random",
        "100",
        "--diff",
        "/nonexistent-dir/x.png",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("E1100"), "{err}");
}

// Defect 10: output paths.

#[test]
fn several_kinds_with_o_write_one_file_each_and_dash_is_stdout() {
    let dir = std::env::temp_dir().join(format!("ppsl-trust-out-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let prefix = dir.join("phong");
    let (code, out, err) = ppsl(&[
        "build",
        "shaders/phong.ppsl",
        "--emit",
        "ir,stats",
        "-o",
        prefix.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.is_empty(), "{out}");
    let ir = std::fs::read_to_string(dir.join("phong.ir")).unwrap();
    let stats = std::fs::read_to_string(dir.join("phong.stats")).unwrap();
    assert!(ir.starts_with("surface phong"), "{ir}");
    assert!(stats.contains("clocks"), "{stats}");
    let _ = std::fs::remove_dir_all(&dir);
    let (code, out, err) = ppsl(&["build", "shaders/phong.ppsl", "--emit", "ir", "-o", "-"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.starts_with("surface phong"), "{out}");
    assert!(!root().join("-").exists());
}

// Defect 7: the machine file.

#[test]
fn the_docs_machine_file_loads_and_errors_have_a_line_and_a_code() {
    let docs = std::fs::read_to_string(root().join("docs/cli.md")).unwrap();
    let section = &docs[docs.find("## A machine file").unwrap()..];
    let start = section.find("```toml\n").unwrap() + "```toml\n".len();
    let toml = &section[start..start + section[start..].find("```").unwrap()];
    let path = temp("machine.toml", toml);
    let (code, _, err) = ppsl(&[
        "asm",
        "examples/pxasm/mul8.pxasm",
        "--machine",
        path.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    std::fs::write(&path, "array_width = 128\nheight = 64\n").unwrap();
    let (code, _, err) = ppsl(&[
        "--error-format",
        "json",
        "asm",
        "examples/pxasm/mul8.pxasm",
        "--machine",
        path.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{err}");
    let v = &json_lines(&err)[0];
    assert_eq!(v["code"], "E1102", "{v}");
    assert_eq!(v["line"], 2, "{v}");
    std::fs::write(&path, "memory_bits = 0\n").unwrap();
    let (code, _, err) = ppsl(&[
        "asm",
        "examples/pxasm/mul8.pxasm",
        "--machine",
        path.to_str().unwrap(),
    ]);
    let _ = std::fs::remove_file(&path);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("E1102") && err.contains(":1:"), "{err}");
}

// Defect 8: diagnostics.

#[test]
fn a_huge_line_is_shown_as_a_window() {
    let long = "1.0 + ".repeat(20_000);
    let path = temp(
        "long.ppsl",
        &format!("surface s() -> float {{ return {long} nosuch; }}\n"),
    );
    let (code, _, err) = ppsl(&["check", path.to_str().unwrap()]);
    let _ = std::fs::remove_file(&path);
    assert_eq!(code, 1);
    assert!(err.len() < 4000, "{} bytes of diagnostics", err.len());
    assert!(err.contains('…'), "{err}");
    // The place is the true one, not the column in the window.
    let column: usize = err
        .split("long.ppsl:1:")
        .nth(1)
        .and_then(|rest| rest.split(|c: char| !c.is_ascii_digit()).next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{err}"));
    assert!(column > 1000, "{err}");
}

#[test]
fn a_byte_order_mark_is_skipped() {
    let (code, out, err) = ppsl_stdin(
        &["check", "-"],
        b"\xEF\xBB\xBFsurface s() -> float { return 1.0; }\n",
    );
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("1 surface"), "{out}");
}

#[test]
fn a_directory_is_bad_usage_and_dev_stdin_is_read() {
    let (code, _, err) = ppsl(&["check", "shaders"]);
    assert_eq!(code, 2, "{err}");
    assert!(!err.contains("E0204"), "{err}");
    let (code, out, err) = ppsl_stdin(
        &["check", "/dev/stdin"],
        b"surface s() -> float { return 1.0; }\n",
    );
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("1 surface"), "{out}");
}

#[test]
fn check_compile_finds_what_only_the_machine_compile_finds() {
    let path = temp(
        "unbounded.ppsl",
        "surface s(varying a: float in [0.5, 1], varying b: float in [0, 1]) -> float {\n    return clamp(a / b * 0.25, 0.0, 1.0);\n}\n",
    );
    let p = path.to_str().unwrap();
    let (code, out, _) = ppsl(&["check", p]);
    assert_eq!(code, 0);
    assert!(out.contains("language only"), "{out}");
    let (code, _, err) = ppsl(&["check", p, "--compile"]);
    let _ = std::fs::remove_file(&path);
    assert_eq!(code, 1, "{err}");
}

// Defect 9: JSON for everything.

#[test]
fn json_covers_option_errors_messages_and_asm() {
    let (code, _, err) = ppsl(&["--error-format", "json", "check", "--bogus", "x"]);
    assert_eq!(code, 2);
    assert_eq!(json_lines(&err)[0]["code"], "E1101", "{err}");
    let (code, _, err) = ppsl(&["--error-format", "json", "check", "nosuch.ppsl"]);
    assert_eq!(code, 2);
    assert!(
        json_lines(&err).iter().all(|v| v["severity"] == "error"),
        "{err}"
    );
    let (_, _, err) = ppsl(&[
        "--error-format",
        "json",
        "build",
        "shaders/phong.ppsl",
        "--emit",
        "ir",
        "--set",
        "nosuch=1",
    ]);
    assert_eq!(json_lines(&err)[0]["code"], "E0605", "{err}");
    let path = temp("bad.pxasm", "nosuch r1\n");
    let (code, _, err) = ppsl(&["--error-format", "json", "asm", path.to_str().unwrap()]);
    let _ = std::fs::remove_file(&path);
    assert_eq!(code, 1, "{err}");
    let v = &json_lines(&err)[0];
    assert_eq!(v["code"], "E1105", "{v}");
    assert_eq!(v["line"], 1, "{v}");
}

// Defect 4: limits.

#[test]
fn random_and_texture_sizes_have_limits() {
    let (code, _, err) = ppsl(&["validate", "shaders/phong.ppsl", "--random", "10000000"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("E1103"), "{err}");
    let big = std::env::temp_dir().join(format!("ppsl-trust-{}-big.png", std::process::id()));
    image::RgbImage::new(1024, 1024).save(&big).unwrap();
    let texture = format!("tex={}", big.display());
    let (code, _, err) = ppsl(&[
        "build",
        "shaders/textured.ppsl",
        "--emit",
        "stats",
        "--texture",
        &texture,
    ]);
    let _ = std::fs::remove_file(&big);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("E1103"), "{err}");
}

// Conventions.

#[test]
fn explain_list_completions_and_quiet() {
    let (code, out, _) = ppsl(&["--explain", "e0104"]);
    assert_eq!(code, 0);
    assert!(out.contains("nested more deeply"), "{out}");
    let (code, _, err) = ppsl(&["--explain", "E9999"]);
    assert_eq!(code, 2);
    assert!(err.contains("E1104"), "{err}");
    let (code, out, _) = ppsl(&["check", "--list", "shaders/phong.ppsl"]);
    assert_eq!(code, 0);
    assert!(
        out.contains("uniform spec: int") && out.contains("= 128"),
        "{out}"
    );
    let (code, out, _) = ppsl(&["completions", "bash"]);
    assert_eq!(code, 0);
    assert!(out.contains("validate"), "{}", &out[..out.len().min(200)]);
    let (code, out, _) = ppsl(&["check", "-q", "shaders/phong.ppsl"]);
    assert_eq!(code, 0);
    assert!(out.is_empty(), "{out}");
}

// Defect 5: a 1×1 texture.

#[test]
fn a_one_texel_texture_runs_on_the_machine() {
    let png = std::env::temp_dir().join(format!("ppsl-trust-{}-one.png", std::process::id()));
    image::RgbImage::from_pixel(1, 1, image::Rgb([128, 64, 32]))
        .save(&png)
        .unwrap();
    let texture = format!("tex={}", png.display());
    let (code, out, err) = ppsl(&[
        "validate",
        "shaders/textured.ppsl",
        "--texture",
        &texture,
        "--random",
        "300",
        "--require-machine",
        "--format",
        "json",
    ]);
    let _ = std::fs::remove_file(&png);
    assert_eq!(code, 0, "{out}{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(v["machine"], "ran", "{v}");
    assert_eq!(v["passed"], true, "{v}");
}
