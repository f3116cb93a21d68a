//! The `ppsl` command line (CLI.md): argument parsing with clap and dispatch to one module per
//! command. Exit codes: 0 success, 1 errors in the input, 2 bad usage, 3 validation violation.

mod build;
mod check;
mod diagnostics;
mod profile;
mod render;
mod validate;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand, ValueEnum};
use ppsl_compiler::arch::{Machine, MachineOverrides};

pub mod asm;
pub mod bench_compile;
pub mod bench_jit;
pub mod bench_paper;
pub mod bench_sim;

/// Exit status for success (warnings allowed).
pub const EXIT_OK: u8 = 0;
/// Exit status when the input has errors (diagnostics were printed).
pub const EXIT_INPUT: u8 = 1;
/// Exit status for bad usage: an unknown flag, an unreadable file named on the command line.
pub const EXIT_USAGE: u8 = 2;
/// Exit status when validation ran and found a violation.
pub const EXIT_VIOLATION: u8 = 3;

#[derive(Debug, Parser)]
#[command(
    name = "ppsl",
    version,
    about = "The Pixel-Planes shading language: compile shaders to bit-serial microcode and native code, render and validate",
    propagate_version = true
)]
pub struct Cli {
    #[command(flatten)]
    pub global: GlobalArgs,
    #[command(subcommand)]
    pub command: Command,
}

/// Options every command accepts, before or after the command name.
#[derive(Debug, Clone, Args)]
pub struct GlobalArgs {
    /// How diagnostics are written to stderr.
    #[arg(long, global = true, value_enum, default_value_t = ErrorFormat::Human)]
    pub error_format: ErrorFormat,
    /// When to color human output.
    #[arg(long, global = true, value_enum, default_value_t = ColorChoice::Auto)]
    pub color: ColorChoice,
    /// A uniform's value, NAME=VALUE (repeatable), e.g. `--set spec=32 --set L=0,0.6,0.8`.
    #[arg(long = "set", global = true, value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// A texture parameter's image, NAME=FILE.png (repeatable): 8-bit sRGB bytes taken as
    /// linear values byte/255, power-of-two sizes. A texture with none gets the default test
    /// texture: a 64×64 colored checker (8×8 squares; red rises with x, green with y, blue
    /// 224 on light squares, 32 on dark ones).
    #[arg(long = "texture", global = true, value_name = "NAME=FILE.png")]
    pub texture: Vec<String>,
    /// Output precision in bits per channel.
    #[arg(long, global = true, default_value_t = 8, value_name = "N")]
    pub output_bits: u32,
    /// A machine description (TOML); the flags below override its fields.
    #[arg(long, global = true, value_name = "FILE.toml")]
    pub machine: Option<PathBuf>,
    /// Bits of on-chip memory per pixel processor.
    #[arg(long, global = true, value_name = "N")]
    pub bits: Option<u32>,
    /// Array size of one renderer, WxH (e.g. 128x128).
    #[arg(long, global = true, value_name = "WxH")]
    pub array: Option<String>,
    /// Number of renderers.
    #[arg(long, global = true, value_name = "N")]
    pub renderers: Option<u32>,
    /// Clock of the pixel processors in MHz.
    #[arg(long, global = true, value_name = "F")]
    pub clock_mhz: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ErrorFormat {
    Human,
    Json,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ColorChoice {
    Auto,
    Always,
    Never,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum OutputFormat {
    Text,
    Json,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Parse and check shader files; silent on success except a summary line.
    Check(CheckArgs),
    /// Compile a surface and emit IR, microcode, stats, CLIF, the G-buffer layout or a memory map.
    Build(BuildArgs),
    /// Render a scene to a PNG.
    Render(RenderArgs),
    /// Run a shader through every oracle and compare.
    Validate(ValidateArgs),
    /// Benchmarks: the paper's table, the JIT, the simulator, the machine compiler's speed.
    Bench(BenchArgs),
    /// Print the source with clocks and bits per line.
    Profile(ProfileArgs),
    /// Assemble and run hand-written microcode on one region.
    Asm(AsmArgs),
}

#[derive(Debug, Args)]
pub struct CheckArgs {
    /// Shader files (.ppsl).
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
}

#[derive(Debug, Args)]
pub struct BuildArgs {
    /// The shader file.
    pub file: PathBuf,
    /// Which surface (may be omitted when the file has one).
    #[arg(long)]
    pub surface: Option<String>,
    /// What to emit, comma-separated: ir, microcode, stats, clif, gbuffer, memmap.
    #[arg(long, value_delimiter = ',', required = true)]
    pub emit: Vec<EmitKind>,
    /// Where to write (a file; for several kinds, a directory prefix). Default: stdout.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    #[arg(long, value_enum, default_value_t = OutputFormat::Text)]
    pub format: OutputFormat,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum EmitKind {
    Ir,
    Microcode,
    Stats,
    Clif,
    Gbuffer,
    Memmap,
}

#[derive(Debug, Args)]
pub struct RenderArgs {
    /// The scene file (.toml).
    pub scene: PathBuf,
    /// The PNG to write.
    #[arg(short, long, required = true)]
    pub output: PathBuf,
    #[arg(long, value_enum, default_value_t = Backend::Machine)]
    pub backend: Backend,
    /// Write frame statistics as JSON here.
    #[arg(long, value_name = "PATH.json")]
    pub stats: Option<PathBuf>,
    /// Threads for geometry and shading (default: one per core).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(usize))]
    pub threads: Option<usize>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Backend {
    Machine,
    Jit,
}

#[derive(Debug, Args)]
pub struct ValidateArgs {
    /// A shader file or a scene file (.toml).
    pub input: PathBuf,
    #[arg(long)]
    pub surface: Option<String>,
    /// Validate on N random inputs within the declared ranges (plus the range corners).
    #[arg(long, value_name = "N")]
    pub random: Option<usize>,
    #[arg(long, default_value_t = 1, value_name = "S")]
    pub seed: u64,
    /// Write a difference image here.
    #[arg(long, value_name = "OUT.png")]
    pub diff: Option<PathBuf>,
    #[arg(long, value_enum, default_value_t = OutputFormat::Text)]
    pub format: OutputFormat,
}

#[derive(Debug, Args)]
pub struct BenchArgs {
    #[arg(value_enum)]
    pub which: BenchKind,
    #[arg(long, value_enum, default_value_t = OutputFormat::Text)]
    pub format: OutputFormat,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum BenchKind {
    Paper,
    Jit,
    Sim,
    Compile,
}

#[derive(Debug, Args)]
pub struct ProfileArgs {
    pub file: PathBuf,
    #[arg(long)]
    pub surface: Option<String>,
}

#[derive(Debug, Args)]
#[command(after_help = "FIELD forms for --dump:\n  \
    NAME            a `.field` of the file, every pixel (a grid when the array is at most 16x16, else a summary)\n  \
    NAME@X,Y        that field at array column X, row Y\n  \
    START:WIDTH     bits START..START+WIDTH (unsigned; add `s` for signed: 8:8s), every pixel\n  \
    START:WIDTH@X,Y that range at one pixel\n  \
    e / e@X,Y       the enable register\n\
Exit status: 0 ok, 1 assembly errors (file:line:col), 2 unreadable file or bad flags.")]
pub struct AsmArgs {
    /// The microcode file (.pxasm).
    pub file: PathBuf,
    /// Fields to print after the run: NAME, NAME@X,Y, START:WIDTH[s][@X,Y], e[@X,Y] (repeatable).
    #[arg(long, num_args = 1.., value_name = "FIELD")]
    pub dump: Vec<String>,
}

/// Parses the command line and runs the command.
pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(err) => {
            let usage = err.use_stderr();
            let _ = err.print();
            return ExitCode::from(if usage { EXIT_USAGE } else { EXIT_OK });
        }
    };
    ExitCode::from(run(&cli))
}

/// Runs a parsed command line and returns its exit status.
pub fn run(cli: &Cli) -> u8 {
    match &cli.command {
        Command::Check(args) => check::run(args, &cli.global),
        Command::Build(args) => build::run(args, &cli.global),
        Command::Validate(args) => validate::run(args, &cli.global),
        Command::Profile(args) => profile::run(args, &cli.global),
        Command::Asm(args) => match machine(&cli.global) {
            Ok(m) => asm::run(&m, args),
            Err(code) => code,
        },
        Command::Bench(BenchArgs {
            which: BenchKind::Jit,
            format,
        }) => bench_jit::run(*format),
        Command::Bench(BenchArgs {
            which: BenchKind::Paper,
            format,
        }) => match machine(&cli.global) {
            Ok(m) => bench_paper::run(&m, *format),
            Err(code) => code,
        },
        Command::Bench(BenchArgs {
            which: BenchKind::Compile,
            format,
        }) => match machine(&cli.global) {
            Ok(m) => bench_compile::run(&m, *format),
            Err(code) => code,
        },
        Command::Bench(BenchArgs {
            which: BenchKind::Sim,
            format,
        }) => match machine(&cli.global) {
            Ok(m) => bench_sim::run(&m, *format),
            Err(code) => code,
        },
        Command::Render(args) => render::run(args, &cli.global),
    }
}

/// Prints `value` as one pretty JSON document; a value that cannot be serialized is reported
/// and gives the exit status.
pub fn print_json(value: &impl serde::Serialize) -> Result<(), u8> {
    match serde_json::to_string_pretty(value) {
        Ok(s) => {
            println!("{s}");
            Ok(())
        }
        Err(e) => {
            eprintln!("ppsl: {e}");
            Err(EXIT_INPUT)
        }
    }
}

/// The machine of the global options: `--machine FILE` (or Pixel-Planes 5) with the flag
/// overrides applied. A bad file or flag is reported and gives the exit status.
pub fn machine(global: &GlobalArgs) -> Result<Machine, u8> {
    let base = match &global.machine {
        Some(path) => Machine::load(path).map_err(|e| {
            eprintln!("ppsl: {e}");
            match e {
                ppsl_compiler::arch::MachineError::Io { .. } => EXIT_USAGE,
                _ => EXIT_INPUT,
            }
        })?,
        None => Machine::default(),
    };
    let overrides = MachineOverrides {
        bits: global.bits,
        array: global.array.clone(),
        renderers: global.renderers,
        clock_mhz: global.clock_mhz,
    };
    base.apply_overrides(&overrides).map_err(|e| {
        eprintln!("ppsl: {e}");
        EXIT_USAGE
    })
}
