//! The command line as a client of the embedding API: what `ppsl build` prints is what
//! `api::ShaderFile` makes for the same file and `--set` values, and the API's errors carry
//! the diagnostics the command prints (same codes, same messages).

mod common;
use common::{ppsl, root};

use ppsl_compiler::analysis::Accuracy;
use ppsl_compiler::arch::Machine;
use ppsl_runtime::Error;
use ppsl_runtime::api::ShaderFile;

#[test]
fn build_stats_are_the_api_machine_programs() {
    let path = root().join("shaders/phong.ppsl");
    let (code, out, err) = ppsl(&[
        "build",
        "shaders/phong.ppsl",
        "--emit",
        "stats",
        "--set",
        "spec=32",
    ]);
    assert_eq!(code, 0, "{err}");
    let (file, _) = ShaderFile::from_path(&path, None).unwrap();
    let binding = file.bind_set(&["spec=32".to_string()]).unwrap();
    let textures = file.textures(&binding, &[]).unwrap();
    let mp = file
        .machine_program(
            &binding,
            &textures,
            &Machine::default(),
            Accuracy::default(),
        )
        .unwrap();
    assert_eq!(out, mp.stats.to_text());
    // A different binding makes a different program: the comparison above can fail.
    let other = file.bind_set(&["spec=2".to_string()]).unwrap();
    let mp2 = file
        .machine_program(&other, &textures, &Machine::default(), Accuracy::default())
        .unwrap();
    assert_ne!(mp2.stats.to_text(), out);
}

#[test]
fn api_errors_carry_the_diagnostics_the_cli_prints() {
    let dir = std::env::temp_dir().join(format!("ppsl-api-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let two = dir.join("two.ppsl");
    std::fs::write(
        &two,
        "surface a() -> float { return 0.0; }\nsurface b() -> float { return 1.0; }\n",
    )
    .unwrap();
    let (code, _, err) = ppsl(&[
        "build",
        two.to_str().unwrap(),
        "--emit",
        "ir",
        "--error-format",
        "json",
    ]);
    assert_eq!(code, 1, "{err}");
    let printed: Vec<serde_json::Value> = err
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let e = ShaderFile::from_path(&two, None).unwrap_err();
    let (diagnostics, _) = e.diagnostics().expect("diagnostics");
    let api: Vec<(String, String)> = diagnostics
        .iter()
        .map(|d| (d.code.as_str().to_string(), d.message.clone()))
        .collect();
    let cli: Vec<(String, String)> = printed
        .iter()
        .map(|v| {
            (
                v["code"].as_str().unwrap().to_string(),
                v["message"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    assert_eq!(api, cli);
    assert_eq!(
        api.last()
            .map(|(c, m)| (c.as_str(), m.ends_with("has 2 surfaces"))),
        Some(("E0208", true))
    );
    // An unreadable file is no diagnostic: the API says `Read`, the command exits 2.
    let missing = dir.join("missing.ppsl");
    assert!(matches!(
        ShaderFile::from_path(&missing, None),
        Err(Error::Read { .. })
    ));
    let (code, _, _) = ppsl(&["build", missing.to_str().unwrap(), "--emit", "ir"]);
    assert_eq!(code, 2);
    std::fs::remove_dir_all(&dir).unwrap();
}
