//! The ppsl compiler. The folders follow the pipeline: `syntax` (lexer, grammar, AST) →
//! `sema` (names, types, uniformity, inlining, unrolling) → `ir` (one typed SSA arena IR for
//! every consumer) → `analysis` (ranges, fixed-point formats) → `back` (pxpl microcode,
//! Cranelift JIT); `interp` is the f64 oracle; `arch` describes the modeled machine (as Cranelift's `isa`); `diag`
//! renders diagnostics. See `src/README.md` for the module map.

pub mod analysis;
pub mod arch;
pub mod back;
pub mod bench;
pub mod diag;
pub mod driver;
pub mod interp;
pub mod ir;
pub mod sema;
pub mod span;
pub mod syntax;

pub use driver::{
    Compilation, Compiler, FileLoader, FsLoader, MemoryLoader, compile_path, compile_source,
};
