//! Fuzz target: bytes → shader source → every oracle. The bytes are the root file's text;
//! one that checks goes through `ppsl validate`'s judge (the f64 interpreter, the JIT within
//! its bound, the machine's simulator against the exact evaluator) on its range corners and
//! two random pixels, as `ppsl fuzz` runs a generated program. Nothing may panic, no judge
//! may find a violation, and a machine refusal must be a coded diagnostic with a span.
//! Source that does not check is fine (the parse target covers the front end's spans).

#![no_main]

use libfuzzer_sys::fuzz_target;
use ppsl_runtime::fuzz::{Config, Outcome, run_files};

fuzz_target!(|bytes: &[u8]| {
    let Ok(text) = std::str::from_utf8(bytes) else {
        return;
    };
    let config = Config {
        random_pixels: 2,
        threads: 1,
        ..Config::default()
    };
    let outcome = run_files(&[("gen.ppsl", text.to_string())], 1, &config.machine, &config);
    if let Outcome::Failed { class, detail } = &outcome {
        panic!("{class}\n{detail}\n--- source:\n{text}");
    }
});
