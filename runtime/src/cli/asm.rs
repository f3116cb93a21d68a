//! `ppsl asm FILE.pxasm [--dump FIELD...]`: assembles hand-written microcode, runs it on one
//! region of the machine given by the global flags, prints its clocks and time at the model
//! clock, and dumps chosen fields of chosen pixels.

use std::path::Path;

use ppsl_compiler::arch::Machine;
use ppsl_compiler::arch::asm::assemble;
use ppsl_compiler::arch::isa::Program;

use ppsl_compiler::diag::{Code, Diagnostic};
use ppsl_compiler::span::{FileId, SourceMap, Span};

use super::AsmArgs;
use super::diagnostics::Reporter;
use super::error::{CliError, CliResult};
use super::output::print;
use ppsl_runtime::machine::Simulator;

/// What one `--dump` asks for.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DumpSpec {
    /// How to print it (the text given, without the pixel).
    pub label: String,
    pub what: DumpWhat,
    /// One pixel (column, row), or every pixel.
    pub pixel: Option<(u32, u32)>,
}

/// The bits a dump shows.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DumpWhat {
    Bits {
        start: u32,
        width: u32,
        signed: bool,
    },
    Enable,
}

/// Parses a `--dump` argument against the program's fields.
pub fn parse_dump(text: &str, program: &Program) -> Result<DumpSpec, String> {
    let (name, pixel) = match text.split_once('@') {
        Some((name, at)) => {
            let (x, y) = at
                .split_once(',')
                .ok_or_else(|| format!("`{at}` in `{text}` is not a pixel X,Y"))?;
            let num = |s: &str| {
                s.trim()
                    .parse::<u32>()
                    .map_err(|_| format!("`{s}` in `{text}` is not a pixel coordinate"))
            };
            (name, Some((num(x)?, num(y)?)))
        }
        None => (text, None),
    };
    let what = if name == "e" {
        DumpWhat::Enable
    } else if let Some((start, width)) = name.split_once(':') {
        let (width, signed) = match width.strip_suffix('s') {
            Some(w) => (w, true),
            None => (width, false),
        };
        let start = start
            .parse::<u32>()
            .map_err(|_| format!("`{start}` in `{text}` is not a bit number"))?;
        let width = width
            .parse::<u32>()
            .map_err(|_| format!("`{width}` in `{text}` is not a width"))?;
        DumpWhat::Bits {
            start,
            width,
            signed,
        }
    } else {
        let f = program.field(name).ok_or_else(|| {
            let known: Vec<&str> = program.fields.iter().map(|f| f.name.as_str()).collect();
            format!(
                "no field `{name}` in the program (its fields: {}; or use START:WIDTH)",
                if known.is_empty() {
                    "none".to_string()
                } else {
                    known.join(", ")
                }
            )
        })?;
        DumpWhat::Bits {
            start: f.start as u32,
            width: f.width as u32,
            signed: f.signed,
        }
    };
    Ok(DumpSpec {
        label: name.to_string(),
        what,
        pixel,
    })
}

/// Runs the command: assembly errors are diagnostics at their place in the file (E1105),
/// a bad `--dump` is bad usage.
pub fn run(machine: &Machine, args: &AsmArgs, reporter: &Reporter) -> CliResult {
    let name = args.file.display().to_string();
    if args.file.is_dir() {
        return Err(CliError::io(&args.file, "read", "it is a directory"));
    }
    let bytes = std::fs::read(&args.file).map_err(|e| CliError::io(&args.file, "read", e))?;
    let mut sources = SourceMap::new();
    let Ok(text) = String::from_utf8(bytes) else {
        let file = sources.add_text(name, "");
        let d = Diagnostic::new(
            Code::NotUtf8,
            Span::new(file, 0, 0),
            "the file is not UTF-8",
        );
        reporter.emit(&sources, &d);
        return Err(CliError::Reported);
    };
    let file = sources.add_text(name.clone(), text.clone());
    match assemble_and_run(machine, &name, &text, &args.dump) {
        Ok(out) => print(&out),
        Err(AsmFailure::Errors(errors)) => {
            let diags: Vec<Diagnostic> = errors
                .iter()
                .map(|(place, message)| {
                    let span = place.map_or(Span::new(file, 0, 0), |p| span_of(&sources, file, p));
                    Diagnostic::new(Code::BadMicrocode, span, message.clone())
                })
                .collect();
            let _ = reporter.emit_all(&sources, &diags);
            Err(CliError::Reported)
        }
        Err(AsmFailure::Usage(message)) => Err(CliError::usage(Code::BadOption, message)),
    }
}

/// Where an assembly error is: 1-based line and the 1-based columns it covers.
pub type AsmPlace = (u32, u32, u32);

/// Why `asm` did not run: errors in the file (each at its place when it has one), or a bad
/// `--dump`.
#[derive(Debug, Clone, PartialEq)]
pub enum AsmFailure {
    Errors(Vec<(Option<AsmPlace>, String)>),
    Usage(String),
}

/// The byte span of a line and column range of `file`.
fn span_of(sources: &SourceMap, file: FileId, (line, col, end_col): AsmPlace) -> Span {
    let f = sources.get(file);
    let start_of_line = f
        .line_starts()
        .get(line.saturating_sub(1) as usize)
        .copied()
        .unwrap_or(f.text.len());
    let rest = &f.text[start_of_line..];
    let line_text = rest.split('\n').next().unwrap_or_default();
    let byte = |col: u32| {
        line_text
            .char_indices()
            .nth(col.saturating_sub(1) as usize)
            .map_or(line_text.len(), |(i, _)| i)
    };
    let start = byte(col);
    let end = byte(end_col.max(col + 1)).max(start);
    Span::new(file, start_of_line + start, start_of_line + end)
}

/// The whole command on text: the report on success, else why not.
pub fn assemble_and_run(
    machine: &Machine,
    file: &str,
    text: &str,
    dumps: &[String],
) -> Result<String, AsmFailure> {
    let assembled = assemble(text).map_err(|errs| {
        AsmFailure::Errors(
            errs.iter()
                .map(|e| {
                    (
                        Some((e.span.line, e.span.col, e.span.end_col)),
                        e.message.clone(),
                    )
                })
                .collect(),
        )
    })?;
    let program = &assembled.program;
    if let Err(e) = program.validate(machine) {
        let line = assembled.lines.get(e.index).copied();
        return Err(AsmFailure::Errors(vec![(
            line.map(|l| (l, 1, u32::MAX)),
            format!("{} (on this machine)", e.message),
        )]));
    }
    let specs: Vec<DumpSpec> = dumps
        .iter()
        .map(|d| parse_dump(d, program))
        .collect::<Result<_, _>>()
        .map_err(|e| AsmFailure::Usage(format!("--dump: {e}")))?;
    for s in &specs {
        if let DumpWhat::Bits { start, width, .. } = s.what
            && (width == 0 || width > 64 || start + width > machine.memory_bits)
        {
            return Err(AsmFailure::Usage(format!(
                "--dump {}: bits {start}..{} are not a 1..=64-bit range inside memory (0..{})",
                s.label,
                start + width,
                machine.memory_bits
            )));
        }
        if let Some((x, y)) = s.pixel
            && (x >= machine.array_width || y >= machine.array_height)
        {
            return Err(AsmFailure::Usage(format!(
                "--dump {}@{x},{y}: the pixel is outside the {}x{} array",
                s.label, machine.array_width, machine.array_height
            )));
        }
    }
    let mut sim = Simulator::new(machine);
    let clocks = sim
        .run(program)
        .map_err(|e| AsmFailure::Errors(vec![(None, format!("the simulator stopped: {e}"))]))?;
    let mut out = format!(
        "{}: {} operations, {clocks} clocks, {:.3} µs at {} MHz ({}x{} array, {} per pixel)\n",
        Path::new(file).display(),
        program.instrs.len(),
        machine.clocks_to_us(clocks),
        machine.clock_mhz,
        machine.array_width,
        machine.array_height,
        ppsl_compiler::diag::plural(machine.memory_bits, "bit")
    );
    for s in &specs {
        let values: Vec<i64> = match s.what {
            DumpWhat::Bits {
                start,
                width,
                signed,
            } => sim
                .read_field(start, width, signed)
                .map_err(|e| AsmFailure::Usage(format!("--dump {}: {e}", s.label)))?,
            DumpWhat::Enable => sim.read_enable().into_iter().map(i64::from).collect(),
        };
        let w = machine.array_width as usize;
        match s.pixel {
            Some((x, y)) => {
                out += &format!(
                    "{}@{x},{y} = {}\n",
                    s.label,
                    values[y as usize * w + x as usize]
                );
            }
            None if machine.array_width <= 16 && machine.array_height <= 16 => {
                out += &format!("{}:\n", s.label);
                for row in values.chunks(w) {
                    let cells: Vec<String> = row.iter().map(|v| format!("{v:>5}")).collect();
                    out += &format!("{}\n", cells.join(""));
                }
            }
            None => {
                let min = values.iter().min().copied().unwrap_or(0);
                let max = values.iter().max().copied().unwrap_or(0);
                let first: Vec<String> = values.iter().take(8).map(|v| v.to_string()).collect();
                out += &format!(
                    "{}: {} pixels, min {min}, max {max}; row 0 begins {} ...\n",
                    s.label,
                    values.len(),
                    first.join(" ")
                );
            }
        }
    }
    Ok(out)
}
