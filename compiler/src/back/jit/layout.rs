//! The data layout of a compiled surface: which f32 planes it reads (structure of arrays, one
//! plane per component, all of one length), which it writes, and where each uniform lives in
//! the uniform block.
//!
//! Input planes, in order: every varying component (each varying parameter in declaration
//! order, its components x, y, z — the order of [`crate::interp::InputLayout`]); then, for
//! each `perspective` varying in declaration order, its d/dx components and its d/dy
//! components; then the built-in inputs the surface reads, in the order `screen.x`,
//! `screen.y`, `depth`, `P.x`, `P.y`, `P.z`, `I.x`, `I.y`, `I.z` (the runtime fills `P` and `I`
//! with [`crate::ir::View`]). Output planes: one per result component (1 or 3).
//!
//! The uniform block is 32-bit words: per uniform parameter in declaration order, its
//! components as f32 bits (`float`, `vec2`, `vec3`), an i32 (`int`), 0 or 1 (`bool`) or the
//! texture table index (`texture`).

use crate::interp::{InputLayout, PixelInputs};
use crate::ir::binding::{Binding, Bound};
use crate::ir::{Axis, ConstValue, Input, ParamId, ParamKind, Surface, Type};

use super::JitError;

/// What one input plane holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum InputPlane {
    /// Component `component` of varying parameter `param`.
    Varying { param: ParamId, component: u8 },
    /// Component `component` of the derivative of perspective varying `param`.
    Derivative {
        param: ParamId,
        axis: Axis,
        component: u8,
    },
    /// Component `component` of a built-in input.
    Input { input: Input, component: u8 },
}

impl InputPlane {
    /// What this plane holds for one pixel (in f64; the plane stores it rounded to f32):
    /// the one definition that every filler of JIT planes shares. `P` and `I` come from the
    /// pixel's view; a plane the layout does not know reads 0.
    pub fn value(&self, surface: &Surface, layout: &InputLayout, px: &PixelInputs) -> f64 {
        match *self {
            InputPlane::Varying { param, component } => layout.varying_offsets[param]
                .map_or(0.0, |off| px.varyings[off + component as usize]),
            InputPlane::Derivative {
                param,
                axis,
                component,
            } => layout
                .derivative_offset(surface, param, axis)
                .map_or(0.0, |off| px.derivatives[off + component as usize]),
            InputPlane::Input { input, component } => {
                let c = component as usize;
                match input {
                    Input::Screen => px.screen[c],
                    Input::Depth => px.depth,
                    Input::Position => px.view.eye_position(px.screen, px.depth)[c],
                    Input::Incident => px.view.incident(px.screen, px.depth)[c],
                    Input::EyeSlope => px.view.eye_slope(px.screen)[c],
                }
            }
        }
    }

    /// A readable name: `N.x`, `ddy(uv).y`, `screen.x`, `depth`.
    pub fn name(&self, surface: &Surface) -> String {
        let letter = |c: u8| ["x", "y", "z"][c as usize];
        let param_name = |p: ParamId| surface.params[p].name.clone();
        let dotted = |base: String, ty: Type, c: u8| {
            if ty.components() == 1 {
                base
            } else {
                format!("{base}.{}", letter(c))
            }
        };
        match *self {
            InputPlane::Varying { param, component } => {
                dotted(param_name(param), surface.params[param].ty, component)
            }
            InputPlane::Derivative {
                param,
                axis,
                component,
            } => {
                let d = match axis {
                    Axis::X => "ddx",
                    Axis::Y => "ddy",
                };
                dotted(
                    format!("{d}({})", param_name(param)),
                    surface.params[param].ty,
                    component,
                )
            }
            InputPlane::Input { input, component } => {
                dotted(input.name().to_string(), input.ty(), component)
            }
        }
    }
}

/// The planes and uniform block of one compiled surface.
#[derive(Debug, Clone, PartialEq)]
pub struct JitLayout {
    pub inputs: Vec<InputPlane>,
    /// The number of output planes (1 or 3).
    pub outputs: usize,
    /// Per parameter: the first word of a uniform's value in the uniform block.
    pub uniform_offsets: Vec<Option<usize>>,
    /// The length of the uniform block, in 32-bit words.
    pub uniform_words: usize,
}

impl JitLayout {
    /// The input planes for `pixels`, in this layout's order: each plane one f32 per pixel,
    /// from [`InputPlane::value`] (the one filler every caller shares).
    pub fn planes<'a>(
        &self,
        surface: &Surface,
        pixels: impl IntoIterator<Item = PixelInputs<'a>>,
    ) -> Vec<Vec<f32>> {
        let layout = InputLayout::of(surface);
        let mut planes = vec![Vec::new(); self.inputs.len()];
        for px in pixels {
            for (plane, out) in self.inputs.iter().zip(&mut planes) {
                out.push(plane.value(surface, &layout, &px) as f32);
            }
        }
        planes
    }

    pub fn of(surface: &Surface) -> JitLayout {
        let interp = InputLayout::of(surface);
        let mut inputs = Vec::new();
        for (param, p) in surface.params.iter().enumerate() {
            if interp.varying_offsets[param].is_some() {
                for component in 0..p.ty.components() as u8 {
                    inputs.push(InputPlane::Varying { param, component });
                }
            }
        }
        for (param, p) in surface.params.iter().enumerate() {
            if interp.derivative_offsets[param].is_some() {
                for axis in [Axis::X, Axis::Y] {
                    for component in 0..p.ty.components() as u8 {
                        inputs.push(InputPlane::Derivative {
                            param,
                            axis,
                            component,
                        });
                    }
                }
            }
        }
        let read = surface.inputs_read();
        for input in Input::EVERY {
            if read.contains(&input) {
                for component in 0..input.ty().components() as u8 {
                    inputs.push(InputPlane::Input { input, component });
                }
            }
        }
        let mut uniform_offsets = Vec::with_capacity(surface.params.len());
        let mut uniform_words = 0;
        for p in &surface.params {
            if p.kind == ParamKind::Uniform {
                uniform_offsets.push(Some(uniform_words));
                uniform_words += p.ty.components();
            } else {
                uniform_offsets.push(None);
            }
        }
        JitLayout {
            inputs,
            outputs: surface.result.components(),
            uniform_offsets,
            uniform_words,
        }
    }

    pub fn plane_index(&self, plane: InputPlane) -> Option<usize> {
        self.inputs.iter().position(|p| *p == plane)
    }

    /// The uniform block for `binding` (which must have been made for the same surface).
    pub fn uniform_block(
        &self,
        surface: &Surface,
        binding: &Binding,
    ) -> Result<Vec<u32>, JitError> {
        if binding.len() != surface.params.len() {
            return Err(JitError::Layout(
                "the binding was made for another surface".into(),
            ));
        }
        let mut words = vec![0u32; self.uniform_words];
        for (param, offset) in self.uniform_offsets.iter().enumerate() {
            let Some(offset) = *offset else { continue };
            let name = &surface.params[param].name;
            match binding.bound(param) {
                Some(Bound::Value(value)) => match value {
                    ConstValue::Int(i) => {
                        let i = i32::try_from(i).map_err(|_| {
                            JitError::Layout(format!(
                                "the value {i} of `{name}` does not fit the JIT's 32-bit integers"
                            ))
                        })?;
                        words[offset] = i as u32;
                    }
                    ConstValue::Bool(b) => words[offset] = b as u32,
                    other => {
                        for (k, c) in other.components().iter().enumerate() {
                            words[offset + k] = (*c as f32).to_bits();
                        }
                    }
                },
                Some(Bound::Texture(id)) => words[offset] = id.0,
                None => {
                    return Err(JitError::Layout(format!(
                        "the uniform `{name}` has no value"
                    )));
                }
            }
        }
        Ok(words)
    }
}
