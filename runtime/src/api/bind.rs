//! From the scene's bound materials ([`crate::scene::material`]) to what the frame shades:
//! per material its surface, binding, textures (one shared table for materials one pass
//! shades) and the per-object constants of the varyings the geometry does not supply.

use std::collections::HashMap;
use std::sync::Arc;

use crate::frame::material::{FrameMaterial, default_constants};
use crate::scene::BoundMaterial;

/// The frame's materials for `bound` (in order).
pub fn frame_materials(bound: Vec<BoundMaterial>) -> Vec<FrameMaterial> {
    let mut tables = HashMap::new();
    bound
        .into_iter()
        .map(|b| {
            let mut constants = default_constants(&b.surface);
            for (p, value) in &b.varying_constants {
                constants[*p] = Some(value.components());
            }
            if let Some(uv) = b.uv
                && let Some(fallback) = uv.fallback
            {
                constants[uv.param] = Some(fallback.components());
            }
            let textures = Arc::clone(
                tables
                    .entry(b.key.clone())
                    .or_insert_with(|| Arc::new(b.textures.clone())),
            );
            FrameMaterial {
                name: b.name,
                surface: b.surface,
                binding: b.binding,
                textures,
                constants,
            }
        })
        .collect()
}
