//! `ppsl build FILE [--surface NAME] --emit KINDS [--reserve R] [-o PATH] [--format text|json]`: compiles
//! one surface and writes what is asked for: `ir` (the IR's text form, with source lines;
//! after specialization when `--set` is given, so that the values show); `microcode` (the
//! listing, which re-assembles, with each source line before its code), `stats` and
//! `gbuffer` (the G-buffer layout) from the machine program made for the uniforms' defaults
//! or `--set` values on the `--machine`/`--bits`/... machine at `--output-bits`; `clif` (the
//! Cranelift IR of the JIT's shading function, headed by its plane layout: the same for
//! every `--set`, since uniforms are its arguments, though the values are still checked);
//! `memmap` (a PNG of pixel memory, bits × clocks with axes, one color per value, names,
//! spills and source lines, [`ppsl_runtime::memmap`]; alone, with `-o FILE.png`). `--reserve R`
//! compiles for the machine less its top R bits: the program a machine frame uses for this
//! binding (docs/frames.md). Several kinds in text with `-o PREFIX` go to one file each
//! ([`super::output::prefixed`]).

use std::path::{Path, PathBuf};

use ppsl_compiler::back::jit::clif_text;
use ppsl_compiler::diag::Code;
use ppsl_compiler::ir::print::print_surface;
use ppsl_compiler::ir::specialize::specialize;

use super::diagnostics::Reporter;
use super::error::{CliError, CliResult};
use super::inputs::{binding, compile_and_choose, machine_program_reserved};
use super::output::{is_stdout, prefixed, write_output};
use super::{BuildArgs, EmitKind, GlobalArgs, OutputFormat};

/// Runs the command.
pub fn run(args: &BuildArgs, global: &GlobalArgs, reporter: &Reporter) -> CliResult {
    let chosen = compile_and_choose(&args.file, args.surface.as_deref(), reporter)?;
    let (c, surface) = (chosen.compilation(), chosen.surface());
    if args.emit.contains(&EmitKind::Memmap)
        && (args.emit.len() > 1 || is_stdout(args.output.as_deref()))
    {
        return Err(CliError::usage(
            Code::BadOption,
            "`--emit memmap` writes a PNG: give it alone, with `-o FILE.png`",
        ));
    }
    // Every kind binds the surface, so a bad `--set` is refused whatever is emitted.
    let bound = binding(surface, &c.sources, reporter, &global.set)?;
    let needs_machine = args.emit.iter().any(|k| {
        matches!(
            k,
            EmitKind::Microcode | EmitKind::Stats | EmitKind::Gbuffer | EmitKind::Memmap
        )
    });
    let program = if needs_machine {
        Some(machine_program_reserved(
            surface,
            &c.sources,
            reporter,
            global,
            args.reserve,
        )?)
    } else {
        None
    };
    let json = args.format == OutputFormat::Json;
    // (kind, text) in the order asked for.
    let mut parts: Vec<(EmitKind, String)> = Vec::new();
    let mut doc = serde_json::Map::new();
    for &kind in &args.emit {
        let text = match (kind, &program) {
            (EmitKind::Ir, _) => {
                let shown = if global.set.is_empty() {
                    surface.clone()
                } else {
                    specialize(surface, &bound)
                };
                print_surface(&shown, Some(&c.sources))
            }
            (EmitKind::Microcode, Some(mp)) => mp.listing(Some(&c.sources)),
            (EmitKind::Stats, Some(mp)) => {
                if json {
                    if let serde_json::Value::Object(m) = mp.stats.to_json() {
                        doc.extend(m);
                    }
                    continue;
                }
                mp.stats.to_text()
            }
            (EmitKind::Gbuffer, Some(mp)) => {
                if json {
                    doc.insert("gbuffer".into(), mp.gbuffer.to_json(&surface.name));
                    continue;
                }
                mp.gbuffer.to_text(&surface.name)
            }
            (EmitKind::Memmap, Some(mp)) => {
                let path = args.output.as_deref().unwrap_or(Path::new("memmap.png"));
                let machine = super::inputs::machine(global, reporter)?;
                let picture = ppsl_runtime::memmap::render(mp, &machine, Some(&c.sources));
                return ppsl_runtime::picture::save_png(&picture, path)
                    .map_err(|e| CliError::io(path, "write", e));
            }
            (EmitKind::Clif, _) => clif_text(surface).map_err(|e| CliError::Input {
                // The front end's IR failed the JIT's checks: a compiler bug, not the
                // user's; say what failed rather than panic.
                code: None,
                message: format!("cannot generate CLIF for `{}`: {e}", surface.name),
            })?,
            (_, None) => unreachable!("the machine program is made for every kind that needs it"),
        };
        if json {
            doc.insert(emit_name(kind).into(), text.into());
        } else {
            parts.push((kind, text));
        }
    }
    if json {
        return write_output(
            args.output.as_deref(),
            &format!("{}\n", serde_json::Value::Object(doc)),
        );
    }
    match args.output.as_deref() {
        Some(prefix) if parts.len() > 1 && !is_stdout(Some(prefix)) => {
            for (kind, text) in &parts {
                let path: PathBuf = prefixed(prefix, &surface.name, emit_name(*kind));
                write_output(Some(&path), text)?;
            }
            Ok(())
        }
        path => {
            let all: String = parts.into_iter().map(|(_, t)| t).collect();
            write_output(path, &all)
        }
    }
}

fn emit_name(kind: EmitKind) -> &'static str {
    match kind {
        EmitKind::Ir => "ir",
        EmitKind::Microcode => "microcode",
        EmitKind::Stats => "stats",
        EmitKind::Clif => "clif",
        EmitKind::Gbuffer => "gbuffer",
        EmitKind::Memmap => "memmap",
    }
}
