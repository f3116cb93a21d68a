//! The textures a pass binds: PNG files (`--texture NAME=FILE.png`) and the default test
//! texture for a texture parameter given none.
//!
//! A PNG's 8-bit sRGB bytes are taken as linear values `byte / 255` (no gamma decoding: the
//! shading language has no color spaces; a texture is data). Gray and palette images are
//! expanded to RGB and alpha is dropped. The machine backend needs power-of-two sizes (its
//! lookups address texels by bit slices of `uv`), so other sizes are refused here for every
//! path alike. The default is [`MipTexture::test_pattern`] at [`DEFAULT_SIZE`]².

use std::path::Path;

use ppsl_compiler::diag::Code;
use ppsl_compiler::interp::{MipTexture, TextureTable};
use ppsl_compiler::ir::binding::Binding;
use ppsl_compiler::ir::{ParamKind, Surface, Type};

/// Width and height of the default test texture (the paper's 64 × 64 texture).
pub const DEFAULT_SIZE: usize = 64;

/// The largest width and height of a texture: the machine path compiles a lookup into
/// code and tables that grow with the texel count (release build: 256² takes 10 s and
/// 415 MB, 1024² took 25 s and 5 GB, 4096² ran out of memory), so larger images are
/// refused before decoding.
pub const MAX_SIDE: usize = 256;

/// What a texture must be, as a hint under an error.
pub const RULE: &str = "a texture is a PNG whose width and height are powers of two, 1 to 256";

/// Why an image cannot be a texture.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TextureError {
    /// E0606 for an unreadable or misshapen image, E1103 for one past [`MAX_SIDE`].
    pub code: Code,
    pub message: String,
}

impl TextureError {
    pub fn code(&self) -> Code {
        self.code
    }
}

impl std::error::Error for TextureError {}

impl std::fmt::Display for TextureError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

/// Loads a PNG as a MIP-mapped texture; `Err` says why not (in the user's words).
pub fn load_png(path: &Path) -> Result<MipTexture, TextureError> {
    let bad = |message: String| TextureError {
        code: Code::BadTexture,
        message,
    };
    let unreadable =
        |e: &dyn std::fmt::Display| bad(format!("cannot read `{}`: {e}", path.display()));
    // The size first, from the header: a large image is refused before it is decoded.
    let (w, h) = image::ImageReader::open(path)
        .map_err(|e| unreadable(&e))?
        .with_guessed_format()
        .map_err(|e| unreadable(&e))?
        .into_dimensions()
        .map_err(|e| unreadable(&e))?;
    let (w, h) = (w as usize, h as usize);
    if !w.is_power_of_two() || !h.is_power_of_two() {
        return Err(bad(format!(
            "`{}` is {w}×{h}: texture sizes must be powers of two",
            path.display()
        )));
    }
    if w > MAX_SIDE || h > MAX_SIDE {
        return Err(TextureError {
            code: Code::PastLimit,
            message: format!(
                "`{}` is {w}×{h}: textures may be at most {MAX_SIDE}×{MAX_SIDE}",
                path.display()
            ),
        });
    }
    let img = image::open(path).map_err(|e| unreadable(&e))?;
    let rgb = img.to_rgb8();
    let texels = rgb
        .pixels()
        .map(|p| p.0.map(|b| f64::from(b) / 255.0))
        .collect();
    MipTexture::new(w, h, texels).map_err(|e| bad(format!("`{}`: {e}", path.display())))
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
