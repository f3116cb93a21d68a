//! The `ppsl` command line (docs/cli.md): argument parsing with clap and dispatch to one
//! module per command. Exit codes: 0 success, 1 errors in the input, 2 bad usage, 3
//! validation violation; each command returns a [`CliError`] that says which.

mod build;
mod check;
mod diagnostics;
mod error;
mod explain;
mod fuzz;
mod inputs;
mod output;
mod profile;
mod progress;
mod render;
mod validate;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand, ValueEnum};

pub use error::{CliError, CliResult};

pub mod asm;
pub mod bench_compile;
pub mod bench_frame;
pub mod bench_jit;
pub mod bench_paper;
pub mod bench_sim;
pub mod bench_sweep;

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
    /// Print the explanation of a diagnostic code (e.g. E0104) and exit.
    #[arg(long, value_name = "CODE")]
    pub explain: Option<String>,
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// Options every command accepts, before or after the command name.
#[derive(Debug, Clone, Args)]
pub struct GlobalArgs {
    /// How diagnostics and messages are written to stderr: rendered text, or one JSON object
    /// per line.
    #[arg(long, global = true, value_enum, default_value_t = ErrorFormat::Human)]
    pub error_format: ErrorFormat,
    /// When to color human output (`auto`: when stderr is a terminal and NO_COLOR is unset).
    #[arg(long, global = true, value_enum, default_value_t = ColorChoice::Auto)]
    pub color: ColorChoice,
    /// Print errors only: no warnings, notes, summaries or progress.
    #[arg(short, long, global = true)]
    pub quiet: bool,
    /// Treat warnings as errors (exit 1 when there is one).
    #[arg(long, global = true)]
    pub deny_warnings: bool,
    /// A uniform's value, NAME=VALUE (repeatable), e.g. `--set spec=32 --set L=0,0.6,0.8`;
    /// checked against the parameter's type and range wherever a surface is bound.
    #[arg(long = "set", global = true, value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// A texture parameter's image, NAME=FILE.png (repeatable): 8-bit sRGB bytes taken as
    /// linear values byte/255, width and height powers of two from 1 to 256. A texture with none gets the default test
    /// texture: a 64×64 colored checker (8×8 squares; red rises with x, green with y, blue
    /// 224 on light squares, 32 on dark ones).
    #[arg(long = "texture", global = true, value_name = "NAME=FILE.png")]
    pub texture: Vec<String>,
    /// Output precision in bits per channel, 1..=16 [default: 8] (`bench sweep`: a
    /// comma-separated list of them).
    #[arg(long, global = true, value_delimiter = ',', value_name = "N")]
    pub output_bits: Vec<u32>,
    /// A machine description (TOML, the fields of docs/cli.md); the flags below override its
    /// fields. Default: Pixel-Planes 5.
    #[arg(long, global = true, value_name = "FILE.toml")]
    pub machine: Option<PathBuf>,
    /// Bits of on-chip memory per pixel processor, 1..=60000 [default: 208] (`bench sweep`:
    /// a comma-separated list).
    #[arg(long, global = true, value_delimiter = ',', value_name = "N")]
    pub bits: Vec<u32>,
    /// Array size of one renderer, WxH, each side 1..=8192 [default: 128x128] (`bench sweep`:
    /// a comma-separated list).
    #[arg(
        long,
        global = true,
        visible_alias = "arrays",
        value_delimiter = ',',
        value_name = "WxH"
    )]
    pub array: Vec<String>,
    /// Number of renderers, 1..=65536 [default: 16] (`bench sweep`: a comma-separated list).
    #[arg(long, global = true, value_delimiter = ',', value_name = "N")]
    pub renderers: Vec<u32>,
    /// Clock of the pixel processors in MHz, above 0 [default: 40].
    #[arg(long, global = true, value_name = "F")]
    pub clock_mhz: Option<f64>,
}

/// How diagnostics are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ErrorFormat {
    /// Rendered text with the source line underlined.
    Human,
    /// One JSON object per line.
    Json,
}

/// When to color human output.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ColorChoice {
    /// When stderr is a terminal and NO_COLOR is not set.
    Auto,
    /// Always, even into a file or pipe.
    Always,
    /// Never.
    Never,
}

/// How a command's report is printed on stdout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum OutputFormat {
    /// Text for people.
    Text,
    /// One JSON document.
    Json,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Parse and check shader files; silent on success except a summary line (`--list` for
    /// their surfaces and parameters, `--compile` to compile them for the machine too).
    Check(CheckArgs),
    /// Compile a surface and emit IR, microcode, stats, CLIF, the G-buffer layout or a memory map.
    Build(BuildArgs),
    /// Render a scene to a PNG.
    Render(RenderArgs),
    /// Run a shader through every oracle and compare.
    Validate(ValidateArgs),
    /// Benchmarks: the paper's table, the JIT, the simulator, the machine compiler's speed,
    /// the design-space sweep.
    Bench(BenchArgs),
    /// Print the source with clocks and bits per line.
    Profile(ProfileArgs),
    /// Assemble and run hand-written microcode on one region.
    Asm(AsmArgs),
    /// Run N random programs through every oracle (the differential suite's campaign) on
    /// the machine of the machine flags; each failure's shrunk source goes to `--out`.
    Fuzz(FuzzArgs),
    /// Print a shell completion script (e.g. `ppsl completions bash > ~/.local/share/bash-completion/completions/ppsl`).
    Completions(CompletionsArgs),
}

#[derive(Debug, Args)]
pub struct CheckArgs {
    /// Shader files (.ppsl; `-` for standard input).
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Also compile every surface for the machine (at the defaults or `--set` values), to
    /// find what only that compile finds: unbounded ranges, unreachable precision, memory.
    #[arg(long)]
    pub compile: bool,
    /// List each file's surfaces and their parameters (kind, type, range, default) instead
    /// of the summary line.
    #[arg(long)]
    pub list: bool,
}

#[derive(Debug, Args)]
pub struct BuildArgs {
    /// The shader file (.ppsl; `-` for standard input).
    pub file: PathBuf,
    /// Which surface (may be omitted when the file has only one).
    #[arg(long, value_name = "NAME")]
    pub surface: Option<String>,
    /// What to emit, comma-separated: ir, microcode, stats, clif, gbuffer, memmap.
    #[arg(long, value_delimiter = ',', required = true, value_name = "KINDS")]
    pub emit: Vec<EmitKind>,
    /// Compile for the machine less its top R memory bits (a frame's own bits: its z-buffer
    /// and material id; docs/frames.md): the program a frame uses for this binding.
    #[arg(long, value_name = "R", default_value_t = 0)]
    pub reserve: u32,
    /// Where to write; `-` is stdout. With several kinds in text, a prefix: `-o out/phong`
    /// writes `out/phong.ir`, `out/phong.microcode`, … (a directory: `DIR/SURFACE.KIND`).
    /// [default: stdout]
    #[arg(short, long, value_name = "PATH")]
    pub output: Option<PathBuf>,
    /// Text, or one JSON document holding every kind asked for.
    #[arg(long, value_enum, default_value_t = OutputFormat::Text)]
    pub format: OutputFormat,
}

/// What `build` can emit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum EmitKind {
    /// The checked IR (after specialization when `--set` is given).
    Ir,
    /// The machine program's listing, which re-assembles.
    Microcode,
    /// The machine program's clocks, memory and error bounds.
    Stats,
    /// The Cranelift IR of the JIT's shading function.
    Clif,
    /// The G-buffer layout the geometry pass writes.
    Gbuffer,
    /// A PNG of pixel memory over time (alone, with `-o FILE.png`).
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
    /// Write frame statistics here: JSON for a `.json` path, text otherwise (`-`: stdout).
    #[arg(long, value_name = "PATH.json")]
    pub stats: Option<PathBuf>,
    /// Threads for geometry and shading (default: one per core).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(usize))]
    pub threads: Option<usize>,
    /// Where the machine frame's G-buffer comes from: the geometry pass in microcode, or the
    /// CPU reference rasterizer's G-buffer written into pixel memory.
    #[arg(long, value_enum, default_value_t = GeometryArg::Microcode)]
    pub geometry: GeometryArg,
    /// Also render with the JIT and print how the frame compares (PSNR, pixels per
    /// difference).
    #[arg(long, value_enum, value_name = "BACKEND")]
    pub compare: Option<CompareArg>,
    /// Instead of rendering, emit the frame's pixel-memory contract: `memmap` writes its
    /// picture to `-o` (a PNG) and its text to stdout (docs/frames.md); no frame is simulated.
    #[arg(long, value_enum, value_name = "KIND")]
    pub emit: Option<RenderEmit>,
}

/// What `render --emit` writes instead of a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RenderEmit {
    /// The frame's memory map: its reserve, shared G-buffer, saved blocks and each pass's
    /// fields and bits.
    Memmap,
}

/// Where a machine frame's G-buffer comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum GeometryArg {
    Microcode,
    Reference,
}

/// What `render --compare` compares the frame with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum CompareArg {
    Jit,
}

/// Which backend renders.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Backend {
    Machine,
    Jit,
}

#[derive(Debug, Args)]
pub struct ValidateArgs {
    /// A shader file (.ppsl; `-` for standard input), or a scene file (.toml): its machine
    /// frame against its JIT frame.
    pub input: PathBuf,
    /// Which surface (may be omitted when the file has only one).
    #[arg(long, value_name = "NAME")]
    pub surface: Option<String>,
    /// Validate on N random pixels within the declared ranges (plus the range corners),
    /// 0..=1000000 (0: the corners only) [default: 16384].
    #[arg(long, value_name = "N")]
    pub random: Option<usize>,
    /// Seed of the random pixels (the same seed, the same pixels).
    #[arg(long, default_value_t = 1, value_name = "S")]
    pub seed: u64,
    /// Write a contact sheet as a PNG here: the machine's and the JIT's images and the
    /// error per pixel in output LSBs with the bound (a shader: its first region; a scene:
    /// the two frames and the machine frame's error against the f64 oracle).
    #[arg(long, value_name = "OUT.png")]
    pub diff: Option<PathBuf>,
    /// Fail (exit 3) when the machine cannot run the surface and only the JIT was checked.
    #[arg(long)]
    pub require_machine: bool,
    /// Text, or one JSON document.
    #[arg(long, value_enum, default_value_t = OutputFormat::Text)]
    pub format: OutputFormat,
    /// A scene: where the machine frame's G-buffer comes from.
    #[arg(long, value_enum, default_value_t = GeometryArg::Microcode)]
    pub geometry: GeometryArg,
    /// A scene: threads for the frames (default: one per core).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(usize))]
    pub threads: Option<usize>,
}

#[derive(Debug, Args)]
#[command(
    after_help = "Every program is generated from its seed: `ppsl fuzz 1 --seed S` reruns program S. \
Without --bits or --machine, every eighth program also tries a memory of 64, 96 or 128 bits.\n\
Exit status: 0 every program passed, 3 a failure (its shrunk source is in --out), 2 bad usage."
)]
pub struct FuzzArgs {
    /// How many random programs, 1..=10000000.
    #[arg(value_name = "N")]
    pub count: u64,
    /// The first program's seed: the programs are S, S+1, …, S+N-1.
    #[arg(long, default_value_t = 0, value_name = "S")]
    pub seed: u64,
    /// Where each failure is written: DIR/seed-S/ holds its shrunk source and report.
    #[arg(long, default_value = "fuzz-failures", value_name = "DIR")]
    pub out: PathBuf,
    /// Random pixels per surface, after each varying's range corners, 0..=4096.
    #[arg(long, default_value_t = 24, value_name = "P")]
    pub pixels: usize,
    /// Worker threads (default: one per core, at most 8).
    #[arg(long, value_name = "T")]
    pub threads: Option<usize>,
    /// Text, or one JSON document.
    #[arg(long, value_enum, default_value_t = OutputFormat::Text)]
    pub format: OutputFormat,
}

#[derive(Debug, Args)]
#[command(
    after_help = "bench sweep: the machine axes are the comma-separated lists of --bits, --array (--arrays), \
--renderers and --output-bits [default: 128,160,208,256,512; 64x64,128x128,256x256; 8,16,32; 8,10,12] \
and --backing-store [default: on,off]; --machine and --clock-mhz set the base machine they vary.\n\
Exit status: 0 ok, 1 errors in the input (a shader, the scene; E1106: --merge files that are not one sweep), 2 bad usage."
)]
pub struct BenchArgs {
    /// Which benchmark.
    #[arg(value_enum)]
    pub which: BenchKind,
    /// Text, or one JSON document.
    #[arg(long, value_enum, default_value_t = OutputFormat::Text)]
    pub format: OutputFormat,
    /// sweep: the scene whose modeled frame time each row gives (frame: the one scene
    /// timed), every material shaded by
    /// the row's shader [default: the library's scenes/teapot.toml].
    #[arg(long, value_name = "SCENE.toml")]
    pub scene: Option<PathBuf>,
    /// sweep: the library shaders to sweep, by file stem (e.g. `phong,toon`) [default: every
    /// shaders/*.ppsl].
    #[arg(long, value_delimiter = ',', value_name = "NAMES")]
    pub shaders: Vec<String>,
    /// sweep: the backing store, on (the base machine's, 4,096 bits on Pixel-Planes 5), off
    /// (none), or both [default: on,off].
    #[arg(long, value_delimiter = ',', value_enum, value_name = "on|off")]
    pub backing_store: Vec<OnOff>,
    /// sweep: run the K-th of N contiguous slices of the rows (1 ≤ K ≤ N); `--merge` joins
    /// the slices' JSON.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// sweep: join the JSON of shards of one sweep (checked: the same scene, base machine,
    /// shaders and axes, every row exactly once) instead of running one.
    #[arg(long, num_args = 1.., value_name = "FILE.json")]
    pub merge: Vec<PathBuf>,
    /// sweep: also write a PNG of frame time against memory bits, one line per shader.
    #[arg(long, value_name = "OUT.png")]
    pub plot: Option<PathBuf>,
}

/// A backing store swept on or off.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum OnOff {
    On,
    Off,
}

impl BenchArgs {
    /// The first sweep-only flag given, for the benchmarks that take none.
    fn sweep_flag(&self) -> Option<&'static str> {
        [
            ("--scene", self.scene.is_some()),
            ("--shaders", !self.shaders.is_empty()),
            ("--backing-store", !self.backing_store.is_empty()),
            ("--shard", self.shard.is_some()),
            ("--merge", !self.merge.is_empty()),
            ("--plot", self.plot.is_some()),
        ]
        .into_iter()
        .find_map(|(flag, given)| given.then_some(flag))
    }
}

/// The benchmarks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum BenchKind {
    /// The paper's timing table beside the compiled library shaders.
    Paper,
    /// The JIT against hand-written Rust and the interpreter.
    Jit,
    /// The Phong pass on the simulator against the yardstick loop.
    Sim,
    /// How long making each library shader's machine program takes.
    Compile,
    /// The library compiled and timed on other machines: memory, backing store, array,
    /// renderers, output bits.
    Sweep,
    /// Whole frames on the modeled machine at 1280×1024 (the teapot and the bunny, or
    /// `--scene`): modeled time, clocks and instructions per triangle, wall time on 1 and 2
    /// threads, the simulator's speed on the geometry pass.
    Frame,
}

#[derive(Debug, Args)]
pub struct ProfileArgs {
    /// The shader file (.ppsl; `-` for standard input).
    pub file: PathBuf,
    /// Which surface (may be omitted when the file has only one).
    #[arg(long, value_name = "NAME")]
    pub surface: Option<String>,
}

/// The shells `ppsl completions` writes for.
pub use clap_complete::Shell;

#[derive(Debug, Args)]
pub struct CompletionsArgs {
    /// The shell: bash, zsh, fish, elvish or powershell.
    #[arg(value_enum)]
    pub shell: Shell,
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
        Err(err) => return ExitCode::from(usage_error(err)),
    };
    ExitCode::from(run(&cli))
}

/// Reports a command line clap refused (or `--help`/`--version`, which print on stdout and
/// succeed); returns the exit status.
fn usage_error(err: clap::Error) -> u8 {
    use clap::error::ErrorKind;
    if matches!(
        err.kind(),
        ErrorKind::DisplayHelp
            | ErrorKind::DisplayVersion
            | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
    ) {
        let _ = output::print(&err.render().to_string());
        return if err.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
            EXIT_USAGE
        } else {
            EXIT_OK
        };
    }
    // `--error-format json` applies to option errors too: it is read from the raw arguments,
    // since the parse that would have given it failed.
    let args: Vec<String> = std::env::args().collect();
    let json = args
        .windows(2)
        .any(|w| w[0] == "--error-format" && w[1] == "json")
        || args.iter().any(|a| a == "--error-format=json");
    if json {
        let text = err.render().to_string();
        let message = text
            .lines()
            .next()
            .unwrap_or_default()
            .trim_start_matches("error: ")
            .to_string();
        let value = serde_json::json!({
            "code": ppsl_compiler::diag::Code::BadOption.as_str(),
            "severity": "error",
            "message": message,
            "file": null, "line": null, "column": null, "end_line": null, "end_column": null,
            "label": "", "secondary": [],
            "notes": text.lines().skip(1).map(str::trim).filter(|l| !l.is_empty()).collect::<Vec<_>>(),
        });
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), "{value}");
    } else {
        let _ = err.print();
    }
    EXIT_USAGE
}

/// Runs a parsed command line and returns its exit status.
pub fn run(cli: &Cli) -> u8 {
    let reporter = diagnostics::Reporter::new(&cli.global);
    match dispatch(cli, &reporter) {
        Ok(()) => EXIT_OK,
        Err(e) => {
            reporter.error(&e);
            e.exit_code()
        }
    }
}

fn dispatch(cli: &Cli, reporter: &diagnostics::Reporter) -> CliResult {
    let global = &cli.global;
    if let Some(code) = &cli.explain {
        return explain::run(code);
    }
    let Some(command) = &cli.command else {
        let mut cmd = <Cli as clap::CommandFactory>::command();
        return Err(CliError::usage(
            ppsl_compiler::diag::Code::BadOption,
            format!("a command is needed\n\n{}", cmd.render_usage()),
        ));
    };
    match command {
        Command::Check(args) => check::run(args, global, reporter),
        Command::Build(args) => build::run(args, global, reporter),
        Command::Validate(args) => validate::run(args, global, reporter),
        Command::Profile(args) => profile::run(args, global, reporter),
        Command::Asm(args) => {
            inputs::refuse_bindings(global, "asm")?;
            let m = inputs::machine(global, reporter)?;
            asm::run(&m, args, reporter)
        }
        Command::Bench(args) => {
            inputs::refuse_bindings(global, "bench")?;
            let format = args.format;
            if args.which != BenchKind::Sweep
                && let Some(flag) = args.sweep_flag()
                && !(args.which == BenchKind::Frame && flag == "--scene")
            {
                return Err(CliError::usage(
                    ppsl_compiler::diag::Code::BadOption,
                    format!("`{flag}` is for `bench sweep` only"),
                ));
            }
            match args.which {
                BenchKind::Sweep => bench_sweep::run(args, global, reporter),
                BenchKind::Jit => bench_jit::run(format, reporter),
                BenchKind::Paper => bench_paper::run(&inputs::machine(global, reporter)?, format),
                BenchKind::Compile => {
                    bench_compile::run(&inputs::machine(global, reporter)?, format)
                }
                BenchKind::Sim => bench_sim::run(&inputs::machine(global, reporter)?, format),
                BenchKind::Frame => bench_frame::run(args, &inputs::machine(global, reporter)?),
            }
        }
        Command::Completions(args) => {
            let mut cmd = <Cli as clap::CommandFactory>::command();
            let mut script = Vec::new();
            clap_complete::generate(args.shell, &mut cmd, "ppsl", &mut script);
            output::print(&String::from_utf8_lossy(&script))
        }
        Command::Render(args) => render::run(args, global, reporter),
        Command::Fuzz(args) => fuzz::run(args, global, reporter),
    }
}
