//! The machine code of the shader library, snapshotted so that a change that moves clocks or
//! bits shows in review: for every surface in `shaders/` (at its uniforms' defaults on
//! Pixel-Planes 5, 8-bit outputs) that compiles on the machine, its microcode listing (with
//! source lines), its stats (`ppsl build --emit stats`) and its per-line profile with the cost
//! floor (`ppsl profile`); for every one that does not, the
//! rendered diagnostics of the refusal. A surface with textures is compiled with the CLI's
//! default 64×64 test texture for its stats (its listing, about 180,000 instructions, is not
//! kept), and with the 8×8 test pattern (85 texels) for a listing of reviewable size. Also
//! the work of the fraction-bit search that chose each program's formats (op-rule
//! evaluations, `Plan::search_evaluations`), one table: a change that makes the search do
//! more shows there, where a compile-time figure could not be tested.

use std::path::{Path, PathBuf};

use ppsl_compiler::analysis::Accuracy;
use ppsl_compiler::arch::Machine;
use ppsl_compiler::back::pxpl::{MachineProgram, compile_machine_textured};
use ppsl_compiler::diag::render;
use ppsl_compiler::interp::{MipTexture, TextureTable};
use ppsl_compiler::ir::View;
use ppsl_compiler::ir::binding::Binding;
use ppsl_compiler::span::{FileId, SourceMap};

/// The library's files, relative to this crate (the test's working directory), so rendered
/// paths do not depend on where the workspace lives.
fn shader_files() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shaders");
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("shaders/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "ppsl"))
        .map(|p| Path::new("../shaders").join(p.file_name().unwrap()))
        .collect();
    files.sort();
    files
}

#[test]
fn every_library_shader_snapshots_its_microcode_and_stats_or_its_refusal() {
    let mut on_machine = Vec::new();
    let mut work = String::new();
    for file in shader_files() {
        let c = ppsl_compiler::compile_path(&file);
        assert!(!c.has_errors(), "{}: {:?}", file.display(), c.diagnostics);
        let module = c.module.as_ref().expect("a module");
        let stem = file.file_stem().unwrap().to_string_lossy().to_string();
        for surface in &module.surfaces {
            let binding = Binding::new(surface, &[]).expect("defaults bind");
            // A file's name once when its one surface has it (`phong__listing`).
            let name = if stem == surface.name {
                stem.clone()
            } else {
                format!("{stem}__{}", surface.name)
            };
            let compile = |table: &TextureTable| {
                compile_machine_textured(
                    surface,
                    &binding,
                    table,
                    &Machine::default(),
                    &View::default(),
                    Accuracy::default(),
                )
            };
            let textured = surface
                .params
                .iter()
                .any(|p| p.ty == ppsl_compiler::ir::Type::Texture);
            let table = ppsl_runtime::textures::table(surface, &binding, &[]);
            let compiled = compile(&table);
            if let Ok(mp) = &compiled {
                work.push_str(&format!("{name:<18} {}\n", mp.plan.search_evaluations));
            }
            match compiled {
                Ok(mp) if textured => {
                    insta::assert_snapshot!(format!("{name}__stats"), mp.stats.to_text());
                    profile(&name, &mp, &c.sources);
                    let small = TextureTable {
                        textures: vec![MipTexture::test_pattern(8, 8); table.textures.len()],
                    };
                    let mp = compile(&small).expect("compiles at 8×8 as at 64×64");
                    insta::assert_snapshot!(format!("{name}__8x8__stats"), mp.stats.to_text());
                    insta::assert_snapshot!(
                        format!("{name}__8x8__listing"),
                        mp.listing(Some(&c.sources))
                    );
                    on_machine.push(surface.name.clone());
                }
                Ok(mp) => {
                    insta::assert_snapshot!(format!("{name}__stats"), mp.stats.to_text());
                    profile(&name, &mp, &c.sources);
                    insta::assert_snapshot!(
                        format!("{name}__listing"),
                        mp.listing(Some(&c.sources))
                    );
                    on_machine.push(surface.name.clone());
                }
                Err(diags) => {
                    let text: String = diags
                        .iter()
                        .map(|d| render::to_text(&c.sources, d))
                        .collect();
                    assert!(!text.is_empty(), "{name}: refused without a diagnostic");
                    insta::assert_snapshot!(format!("{name}__refused"), text);
                }
            }
        }
    }
    assert!(on_machine.iter().any(|n| n == "phong"), "{on_machine:?}");
    assert!(on_machine.iter().any(|n| n == "textured"), "{on_machine:?}");
    insta::assert_snapshot!("search_work", work);
}

/// The per-line profile with its cost floor (`ppsl profile`), snapshotted; the floor is the
/// sum of the lines' floors, and no floor exceeds the clocks of the code it is the floor of.
fn profile(name: &str, mp: &MachineProgram, sources: &SourceMap) {
    let lines: u64 = mp.profile.iter().map(|p| p.floor).sum();
    assert_eq!(lines, mp.stats.floor_clocks, "{name}");
    assert!(mp.stats.floor_clocks > 0, "{name}: no floor");
    for p in &mp.profile {
        assert!(
            p.floor <= p.clocks,
            "{name}: floor {} above the {} clocks of {:?} ({:?})",
            p.floor,
            p.clocks,
            p.span,
            p.ops
        );
    }
    insta::assert_snapshot!(
        format!("{name}__profile"),
        mp.profile_text(sources, FileId(0))
    );
}
