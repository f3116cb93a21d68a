//! The Cranelift JIT backend: a surface compiled to one native function that shades a run of
//! pixels in f32, four per SIMD instruction (see [`codegen`] for the code shape and
//! [`layout`] for the planes it reads and writes).
//!
//! Safety by construction: [`JitFunction::run`] takes slices, checks the number of planes,
//! every plane's length and the uniform block's length once, then makes the one call into
//! generated code; the generated loop never indexes past the checked length. One compiled
//! function serves every binding (uniforms are read from the uniform block), so
//! [`JitCache`] can key compiled code by the surface's IR text alone.

mod bound;
mod cache;
mod codegen;
mod layout;
mod sample;

pub use bound::{ErrorBound, U as F32_UNIT_ROUNDOFF, f32_error_bound};
pub use cache::JitCache;
pub use layout::{InputPlane, JitLayout};

use std::ffi::c_void;
use std::time::{Duration, Instant};

use cranelift_codegen::Context;
use cranelift_codegen::ir::types::{F32, I32, I64};
use cranelift_codegen::ir::{AbiParam, Function, Signature};
use cranelift_codegen::isa::OwnedTargetIsa;
use cranelift_codegen::settings::{self, Configurable};
use cranelift_frontend::{FunctionBuilder, FunctionBuilderContext};
use cranelift_jit::{JITBuilder, JITModule};
use cranelift_module::{FuncId, Linkage, Module};

use crate::interp::TextureSource;
use crate::ir::binding::Binding;
use crate::ir::validate::validate;
use crate::ir::{Builtin, Expr, Surface};

/// Why a surface cannot be compiled or run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum JitError {
    /// The surface breaks an IR invariant (a compiler bug upstream).
    #[error("the IR of the surface is invalid: {0}")]
    InvalidIr(#[from] crate::ir::validate::InvalidIr),
    /// Cranelift could not be set up or rejected the generated code.
    #[error("code generation failed: {0}")]
    Codegen(String),
    /// Uniform values that do not fit the compiled layout.
    #[error("{0}")]
    Layout(String),
    /// Planes or a uniform block that do not match the compiled layout.
    #[error("the buffers do not match the compiled surface: {0}")]
    Mismatch(String),
}

/// The generated function: input plane pointers, output plane pointers, uniform block,
/// pixel count, texture source.
type ShadeFn =
    unsafe extern "C" fn(*const *const f32, *const *mut f32, *const u32, i64, *const c_void);

/// A compiled surface.
pub struct JitFunction {
    surface: Surface,
    layout: JitLayout,
    entry: ShadeFn,
    compile_time: Duration,
}

impl std::fmt::Debug for JitFunction {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("JitFunction")
            .field("surface", &self.surface.name)
            .field("layout", &self.layout)
            .finish()
    }
}

impl JitFunction {
    /// Compiles `surface` (validated first) to native code.
    pub fn compile(surface: &Surface) -> Result<JitFunction, JitError> {
        let start = Instant::now();
        validate(surface)?;
        let layout = JitLayout::of(surface);
        let mut builder =
            JITBuilder::with_isa(native_isa()?, cranelift_module::default_libcall_names());
        builder.symbol(sample::SYMBOL, sample::ppsl_jit_sample as *const u8);
        let mut module = JITModule::new(builder);
        let (id, mut ctx) = generate(&mut module, surface, &layout)?;
        module
            .define_function(id, &mut ctx)
            .map_err(|e| JitError::Codegen(format!("{e:?}")))?;
        module.clear_context(&mut ctx);
        module
            .finalize_definitions()
            .map_err(|e| JitError::Codegen(e.to_string()))?;
        let code = module.get_finalized_function(id);
        // SAFETY: `code` is the function just defined with the signature of `ShadeFn`
        // (`signature` below: three pointers, an i64, a pointer; the platform's C convention).
        // Dropping the module leaves its code mapped (Cranelift's system memory provider
        // leaks on drop precisely so that finalized function pointers stay valid).
        let entry = unsafe { std::mem::transmute::<*const u8, ShadeFn>(code) };
        Ok(JitFunction {
            surface: surface.clone(),
            layout,
            entry,
            compile_time: start.elapsed(),
        })
    }

    pub fn layout(&self) -> &JitLayout {
        &self.layout
    }

    pub fn surface(&self) -> &Surface {
        &self.surface
    }

    /// How long compiling took.
    pub fn compile_time(&self) -> Duration {
        self.compile_time
    }

    /// The uniform block for `binding`.
    pub fn uniforms(&self, binding: &Binding) -> Result<Vec<u32>, JitError> {
        self.layout.uniform_block(&self.surface, binding)
    }

    /// Shades every pixel: `inputs` in the order of [`JitLayout::inputs`], `outputs` one
    /// plane per result component, all of one length; `uniforms` from
    /// [`JitFunction::uniforms`]. Results are unclamped.
    pub fn run(
        &self,
        uniforms: &[u32],
        inputs: &[&[f32]],
        outputs: &mut [&mut [f32]],
        textures: &dyn TextureSource,
    ) -> Result<(), JitError> {
        let layout = &self.layout;
        if inputs.len() != layout.inputs.len() {
            return Err(JitError::Mismatch(format!(
                "{} input planes given, the surface reads {}",
                inputs.len(),
                layout.inputs.len()
            )));
        }
        if outputs.len() != layout.outputs {
            return Err(JitError::Mismatch(format!(
                "{} output planes given, the surface writes {}",
                outputs.len(),
                layout.outputs
            )));
        }
        if uniforms.len() != layout.uniform_words {
            return Err(JitError::Mismatch(format!(
                "a uniform block of {} words, the surface needs {}",
                uniforms.len(),
                layout.uniform_words
            )));
        }
        let n = outputs[0].len();
        for (k, plane) in inputs.iter().enumerate() {
            if plane.len() != n {
                return Err(JitError::Mismatch(format!(
                    "input plane {k} ({}) has {} pixels, the output has {n}",
                    layout.inputs[k].name(&self.surface),
                    plane.len()
                )));
            }
        }
        if let Some(k) = outputs.iter().position(|p| p.len() != n) {
            return Err(JitError::Mismatch(format!(
                "output plane {k} has {} pixels, output plane 0 has {n}",
                outputs[k].len()
            )));
        }
        let inputs: Vec<*const f32> = inputs.iter().map(|p| p.as_ptr()).collect();
        let outputs: Vec<*mut f32> = outputs.iter_mut().map(|p| p.as_mut_ptr()).collect();
        self.call(uniforms, &inputs, &outputs, n, textures);
        Ok(())
    }

    /// The one call into generated code.
    fn call(
        &self,
        uniforms: &[u32],
        inputs: &[*const f32],
        outputs: &[*mut f32],
        n: usize,
        textures: &dyn TextureSource,
    ) {
        let source: *const &dyn TextureSource = &textures;
        // SAFETY: `run` checked that there is one pointer per plane of the layout the code
        // was generated for, that every plane has `n` f32s and that the uniform block has
        // the layout's length; the code reads planes and writes outputs only at indices
        // below `n`, reads uniform words below that length, and passes `source` (live for
        // this call) only to `ppsl_jit_sample`. Output planes are distinct `&mut` slices,
        // so no write aliases an input. `n` fits i64 because a slice never exceeds
        // isize::MAX bytes.
        unsafe {
            (self.entry)(
                inputs.as_ptr(),
                outputs.as_ptr(),
                uniforms.as_ptr(),
                n as i64,
                source as *const c_void,
            )
        }
    }
}

/// The Cranelift IR of the surface's function (`ppsl build --emit clif`), before
/// optimization, headed by its plane layout.
pub fn clif_text(surface: &Surface) -> Result<String, JitError> {
    validate(surface)?;
    let layout = JitLayout::of(surface);
    let mut module = JITModule::new(JITBuilder::with_isa(
        native_isa()?,
        cranelift_module::default_libcall_names(),
    ));
    let (_, ctx) = generate(&mut module, surface, &layout)?;
    let mut text = format!("; surface {}\n", surface.name);
    for (k, plane) in layout.inputs.iter().enumerate() {
        text.push_str(&format!("; input plane {k}: {}\n", plane.name(surface)));
    }
    text.push_str(&format!(
        "; output planes: {}\n; uniform words: {}\n",
        layout.outputs, layout.uniform_words
    ));
    text.push_str(&ctx.func.display().to_string());
    Ok(text)
}

/// The machine code Cranelift makes of the surface's function, in Cranelift's own assembly
/// notation (after optimization and register allocation): for looking at what the vector
/// loop costs.
pub fn machine_code_text(surface: &Surface) -> Result<String, JitError> {
    validate(surface)?;
    let layout = JitLayout::of(surface);
    let mut builder =
        JITBuilder::with_isa(native_isa()?, cranelift_module::default_libcall_names());
    builder.symbol(sample::SYMBOL, sample::ppsl_jit_sample as *const u8);
    let mut module = JITModule::new(builder);
    let (id, mut ctx) = generate(&mut module, surface, &layout)?;
    ctx.set_disasm(true);
    module
        .define_function(id, &mut ctx)
        .map_err(|e| JitError::Codegen(format!("{e:?}")))?;
    let text = ctx
        .compiled_code()
        .and_then(|c| c.vcode.clone())
        .unwrap_or_default();
    Ok(format!("; surface {}\n{text}", surface.name))
}

/// The host's ISA with `opt_level = speed` (`none` is no faster to compile: without GVN the
/// register allocator gets more values), and the verifier in debug builds only.
fn native_isa() -> Result<OwnedTargetIsa, JitError> {
    let err = |e: &dyn std::fmt::Display| JitError::Codegen(e.to_string());
    let mut flags = settings::builder();
    flags.set("opt_level", "speed").map_err(|e| err(&e))?;
    let verify = if cfg!(debug_assertions) {
        "true"
    } else {
        "false"
    };
    flags.set("enable_verifier", verify).map_err(|e| err(&e))?;
    flags.set("is_pic", "false").map_err(|e| err(&e))?;
    // Redundant-load elimination would merge the loads of splatted uniforms into one value
    // per iteration, which then competes for registers (see `codegen::Gen::prelude`); the
    // generated code has no other redundant loads.
    flags
        .set("enable_alias_analysis", "false")
        .map_err(|e| err(&e))?;
    let isa = cranelift_native::builder().map_err(|e| err(&e))?;
    isa.finish(settings::Flags::new(flags)).map_err(|e| err(&e))
}

/// Declares and builds the shading function in `module`.
fn generate(
    module: &mut JITModule,
    surface: &Surface,
    layout: &JitLayout,
) -> Result<(FuncId, Context), JitError> {
    let ptr = module.target_config().pointer_type();
    let mut sig = module.make_signature();
    for ty in [ptr, ptr, ptr, I64, ptr] {
        sig.params.push(AbiParam::new(ty));
    }
    let id = module
        .declare_function("shade", Linkage::Local, &sig)
        .map_err(|e| JitError::Codegen(e.to_string()))?;
    let mut ctx = module.make_context();
    ctx.func = Function::with_name_signature(Default::default(), sig);
    let samples = surface.values.iter().any(|(_, v)| {
        matches!(
            v.expr,
            Expr::Call {
                fun: Builtin::Sample,
                ..
            }
        )
    });
    let sample = if samples {
        let mut s: Signature = module.make_signature();
        for ty in [ptr, I32, F32, F32, F32, F32, ptr, I32] {
            s.params.push(AbiParam::new(ty));
        }
        let fid = module
            .declare_function(sample::SYMBOL, Linkage::Import, &s)
            .map_err(|e| JitError::Codegen(e.to_string()))?;
        Some(module.declare_func_in_func(fid, &mut ctx.func))
    } else {
        None
    };
    let mut fbc = FunctionBuilderContext::new();
    let mut fb = FunctionBuilder::new(&mut ctx.func, &mut fbc);
    let block = fb.create_block();
    fb.append_block_params_for_function_params(block);
    fb.switch_to_block(block);
    fb.seal_block(block);
    let p = fb.block_params(block).to_vec();
    let entry = codegen::Entry {
        inputs: p[0],
        outputs: p[1],
        uniforms: p[2],
        count: p[3],
        textures: p[4],
    };
    codegen::build(&mut fb, surface, layout, ptr, entry, sample);
    fb.finalize(module.target_config());
    Ok((id, ctx))
}
