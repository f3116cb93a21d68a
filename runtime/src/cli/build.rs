//! `ppsl build FILE [--surface NAME] --emit KINDS [-o PATH]`: compiles one surface and writes
//! what is asked for: `--emit ir` (the IR's text form, with source lines) and `--emit clif`
//! (the Cranelift IR of the JIT's shading function, before Cranelift's optimizer, headed by
//! its plane layout; uniforms are arguments, so it is the same for every `--set`). The other
//! kinds report that they are not built yet.

use std::path::Path;

use ppsl_compiler::Compilation;
use ppsl_compiler::back::jit::clif_text;
use ppsl_compiler::diag::{Code, Diagnostic};
use ppsl_compiler::ir::Surface;
use ppsl_compiler::ir::print::print_surface;
use ppsl_compiler::span::{FileId, Span};

use super::diagnostics::{Reporter, compile_file};
use super::{BuildArgs, EXIT_INPUT, EXIT_OK, EXIT_USAGE, EmitKind, GlobalArgs};

pub fn run(args: &BuildArgs, global: &GlobalArgs) -> u8 {
    let reporter = Reporter::new(global);
    let c = match compile_file(&args.file) {
        Ok(c) => c,
        Err(message) => {
            eprintln!("{message}");
            return EXIT_USAGE;
        }
    };
    reporter.emit_all(&c);
    let Some(module) = &c.module else {
        return EXIT_INPUT;
    };
    let surface = match choose_surface(&c, &module.surfaces, args.surface.as_deref()) {
        Ok(s) => s,
        Err(d) => {
            reporter.emit(&c.sources, &d);
            return EXIT_INPUT;
        }
    };
    let mut out = String::new();
    for kind in &args.emit {
        match kind {
            EmitKind::Ir => out.push_str(&print_surface(surface, Some(&c.sources))),
            EmitKind::Clif => match clif_text(surface) {
                Ok(text) => out.push_str(&text),
                Err(e) => {
                    // The front end's IR failed the JIT's checks: a compiler bug, not the
                    // user's; say what failed rather than panic.
                    eprintln!("ppsl: cannot generate CLIF for `{}`: {e}", surface.name);
                    return EXIT_INPUT;
                }
            },
            other => {
                eprintln!("ppsl: `--emit {}` is not built yet", emit_name(*other));
                return EXIT_USAGE;
            }
        }
    }
    write_output(args.output.as_deref(), &out)
}

/// The surface `--surface` names, or the only one.
fn choose_surface<'m>(
    c: &Compilation,
    surfaces: &'m [Surface],
    name: Option<&str>,
) -> Result<&'m Surface, Diagnostic> {
    let root = Span::new(FileId(0), 0, 0);
    let names: Vec<String> = surfaces.iter().map(|s| format!("`{}`", s.name)).collect();
    let file = &c.sources.get(FileId(0)).name;
    match (name, surfaces) {
        (Some(name), _) => surfaces.iter().find(|s| s.name == name).ok_or_else(|| {
            let d = Diagnostic::new(
                Code::UnknownSurface,
                root,
                format!("`{file}` has no surface `{name}`"),
            );
            if names.is_empty() {
                d
            } else {
                d.with_note(format!("its surfaces: {}", names.join(", ")))
            }
        }),
        (None, [only]) => Ok(only),
        (None, []) => Err(Diagnostic::new(
            Code::UnknownSurface,
            root,
            format!("`{file}` has no surface"),
        )),
        (None, _) => Err(Diagnostic::new(
            Code::UnknownSurface,
            root,
            format!("`{file}` has {} surfaces", surfaces.len()),
        )
        .with_note(format!(
            "choose one with `--surface NAME`: {}",
            names.join(", ")
        ))),
    }
}

fn write_output(path: Option<&Path>, text: &str) -> u8 {
    match path {
        None => {
            print!("{text}");
            EXIT_OK
        }
        Some(p) => match std::fs::write(p, text) {
            Ok(()) => EXIT_OK,
            Err(e) => {
                eprintln!("ppsl: cannot write `{}`: {e}", p.display());
                EXIT_USAGE
            }
        },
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
