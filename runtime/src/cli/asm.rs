//! `ppsl asm FILE.pxasm [--dump FIELD...]`: assembles hand-written microcode, runs it on one
//! region of the machine given by the global flags, prints its clocks and time at the model
//! clock, and dumps chosen fields of chosen pixels.

use std::path::Path;

use ppsl_compiler::arch::Machine;
use ppsl_compiler::arch::asm::assemble;
use ppsl_compiler::arch::isa::Program;

use super::{AsmArgs, EXIT_INPUT, EXIT_OK, EXIT_USAGE};
use crate::machine::Simulator;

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

/// Runs the command; returns the exit status.
pub fn run(machine: &Machine, args: &AsmArgs) -> u8 {
    let file = args.file.display().to_string();
    let text = match std::fs::read(&args.file) {
        Ok(bytes) => match String::from_utf8(bytes) {
            Ok(t) => t,
            Err(_) => {
                eprintln!("{file}: error: the file is not UTF-8");
                return EXIT_INPUT;
            }
        },
        Err(e) => {
            eprintln!("ppsl: cannot read {file}: {e}");
            return EXIT_USAGE;
        }
    };
    match assemble_and_run(machine, &file, &text, &args.dump) {
        Ok(out) => {
            print!("{out}");
            EXIT_OK
        }
        Err((code, msg)) => {
            eprint!("{msg}");
            code
        }
    }
}

/// The whole command on text: the report on success, else (exit status, diagnostics).
pub fn assemble_and_run(
    machine: &Machine,
    file: &str,
    text: &str,
    dumps: &[String],
) -> Result<String, (u8, String)> {
    let assembled = assemble(text).map_err(|errs| {
        let msg: String = errs
            .iter()
            .map(|e| {
                format!(
                    "{file}:{}:{}: error: {}\n",
                    e.span.line, e.span.col, e.message
                )
            })
            .collect();
        (EXIT_INPUT, msg)
    })?;
    let program = &assembled.program;
    if let Err(e) = program.validate(machine) {
        let line = assembled.lines.get(e.index).copied();
        let at = line.map_or(String::new(), |l| format!("{l}:1:"));
        return Err((
            EXIT_INPUT,
            format!("{file}:{at} error: {} (on this machine)\n", e.message),
        ));
    }
    let specs: Vec<DumpSpec> = dumps
        .iter()
        .map(|d| parse_dump(d, program))
        .collect::<Result<_, _>>()
        .map_err(|e| (EXIT_USAGE, format!("ppsl: --dump: {e}\n")))?;
    for s in &specs {
        if let DumpWhat::Bits { start, width, .. } = s.what
            && (width == 0 || width > 64 || start + width > machine.memory_bits)
        {
            return Err((
                EXIT_USAGE,
                format!(
                    "ppsl: --dump {}: bits {start}..{} are not a 1..=64-bit range inside memory (0..{})\n",
                    s.label,
                    start + width,
                    machine.memory_bits
                ),
            ));
        }
        if let Some((x, y)) = s.pixel
            && (x >= machine.array_width || y >= machine.array_height)
        {
            return Err((
                EXIT_USAGE,
                format!(
                    "ppsl: --dump {}@{x},{y}: the pixel is outside the {}x{} array\n",
                    s.label, machine.array_width, machine.array_height
                ),
            ));
        }
    }
    let mut sim = Simulator::new(machine);
    let clocks = sim
        .run(program)
        .map_err(|e| (EXIT_INPUT, format!("{file}: error: {e}\n")))?;
    let mut out = format!(
        "{}: {} operations, {clocks} clocks, {:.3} µs at {} MHz ({}x{} array, {} bits per pixel)\n",
        Path::new(file).display(),
        program.instrs.len(),
        machine.clocks_to_us(clocks),
        machine.clock_mhz,
        machine.array_width,
        machine.array_height,
        machine.memory_bits
    );
    for s in &specs {
        let values: Vec<i64> = match s.what {
            DumpWhat::Bits {
                start,
                width,
                signed,
            } => sim
                .read_field(start, width, signed)
                .map_err(|e| (EXIT_USAGE, format!("ppsl: --dump {}: {e}\n", s.label)))?,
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
