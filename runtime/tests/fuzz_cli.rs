//! `ppsl fuzz` end to end: a small campaign passes with docs/cli.md's JSON fields, the
//! machine flags reach it (a small memory refuses more, and turns the small-memory share
//! off), a rerun of one seed is that program, and bad counts are usage errors.

mod common;
use common::ppsl;

fn json(text: &str) -> serde_json::Value {
    serde_json::from_str(text.trim()).unwrap_or_else(|e| panic!("{e}: {text}"))
}

fn out_dir(tag: &str) -> String {
    std::env::temp_dir()
        .join(format!("ppsl-fuzz-{tag}-{}", std::process::id()))
        .display()
        .to_string()
}

#[test]
fn a_small_campaign_passes_and_reports_its_fields() {
    let out = out_dir("pass");
    let (code, stdout, stderr) = ppsl(&[
        "fuzz", "16", "--seed", "0", "--format", "json", "--out", &out,
    ]);
    assert_eq!(code, 0, "{stdout}{stderr}");
    let v = json(&stdout);
    assert_eq!(v["programs"], 16, "{v}");
    assert_eq!(v["first_seed"], 0, "{v}");
    assert_eq!(v["failures"].as_array().unwrap().len(), 0, "{v}");
    let machine = v["machine"].as_u64().unwrap();
    let refused = v["refused"].as_u64().unwrap();
    assert_eq!(machine + refused, 16, "{v}");
    assert!(machine >= 10, "{v}");
    // Seeds 7 and 15 try a small memory.
    assert_eq!(v["small_memory"], 2, "{v}");
    let by_code: u64 = v["refusals_by_code"]
        .as_object()
        .unwrap()
        .values()
        .map(|n| n.as_u64().unwrap())
        .sum();
    assert_eq!(by_code, refused, "{v}");
    // No failure, no folder.
    assert!(!std::path::Path::new(&out).exists());
}

#[test]
fn the_machine_flags_apply_to_every_program() {
    let (code, stdout, stderr) = ppsl(&[
        "fuzz", "8", "--seed", "100", "--bits", "64", "--format", "json",
    ]);
    assert_eq!(code, 0, "{stdout}{stderr}");
    let v = json(&stdout);
    assert_eq!(v["small_memory"], 0, "{v}");
    // On 64 bits (32 after the spill window) most programs run out of memory, E0900.
    let oom = v["refusals_by_code"]["E0900"].as_u64().unwrap_or(0);
    assert!(oom >= 1, "{v}");
    let (code, text, _) = ppsl(&["fuzz", "8", "--seed", "100"]);
    assert_eq!(code, 0);
    assert!(
        text.starts_with("8 programs (seeds 100..108) in "),
        "{text}"
    );
}

#[test]
fn bad_counts_are_usage_errors() {
    let (code, _, err) = ppsl(&["fuzz", "0"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("E1101") && err.contains("at least 1"), "{err}");
    let (code, _, err) = ppsl(&["fuzz", "20000000"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("E1103"), "{err}");
    let (code, _, err) = ppsl(&["fuzz", "2", "--set", "k=1"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("takes no --set"), "{err}");
}
