//! Every shader in `shaders/` through the front end and the interpreter: each file checks
//! without errors, the IR of every surface is recorded as an insta snapshot (re-bless with
//! `cargo insta review` or `INSTA_UPDATE=always`), and every surface interprets to finite
//! results on random inputs within its declared ranges and on their corners.

use std::path::{Path, PathBuf};

use ppsl_compiler::interp::{InputSampler, Interpreter, MipTexture, TextureTable};
use ppsl_compiler::ir::binding::Binding;
use ppsl_compiler::ir::print::print_surface;
use ppsl_compiler::ir::{Surface, View};
use ppsl_compiler::{Compilation, compile_path};

/// The shader files, named relative to this crate so names are the same in every checkout.
fn shader_files() -> Vec<PathBuf> {
    let mut files = Vec::new();
    for dir in ["../shaders", "../shaders/lib"] {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join(dir);
        for entry in std::fs::read_dir(&root).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "ppsl") {
                files.push(Path::new(dir).join(path.file_name().unwrap()));
            }
        }
    }
    files.sort();
    files
}

fn compile(file: &Path) -> Compilation {
    // The tests run in this crate's folder; compiling relative paths keeps spans portable.
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    assert_eq!(std::env::current_dir().unwrap(), manifest);
    compile_path(file)
}

/// A 4×4 texture of distinct colors, for surfaces that sample one.
fn textures() -> TextureTable {
    let texels = (0..16)
        .map(|i| [i as f64 / 15.0, 1.0 - i as f64 / 15.0, (i % 4) as f64 / 3.0])
        .collect();
    TextureTable {
        textures: vec![MipTexture::new(4, 4, texels).unwrap()],
    }
}

fn interpret_everywhere(surface: &Surface) -> usize {
    let binding = Binding::new(surface, &[]).unwrap_or_else(|e| {
        panic!("{}: default binding: {}", surface.name, e[0]);
    });
    let view = View::default();
    let sampler = InputSampler::new(surface, view);
    let interp = Interpreter::new(surface);
    let textures = textures();
    let mut pixels = sampler.random_many(11, 2000);
    pixels.extend(sampler.corners());
    for px in &pixels {
        let out = interp.eval(&binding, &px.inputs(view), &textures);
        assert_eq!(out.len(), surface.result.components());
        assert!(
            out.iter().all(|v| v.is_finite()),
            "{}: {out:?} at {px:?}",
            surface.name
        );
    }
    pixels.len()
}

#[test]
fn every_shader_checks_snapshots_its_ir_and_interprets() {
    let files = shader_files();
    assert!(files.len() >= 10, "{files:?}");
    let mut surfaces = 0;
    for file in &files {
        let c = compile(file);
        assert!(!c.has_errors(), "{}: {:?}", file.display(), c.diagnostics);
        let module = c.module.as_ref().unwrap();
        for surface in &module.surfaces {
            surfaces += 1;
            let ir = print_surface(surface, Some(&c.sources));
            insta::assert_snapshot!(format!("ir-{}", surface.name), ir);
            assert!(interpret_everywhere(surface) > 2000);
        }
    }
    assert!(surfaces >= 9, "only {surfaces} surfaces in the library");
}
