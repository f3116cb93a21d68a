//! The f64 interpreter of the IR: runs a surface on given uniform values and per-pixel
//! inputs. It is the oracle every backend is checked against.
//!
//! [`Interpreter::new`] lays every value's components out in one flat buffer; an evaluation
//! fills the buffer in arena order (operands precede users) with the operations' meanings
//! from [`crate::ir::eval`] and [`crate::ir::builtins`], reading parameters from the
//! [`Binding`] and the [`PixelInputs`], and textures from a [`TextureSource`]. Results are
//! unclamped; [`quantize`] is the output conversion.

mod inputs;
mod output;
pub mod random;
mod texture;

pub use inputs::{InputLayout, PixelInputs};
pub use output::{error_lsb, quantize};
pub use random::{InputSampler, PixelSample, Rng};
pub use texture::{MipLevel, MipTexture, NoTextures, TextureSource, TextureTable};

use crate::ir::binding::Binding;
use crate::ir::eval::eval_pure;
use crate::ir::{Builtin, Expr, Handle, Input, ParamKind, Surface, Value};

/// A surface prepared for evaluation.
#[derive(Debug, Clone)]
pub struct Interpreter {
    surface: Surface,
    layout: InputLayout,
    /// Per value: the offset of its first component in the buffer.
    offsets: Vec<usize>,
    /// The buffer length: every value's components.
    total: usize,
}

/// Every value's components after one evaluation.
#[derive(Debug, Clone)]
pub struct Trace<'i> {
    interpreter: &'i Interpreter,
    buffer: Vec<f64>,
}

impl Trace<'_> {
    /// The components of `value`.
    pub fn value(&self, value: Handle<Value>) -> &[f64] {
        self.interpreter.slice(&self.buffer, value)
    }

    /// The components of the surface's output.
    pub fn output(&self) -> &[f64] {
        self.value(self.interpreter.surface.output)
    }
}

impl Interpreter {
    pub fn new(surface: &Surface) -> Interpreter {
        let mut offsets = Vec::with_capacity(surface.values.len());
        let mut total = 0;
        for (_, value) in surface.values.iter() {
            offsets.push(total);
            total += value.ty.components();
        }
        Interpreter {
            surface: surface.clone(),
            layout: InputLayout::of(surface),
            offsets,
            total,
        }
    }

    pub fn surface(&self) -> &Surface {
        &self.surface
    }

    /// How [`PixelInputs`] must be laid out for this surface.
    pub fn layout(&self) -> &InputLayout {
        &self.layout
    }

    /// The output components of one pixel (unclamped).
    pub fn eval(
        &self,
        binding: &Binding,
        pixel: &PixelInputs,
        textures: &dyn TextureSource,
    ) -> Vec<f64> {
        self.trace(binding, pixel, textures).output().to_vec()
    }

    /// Every value's components for one pixel (to see which comparisons decided what).
    pub fn trace(
        &self,
        binding: &Binding,
        pixel: &PixelInputs,
        textures: &dyn TextureSource,
    ) -> Trace<'_> {
        self.trace_forced(binding, pixel, textures, &[])
    }

    /// [`Interpreter::trace`] with the values listed in `overrides` forced to the given
    /// components: a marginal pixel re-evaluated with the machine's decisions (docs/design.md,
    /// "Validation") — a comparison's outcome (`1.0` or `0.0`), or every component of a
    /// `floor`, `fract` or `step`.
    pub fn trace_forced(
        &self,
        binding: &Binding,
        pixel: &PixelInputs,
        textures: &dyn TextureSource,
        overrides: &[(Handle<Value>, Vec<f64>)],
    ) -> Trace<'_> {
        let mut buffer = vec![0.0; self.total];
        self.run(binding, pixel, textures, overrides, &mut buffer);
        Trace {
            interpreter: self,
            buffer,
        }
    }

    /// The output components with the overrides of [`Interpreter::trace_forced`].
    pub fn eval_forced(
        &self,
        binding: &Binding,
        pixel: &PixelInputs,
        textures: &dyn TextureSource,
        overrides: &[(Handle<Value>, Vec<f64>)],
    ) -> Vec<f64> {
        self.trace_forced(binding, pixel, textures, overrides)
            .output()
            .to_vec()
    }

    fn slice<'b>(&self, buffer: &'b [f64], value: Handle<Value>) -> &'b [f64] {
        let start = self.offsets[value.index()];
        let n = self.surface.values[value].ty.components();
        &buffer[start..start + n]
    }

    fn run(
        &self,
        binding: &Binding,
        pixel: &PixelInputs,
        textures: &dyn TextureSource,
        overrides: &[(Handle<Value>, Vec<f64>)],
        buffer: &mut [f64],
    ) {
        assert_eq!(
            pixel.varyings.len(),
            self.layout.varying_len,
            "the pixel's varyings do not match the surface's layout"
        );
        assert_eq!(
            pixel.derivatives.len(),
            self.layout.derivative_len,
            "the pixel's derivatives do not match the surface's layout"
        );
        assert_eq!(
            binding.len(),
            self.surface.params.len(),
            "the binding was made for another surface"
        );
        let surface = &self.surface;
        for (handle, value) in surface.values.iter() {
            let start = self.offsets[handle.index()];
            let n = value.ty.components();
            let (done, rest) = buffer.split_at_mut(start);
            let out = &mut rest[..n];
            if let Some((_, forced)) = overrides.iter().find(|(h, _)| *h == handle) {
                for (o, &x) in out.iter_mut().zip(forced) {
                    *o = x;
                }
                continue;
            }
            let operand = |h: Handle<Value>| self.slice(done, h);
            match &value.expr {
                Expr::Literal(c) => out.copy_from_slice(&c.components()),
                Expr::Param(p) => match surface.params[*p].kind {
                    ParamKind::Varying => {
                        let at = self.layout.varying_offsets[*p].unwrap_or(0);
                        out.copy_from_slice(&pixel.varyings[at..at + n]);
                    }
                    // A texture's components are never read: `sample` looks at the binding.
                    ParamKind::Uniform => match binding.value(*p) {
                        Some(c) => out.copy_from_slice(&c.components()),
                        None => out.fill(0.0),
                    },
                },
                Expr::Input(input) => match input {
                    Input::Screen => out.copy_from_slice(&pixel.screen),
                    Input::Depth => out[0] = pixel.depth,
                    Input::Position => {
                        out.copy_from_slice(&pixel.view.eye_position(pixel.screen, pixel.depth))
                    }
                    Input::Incident => {
                        out.copy_from_slice(&pixel.view.incident(pixel.screen, pixel.depth))
                    }
                    Input::EyeSlope => out.copy_from_slice(&pixel.view.eye_slope(pixel.screen)),
                },
                Expr::Derivative { param, axis } => {
                    let at = self
                        .layout
                        .derivative_offset(surface, *param, *axis)
                        .unwrap_or(0);
                    out.copy_from_slice(&pixel.derivatives[at..at + n]);
                }
                Expr::Call {
                    fun: Builtin::Sample,
                    args,
                } => {
                    let texture = match surface.values[args[0]].expr {
                        Expr::Param(p) => binding.texture(p),
                        _ => None,
                    };
                    let uv = operand(args[1]);
                    let footprint = args.get(2).map_or([0.0, 0.0], |&f| {
                        let f = operand(f);
                        [f[0], f[1]]
                    });
                    let color = match texture {
                        Some(id) => textures.sample(id, [uv[0], uv[1]], footprint),
                        None => [0.0; 3],
                    };
                    out.copy_from_slice(&color);
                }
                expr => {
                    let ops = expr.operands();
                    let mut args: [&[f64]; 3] = [&[]; 3];
                    for (slot, h) in args.iter_mut().zip(&ops) {
                        *slot = operand(*h);
                    }
                    eval_pure(expr, value.ty, &args[..ops.len()], out);
                }
            }
        }
    }
}
