//! The lowest level of the API: one compiled surface, bound to uniform values, run by the
//! JIT over input planes the caller fills (one f32 plane per input of
//! [`Shader::input_names`], all of one length).

use ppsl_compiler::back::jit::JitFunction;
use ppsl_compiler::diag::{Code, Diagnostics};
use ppsl_compiler::interp::{TextureTable, quantize};
use ppsl_compiler::ir::binding::Binding;
use ppsl_compiler::ir::{ConstValue, Surface};

use crate::{Error, Result};

/// A compiled, bound surface.
///
/// ```
/// use ppsl_runtime::api::Shader;
///
/// let s = Shader::from_source(
///     "half.ppsl",
///     "surface half(varying x: float in [0, 1]) -> float { return x * 0.5; }",
///     &[],
/// )?;
/// assert_eq!(s.input_names(), vec!["x"]);
/// let out = s.shade(&[&[0.0, 0.5, 1.0]])?;
/// assert_eq!(out[0], vec![0.0, 0.25, 0.5]);
/// assert_eq!(s.codes(&out, 8)[0], vec![0, 64, 128]);
/// # Ok::<(), ppsl_runtime::Error>(())
/// ```
#[derive(Debug)]
pub struct Shader {
    function: JitFunction,
    binding: Binding,
    textures: TextureTable,
    uniforms: Vec<u32>,
}

impl Shader {
    /// Compiles the only surface of `text` with uniform values `params` (the others at
    /// their defaults; textures the default test texture).
    pub fn from_source(name: &str, text: &str, params: &[(&str, ConstValue)]) -> Result<Shader> {
        let c = ppsl_compiler::compile_source(name, text);
        let fail = |diagnostics: Diagnostics| Error::diagnosed(diagnostics, c.sources.clone());
        let Some(module) = &c.module else {
            return Err(fail(c.diagnostics.clone()));
        };
        let Some(surface) = module.surfaces.first() else {
            return Err(Error::nowhere(
                name,
                Code::UnknownSurface,
                format!("`{name}` has no surface"),
            ));
        };
        let overrides: Vec<(String, ConstValue)> =
            params.iter().map(|(n, v)| (n.to_string(), *v)).collect();
        let binding = Binding::new(surface, &overrides).map_err(|errors| {
            let mut d = Diagnostics::new();
            for e in errors.iter().filter_map(|e| e.to_diagnostic()) {
                d.push(e);
            }
            fail(d)
        })?;
        Shader::new(surface, binding)
    }

    /// Compiles `surface` bound to `binding`.
    pub fn new(surface: &Surface, binding: Binding) -> Result<Shader> {
        let jit = |e: ppsl_compiler::back::jit::JitError| {
            Error::nowhere(&surface.name, Code::JitFailed, e.to_string())
        };
        let function = JitFunction::compile(surface).map_err(jit)?;
        let uniforms = function.uniforms(&binding).map_err(jit)?;
        let textures = crate::textures::table(surface, &binding, &[]);
        Ok(Shader {
            function,
            binding,
            textures,
            uniforms,
        })
    }

    /// The names of the input planes, in the order [`Shader::shade`] takes them: varying
    /// components (`N.x`), derivative planes (`ddx(uv).y`), then built-ins (`screen.x`,
    /// `depth`, `P.z`).
    pub fn input_names(&self) -> Vec<String> {
        let s = self.function.surface();
        self.function
            .layout()
            .inputs
            .iter()
            .map(|p| p.name(s))
            .collect()
    }

    pub fn surface(&self) -> &Surface {
        self.function.surface()
    }

    pub fn binding(&self) -> &Binding {
        &self.binding
    }

    /// Shades every pixel of the planes; one output plane per result component (unclamped).
    pub fn shade(&self, inputs: &[&[f32]]) -> Result<Vec<Vec<f32>>> {
        let n = inputs.first().map_or(0, |p| p.len());
        let mut outs = vec![vec![0f32; n]; self.function.layout().outputs];
        let mut refs: Vec<&mut [f32]> = outs.iter_mut().map(Vec::as_mut_slice).collect();
        self.function
            .run(&self.uniforms, inputs, &mut refs, &self.textures)
            .map_err(|e| Error::nowhere(&self.surface().name, Code::JitFailed, e.to_string()))?;
        Ok(outs)
    }

    /// The stored `bits`-bit codes of shaded outputs (the machine's quantization).
    pub fn codes(&self, outputs: &[Vec<f32>], bits: u32) -> Vec<Vec<u32>> {
        outputs
            .iter()
            .map(|p| p.iter().map(|&v| quantize(f64::from(v), bits)).collect())
            .collect()
    }
}
