//! Fuzz target: arbitrary bytes into `syntax::parse`. It must not panic, hang or overflow
//! the stack, and every diagnostic's span must lie inside the input.

#![no_main]

use libfuzzer_sys::fuzz_target;
use ppsl_compiler::span::FileId;
use ppsl_compiler::syntax::parse;

fuzz_target!(|bytes: &[u8]| {
    let (ast, diagnostics) = parse(FileId(0), bytes);
    assert_eq!(ast.is_some(), diagnostics.is_empty());
    for d in &diagnostics {
        let spans = std::iter::once(d.span()).chain(d.secondary.iter().map(|l| l.span));
        for span in spans {
            assert!(span.start <= span.end && span.end as usize <= bytes.len());
        }
    }
});
