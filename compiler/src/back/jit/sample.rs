//! The one call out of generated code: texture lookups. Generated code calls
//! [`ppsl_jit_sample`] once per lane with the texture source that [`super::JitFunction::run`]
//! was given, so the JIT samples with exactly the interpreter's filtering (in f64, rounded to
//! f32).

use std::ffi::c_void;

use crate::interp::TextureSource;
use crate::ir::binding::TextureId;

/// The symbol name generated code imports.
pub(super) const SYMBOL: &str = "ppsl_jit_sample";

/// Looks up `id` at `(u, v)` with footprint `(fu, fv)` and writes red, green and blue to
/// `out[0]`, `out[stride]`, `out[2 · stride]`.
///
/// # Safety
/// `source` must point to a live `&dyn TextureSource` and `out` to at least
/// `2 · stride + 1` writable f32s. Generated code passes the pointer that
/// [`super::JitFunction::run`] made from a reference for the duration of the call, and a stack
/// slot of 12 f32s with a stride of at most 4.
pub(super) unsafe extern "C" fn ppsl_jit_sample(
    source: *const c_void,
    id: u32,
    u: f32,
    v: f32,
    fu: f32,
    fv: f32,
    out: *mut f32,
    stride: u32,
) {
    // SAFETY: see the function's contract above; both pointers come from `run` and the
    // generated code, which keep them valid and in bounds.
    let source = unsafe { &*(source as *const &dyn TextureSource) };
    let color = source.sample(TextureId(id), [u as f64, v as f64], [fu as f64, fv as f64]);
    for (c, value) in color.iter().enumerate() {
        // SAFETY: `c · stride ≤ 2 · stride`, within the slot by the contract.
        unsafe { out.add(c * stride as usize).write(*value as f32) };
    }
}
