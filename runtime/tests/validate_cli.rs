//! `ppsl validate` end to end (exit codes, docs/cli.md's JSON fields, the difference image, the
//! machine-skipped path) and the library's violation path: corrupting one stored code must
//! show as a mismatch and a violation, and fail the report with exit status 3.

mod common;
use common::{ppsl, root};

use ppsl_compiler::analysis::Accuracy;
use ppsl_compiler::arch::Machine;
use ppsl_compiler::back::pxpl::compile_machine;
use ppsl_compiler::ir::View;
use ppsl_compiler::ir::binding::Binding;
use ppsl_runtime::validate::{Options, Report, judge_machine, machine_codes, samples, validate};

fn json(text: &str) -> serde_json::Value {
    serde_json::from_str(text.trim()).unwrap_or_else(|e| panic!("{e}: {text}"))
}

#[test]
fn phong_passes_with_every_field_and_writes_the_difference_image() {
    let diff = std::env::temp_dir().join(format!("ppsl-validate-{}.png", std::process::id()));
    let (code, out, err) = ppsl(&[
        "validate",
        "shaders/phong.ppsl",
        "--format",
        "json",
        "--diff",
        diff.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{out}{err}");
    let v = json(&out);
    assert_eq!(v["passed"], true, "{v}");
    assert_eq!(v["exact_mismatches"], 0, "{v}");
    // One region of random pixels plus the range corners.
    let pixels = v["pixels"].as_u64().unwrap();
    assert!(pixels > 16_384, "{v}");
    let jit = v["jit_max_abs_error"].as_f64().unwrap();
    assert!(jit > 0.0 && jit < 1e-3, "{v}");
    let outputs = v["outputs"].as_array().unwrap();
    assert_eq!(outputs.len(), 1, "{v}");
    let o = &outputs[0];
    assert_eq!(o["name"], "intensity");
    let (max, bound) = (
        o["max_error_lsb"].as_f64().unwrap(),
        o["bound_lsb"].as_f64().unwrap(),
    );
    assert!(max > 0.0 && max <= bound && bound <= 1.0, "{v}");
    assert_eq!(o["violations"], 0);
    for field in ["marginal", "out_of_domain"] {
        assert!(o[field].is_u64(), "{field}: {v}");
    }
    assert!(o["psnr_db"].as_f64().unwrap() > 40.0, "{v}");
    let img = image::open(&diff).expect("the difference image").to_rgb8();
    let _ = std::fs::remove_file(&diff);
    // The contact sheet: a sphere of `N` over one 128 × 128 region, drawn at ×2 — the
    // machine's image, the JIT's and the error map side by side from (16, 58), each 256
    // wide with 16 between (phong's panel titles are narrower than its panels).
    use ppsl_runtime::validate::diff::EMPTY;
    let at = |x: u32, y: u32| img.get_pixel(x, y).0;
    let (machine, jit, errors) = (16, 16 + 272, 16 + 2 * 272);
    assert!(img.width() >= errors + 256 && img.height() > 58 + 256);
    for panel in [machine, jit, errors] {
        assert_eq!(
            at(panel, 58),
            EMPTY.0,
            "off the sphere, the corner is empty"
        );
    }
    // The sphere's middle faces the light: bright on both targets, equal as gray.
    let centre = at(machine + 128, 58 + 128);
    assert!(centre[0] > 200 && centre[0] == centre[1], "{centre:?}");
    assert_eq!(at(jit + 128, 58 + 128), centre);
    // Errors are within the bound: no magenta in the map.
    let magenta = (errors..errors + 256).any(|x| (58..58 + 256).any(|y| at(x, y) == [255, 0, 255]));
    assert!(!magenta);
}

#[test]
fn text_output_is_a_readable_table() {
    let (code, out, err) = ppsl(&["validate", "shaders/phong.ppsl", "--random", "300"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("intensity"), "{out}");
    assert!(out.contains("0 mismatching pixels"), "{out}");
    assert!(out.trim_end().ends_with("passed"), "{out}");
}

#[test]
fn a_surface_off_the_machine_validates_on_the_jit_and_says_why() {
    // A division whose divisor reaches 0 has no bounded range on the machine (E0800).
    let path = std::env::temp_dir().join(format!("ppsl-validate-off-{}.ppsl", std::process::id()));
    std::fs::write(
        &path,
        "surface s(varying a: float in [0.5, 1], varying b: float in [0, 1]) -> float {\n    return clamp(a / b * 0.25, 0.0, 1.0);\n}\n",
    )
    .unwrap();
    let (code, out, err) = ppsl(&[
        "validate",
        path.to_str().unwrap(),
        "--random",
        "500",
        "--format",
        "json",
    ]);
    let _ = std::fs::remove_file(&path);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("skipped") && err.contains("error[E0"), "{err}");
    let v = json(&out);
    assert_eq!(v["passed"], true);
    assert!(
        v["machine_skipped"].as_str().unwrap().starts_with("E0"),
        "{v}"
    );
    assert_eq!(v["outputs"].as_array().unwrap().len(), 0);
}

#[test]
fn missing_scenes_and_bad_settings_are_refused() {
    // A scene is validated as a frame (tests/tests/machine_frames.rs, render_cli.rs); one
    // that does not exist is bad usage.
    let (code, _, err) = ppsl(&["validate", "scenes/none.toml"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("none.toml"), "{err}");
    let (code, _, err) = ppsl(&["validate", "shaders/phong.ppsl", "--set", "nosuch=1"]);
    assert_eq!(code, 1, "{err}");
}

#[test]
fn a_corrupted_code_is_a_mismatch_and_a_violation() {
    let c = ppsl_compiler::compile_path(root().join("shaders/phong.ppsl"));
    let surface = &c.module.as_ref().unwrap().surfaces[0];
    let binding = Binding::new(surface, &[]).unwrap();
    let machine = Machine::default();
    let view = View::default();
    let mp = compile_machine(surface, &binding, &machine, &view, Accuracy::default()).unwrap();
    let options = Options {
        random: 400,
        seed: 9,
        ..Default::default()
    };
    let honest = validate(
        surface,
        &binding,
        &Default::default(),
        &machine,
        Accuracy::default(),
        options,
    );
    assert!(honest.passed, "{}", honest.to_text());

    let inputs = samples(surface, view, &machine, options);
    let (pixels, mut codes, _) = machine_codes(&mp, &machine, &inputs, view).unwrap();
    let mut report: Report = honest.clone();
    judge_machine(&mp, &pixels, &codes, &mut report);
    assert!(report.passed);
    // A judged pixel (not out of domain), its code moved by 3 LSB: over the ≤ 1 LSB bound.
    let p = (0..pixels.len())
        .rev()
        .find(|&p| !report.verdicts[p].out_of_domain)
        .unwrap();
    codes[0][p] = if codes[0][p] >= 128 {
        codes[0][p] - 3
    } else {
        codes[0][p] + 3
    };
    judge_machine(&mp, &pixels, &codes, &mut report);
    assert_eq!(report.exact_mismatches, 1, "{}", report.to_text());
    assert_eq!(report.outputs[0].violations, 1, "{}", report.to_text());
    assert!(!report.passed);
    assert_eq!(report.exit_code(), 3);
    assert!(report.to_text().contains("FAILED"));
}

/// `--texture NAME=FILE.png`: a PNG of the user's runs through every oracle (the machine bit
/// for bit, within its bound); a non-power-of-two size, an unreadable file and a name that
/// is not a texture are E0606 at the parameter, exit 1.
#[test]
fn textured_validates_with_a_png_and_refuses_bad_textures() {
    let dir = std::env::temp_dir();
    let write = |name: &str, w: u32, h: u32| {
        let path = dir.join(format!("ppsl-tex-{}-{name}.png", std::process::id()));
        let img = image::RgbImage::from_fn(w, h, |x, y| {
            image::Rgb([(x * 16) as u8, (y * 16) as u8, ((x ^ y) * 40) as u8])
        });
        img.save(&path).unwrap();
        path
    };
    let good = write("good", 16, 8);
    let arg = format!("tex={}", good.display());
    let (code, out, err) = ppsl(&[
        "validate",
        "shaders/textured.ppsl",
        "--random",
        "200",
        "--texture",
        &arg,
        "--format",
        "json",
    ]);
    assert_eq!(code, 0, "{out}{err}");
    let v = json(&out);
    assert_eq!(v["passed"], true, "{v}");
    assert_eq!(v["exact_mismatches"], 0, "{v}");
    assert!(v["clocks"].as_u64().unwrap() > 0, "{v}");
    let odd = write("odd", 12, 8);
    for (arg, what) in [
        (format!("tex={}", odd.display()), "powers of two"),
        ("tex=/nonexistent/t.png".to_string(), "cannot read"),
        (format!("amb={}", good.display()), "not a texture"),
    ] {
        let (code, _, err) = ppsl(&[
            "build",
            "shaders/textured.ppsl",
            "--emit",
            "stats",
            "--texture",
            &arg,
        ]);
        assert_eq!(code, 1, "{err}");
        assert!(err.contains("E0606") && err.contains(what), "{err}");
    }
    let _ = std::fs::remove_file(good);
    let _ = std::fs::remove_file(odd);
}
