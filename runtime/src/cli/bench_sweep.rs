//! `ppsl bench sweep`: the design-space sweep ([`ppsl_runtime::bench::sweep`]) — the axes
//! read from the machine flags' lists, the library and the scene found, one shard run with a
//! progress bar, or shards' JSON joined (`--merge`); printed as a table with the headline
//! (each shader's smallest memory without spilling) or one JSON document, and plotted.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use ppsl_compiler::arch::{Machine, MachineOverrides};
use ppsl_compiler::diag::Code;
use ppsl_compiler::span::SourceMap;

use super::diagnostics::Reporter;
use super::error::{CliError, CliResult};
use super::inputs;
use super::output::{print, print_json};
use super::{BenchArgs, GlobalArgs, OnOff, OutputFormat};
use ppsl_runtime::bench::jit::{find_library, library_files};
use ppsl_runtime::bench::sweep::{
    self, Axes, DEFAULT_ARRAYS, DEFAULT_BITS, DEFAULT_OUTPUT_BITS, DEFAULT_RENDERERS, Fit, Plan,
    Shard, Sweep, SweepShader,
};

/// The scene timed without `--scene`, in the library folder.
const DEFAULT_SCENE: &str = "scenes/teapot.toml";

/// Runs `bench sweep`.
pub fn run(args: &BenchArgs, global: &GlobalArgs, reporter: &Reporter) -> CliResult {
    let sweep = if args.merge.is_empty() {
        run_sweep(args, global, reporter)?
    } else {
        merge_files(args, global)?
    };
    if let Some(path) = &args.plot {
        ppsl_runtime::picture::save_png(&sweep::plot(&sweep), path)
            .map_err(|e| CliError::io(path, "write", e))?;
    }
    match args.format {
        OutputFormat::Json => print_json(&sweep),
        OutputFormat::Text => print(&text(&sweep)),
    }
}

/// The axes of the machine flags' lists and `--backing-store`, the issue's grid for those
/// not given; every value checked against the base machine, none twice.
pub fn axes(args: &BenchArgs, global: &GlobalArgs, base: &Machine) -> CliResult<Axes> {
    let or = |given: &[u32], default: &[u32]| {
        if given.is_empty() {
            default.to_vec()
        } else {
            given.to_vec()
        }
    };
    let arrays: Vec<String> = if global.array.is_empty() {
        DEFAULT_ARRAYS.iter().map(|s| s.to_string()).collect()
    } else {
        global.array.iter().map(|a| a.trim().to_string()).collect()
    };
    let axes = Axes {
        bits: or(&global.bits, &DEFAULT_BITS),
        backing_store: if args.backing_store.is_empty() {
            vec![true, false]
        } else {
            args.backing_store.iter().map(|&b| b == OnOff::On).collect()
        },
        arrays,
        renderers: or(&global.renderers, &DEFAULT_RENDERERS),
        output_bits: or(&global.output_bits, &DEFAULT_OUTPUT_BITS),
    };
    for &bits in &axes.bits {
        inputs::apply(
            base.clone(),
            &MachineOverrides {
                bits: Some(bits),
                ..MachineOverrides::default()
            },
        )?;
    }
    for array in &axes.arrays {
        inputs::apply(
            base.clone(),
            &MachineOverrides {
                array: Some(array.clone()),
                ..MachineOverrides::default()
            },
        )?;
    }
    for &renderers in &axes.renderers {
        inputs::apply(
            base.clone(),
            &MachineOverrides {
                renderers: Some(renderers),
                ..MachineOverrides::default()
            },
        )?;
    }
    for &ob in &axes.output_bits {
        inputs::accuracy(ob)?;
    }
    twice("--bits", &axes.bits)?;
    twice("--array", &axes.arrays)?;
    twice("--renderers", &axes.renderers)?;
    twice("--output-bits", &axes.output_bits)?;
    let stores: Vec<&str> = axes
        .backing_store
        .iter()
        .map(|&b| if b { "on" } else { "off" })
        .collect();
    twice("--backing-store", &stores)?;
    Ok(axes)
}

/// Refuses an axis that names a value twice (its rows would be one row twice).
fn twice<T: PartialEq + std::fmt::Display>(flag: &str, values: &[T]) -> CliResult {
    for (i, v) in values.iter().enumerate() {
        if values[..i].contains(v) {
            return Err(CliError::usage(
                Code::BadOption,
                format!("`{flag}`: {v} is given twice"),
            ));
        }
    }
    Ok(())
}

/// The base machine: `--machine` (or Pixel-Planes 5) with `--clock-mhz`.
fn base_machine(global: &GlobalArgs, reporter: &Reporter) -> CliResult<Machine> {
    let base = match &global.machine {
        Some(path) => inputs::load_machine(path, reporter)?,
        None => Machine::default(),
    };
    inputs::apply(
        base,
        &MachineOverrides {
            clock_mhz: global.clock_mhz,
            ..MachineOverrides::default()
        },
    )
}

/// The library's shaders that `--shaders` names (all without it), each at its defaults.
fn shaders(dir: &Path, wanted: &[String]) -> CliResult<Vec<SweepShader>> {
    let files = library_files(dir);
    let stem = |p: &PathBuf| {
        p.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    let names: Vec<String> = files.iter().map(stem).collect();
    for w in wanted {
        if !names.contains(w) {
            return Err(CliError::usage(
                Code::BadOption,
                format!(
                    "`--shaders {w}`: no `{w}.ppsl` in {} (there are: {})",
                    dir.display(),
                    names.join(", ")
                ),
            ));
        }
    }
    twice("--shaders", wanted)?;
    let mut out = Vec::new();
    for (file, name) in files.iter().zip(&names) {
        if !wanted.is_empty() && !wanted.contains(name) {
            continue;
        }
        let c = ppsl_compiler::compile_path(file);
        let module = match c.module {
            Some(m) if !c.has_errors() => m,
            _ => {
                return Err(CliError::Input {
                    code: None,
                    message: format!(
                        "bench sweep: `{}` does not compile (see `ppsl check`)",
                        file.display()
                    ),
                });
            }
        };
        let several = module.surfaces.len() > 1;
        for surface in &module.surfaces {
            let label = if several {
                format!("{name}/{}", surface.name)
            } else {
                name.clone()
            };
            out.push(
                SweepShader::new(label, surface).map_err(|message| CliError::Input {
                    code: None,
                    message: format!("bench sweep: {message}"),
                })?,
            );
        }
    }
    Ok(out)
}

/// Runs the sweep (or `--shard`'s slice of it).
fn run_sweep(args: &BenchArgs, global: &GlobalArgs, reporter: &Reporter) -> CliResult<Sweep> {
    let shard = args
        .shard
        .as_deref()
        .map(Shard::parse)
        .transpose()
        .map_err(|m| CliError::usage(Code::BadOption, format!("`--shard`: {m}")))?;
    let base = base_machine(global, reporter)?;
    let axes = axes(args, global, &base)?;
    let Some(dir) = find_library() else {
        return Err(CliError::Input {
            code: None,
            message: "bench sweep: no `shaders/phong.ppsl` here or near the executable".into(),
        });
    };
    let shaders = shaders(&dir, &args.shaders)?;
    let (scene_path, scene_name) = match &args.scene {
        Some(p) => (p.clone(), p.display().to_string()),
        None => (dir.join(DEFAULT_SCENE), format!("shaders/{DEFAULT_SCENE}")),
    };
    if !scene_path.is_file() {
        return Err(CliError::io(&scene_path, "read", "no such file"));
    }
    let mut sources = SourceMap::new();
    let scene = match ppsl_runtime::scene::file::load_scene(&scene_path, &mut sources) {
        Ok((scene, warnings)) => {
            reporter.emit_all(&sources, &warnings)?;
            scene
        }
        Err(diagnostics) => {
            let _ = reporter.emit_all(&sources, &diagnostics);
            return Err(CliError::Reported);
        }
    };
    let plan = Plan {
        scene: scene_name,
        machine: base,
        shaders: shaders.iter().map(|s| s.name.clone()).collect(),
        axes,
    };
    let total = shard.map_or(plan.keys().len(), |s| s.range(plan.keys().len()).len());
    let bar = super::progress::Bar::start(reporter, "bench sweep".into(), total as u64);
    let done = |n: usize, len: usize| bar.set(n as u64, len as u64, "rows");
    sweep::run(&plan, shard, &shaders, &scene, &done).map_err(|message| CliError::Input {
        code: None,
        message: format!("bench sweep: {message}"),
    })
}

/// Reads and joins `--merge`'s files; the axis flags are the files' own, so none is taken.
fn merge_files(args: &BenchArgs, global: &GlobalArgs) -> CliResult<Sweep> {
    let given = [
        ("--shard", args.shard.is_some()),
        ("--scene", args.scene.is_some()),
        ("--shaders", !args.shaders.is_empty()),
        ("--backing-store", !args.backing_store.is_empty()),
        ("--bits", !global.bits.is_empty()),
        ("--array", !global.array.is_empty()),
        ("--renderers", !global.renderers.is_empty()),
        ("--output-bits", !global.output_bits.is_empty()),
        ("--machine", global.machine.is_some()),
        ("--clock-mhz", global.clock_mhz.is_some()),
    ];
    if let Some((flag, _)) = given.iter().find(|(_, g)| *g) {
        return Err(CliError::usage(
            Code::BadOption,
            format!("`{flag}` with `--merge`: the files say what sweep they are"),
        ));
    }
    let mut parts = Vec::new();
    for path in &args.merge {
        let text = std::fs::read_to_string(path).map_err(|e| CliError::io(path, "read", e))?;
        let name = path.display().to_string();
        let part = sweep::parse(&name, &text).map_err(merge_error)?;
        parts.push((name, part));
    }
    sweep::merge(&parts).map_err(merge_error)
}

/// A merge that fails: E1106, exit 1.
fn merge_error(e: sweep::MergeError) -> CliError {
    CliError::Input {
        code: Some(Code::SweepMerge),
        message: format!("bench sweep --merge: {e}"),
    }
}

/// A count or `-`.
fn or_dash<T: std::fmt::Display>(v: Option<T>) -> String {
    v.map_or_else(|| "-".to_string(), |v| v.to_string())
}

/// The table and the headline.
pub fn text(s: &Sweep) -> String {
    let mut out = String::new();
    let shard = s
        .shard
        .map(|sh| format!(" (shard {}/{})", sh.index, sh.count))
        .unwrap_or_default();
    let _ = writeln!(
        out,
        "design-space sweep: {} rows of {}{shard}; frame times of {} with every material shaded by the row's shader (geometry pass not counted)",
        s.rows.len(),
        s.rows_total,
        s.plan.scene
    );
    let _ = writeln!(
        out,
        "{:<16} {:>5} {:>5} {:>3} {:>9} {:>4} {:>8} {:>5} {:>5} {:>11} {:>7} {:>7}",
        "shader",
        "bits",
        "store",
        "out",
        "array",
        "rend",
        "clocks",
        "spill",
        "peak",
        "frame µs",
        "refused",
        "frame"
    );
    for r in &s.rows {
        let _ = writeln!(
            out,
            "{:<16} {:>5} {:>5} {:>3} {:>9} {:>4} {:>8} {:>5} {:>5} {:>11} {:>7} {:>7}",
            r.shader,
            r.memory_bits,
            if r.backing_store { "on" } else { "off" },
            r.output_bits,
            r.array,
            r.renderers,
            or_dash(r.clocks),
            or_dash(r.spill_blocks),
            or_dash(r.peak_bits),
            or_dash(r.frame_us.map(|us| format!("{us:.1}"))),
            r.refused.as_deref().unwrap_or("-"),
            r.frame_refused.as_deref().unwrap_or("-"),
        );
    }
    let fits = sweep::fits(s);
    if !fits.is_empty() {
        let (array, renderers) = sweep::plot_machine(&s.plan.axes);
        let _ = writeln!(
            out,
            "\nsmallest memory without spilling (backing store on, {array}, {renderers} renderers), and what less costs:"
        );
        for f in &fits {
            let _ = writeln!(out, "{}", headline(f));
        }
    }
    out
}

/// One shader's headline line.
fn headline(f: &Fit) -> String {
    let us = |v: Option<f64>| or_dash(v.map(|us| format!("{us:.1} µs")));
    let mut line = match f.fits_bits {
        Some(bits) => format!(
            "  {:<16} {:>2}-bit: {bits} bits ({} clocks, frame {})",
            f.shader,
            f.output_bits,
            or_dash(f.fits_clocks),
            us(f.fits_frame_us)
        ),
        None => format!(
            "  {:<16} {:>2}-bit: spills or is refused at every memory swept",
            f.shader, f.output_bits
        ),
    };
    let below: Vec<String> = f
        .below
        .iter()
        .rev()
        .map(|b| match (&b.refused, b.clocks) {
            (Some(code), _) => format!("{}: refused {code}", b.memory_bits),
            (None, Some(clocks)) => {
                let more = f
                    .fits_clocks
                    .map(|c| format!(" ({:+.1} %)", (clocks as f64 / c as f64 - 1.0) * 100.0))
                    .unwrap_or_default();
                format!(
                    "{}: {clocks} clocks{more}, {} spill blocks, frame {}",
                    b.memory_bits,
                    or_dash(b.spill_blocks),
                    us(b.frame_us)
                )
            }
            (None, None) => format!("{}: -", b.memory_bits),
        })
        .collect();
    if !below.is_empty() {
        let _ = write!(line, "; below: {}", below.join("; "));
    }
    line
}

#[cfg(test)]
mod tests {
    use clap::Parser as _;

    use super::super::{Cli, Command};
    use super::*;

    /// The axes of a `ppsl bench sweep …` command line.
    fn parsed(args: &[&str]) -> CliResult<Axes> {
        let cli = Cli::try_parse_from(["ppsl", "bench", "sweep"].iter().chain(args))
            .map_err(|e| CliError::usage(Code::BadOption, e.to_string()))?;
        let Some(Command::Bench(bench)) = &cli.command else {
            panic!("not bench: {cli:?}")
        };
        axes(bench, &cli.global, &Machine::default())
    }

    #[test]
    fn the_axes_default_to_the_issues_grid() {
        let a = parsed(&[]).unwrap();
        assert_eq!(a, Axes::default());
        assert_eq!(a.bits, [128, 160, 208, 256, 512]);
        assert_eq!(a.backing_store, [true, false]);
        assert_eq!(a.arrays, ["64x64", "128x128", "256x256"]);
        assert_eq!(a.renderers, [8, 16, 32]);
        assert_eq!(a.output_bits, [8, 10, 12]);
    }

    #[test]
    fn each_axis_takes_a_list() {
        let a = parsed(&[
            "--bits",
            "128,208,512",
            "--arrays",
            "128x128",
            "--renderers",
            "16,24",
            "--output-bits",
            "8",
            "--backing-store",
            "off",
        ])
        .unwrap();
        assert_eq!(a.bits, [128, 208, 512]);
        assert_eq!(a.arrays, ["128x128"]);
        assert_eq!(a.renderers, [16, 24]);
        assert_eq!(a.output_bits, [8]);
        assert_eq!(a.backing_store, [false]);
        // Repeated flags add to the list, like a comma.
        let a = parsed(&["--bits", "128", "--bits", "160", "--array", "64x64,256x256"]).unwrap();
        assert_eq!(a.bits, [128, 160]);
        assert_eq!(a.arrays, ["64x64", "256x256"]);
    }

    #[test]
    fn a_bad_axis_value_is_a_usage_error_naming_its_flag() {
        for (args, says) in [
            (&["--bits", "128,0"][..], "--bits"),
            (&["--bits", "128,128"], "given twice"),
            (&["--array", "64x64,12"], "--array"),
            (&["--renderers", "0"], "--renderers"),
            (&["--output-bits", "8,17"], "--output-bits 17"),
            (&["--backing-store", "on,on"], "given twice"),
            (&["--bits", "12x"], "invalid"),
        ] {
            let e = parsed(args).unwrap_err();
            assert_eq!(e.exit_code(), super::super::EXIT_USAGE, "{args:?}");
            let m = e.message().unwrap_or_default();
            assert!(m.contains(says), "{args:?}: {m}");
        }
    }
}
