//! `ppsl bench frame`: whole frames on the modeled machine (the closing measurement):
//! for each scene (by default the shipped teapot and bunny, both with Phong) at 1280 × 1024,
//! the modeled frame time and frames/s with the raster/shade split and clocks per triangle;
//! the geometry pass's instructions per triangle and per region; the wall time of the machine
//! render (geometry pass in microcode) on each thread count; and the simulator's achieved
//! instructions/s on the geometry pass against its per-instruction speed and the yardstick
//! loop's on the same operations. Figures are printed, never asserted: wall times depend on
//! the machine the command runs on.

use std::path::Path;
use std::time::{Duration, Instant};

use rayon::prelude::*;
use serde::Serialize;

use ppsl_compiler::arch::Machine;
use ppsl_compiler::diag::Code;

use super::sim::speeds;
use crate::api::Renderer;
use crate::geometry::Geometry;
use crate::machine::raster::{RasterMaterial, geometry_program};
use crate::machine::{DecodedProgram, Simulator};

/// The screen every scene is rendered at.
pub const WIDTH: u32 = 1280;
pub const HEIGHT: u32 = 1024;

/// One scene's figures.
#[derive(Debug, Clone, Serialize)]
pub struct FrameBench {
    pub scene: String,
    pub width: u32,
    pub height: u32,
    /// Triangles as loaded, and primitives the geometry passes rasterize (summed over the
    /// regions they are binned in).
    pub triangles: usize,
    pub rasterized: usize,
    pub regions: usize,
    /// The modeled frame: the busiest renderer's split, the frame time, frames/s and what
    /// limits them.
    pub frame_us: f64,
    pub fps: f64,
    pub limit: String,
    pub raster_us: f64,
    pub shade_us: f64,
    pub transfer_us: f64,
    /// The geometry passes' clocks summed over every region (as made here, and as the
    /// frame's regions counted them), per triangle loaded.
    pub raster_clocks: u64,
    pub frame_raster_clocks: u64,
    pub raster_clocks_per_triangle: f64,
    /// The geometry passes' instructions summed, per triangle loaded, per primitive
    /// rasterized, and per region (mean and largest).
    pub geometry_instructions: usize,
    pub instructions_per_triangle: f64,
    pub instructions_per_primitive: f64,
    pub instructions_per_region: f64,
    pub instructions_max_region: usize,
    /// Wall ms of the machine render, per thread count.
    pub wall_ms: Vec<(usize, f64)>,
    /// The simulator on the geometry passes, one thread: instructions/s achieved running
    /// every region's pass once, the best instructions/s on the largest region's pass, and
    /// the yardstick loop's on the same operations.
    pub geometry_ips: f64,
    pub best_ips: f64,
    pub yardstick_ips: f64,
}

/// Runs the benchmark on the scene at `path` (its screen set to [`WIDTH`] × [`HEIGHT`]) on
/// `machine`, the machine render timed on each of `threads`.
pub fn run(path: &Path, machine: &Machine, threads: &[usize]) -> Result<FrameBench, crate::Error> {
    let fail = |m: String| crate::Error::nowhere("bench frame", Code::BackendNotYet, m);
    let (loaded, _) = Renderer::load(path, &[])?;
    let mut scene = loaded.scene().clone();
    scene.screen.width = WIDTH;
    scene.screen.height = HEIGHT;
    let materials = loaded.materials().to_vec();
    let make = || Renderer::with_materials(scene.clone(), materials.clone()).machine(machine);
    // The machine render, on each thread count (the first also gives the modeled figures;
    // its passes compiled before the clock starts).
    let mut wall_ms = Vec::new();
    let mut first = None;
    for &t in threads {
        let r = make().threads(t);
        r.frame_passes()?;
        let start = Instant::now();
        let frame = r.render_machine()?;
        wall_ms.push((t, start.elapsed().as_secs_f64() * 1e3));
        first.get_or_insert((r, frame.frame.stats));
    }
    let (renderer, stats) = first.ok_or_else(|| fail("no thread count given".into()))?;
    let ms = stats
        .machine
        .as_ref()
        .ok_or_else(|| fail("the frame has no machine figures".into()))?;
    // The geometry passes themselves, made as the frame makes them.
    let geometry = Geometry::build(&scene, machine.array_width, machine.array_height)
        .map_err(|e| fail(e.to_string()))?;
    let group_of = crate::frame::group_materials(&materials);
    // The first render's passes, from its cache.
    let passes = renderer.frame_passes()?;
    let raster: Vec<RasterMaterial> = group_of
        .iter()
        .zip(&materials)
        .filter_map(|(g, material)| {
            let p = passes.passes.iter().find(|p| p.group == *g)?;
            Some(RasterMaterial {
                program: &p.program,
                material,
            })
        })
        .collect();
    if raster.len() != materials.len() {
        return Err(fail("a material has no pass".into()));
    }
    let gps = (0..geometry.regions.count())
        .into_par_iter()
        .map(|k| geometry_program(&geometry, k, &scene, &raster, &passes.layout, machine))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| fail(e.to_string()))?;
    let instrs: usize = gps.iter().map(|g| g.program.instrs.len()).sum();
    let clocks: u64 = gps.iter().map(|g| g.clocks).sum();
    let rasterized: usize = gps.iter().map(|g| g.primitives).sum();
    let largest = gps
        .iter()
        .enumerate()
        .max_by_key(|(_, g)| g.program.instrs.len())
        .map(|(k, _)| k)
        .ok_or_else(|| fail("no regions".into()))?;
    // The simulator on them: every region once, one thread.
    let mut sim = Simulator::new(machine);
    let start = Instant::now();
    for (k, gp) in gps.iter().enumerate() {
        let rect = geometry.regions.rect(k);
        sim.set_origin(rect.x0, rect.y0);
        sim.run(&gp.program).map_err(|e| fail(e.to_string()))?;
    }
    let geometry_ips = instrs as f64 / start.elapsed().as_secs_f64();
    let program = &gps[largest].program;
    let code = DecodedProgram::new(machine, program).map_err(|e| fail(e.to_string()))?;
    let (best_ips, yardstick_ips) = speeds(program, &code, machine, Duration::from_millis(500));
    let t = &ms.time;
    let triangles = stats.triangles;
    Ok(FrameBench {
        scene: path.display().to_string(),
        width: WIDTH,
        height: HEIGHT,
        triangles,
        rasterized,
        regions: gps.len(),
        frame_us: t.frame_us,
        fps: t.fps,
        limit: t.limit.to_string(),
        raster_us: t.raster_us.unwrap_or(0.0),
        shade_us: t.shade_us,
        transfer_us: t.transfer_us,
        raster_clocks: clocks,
        frame_raster_clocks: ms.regions.iter().filter_map(|r| r.raster).sum(),
        raster_clocks_per_triangle: clocks as f64 / triangles.max(1) as f64,
        geometry_instructions: instrs,
        instructions_per_triangle: instrs as f64 / triangles.max(1) as f64,
        instructions_per_primitive: instrs as f64 / rasterized.max(1) as f64,
        instructions_per_region: instrs as f64 / gps.len().max(1) as f64,
        instructions_max_region: gps[largest].program.instrs.len(),
        wall_ms,
        geometry_ips,
        best_ips,
        yardstick_ips,
    })
}
