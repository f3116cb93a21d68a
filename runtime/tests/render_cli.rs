//! `ppsl render` end to end: a shipped scene to a PNG with `--stats`, the default (machine)
//! backend, the machine from the reference geometry with `--compare jit` and `validate SCENE`,
//! `--set` on a scene, `--emit memmap` (a frame's memory contract), and an unreadable scene path.

mod common;
use common::{ppsl, root};

fn out_dir() -> std::path::PathBuf {
    let dir = root().join("target").join("render-cli-test");
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn renders_a_shipped_scene_with_stats() {
    let png = out_dir().join("teapot.png");
    let stats = out_dir().join("teapot.json");
    let (code, _, err) = ppsl(&[
        "render",
        "shaders/scenes/teapot.toml",
        "-o",
        png.to_str().unwrap(),
        "--backend",
        "jit",
        "--stats",
        stats.to_str().unwrap(),
        "--threads",
        "2",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(err.is_empty(), "no progress bar off a terminal: {err}");
    let image = image::open(&png).unwrap().to_rgb8();
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    assert_eq!(doc["width"], image.width());
    assert_eq!(doc["height"], image.height());
    assert_eq!(doc["backend"], "jit");
    assert_eq!(doc["threads"], 2);
    for null in ["frame_us", "fps", "raster_us", "shade_us"] {
        assert!(doc[null].is_null(), "{null}: {doc}");
    }
    let regions = doc["regions"].as_u64().unwrap();
    let (w, h) = (u64::from(image.width()), u64::from(image.height()));
    assert_eq!(regions, w.div_ceil(128) * h.div_ceil(128));
    assert!(doc["triangles"].as_u64().unwrap() > 1000);
    let passes = doc["passes"].as_array().unwrap();
    assert_eq!(passes.len(), 1);
    assert_eq!(passes[0]["surface"], "phong");
    assert!(passes[0]["clocks"].is_null());
    assert!(passes[0]["regions"].as_u64().unwrap() <= regions);
    for stage in ["load", "geometry", "shading", "write"] {
        assert!(doc["wall_ms"][stage].as_f64().unwrap() > 0.0, "{stage}");
    }
    // The teapot is lit: some pixel is brighter than the background.
    let covered = doc["covered_pixels"].as_u64().unwrap();
    assert!(covered > 1000);
    assert!(image.pixels().any(|p| p.0[0] > 200));
}

/// The default backend is the machine, whose default geometry source is the geometry pass in
/// microcode: until that lands (`machine::raster::geometry_program`) a plain `render` is error
/// E1206 naming `--geometry reference`; after, it renders and prints the modeled frame time.
#[test]
fn the_default_backend_is_the_machine() {
    let png = out_dir().join("default.png");
    let _ = std::fs::remove_file(&png);
    let (code, out, err) = ppsl(&[
        "render",
        "shaders/scenes/teapot.toml",
        "-o",
        png.to_str().unwrap(),
        "--error-format",
        "json",
    ]);
    if code == 0 {
        assert!(out.contains("µs modeled"), "{out}");
        assert!(png.exists());
    } else {
        assert_eq!(code, 1, "{err}");
        let d: serde_json::Value = serde_json::from_str(err.lines().next().unwrap()).unwrap();
        assert_eq!(d["code"], "E1206");
        assert!(err.contains("--geometry reference"), "{err}");
        assert!(!png.exists());
    }
}

#[test]
fn the_machine_renders_from_the_reference_geometry_with_its_modeled_time() {
    let png = out_dir().join("machine.png");
    let stats = out_dir().join("machine.json");
    let (code, out, err) = ppsl(&[
        "render",
        "shaders/scenes/teapot.toml",
        "-o",
        png.to_str().unwrap(),
        "--geometry",
        "reference",
        "--compare",
        "jit",
        "--stats",
        stats.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("µs modeled"), "{out}");
    assert!(out.contains("against the JIT frame: PSNR"), "{out}");
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    assert_eq!(doc["backend"], "machine");
    assert_eq!(doc["geometry"], "reference");
    assert!(
        doc["raster_us"].is_null(),
        "not modeled from the reference: {doc}"
    );
    for field in ["frame_us", "fps", "shade_us", "transfer_us"] {
        assert!(doc[field].as_f64().unwrap() > 0.0, "{field}: {doc}");
    }
    assert_eq!(
        doc["reserved_bits"], 26,
        "a 25-bit z-buffer and a 1-bit material id"
    );
    let passes = doc["passes"].as_array().unwrap();
    assert!(!passes.is_empty());
    assert!(passes.iter().all(|p| p["clocks"].as_u64().unwrap() > 0));
    // validate SCENE: the same frame passes its checks.
    let (code, out, err) = ppsl(&[
        "validate",
        "shaders/scenes/teapot.toml",
        "--geometry",
        "reference",
        "--format",
        "json",
    ]);
    assert_eq!(code, 0, "{out}{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["passed"], true);
    assert_eq!(v["coverage_differs"], 0);
}

#[test]
fn set_on_a_scene_changes_the_picture_and_unknown_names_are_errors() {
    let render = |name: &str, set: &[&str]| {
        let png = out_dir().join(name);
        let mut args = vec![
            "render",
            "shaders/scenes/teapot.toml",
            "-o",
            png.to_str().unwrap(),
            "--backend",
            "jit",
        ];
        for s in set {
            args.extend(["--set", s]);
        }
        let (code, _, err) = ppsl(&args);
        (code, err, png)
    };
    let (code, err, plain) = render("plain.png", &[]);
    assert_eq!(code, 0, "{err}");
    let (code, err, dim) = render("dim.png", &["light=0.2"]);
    assert_eq!(code, 0, "{err}");
    let sum = |p: &std::path::Path| -> u64 {
        image::open(p)
            .unwrap()
            .to_rgb8()
            .pixels()
            .map(|p| u64::from(p.0[0]))
            .sum()
    };
    assert!(sum(&dim) < sum(&plain));
    let (code, err, _) = render("bad.png", &["no_such_parameter=1"]);
    assert_eq!(code, 1);
    assert!(err.contains("E1025"), "{err}");
}

#[test]
fn a_missing_scene_file_is_bad_usage() {
    let (code, _, err) = ppsl(&["render", "nope.toml", "-o", "nope.png", "--backend", "jit"]);
    assert_eq!(code, 2);
    assert!(err.contains("nope.toml"), "{err}");
}

/// `ppsl build --reserve R` makes the program a machine frame runs for that binding: the
/// same instructions as the frame's compile (the machine less R, the default view), and
/// stats that say so; a reserve leaving no memory is E1203.
#[test]
fn build_reserve_makes_the_frames_program() {
    let (code, out, err) = ppsl(&[
        "build",
        "shaders/phong.ppsl",
        "--emit",
        "microcode",
        "--reserve",
        "25",
    ]);
    assert_eq!(code, 0, "{err}");
    let (file, _) =
        ppsl_runtime::api::ShaderFile::from_path(&root().join("shaders/phong.ppsl"), None).unwrap();
    let binding = file.bind(&[]).unwrap();
    let textures = file.textures(&binding, &[]).unwrap();
    let machine = ppsl_compiler::arch::Machine::default();
    let reduced = ppsl_compiler::back::pxpl::reserved_machine(&machine, 25).unwrap();
    let framed = ppsl_compiler::back::pxpl::compile_machine_textured(
        file.surface(),
        &binding,
        &textures,
        &reduced,
        &ppsl_compiler::ir::View::default(),
        ppsl_compiler::analysis::Accuracy::default(),
    )
    .unwrap();
    // The instructions, comments and source lines aside.
    let code_lines = |text: &str| -> Vec<String> {
        text.lines()
            .map(|l| l.split(';').next().unwrap_or("").trim().to_string())
            .filter(|l| !l.is_empty())
            .collect()
    };
    assert!(code_lines(&out).len() > 1000, "{out}");
    assert_eq!(code_lines(&out), code_lines(&framed.listing(None)));
    let (code, out, err) = ppsl(&[
        "build",
        "shaders/phong.ppsl",
        "--emit",
        "stats",
        "--format",
        "json",
        "--reserve",
        "25",
    ]);
    assert_eq!(code, 0, "{err}");
    let stats: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(stats["memory_bits"], 183);
    assert_eq!(stats["clocks"], framed.stats.clocks);
    let (code, _, err) = ppsl(&[
        "--error-format",
        "json",
        "build",
        "shaders/phong.ppsl",
        "--emit",
        "stats",
        "--reserve",
        "208",
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("E1203"), "{err}");
}

/// `render --emit memmap`: the frame's memory contract, its picture to `-o` and its text to
/// stdout (the reserve at the top, every pass named), no frame rendered.
#[test]
fn emits_a_frames_memory_map() {
    let png = out_dir().join("library_memmap.png");
    let (code, out, err) = ppsl(&[
        "render",
        "shaders/scenes/library.toml",
        "--emit",
        "memmap",
        "-o",
        png.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("reserve  m180"), "{out}");
    for surface in ["brushed", "gardner", "checker", "spot"] {
        assert!(out.contains(&format!("`{surface}`")), "{out}");
    }
    let image = image::open(&png).unwrap().to_rgb8();
    assert!(image.width() > 600 && image.height() > 600);
}
