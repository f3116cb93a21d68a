//! Fuzz target: bytes → scene TOML → the scene loader (`scene::parse_scene`, then the
//! materials bound to their shaders). It must not panic, and every diagnostic's span must
//! lie inside the file it names, on character boundaries. The scene's folder is the shipped
//! scenes' (`shaders/scenes`), so that shader and model paths can resolve.

#![no_main]

use std::path::Path;

use glam::Mat4;
use libfuzzer_sys::fuzz_target;
use ppsl_compiler::span::SourceMap;
use ppsl_runtime::scene::{bind_materials, parse_scene};

fuzz_target!(|bytes: &[u8]| {
    let Ok(text) = std::str::from_utf8(bytes) else {
        return;
    };
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shaders/scenes");
    let mut sources = SourceMap::new();
    let diags = match parse_scene("fuzz.toml", text, &base, &mut sources) {
        Ok((scene, mut warnings)) => {
            match bind_materials(&scene, &mut sources, Mat4::IDENTITY, &[]) {
                Ok((_, w)) => warnings.extend(w),
                Err(e) => warnings.extend(e),
            }
            warnings
        }
        Err(e) => e,
    };
    for d in diags.iter() {
        let file = sources.get(d.span().file);
        let r = d.span().range();
        assert!(r.start <= r.end && r.end <= file.text.len(), "{d:?}");
        assert!(
            file.text.is_char_boundary(r.start) && file.text.is_char_boundary(r.end),
            "{d:?}"
        );
    }
});
