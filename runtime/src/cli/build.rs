//! `ppsl build FILE [--surface NAME] --emit KINDS [-o PATH] [--format text|json]`: compiles
//! one surface and writes what is asked for: `ir` (the IR's text form, with source lines);
//! `microcode` (the listing, which re-assembles, with each source line before its code),
//! `stats` (docs/cli.md's fields) and `gbuffer` (the G-buffer layout) from the machine program
//! made for the uniforms' defaults or `--set` values on the `--machine`/`--bits`/... machine
//! at `--output-bits`; `clif` (the Cranelift IR of the JIT's shading function, headed by its
//! plane layout: the same for every `--set`, since uniforms are arguments). `memmap` (a PNG of pixel
//! memory, bits × time, one color per value; alone, with `-o FILE.png`).

use std::path::Path;

use ppsl_compiler::Compilation;
use ppsl_compiler::analysis::Accuracy;
use ppsl_compiler::back::jit::clif_text;
use ppsl_compiler::back::pxpl::{MachineProgram, compile_machine_textured};
use ppsl_compiler::diag::{Code, Diagnostic};
use ppsl_compiler::interp::TextureTable;
use ppsl_compiler::ir::Surface;
use ppsl_compiler::ir::View;
use ppsl_compiler::ir::binding::{Binding, parse_set};
use ppsl_compiler::ir::print::print_surface;
use ppsl_compiler::span::{FileId, Span};

use super::diagnostics::{Reporter, compile_and_choose};
use super::{BuildArgs, EXIT_INPUT, EXIT_OK, EXIT_USAGE, EmitKind, GlobalArgs, OutputFormat};

pub fn run(args: &BuildArgs, global: &GlobalArgs) -> u8 {
    let reporter = Reporter::new(global);
    let chosen = match compile_and_choose(&args.file, args.surface.as_deref(), &reporter) {
        Ok(chosen) => chosen,
        Err(code) => return code,
    };
    let (c, surface) = (&chosen.compilation, chosen.surface());
    if args.emit.contains(&EmitKind::Memmap) && (args.emit.len() > 1 || args.output.is_none()) {
        eprintln!("ppsl: `--emit memmap` writes a PNG: give it alone, with `-o FILE.png`");
        return EXIT_USAGE;
    }
    let needs_machine = args.emit.iter().any(|k| {
        matches!(
            k,
            EmitKind::Microcode | EmitKind::Stats | EmitKind::Gbuffer | EmitKind::Memmap
        )
    });
    let program = if needs_machine {
        match machine_program(surface, c, &reporter, global) {
            Ok(p) => Some(p),
            Err(code) => return code,
        }
    } else {
        None
    };
    let json = args.format == OutputFormat::Json;
    let mut out = String::new();
    let mut doc = serde_json::Map::new();
    for kind in &args.emit {
        match (kind, &program) {
            (EmitKind::Ir, _) => {
                let text = print_surface(surface, Some(&c.sources));
                if json {
                    doc.insert("ir".into(), text.into());
                } else {
                    out.push_str(&text);
                }
            }
            (EmitKind::Microcode, Some(mp)) => {
                let text = mp.listing(Some(&c.sources));
                if json {
                    doc.insert("microcode".into(), text.into());
                } else {
                    out.push_str(&text);
                }
            }
            (EmitKind::Stats, Some(mp)) => {
                if json {
                    if let serde_json::Value::Object(m) = mp.stats.to_json() {
                        doc.extend(m);
                    }
                } else {
                    out.push_str(&mp.stats.to_text());
                }
            }
            (EmitKind::Gbuffer, Some(mp)) => {
                if json {
                    doc.insert("gbuffer".into(), mp.gbuffer.to_json(&surface.name));
                } else {
                    out.push_str(&mp.gbuffer.to_text(&surface.name));
                }
            }
            (EmitKind::Memmap, Some(mp)) => {
                let path = args.output.as_deref().unwrap_or(Path::new("memmap.png"));
                return match crate::memmap::render(&mp.memmap).save(path) {
                    Ok(()) => EXIT_OK,
                    Err(e) => {
                        eprintln!("ppsl: cannot write `{}`: {e}", path.display());
                        EXIT_USAGE
                    }
                };
            }
            (EmitKind::Clif, _) => match clif_text(surface) {
                Ok(text) => {
                    if json {
                        doc.insert("clif".into(), text.into());
                    } else {
                        out.push_str(&text);
                    }
                }
                Err(e) => {
                    // The front end's IR failed the JIT's checks: a compiler bug, not the
                    // user's; say what failed rather than panic.
                    eprintln!("ppsl: cannot generate CLIF for `{}`: {e}", surface.name);
                    return EXIT_INPUT;
                }
            },
            (other, _) => {
                eprintln!("ppsl: `--emit {}` is not built yet", emit_name(*other));
                return EXIT_USAGE;
            }
        }
    }
    if json {
        out = format!("{}\n", serde_json::Value::Object(doc));
    }
    write_output(args.output.as_deref(), &out)
}

/// The machine program for the `--set` values (or defaults), the machine flags and
/// `--output-bits`; diagnostics are reported here.
pub(super) fn machine_program(
    surface: &Surface,
    c: &Compilation,
    reporter: &Reporter,
    global: &GlobalArgs,
) -> Result<MachineProgram, u8> {
    let machine = super::machine(global)?;
    let binding = binding(surface, c, reporter, global)?;
    let table = textures(surface, c, reporter, global, &binding)?;
    let target = target(global)?;
    match compile_machine_textured(
        surface,
        &binding,
        &table,
        &machine,
        &View::default(),
        target,
    ) {
        Ok(mp) => {
            for w in mp.warnings.iter() {
                reporter.emit(&c.sources, w);
            }
            Ok(mp)
        }
        Err(diags) => {
            for d in diags.iter() {
                reporter.emit(&c.sources, d);
            }
            Err(EXIT_INPUT)
        }
    }
}

/// The binding of the `--set` values (or the defaults); errors are reported here.
pub(super) fn binding(
    surface: &Surface,
    c: &Compilation,
    reporter: &Reporter,
    global: &GlobalArgs,
) -> Result<Binding, u8> {
    let mut overrides = Vec::new();
    let mut bad = false;
    for text in &global.set {
        match parse_set(surface, text) {
            Ok(o) => overrides.push(o),
            Err(e) => {
                report_binding(c, reporter, &e);
                bad = true;
            }
        }
    }
    if bad {
        return Err(EXIT_INPUT);
    }
    Binding::new(surface, &overrides).map_err(|errors| {
        for e in &errors {
            report_binding(c, reporter, e);
        }
        EXIT_INPUT
    })
}

/// The textures of the `--texture` flags, the default test texture for the others
/// ([`crate::textures`]); errors (E0606) are reported here, at the texture parameter.
pub(super) fn textures(
    surface: &Surface,
    c: &Compilation,
    reporter: &Reporter,
    global: &GlobalArgs,
    binding: &Binding,
) -> Result<TextureTable, u8> {
    let mut given = Vec::new();
    let mut bad = false;
    for text in &global.texture {
        let Some((name, file)) = text.split_once('=') else {
            eprintln!("error[E0606]: `--texture {text}`: expected NAME=FILE.png");
            bad = true;
            continue;
        };
        let Some((p, param)) = surface
            .params
            .iter()
            .enumerate()
            .find(|(_, p)| p.name == name.trim())
        else {
            let d = Diagnostic::new(
                Code::BadTexture,
                surface.span,
                format!(
                    "`--texture {name}=…`: `{}` has no parameter `{name}`",
                    surface.name
                ),
            );
            reporter.emit(&c.sources, &d);
            bad = true;
            continue;
        };
        if param.ty != ppsl_compiler::ir::Type::Texture {
            let d = Diagnostic::new(
                Code::BadTexture,
                param.span,
                format!(
                    "`--texture {name}=…`: `{name}` is a `{}`, not a texture",
                    param.ty.as_str()
                ),
            )
            .with_label("not a texture");
            reporter.emit(&c.sources, &d);
            bad = true;
            continue;
        }
        match crate::textures::load_png(Path::new(file.trim())) {
            Ok(t) => given.push((p, t)),
            Err(e) => {
                let d = Diagnostic::new(Code::BadTexture, param.span, e.to_string())
                    .with_label("this texture")
                    .with_note("a texture is a PNG whose width and height are powers of two");
                reporter.emit(&c.sources, &d);
                bad = true;
            }
        }
    }
    if bad {
        return Err(EXIT_INPUT);
    }
    Ok(crate::textures::table(surface, binding, &given))
}

/// The compile target of `--output-bits`.
pub(super) fn target(global: &GlobalArgs) -> Result<Accuracy, u8> {
    let Ok(output_bits) = u8::try_from(global.output_bits) else {
        eprintln!("ppsl: `--output-bits {}` is too large", global.output_bits);
        return Err(EXIT_USAGE);
    };
    if !(1..=16).contains(&output_bits) {
        eprintln!("ppsl: `--output-bits` must be between 1 and 16");
        return Err(EXIT_USAGE);
    }
    Ok(Accuracy {
        output_bits,
        ..Accuracy::default()
    })
}

fn report_binding(
    c: &Compilation,
    reporter: &Reporter,
    e: &ppsl_compiler::ir::binding::BindingError,
) {
    match e.to_diagnostic() {
        Some(d) => reporter.emit(&c.sources, &d),
        None => eprintln!("error[{}]: {e}", e.code().as_str()),
    }
}

/// The surface `--surface` names, or the only one.
pub(super) fn choose_surface<'m>(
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

pub(super) fn write_output(path: Option<&Path>, text: &str) -> u8 {
    match path {
        None => {
            use std::io::Write as _;
            // A closed pipe (`| head`) is not an error of ours.
            match std::io::stdout().lock().write_all(text.as_bytes()) {
                Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
                    eprintln!("ppsl: cannot write the output: {e}");
                    EXIT_USAGE
                }
                _ => EXIT_OK,
            }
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
