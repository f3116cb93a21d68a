//! The textures a pass binds: PNG files (`--texture NAME=FILE.png`) and the default test
//! texture for a texture parameter given none.
//!
//! A PNG's 8-bit sRGB bytes are taken as linear values `byte / 255` (no gamma decoding: the
//! shading language has no color spaces; a texture is data). Gray and palette images are
//! expanded to RGB and alpha is dropped. The machine backend needs power-of-two sizes (its
//! lookups address texels by bit slices of `uv`), so other sizes are refused here for every
//! path alike. The default is [`MipTexture::test_pattern`] at [`DEFAULT_SIZE`]².

use std::path::Path;

use ppsl_compiler::interp::{MipTexture, TextureTable};
use ppsl_compiler::ir::binding::Binding;
use ppsl_compiler::ir::{ParamKind, Surface, Type};

use crate::Error;

/// Width and height of the default test texture (the paper's 64 × 64 texture).
pub const DEFAULT_SIZE: usize = 64;

/// Loads a PNG as a MIP-mapped texture; `Err` says why not.
pub fn load_png(path: &Path) -> Result<MipTexture, Error> {
    let img = image::open(path).map_err(|source| Error::ReadImage {
        path: path.to_path_buf(),
        source,
    })?;
    let rgb = img.to_rgb8();
    let (w, h) = (rgb.width() as usize, rgb.height() as usize);
    if !w.is_power_of_two() || !h.is_power_of_two() {
        return Err(Error::TextureSize {
            path: path.to_path_buf(),
            width: w,
            height: h,
        });
    }
    let texels = rgb
        .pixels()
        .map(|p| p.0.map(|b| f64::from(b) / 255.0))
        .collect();
    MipTexture::new(w, h, texels).map_err(|problem| Error::Texture {
        path: path.to_path_buf(),
        problem,
    })
}

/// The texture table of `binding`: per texture parameter, its texture from `given` (by
/// parameter index) or the default test texture.
pub fn table(surface: &Surface, binding: &Binding, given: &[(usize, MipTexture)]) -> TextureTable {
    let mut textures: Vec<MipTexture> = Vec::new();
    for (p, param) in surface.params.iter().enumerate() {
        if param.kind != ParamKind::Uniform || param.ty != Type::Texture {
            continue;
        }
        let Some(id) = binding.texture(p) else {
            continue;
        };
        let t = given
            .iter()
            .find(|(q, _)| *q == p)
            .map(|(_, t)| t.clone())
            .unwrap_or_else(|| MipTexture::test_pattern(DEFAULT_SIZE, DEFAULT_SIZE));
        let i = id.0 as usize;
        if textures.len() <= i {
            textures.resize(i + 1, MipTexture::test_pattern(1, 1));
        }
        textures[i] = t;
    }
    TextureTable { textures }
}
