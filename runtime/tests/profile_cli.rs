//! `ppsl profile` end to end: every source line of Phong with its clocks and bits, the
//! per-line clocks adding up to the pass's total; a surface off the machine is an error.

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
}

#[test]
fn a_surface_off_the_machine_is_an_error() {
    let (code, _, err) = ppsl(&["profile", "shaders/textured.ppsl"]);
    assert_eq!(code, 1);
    assert!(err.contains("error[E0"), "{err}");
}
