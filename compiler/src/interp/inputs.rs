//! The per-pixel inputs of a surface and their layout: what a G-buffer holds for one pixel,
//! as the interpreter (and, as f32 planes, the JIT) reads it.
//!
//! Layout of the varying components: for each varying parameter in declaration order, its
//! components (x, y, z). Layout of the derivatives: for each `perspective` varying in
//! declaration order, its d/dx components, then its d/dy components. `screen` and `depth`
//! are separate; `P` and `I` are derived from them by the [`View`].

use crate::ir::View;
use crate::ir::{Axis, ParamId, ParamKind, Surface};

/// Where each parameter's components sit in [`PixelInputs::varyings`] and
/// [`PixelInputs::derivatives`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct InputLayout {
    /// Per parameter: the offset of its first component, for varyings.
    pub varying_offsets: Vec<Option<usize>>,
    /// The number of varying components of one pixel.
    pub varying_len: usize,
    /// Per parameter: the offset of its d/dx components (d/dy follow), for perspective
    /// varyings.
    pub derivative_offsets: Vec<Option<usize>>,
    /// The number of derivative components of one pixel.
    pub derivative_len: usize,
}

impl InputLayout {
    pub fn of(surface: &Surface) -> InputLayout {
        let mut varying_offsets = Vec::with_capacity(surface.params.len());
        let mut derivative_offsets = Vec::with_capacity(surface.params.len());
        let (mut varying_len, mut derivative_len) = (0, 0);
        for p in &surface.params {
            let is_varying = p.kind == ParamKind::Varying;
            varying_offsets.push(is_varying.then_some(varying_len));
            derivative_offsets.push((is_varying && p.perspective).then_some(derivative_len));
            if is_varying {
                varying_len += p.ty.components();
                if p.perspective {
                    derivative_len += 2 * p.ty.components();
                }
            }
        }
        InputLayout {
            varying_offsets,
            varying_len,
            derivative_offsets,
            derivative_len,
        }
    }

    /// The offset of component 0 of the derivative of `param` along `axis`.
    pub fn derivative_offset(
        &self,
        surface: &Surface,
        param: ParamId,
        axis: Axis,
    ) -> Option<usize> {
        let base = self.derivative_offsets.get(param).copied().flatten()?;
        Some(match axis {
            Axis::X => base,
            Axis::Y => base + surface.params[param].ty.components(),
        })
    }
}

/// One pixel's inputs.
#[derive(Debug, Clone, Copy)]
pub struct PixelInputs<'a> {
    /// The varying components, laid out by [`InputLayout`].
    pub varyings: &'a [f64],
    /// The pixel center, (column + 0.5, row + 0.5).
    pub screen: [f64; 2],
    /// The z-buffer value in [0, 1].
    pub depth: f64,
    /// The camera and screen that define `P` and `I`.
    pub view: View,
    /// The derivative components, laid out by [`InputLayout`].
    pub derivatives: &'a [f64],
}
