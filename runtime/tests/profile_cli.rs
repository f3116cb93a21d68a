//! `ppsl profile` end to end: every source line of Phong with its clocks, floor and bits, the
//! per-line clocks and floors adding up to the pass's totals; a surface off the machine is an
//! error.

mod common;
use common::ppsl;

use std::path::PathBuf;

#[test]
fn phong_profile_lists_every_line_and_adds_up() {
    let (code, out, err) = ppsl(&["profile", "shaders/phong.ppsl"]);
    assert_eq!(code, 0, "{err}");
    let header = out.lines().next().unwrap();
    let total: u64 = header
        .split(", ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("{header}"));
    let source = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shaders/phong.ppsl"),
    )
    .unwrap();
    let rows: Vec<&str> = out.lines().filter(|l| l.contains(" | ")).skip(1).collect();
    assert!(rows.len() >= source.lines().count(), "{out}");
    let normalize = rows
        .iter()
        .find(|r| r.contains("normalize(N)"))
        .unwrap_or_else(|| panic!("{out}"));
    assert!(
        normalize
            .trim_start()
            .starts_with(|c: char| c.is_ascii_digit()),
        "{out}"
    );
    // Every row with a clock count (the setup row too, when there is one).
    let sum: u64 = rows
        .iter()
        .filter_map(|r| r.split_whitespace().next()?.parse::<u64>().ok())
        .sum();
    assert_eq!(sum, total, "{out}");
    // The floor column adds up to the header's floor, which is below the clocks.
    let floor: u64 = header
        .split(", floor ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("{header}"));
    let floors: u64 = rows
        .iter()
        .filter_map(|r| r.split_whitespace().nth(2)?.parse::<u64>().ok())
        .sum();
    assert_eq!(floors, floor, "{out}");
    assert!(0 < floor && floor < total, "{out}");
}

#[test]
fn a_surface_off_the_machine_is_an_error() {
    // A division whose divisor reaches 0 has no bounded range on the machine (E0800).
    let path = std::env::temp_dir().join(format!("ppsl-profile-off-{}.ppsl", std::process::id()));
    std::fs::write(
        &path,
        "surface s(varying a: float in [0.5, 1], varying b: float in [0, 1]) -> float {\n    return clamp(a / b * 0.25, 0.0, 1.0);\n}\n",
    )
    .unwrap();
    let (code, _, err) = ppsl(&["profile", path.to_str().unwrap()]);
    let _ = std::fs::remove_file(&path);
    assert_eq!(code, 1);
    assert!(err.contains("error[E0800]"), "{err}");
}

#[test]
fn textured_profiles_at_the_default_texture() {
    let (code, out, err) = ppsl(&["profile", "shaders/textured.ppsl"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.lines().any(|l| l.contains("sample(")), "{out}");
}
