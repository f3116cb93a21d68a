//! `ppsl asm` and `ppsl bench sim` end to end: the shipped examples compute what their
//! comments say, errors carry file:line:col, and exit codes follow docs/cli.md.

mod common;
use common::ppsl;

#[test]
fn examples_compute_what_they_say() {
    let (code, out, err) = ppsl(&[
        "asm",
        "examples/pxasm/add8.pxasm",
        "--dump",
        "z@5,3",
        "z@127,127",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("37 clocks") && out.contains("0.925 µs"),
        "{out}"
    );
    assert!(
        out.contains("z@5,3 = 12") && out.contains("z@127,127 = 126"),
        "{out}"
    ); // 127 + 255 mod 256
    let (code, out, _) = ppsl(&[
        "asm",
        "examples/pxasm/mul8.pxasm",
        "--dump",
        "p@7,4",
        "p@127,127",
        "16:16@3,0",
    ]);
    assert_eq!(code, 0);
    assert!(
        out.contains("p@7,4 = 49")
            && out.contains("p@127,127 = 16510")
            && out.contains("16:16@3,0 = 9"),
        "{out}"
    );
    let (code, out, _) = ppsl(&[
        "asm",
        "examples/pxasm/edge.pxasm",
        "--dump",
        "inside@10,50",
        "inside@40,50",
    ]);
    assert_eq!(code, 0);
    assert!(
        out.contains("inside@10,50 = 1") && out.contains("inside@40,50 = 0"),
        "{out}"
    );
}

#[test]
fn other_machines_from_flags_and_files() {
    let (code, out, _) = ppsl(&[
        "asm",
        "examples/pxasm/add8.pxasm",
        "--array",
        "16x4",
        "--dump",
        "z",
    ]);
    assert_eq!(code, 0);
    assert!(out.contains("16x4 array") && out.contains("z:"), "{out}");
    let dir = std::env::temp_dir().join(format!("ppsl-machine-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let good = dir.join("m.toml");
    std::fs::write(&good, "memory_bits = 256\nclock_mhz = 20.0\n").unwrap();
    let (code, out, _) = ppsl(&[
        "--machine",
        good.to_str().unwrap(),
        "asm",
        "examples/pxasm/add8.pxasm",
    ]);
    assert_eq!(code, 0);
    assert!(
        out.contains("1.850 µs at 20 MHz") && out.contains("256 bits"),
        "{out}"
    );
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "memory_bitz = 256\n").unwrap();
    let (code, _, err) = ppsl(&[
        "--machine",
        bad.to_str().unwrap(),
        "asm",
        "examples/pxasm/add8.pxasm",
    ]);
    assert_eq!(code, 1);
    assert!(err.contains("memory_bitz"), "{err}");
    let (code, _, err) = ppsl(&["asm", "examples/pxasm/add8.pxasm", "--array", "12"]);
    assert_eq!(code, 2);
    assert!(err.contains("--array"), "{err}");
    // 8 bits of memory: z (bits 16..24) is outside, a machine error placed on its line.
    let (code, _, err) = ppsl(&["asm", "examples/pxasm/add8.pxasm", "--bits", "8"]);
    assert_eq!(code, 1);
    assert!(
        err.contains("add8.pxasm:20:1")
            && err.contains("error[E1105]")
            && err.contains("outside memory"),
        "{err}"
    );
}

#[test]
fn errors_and_exit_codes() {
    let dir = std::env::temp_dir().join(format!("ppsl-asm-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("bad.pxasm");
    std::fs::write(&f, "; bad\n    add m1, m2\n    frob\n").unwrap();
    let (code, _, err) = ppsl(&["asm", f.to_str().unwrap()]);
    assert_eq!(code, 1);
    // Diagnostics like the compiler's: a code, the place, the line underlined.
    assert!(err.contains("error[E1105]: expected `,`"), "{err}");
    assert!(err.contains("bad.pxasm:2:15"), "{err}");
    assert!(
        err.contains("error[E1105]: unknown instruction `frob`") && err.contains("bad.pxasm:3:5"),
        "{err}"
    );
    let (code, _, _) = ppsl(&["asm", "no/such/file.pxasm"]);
    assert_eq!(code, 2);
    let (code, _, err) = ppsl(&["asm", "examples/pxasm/add8.pxasm", "--dump", "nope"]);
    assert_eq!(code, 2);
    assert!(err.contains("no field `nope`"), "{err}");
    let (code, _, _) = ppsl(&["asm", "examples/pxasm/add8.pxasm", "--dump", "z@128,0"]);
    assert_eq!(code, 2);
    let (code, _, _) = ppsl(&["asm", "examples/pxasm/add8.pxasm", "--dump", "200:16"]);
    assert_eq!(code, 2);
}

#[test]
fn bench_sim_json_fields() {
    // A small array and screen (2 regions) keep this quick in a debug build.
    let dir = std::env::temp_dir().join(format!("ppsl-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let small = dir.join("small.toml");
    std::fs::write(
        &small,
        "array_width = 64\narray_height = 8\nscreen_width = 128\nscreen_height = 8\n",
    )
    .unwrap();
    let (code, out, err) = ppsl(&[
        "--machine",
        small.to_str().unwrap(),
        "bench",
        "sim",
        "--format",
        "json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for k in [
        "instructions_per_s",
        "bitplane_limit_per_s",
        "ratio",
        "phong_frame_ms",
    ] {
        assert!(v[k].as_f64().is_some_and(|x| x > 0.0), "{k} in {out}");
    }
    // The compiled Phong pass is what is measured.
    assert_eq!(v["phong"], true, "{out}");
    assert!(
        v["program"].as_str().unwrap().contains("Phong pass"),
        "{out}"
    );
    assert_eq!(v["regions"], 2, "{out}");

    // On a machine too small for Phong, the stand-in mix, and the reason.
    let (code, out, err) = ppsl(&[
        "--machine",
        small.to_str().unwrap(),
        "--bits",
        "40",
        "bench",
        "sim",
        "--format",
        "json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["phong"], false, "{out}");
    let program = v["program"].as_str().unwrap();
    assert!(
        program.contains("stand-in") && program.contains("E09"),
        "{out}"
    );
    assert!(
        v["phong_frame_ms"].as_f64().is_some_and(|x| x > 0.0),
        "{out}"
    );
}

#[test]
fn bench_paper_reports_the_rows_of_cli_md() {
    let (code, out, err) = ppsl(&["bench", "paper", "--format", "json"]);
    assert_eq!(code, 0, "{err}");
    let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
    let rows = doc["rows"].as_array().unwrap();
    assert!(rows.len() >= 4);
    for row in rows {
        for field in [
            "stage",
            "paper_us",
            "ppsl_us",
            "ratio",
            "bits",
            "error_bound_lsb",
        ] {
            assert!(!row[field].is_null(), "{field} missing in {row}");
        }
        let (paper, ppsl) = (
            row["paper_us"].as_f64().unwrap(),
            row["ppsl_us"].as_f64().unwrap(),
        );
        assert!((row["ratio"].as_f64().unwrap() - ppsl / paper).abs() < 1e-9);
    }
    let phong = rows
        .iter()
        .find(|r| r["stage"].as_str().unwrap().starts_with("Phong"))
        .unwrap();
    assert_eq!(phong["paper_us"].as_f64(), Some(462.0));
    // Gardner's texture runs on the machine: a row, no longer a skipped stage.
    let gardner = rows
        .iter()
        .find(|r| r["stage"].as_str().unwrap().starts_with("Gardner texture"))
        .unwrap();
    assert_eq!(gardner["paper_us"].as_f64(), Some(500.0));
    let skipped = doc["skipped"].as_array().unwrap();
    assert!(
        skipped
            .iter()
            .all(|s| !s["stage"].as_str().unwrap().contains("Gardner"))
    );
}
