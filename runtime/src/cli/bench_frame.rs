//! `ppsl bench frame [--scene SCENE.toml]`: whole frames on the modeled machine at
//! 1280 × 1024 (logic in [`ppsl_runtime::bench::frame`]; by default the library's teapot and
//! bunny, both Phong), printed as text or one JSON document: the modeled frame time and its
//! split, clocks and instructions per triangle and region, the machine render's wall time on
//! 1 and 2 threads, and the simulator's speed on the geometry pass.

use std::fmt::Write as _;
use std::path::PathBuf;

use ppsl_compiler::arch::Machine;

use super::error::{CliError, CliResult};
use super::output::{print, print_json};
use super::{BenchArgs, OutputFormat};
use ppsl_runtime::bench::frame as bench;

/// The scenes timed without `--scene`, in the library folder.
const DEFAULT_SCENES: [&str; 2] = ["scenes/teapot.toml", "scenes/bunny.toml"];

/// The thread counts the machine render is timed on.
const THREADS: [usize; 2] = [1, 2];

/// Runs the benchmark and prints it.
pub fn run(args: &BenchArgs, machine: &Machine) -> CliResult {
    let scenes: Vec<PathBuf> = match &args.scene {
        Some(p) => vec![p.clone()],
        None => {
            let Some(dir) = ppsl_runtime::bench::jit::find_library() else {
                return Err(CliError::Input {
                    code: None,
                    message: "bench frame: no `shaders/phong.ppsl` here or near the executable"
                        .into(),
                });
            };
            DEFAULT_SCENES.iter().map(|s| dir.join(s)).collect()
        }
    };
    let mut rows = Vec::new();
    for path in &scenes {
        if !path.is_file() {
            return Err(CliError::io(path, "read", "no such file"));
        }
        rows.push(
            bench::run(path, machine, &THREADS).map_err(|e| CliError::Input {
                code: None,
                message: format!("bench frame: {e}"),
            })?,
        );
    }
    if args.format == OutputFormat::Json {
        return print_json(&rows);
    }
    let mut out = String::new();
    for r in &rows {
        let _ = writeln!(out, "{} at {}×{}:", r.scene, r.width, r.height);
        let _ = writeln!(
            out,
            "  modeled: {:.0} µs a frame, {:.1} frames/s (limited by {}); busiest renderer: \
             raster {:.0} µs, shade {:.0} µs, transfer {:.0} µs",
            r.frame_us, r.fps, r.limit, r.raster_us, r.shade_us, r.transfer_us
        );
        let _ = writeln!(
            out,
            "  geometry pass: {} triangles ({} rasterized over {} regions), {:.1} clocks per \
             triangle ({:.2} µs at {} MHz)",
            r.triangles,
            r.rasterized,
            r.regions,
            r.raster_clocks_per_triangle,
            machine.clocks_to_us(r.raster_clocks) / r.triangles.max(1) as f64,
            machine.clock_mhz
        );
        let _ = writeln!(
            out,
            "  geometry pass instructions: {} in all, {:.1} per triangle, {:.1} per primitive \
             rasterized, {:.0} per region (largest {})",
            r.geometry_instructions,
            r.instructions_per_triangle,
            r.instructions_per_primitive,
            r.instructions_per_region,
            r.instructions_max_region
        );
        for (t, ms) in &r.wall_ms {
            let _ = writeln!(
                out,
                "  machine render wall time on {t} thread{}: {:.0} ms",
                if *t == 1 { "" } else { "s" },
                ms
            );
        }
        let _ = writeln!(
            out,
            "  simulator on the geometry pass (one thread): {:.1} M instructions/s over every \
             region, {:.1} M/s best on the largest region's pass, yardstick loop {:.1} M/s \
             ({:.0}% of it)",
            r.geometry_ips / 1e6,
            r.best_ips / 1e6,
            r.yardstick_ips / 1e6,
            100.0 * r.best_ips / r.yardstick_ips
        );
    }
    print(&out)
}
