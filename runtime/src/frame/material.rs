//! A material as the frame shades it: the compiled surface, its uniform binding and texture
//! table, and per varying parameter the per-object constant used where the geometry does
//! not supply the varying. Whoever binds a scene's materials (the scene's binding, the
//! embedding API, a test) makes these; the frame only reads them.

use std::sync::Arc;

use ppsl_compiler::back::jit::JitLayout;
use ppsl_compiler::diag::Diagnostics;
use ppsl_compiler::interp::TextureTable;
use ppsl_compiler::ir::binding::Binding;
use ppsl_compiler::ir::print::print_surface;
use ppsl_compiler::ir::{ParamKind, Surface};

/// One material ready to shade.
#[derive(Debug, Clone)]
pub struct FrameMaterial {
    /// The material's name (for statistics and messages).
    pub name: String,
    pub surface: Arc<Surface>,
    /// Values of the uniform parameters.
    pub binding: Binding,
    pub textures: Arc<TextureTable>,
    /// Per parameter ([`Surface::params`] order): for a varying, its per-object constant
    /// components (the material's value or the default; zeros when it has neither);
    /// `None` for a uniform.
    pub constants: Vec<Option<Vec<f64>>>,
}

impl FrameMaterial {
    /// A material shading `surface` with its defaults: every uniform at its default, every
    /// varying's constant its default (zeros without one), the default test texture for
    /// every texture parameter. The binding's errors (a uniform without a default) come
    /// back as diagnostics.
    pub fn with_defaults(name: &str, surface: &Surface) -> Result<FrameMaterial, Diagnostics> {
        let binding = Binding::new(surface, &[]).map_err(|errors| {
            let mut d = Diagnostics::new();
            for e in errors.iter().filter_map(|e| e.to_diagnostic()) {
                d.push(e);
            }
            d
        })?;
        let textures = crate::textures::table(surface, &binding, &[]);
        Ok(FrameMaterial {
            name: name.to_string(),
            surface: Arc::new(surface.clone()),
            binding,
            textures: Arc::new(textures),
            constants: default_constants(surface),
        })
    }
}

impl FrameMaterial {
    /// What tells shading groups apart: the surface's IR text, the uniform block and the
    /// texture table. Tables are told apart by identity (materials of one pass share theirs);
    /// a surface without textures has none to tell apart.
    pub(crate) fn shading_key(&self) -> (String, Vec<u32>, usize) {
        let text = print_surface(&self.surface, None);
        let uniforms = JitLayout::of(&self.surface)
            .uniform_block(&self.surface, &self.binding)
            .unwrap_or_default();
        let tex = if self.textures.textures.is_empty() {
            0
        } else {
            Arc::as_ptr(&self.textures) as usize
        };
        (text, uniforms, tex)
    }
}

/// Per parameter: a varying's default components (zeros without a default), `None` for a
/// uniform.
pub fn default_constants(surface: &Surface) -> Vec<Option<Vec<f64>>> {
    surface
        .params
        .iter()
        .map(|p| {
            (p.kind == ParamKind::Varying).then(|| {
                p.default
                    .map_or_else(|| vec![0.0; p.ty.components()], |v| v.components())
            })
        })
        .collect()
}
