//! What the commands take in, shared by all of them: the shader file named on the command
//! line (a path, or `-` for standard input), the surface to work on, the `--set` binding,
//! the `--texture` images, `--output-bits` and the machine of `--machine` and its flags.
//! The work is the embedding API's ([`ppsl_runtime::api::ShaderFile`] and its functions); each
//! helper here reads the flags, reports what is wrong through the [`Reporter`] and returns a
//! [`CliError`].

use std::io::Read as _;
use std::path::Path;

use ppsl_compiler::Compilation;
use ppsl_compiler::analysis::Accuracy;
use ppsl_compiler::arch::{Machine, MachineError, MachineOverrides};
use ppsl_compiler::back::pxpl::MachineProgram;
use ppsl_compiler::diag::{Code, Diagnostic, Diagnostics, Severity};
use ppsl_compiler::driver::{Compiler, FsLoader};
use ppsl_compiler::interp::TextureTable;
use ppsl_compiler::ir::Surface;
use ppsl_compiler::ir::binding::{Binding, BindingError};
use ppsl_compiler::span::{SourceMap, Span};

use super::GlobalArgs;
use super::diagnostics::Reporter;
use super::error::{CliError, CliResult};
use ppsl_runtime::Error;
use ppsl_runtime::api::{self, ShaderFile};

/// The name that stands for standard input where a FILE is expected.
pub const STDIN: &str = "-";

/// Compiles the shader file `path` (`-`: standard input, its imports relative to the current
/// directory) through [`api::compile_path`]. A file that cannot be read at all (missing, a
/// directory, no permission) is a usage error, not a diagnostic.
pub fn compile_file(path: &Path) -> CliResult<Compilation> {
    if path.as_os_str() == STDIN {
        let mut bytes = Vec::new();
        std::io::stdin()
            .read_to_end(&mut bytes)
            .map_err(|e| CliError::io(Path::new("<stdin>"), "read", e))?;
        let base = std::env::current_dir().unwrap_or_default();
        return Ok(Compiler::new(FsLoader).compile_bytes_in("<stdin>", None, &base, &bytes));
    }
    api::compile_path(path).map_err(|e| match e {
        Error::Read { path, message } => CliError::io(&path, "read", message),
        other => CliError::Input {
            code: None,
            message: other.to_string(),
        },
    })
}

/// Prints the diagnostics of an API error (the binding errors of [`Error::Binding`] as
/// `--set` reports them) and returns [`CliError::Reported`]; an error without diagnostics
/// is a message with its code.
pub fn report(reporter: &Reporter, sources: &SourceMap, e: Error) -> CliError {
    match e {
        Error::Binding { errors, .. } => {
            for e in &errors {
                report_binding(sources, reporter, e);
            }
            CliError::Reported
        }
        Error::Read { path, message } => CliError::io(&path, "read", message),
        e => match e.diagnostics() {
            Some((diagnostics, sources)) => {
                let _ = reporter.emit_all(sources, diagnostics);
                CliError::Reported
            }
            None => CliError::Input {
                code: None,
                message: e.to_string(),
            },
        },
    }
}

/// What `build`, `profile` and `validate` start with: compiles `path`, prints its
/// diagnostics, and picks the surface `wanted` (or the file's only one).
pub fn compile_and_choose(
    path: &Path,
    wanted: Option<&str>,
    reporter: &Reporter,
) -> CliResult<ShaderFile> {
    let c = compile_file(path)?;
    // The compile's own diagnostics first, as they come (with `--deny-warnings` a warning
    // stops here); the API's error then holds them followed by the choice's.
    reporter.emit_all(&c.sources, &c.diagnostics)?;
    let compiled = c.diagnostics.iter().count();
    match ShaderFile::from_compilation(c, wanted) {
        Ok((file, _already_reported)) => Ok(file),
        Err(e) => {
            if let Some((diagnostics, sources)) = e.diagnostics() {
                for d in diagnostics.iter().skip(compiled) {
                    reporter.emit(sources, d);
                }
            }
            Err(CliError::Reported)
        }
    }
}

/// The binding of the `--set` values (or the defaults) for `surface`; errors and the W0001
/// warning of a `unit` value that is not of unit length are reported here.
pub fn binding(
    surface: &Surface,
    sources: &SourceMap,
    reporter: &Reporter,
    set: &[String],
) -> CliResult<Binding> {
    let binding = api::bind_set(surface, set).map_err(|e| report(reporter, sources, e))?;
    let warnings: Vec<Diagnostic> = binding
        .warnings()
        .iter()
        .map(|w| w.to_diagnostic())
        .collect();
    reporter.emit_all(sources, &warnings)?;
    Ok(binding)
}

/// `check`'s use of `--set`: each value is checked against every surface of the file that
/// has a uniform of its name (the first error per file is enough to fail). Returns the
/// names some surface had, so that the caller can report those that none of the files has.
pub fn check_set(
    surfaces: &[Surface],
    sources: &SourceMap,
    reporter: &Reporter,
    set: &[String],
) -> (Vec<String>, CliResult) {
    let mut known = Vec::new();
    let mut result = Ok(());
    for surface in surfaces {
        let mine: Vec<String> = set
            .iter()
            .filter(|text| {
                let name = text
                    .split_once('=')
                    .map_or(text.as_str(), |(n, _)| n)
                    .trim();
                let has = surface.param_index(name).is_some();
                if has {
                    known.push(name.to_string());
                }
                has || !text.contains('=')
            })
            .cloned()
            .collect();
        if let Err(e) = binding(surface, sources, reporter, &mine) {
            result = Err(e);
        }
    }
    (known, result)
}

fn report_binding(sources: &SourceMap, reporter: &Reporter, e: &BindingError) {
    match e.to_diagnostic() {
        Some(d) => reporter.emit(sources, &d),
        None => reporter.message(Severity::Error, Some(e.code()), &format!("--set: {e}")),
    }
}

/// The textures of the `--texture` flags, the default test texture for the others
/// ([`ppsl_runtime::textures`]); errors (E0606) are reported here, at the texture parameter.
pub fn textures(
    surface: &Surface,
    sources: &SourceMap,
    reporter: &Reporter,
    global: &GlobalArgs,
    binding: &Binding,
) -> CliResult<TextureTable> {
    let mut files = Vec::new();
    let mut bad = false;
    for text in &global.texture {
        let Some((name, file)) = text.split_once('=') else {
            reporter.message(
                Severity::Error,
                Some(Code::BadTexture),
                &format!("`--texture {text}`: expected NAME=FILE.png"),
            );
            bad = true;
            continue;
        };
        files.push((name.trim(), Path::new(file.trim())));
    }
    let table = api::load_textures(surface, sources, binding, &files)
        .map_err(|e| report(reporter, sources, e))?;
    if bad {
        return Err(CliError::Reported);
    }
    Ok(table)
}

/// Refuses `--set` and `--texture` for a command that binds no shader of the user's (`asm`,
/// `bench`): silently ignoring them would look like they had been applied.
pub fn refuse_bindings(global: &GlobalArgs, command: &str) -> CliResult {
    for (flag, given) in [("--set", &global.set), ("--texture", &global.texture)] {
        if let Some(first) = given.first() {
            return Err(CliError::usage(
                Code::BadOption,
                format!(
                    "`{flag} {first}`: `{command}` takes no {flag}: it binds no shader's parameters"
                ),
            ));
        }
    }
    Ok(())
}

/// The one value of a machine or output flag that takes a list only in `bench sweep`
/// (`None` when the flag is not given); a list anywhere else is refused, since a command
/// that runs on one machine would otherwise pick one of them silently.
pub fn one<T: Clone + std::fmt::Display>(values: &[T], flag: &str) -> CliResult<Option<T>> {
    match values {
        [] => Ok(None),
        [v] => Ok(Some(v.clone())),
        _ => {
            let list: Vec<String> = values.iter().map(T::to_string).collect();
            Err(CliError::usage(
                Code::BadOption,
                format!(
                    "`{flag} {}`: one value here (a list is for `bench sweep`)",
                    list.join(",")
                ),
            ))
        }
    }
}

/// The output precision of `--output-bits` (8 without it), not yet range-checked.
pub fn output_bits(global: &GlobalArgs) -> CliResult<u32> {
    Ok(one(&global.output_bits, "--output-bits")?.unwrap_or(8))
}

/// The accuracy target of `--output-bits` (1..=16).
pub fn target(global: &GlobalArgs) -> CliResult<Accuracy> {
    accuracy(output_bits(global)?)
}

/// The accuracy target of `output_bits` output bits (1..=16), or the usage error of
/// `--output-bits` outside that range.
pub fn accuracy(output_bits: u32) -> CliResult<Accuracy> {
    match u8::try_from(output_bits) {
        Ok(output_bits) if (1..=16).contains(&output_bits) => Ok(Accuracy {
            output_bits,
            ..Accuracy::default()
        }),
        _ => Err(CliError::usage(
            Code::BadOption,
            format!("`--output-bits {output_bits}`: the output precision must be 1 to 16 bits"),
        )),
    }
}

/// The machine of the global options: `--machine FILE` (or Pixel-Planes 5) with the flag
/// overrides applied. A machine file's errors are diagnostics at their line in it (E1102).
pub fn machine(global: &GlobalArgs, reporter: &Reporter) -> CliResult<Machine> {
    let base = match &global.machine {
        Some(path) => load_machine(path, reporter)?,
        None => Machine::default(),
    };
    let overrides = MachineOverrides {
        bits: one(&global.bits, "--bits")?,
        array: one(&global.array, "--array")?,
        renderers: one(&global.renderers, "--renderers")?,
        clock_mhz: global.clock_mhz,
    };
    apply(base, &overrides)
}

/// `base` with `overrides` applied, a bad value the usage error of its flag.
pub fn apply(base: Machine, overrides: &MachineOverrides) -> CliResult<Machine> {
    base.apply_overrides(overrides).map_err(|e| {
        let message = match e {
            MachineError::Invalid { field, message } => {
                format!("{}: {message}", flag_of_field(field))
            }
            other => other.to_string(),
        };
        CliError::usage(Code::BadOption, message)
    })
}

/// The flag that sets a machine field.
fn flag_of_field(field: &str) -> &str {
    match field {
        "memory_bits" => "--bits",
        "array_width" | "array_height" => "--array",
        "renderers" => "--renderers",
        "clock_mhz" => "--clock-mhz",
        other => other,
    }
}

/// Reads a machine file; what is wrong in it is a diagnostic at its place (E1102).
pub fn load_machine(path: &Path, reporter: &Reporter) -> CliResult<Machine> {
    if path.is_dir() {
        return Err(CliError::io(path, "read", "it is a directory"));
    }
    let text = std::fs::read_to_string(path).map_err(|e| CliError::io(path, "read", e))?;
    let mut sources = SourceMap::new();
    let file = sources.add_text(path.display().to_string(), text.clone());
    let error = match toml::from_str::<Machine>(&text) {
        Ok(machine) => match machine.validate() {
            Ok(()) => return Ok(machine),
            Err(MachineError::Invalid { field, message }) => {
                let span = key_span(&text, field)
                    .map_or(Span::new(file, 0, 0), |r| Span::new(file, r.start, r.end));
                Diagnostic::new(
                    Code::BadMachineFile,
                    span,
                    format!("bad machine field `{field}`: {message}"),
                )
            }
            Err(other) => Diagnostic::new(
                Code::BadMachineFile,
                Span::new(file, 0, 0),
                other.to_string(),
            ),
        },
        Err(e) => {
            let span = e.span().unwrap_or(0..0);
            Diagnostic::new(
                Code::BadMachineFile,
                Span::new(file, span.start, span.end),
                format!("bad machine file: {}", e.message().trim_end()),
            )
            .with_note(format!("the fields: {}", MACHINE_FIELDS.join(", ")))
        }
    };
    reporter.emit(&sources, &error);
    Err(CliError::Reported)
}

/// Every field of a machine file, for the note under an unknown one.
pub const MACHINE_FIELDS: &[&str] = &[
    "array_width",
    "array_height",
    "memory_bits",
    "backing_store_bits",
    "block_bits",
    "clock_mhz",
    "renderers",
    "screen_width",
    "screen_height",
    "qee_setup_clocks",
    "qee_word_bits",
    "qee_coeff_bits",
    "block_transfer_clocks",
    "overlap_transfers",
];

/// The byte range of the value of `key = …` in a flat TOML file.
fn key_span(text: &str, key: &str) -> Option<std::ops::Range<usize>> {
    let mut offset = 0;
    for line in text.split_inclusive('\n') {
        let trimmed = line.trim_start();
        if let Some(rest) = trimmed.strip_prefix(key)
            && rest.trim_start().starts_with('=')
        {
            let start = offset + (line.len() - trimmed.len());
            return Some(start..offset + line.trim_end().len());
        }
        offset += line.len();
    }
    None
}

/// The machine program of `surface` for the `--set` values (or defaults), the machine
/// flags and `--output-bits`, its warnings reported.
pub fn machine_program(
    surface: &Surface,
    sources: &SourceMap,
    reporter: &Reporter,
    global: &GlobalArgs,
) -> CliResult<MachineProgram> {
    machine_program_reserved(surface, sources, reporter, global, 0)
}

/// [`machine_program`] on the machine less its top `reserve` bits (`build --reserve R`).
pub fn machine_program_reserved(
    surface: &Surface,
    sources: &SourceMap,
    reporter: &Reporter,
    global: &GlobalArgs,
    reserve: u32,
) -> CliResult<MachineProgram> {
    match compile_for_machine_reserved(surface, sources, reporter, global, reserve)? {
        Ok(mp) => {
            reporter.emit_all(sources, &mp.warnings)?;
            Ok(mp)
        }
        Err(diags) => {
            let _ = reporter.emit_all(sources, &diags);
            Err(CliError::Reported)
        }
    }
}

/// Compiles `surface` for the machine of the global options: the program, or the
/// diagnostics that refused it (neither reported yet). Errors in the options themselves are
/// the outer `Err`.
pub fn compile_for_machine(
    surface: &Surface,
    sources: &SourceMap,
    reporter: &Reporter,
    global: &GlobalArgs,
) -> CliResult<Result<MachineProgram, Diagnostics>> {
    compile_for_machine_reserved(surface, sources, reporter, global, 0)
}

/// [`compile_for_machine`] on the machine less its top `reserve` bits.
fn compile_for_machine_reserved(
    surface: &Surface,
    sources: &SourceMap,
    reporter: &Reporter,
    global: &GlobalArgs,
    reserve: u32,
) -> CliResult<Result<MachineProgram, Diagnostics>> {
    let machine = machine(global, reporter)?;
    let binding = binding(surface, sources, reporter, &global.set)?;
    let table = textures(surface, sources, reporter, global, &binding)?;
    let target = target(global)?;
    let _progress = super::progress::Spinner::start(
        reporter,
        format!("compiling `{}` for the machine", surface.name),
    );
    Ok(
        match api::machine_program_reserved(
            surface,
            sources,
            &binding,
            &table,
            &machine,
            &ppsl_compiler::ir::View::default(),
            reserve,
            target,
        ) {
            Ok(mp) => Ok(mp),
            Err(Error::Refused { diagnostics, .. }) => Err(diagnostics),
            Err(e) => return Err(report(reporter, sources, e)),
        },
    )
}
