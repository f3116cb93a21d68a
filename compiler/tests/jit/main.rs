//! The Cranelift JIT against the f64 interpreter, in one suite: on hand-built and random IR
//! (every operation, every built-in at the edges of its domain, the buffer checks of the safe
//! API: [`ir`]) and on every shader of the library compiled from source, at its defaults and
//! at `--set` bindings, with the vector loop against its scalar tail ([`library`]). Each part
//! states its own tolerance against `f32_error_bound`.

#[path = "../common/mod.rs"]
mod common;
mod ir;
mod library;
