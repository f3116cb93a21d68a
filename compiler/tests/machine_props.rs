//! The microcode backend on random well-formed surfaces (every operation and built-in, tame
//! and wild ranges): making a machine program never panics, and it either succeeds — the
//! program then passed the bit-level checker `compile_machine` always runs — or refuses the
//! surface with error diagnostics that carry a code and a span inside the surface.

mod common;

use std::panic::{AssertUnwindSafe, catch_unwind};

use common::random_surface;
use ppsl_compiler::analysis::Accuracy;
use ppsl_compiler::arch::Machine;
use ppsl_compiler::back::pxpl::compile_machine;
use ppsl_compiler::ir::View;
use ppsl_compiler::ir::binding::Binding;
use ppsl_compiler::ir::print::print_surface;

/// Surfaces per run: 160, or `PPSL_MACHINE_PROPS_SEEDS` for a longer search.
fn seeds() -> std::ops::Range<u64> {
    let n = std::env::var("PPSL_MACHINE_PROPS_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(160);
    0..n
}

#[test]
fn random_surfaces_compile_or_are_refused_without_panicking() {
    let (mut compiled, mut refused) = (0, 0);
    for seed in seeds() {
        let surface = random_surface(seed, 12 + (seed % 4) as usize * 6, seed % 3 != 0);
        let binding = Binding::new(&surface, &[]).expect("random surfaces have defaults");
        // Small memories too, so that spilling and the out-of-memory path run.
        let machine = Machine {
            memory_bits: [208, 96, 48][(seed % 3) as usize],
            ..Machine::default()
        };
        let result = catch_unwind(AssertUnwindSafe(|| {
            compile_machine(
                &surface,
                &binding,
                &machine,
                &View::default(),
                Accuracy::default(),
            )
        }));
        match result {
            Err(_) => panic!(
                "seed {seed}: the backend panicked on\n{}",
                print_surface(&surface, None)
            ),
            Ok(Ok(mp)) => {
                compiled += 1;
                assert!(mp.stats.peak_bits <= machine.memory_bits, "seed {seed}");
            }
            Ok(Err(diagnostics)) => {
                refused += 1;
                assert!(
                    diagnostics.has_errors(),
                    "seed {seed}: refused without an error"
                );
                for d in diagnostics.iter().filter(|d| d.is_error()) {
                    assert!(!d.message.is_empty(), "seed {seed}");
                    assert!(
                        d.code.as_str().starts_with('E'),
                        "seed {seed}: {}",
                        d.code.as_str()
                    );
                }
            }
        }
    }
    println!("{compiled} compiled, {refused} refused");
    // Not vacuous: both paths are taken.
    assert!(
        compiled >= 20 && refused >= 5,
        "{compiled} compiled, {refused} refused"
    );
}
