//! `ppsl bench sweep` end to end: a one-row sweep in JSON and text with its plot, the same
//! row as a shard, `--merge` of its file (and refusals with E1106), and the usage errors of
//! the axes and of the flags elsewhere (exit 2, E1101).

mod common;

use common::ppsl;

/// A temporary folder of this test process.
fn temp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("ppsl-sweep-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

const ONE_ROW: [&str; 14] = [
    "bench",
    "sweep",
    "--shaders",
    "toon",
    "--bits",
    "208",
    "--array",
    "128x128",
    "--renderers",
    "16",
    "--output-bits",
    "8",
    "--backing-store",
    "on",
];

#[test]
fn one_row_in_json_and_text_with_its_plot_and_its_merge() {
    let dir = temp("one");
    let plot = dir.join("plot.png");
    let plot_arg = plot.to_str().unwrap();
    let mut args = ONE_ROW.to_vec();
    args.extend(["--format", "json", "--plot", plot_arg]);
    let (code, out, err) = ppsl(&args);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["scene"], "shaders/scenes/teapot.toml");
    assert_eq!(v["rows_total"], 1);
    assert!(v["shard"].is_null());
    let row = &v["rows"][0];
    for (field, want) in [
        ("shader", serde_json::json!("toon")),
        ("memory_bits", serde_json::json!(208)),
        ("array", serde_json::json!("128x128")),
        ("renderers", serde_json::json!(16)),
        ("backing_store", serde_json::json!(true)),
        ("output_bits", serde_json::json!(8)),
        ("spill_blocks", serde_json::json!(0)),
        ("refused", serde_json::Value::Null),
        ("frame_refused", serde_json::Value::Null),
    ] {
        assert_eq!(row[field], want, "{field}: {row}");
    }
    assert!(row["clocks"].as_u64().unwrap() > 0, "{row}");
    assert!(row["frame_us"].as_f64().unwrap() > 0.0, "{row}");
    let png = std::fs::read(&plot).unwrap();
    assert!(
        png.len() > 1000 && png.starts_with(b"\x89PNG"),
        "{}",
        png.len()
    );

    // The only shard of one is the sweep.
    let mut args = ONE_ROW.to_vec();
    args.extend(["--format", "json", "--shard", "1/1"]);
    let (code, shard, err) = ppsl(&args);
    assert_eq!(code, 0, "{err}");
    let s: serde_json::Value = serde_json::from_str(&shard).unwrap();
    assert_eq!(s["shard"], serde_json::json!({"index": 1, "count": 1}));
    assert_eq!(s["rows"], v["rows"]);

    // Merged alone: the sweep again; merged twice: a row in both files.
    let file = dir.join("shard-1.json");
    std::fs::write(&file, &shard).unwrap();
    let f = file.to_str().unwrap();
    let (code, merged, err) = ppsl(&["bench", "sweep", "--merge", f, "--format", "json"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        serde_json::from_str::<serde_json::Value>(&merged).unwrap(),
        v
    );
    let (code, _, err) = ppsl(&["bench", "sweep", "--merge", f, f]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("E1106") && err.contains("in both"), "{err}");
    let junk = dir.join("junk.json");
    std::fs::write(&junk, "{\"rows\": 3}").unwrap();
    let (code, _, err) = ppsl(&["bench", "sweep", "--merge", f, junk.to_str().unwrap()]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("E1106") && err.contains("not a sweep"),
        "{err}"
    );
    let (code, _, err) = ppsl(&["bench", "sweep", "--merge", f, "--bits", "128"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("E1101") && err.contains("--bits"), "{err}");

    // Text: the table and the headline.
    let (code, text, err) = ppsl(&ONE_ROW);
    assert_eq!(code, 0, "{err}");
    assert!(text.contains("1 rows of 1"), "{text}");
    assert!(text.contains("smallest memory without spilling"), "{text}");
    assert!(text.contains("toon") && text.contains("208 bits"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_axes_and_flags_are_usage_errors() {
    for (args, says) in [
        (&["bench", "sweep", "--shard", "3/2"][..], "--shard"),
        (&["bench", "sweep", "--shaders", "nope"], "no `nope.ppsl`"),
        (&["bench", "sweep", "--bits", "64,64"], "given twice"),
        (&["bench", "sweep", "--array", "64"], "--array"),
        (&["bench", "sweep", "--backing-store", "maybe"], "maybe"),
        (
            &["bench", "paper", "--plot", "x.png"],
            "`--plot` is for `bench sweep` only",
        ),
        (&["bench", "paper", "--bits", "128,208"], "one value here"),
        (
            &[
                "build",
                "shaders/phong.ppsl",
                "--emit",
                "stats",
                "--output-bits",
                "8,10",
            ],
            "one value here",
        ),
    ] {
        let (code, out, err) = ppsl(args);
        assert_eq!(code, 2, "{args:?}: {out}{err}");
        assert!(err.contains(says), "{args:?}: {err}");
    }
}
