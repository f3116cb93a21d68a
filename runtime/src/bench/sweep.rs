//! The design-space sweep (`ppsl bench sweep`, docs/cli.md): every library shader compiled
//! and timed on other machines — memory bits per processor, backing store on or off, array
//! size, renderers, output bits — answering the hardware designer's question "how much
//! memory per pixel does this shading workload need?".
//!
//! A row is one (shader, machine). Its `clocks`, `spill_blocks` and `refused` are the shader's
//! own program on that machine at its uniforms' defaults (what `ppsl build --emit stats`
//! gives). Its `frame_us` is the modeled frame time of a shipped scene with every material's
//! shader replaced by this one (uniforms, varying constants and textures at the shader's
//! defaults): the scene's coverage shaded by this workload. It is the figure `ppsl render
//! --geometry reference` reports for that scene (the geometry pass, which depends on the
//! scene and not on the shading workload, is not counted), computed without simulating: the
//! frame's clocks are static (docs/frames.md "The frame time"), so each region's are the
//! same sums the frame makes — the saved G-buffer's store in every region, and where some
//! pixel is covered the pass's enable, the pass and its readout — dealt to the renderers by
//! [`timing::frame_time`]. A test renders such a frame and compares.
//!
//! Rows come in a fixed order (shader, memory, backing store, output bits, array,
//! renderers), so that `--shard K/N` (the K-th of N contiguous slices) and [`merge`] can
//! split and join a sweep with no coordination. The compiler does not read the array size or
//! the renderer count, so each (shader, memory, store, output bits) compiles once and its
//! rows for every array and renderer count are arithmetic.

use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};

use ppsl_compiler::analysis::Accuracy;
use ppsl_compiler::arch::Machine;
use ppsl_compiler::arch::machine::parse_array;
use ppsl_compiler::back::pxpl::{MachineProgram, compile_machine_textured, reserved_machine};
use ppsl_compiler::diag::{Code, Diagnostics};
use ppsl_compiler::ir::{Surface, View};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::frame::machine::{
    PassProgram, RegionClocks, SavedGBuffer, check_blocks, region::readout_clocks, select_program,
    timing,
};
use crate::frame::material::FrameMaterial;
use crate::geometry::Geometry;
use crate::machine::raster::FrameLayout;
use crate::raster::rasterize_region;
use crate::scene::Scene;

/// The grid: memories per processor.
pub const DEFAULT_BITS: [u32; 5] = [128, 160, 208, 256, 512];
/// Arrays of one renderer.
pub const DEFAULT_ARRAYS: [&str; 3] = ["64x64", "128x128", "256x256"];
/// Renderers in the system.
pub const DEFAULT_RENDERERS: [u32; 3] = [8, 16, 32];
/// Output bits per channel.
pub const DEFAULT_OUTPUT_BITS: [u32; 3] = [8, 10, 12];

/// The axes of a sweep: every combination of their values is one machine.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Axes {
    pub bits: Vec<u32>,
    pub backing_store: Vec<bool>,
    /// `WxH`, as [`parse_array`] reads them.
    pub arrays: Vec<String>,
    pub renderers: Vec<u32>,
    pub output_bits: Vec<u32>,
}

impl Default for Axes {
    fn default() -> Self {
        Axes {
            bits: DEFAULT_BITS.to_vec(),
            backing_store: vec![true, false],
            arrays: DEFAULT_ARRAYS.iter().map(|s| s.to_string()).collect(),
            renderers: DEFAULT_RENDERERS.to_vec(),
            output_bits: DEFAULT_OUTPUT_BITS.to_vec(),
        }
    }
}

/// What a sweep is: the scene timed, the base machine the axes vary, the shaders and the
/// axes. Two shards join only when their plans are equal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// The scene file, as named on the command line.
    pub scene: String,
    /// The machine whose fields the axes replace (Pixel-Planes 5, or `--machine`).
    pub machine: Machine,
    /// The shaders, in row order (a library file's stem; `stem/surface` for a file of several).
    pub shaders: Vec<String>,
    pub axes: Axes,
}

/// One machine of the sweep for one shader: where it is in the plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Key {
    pub shader: usize,
    pub bits: u32,
    pub backing_store: bool,
    pub output_bits: u32,
    pub array: usize,
    pub renderers: u32,
}

impl Plan {
    /// Every row's key, in the sweep's order.
    pub fn keys(&self) -> Vec<Key> {
        let a = &self.axes;
        let mut keys = Vec::new();
        for shader in 0..self.shaders.len() {
            for &bits in &a.bits {
                for &backing_store in &a.backing_store {
                    for &output_bits in &a.output_bits {
                        for array in 0..a.arrays.len() {
                            for &renderers in &a.renderers {
                                keys.push(Key {
                                    shader,
                                    bits,
                                    backing_store,
                                    output_bits,
                                    array,
                                    renderers,
                                });
                            }
                        }
                    }
                }
            }
        }
        keys
    }

    /// The machine of `key`: the base with the key's memory, store, array and renderers.
    /// The store "on" is the base's (Pixel-Planes 5's 4,096 bits when the base has none).
    pub fn machine_of(&self, key: &Key) -> Result<Machine, String> {
        let mut m = self.machine.clone();
        m.memory_bits = key.bits;
        m.backing_store_bits = match (key.backing_store, m.backing_store_bits) {
            (false, _) => 0,
            (true, 0) => Machine::default().backing_store_bits,
            (true, b) => b,
        };
        let (w, h) = parse_array(&self.axes.arrays[key.array]).map_err(|e| e.to_string())?;
        m.array_width = w;
        m.array_height = h;
        m.renderers = key.renderers;
        m.validate().map_err(|e| e.to_string())?;
        Ok(m)
    }

    /// The row a key names, with no figures yet.
    fn row(&self, key: &Key) -> Row {
        Row {
            shader: self.shaders[key.shader].clone(),
            memory_bits: key.bits,
            array: self.axes.arrays[key.array].clone(),
            renderers: key.renderers,
            backing_store: key.backing_store,
            output_bits: key.output_bits,
            clocks: None,
            spill_blocks: None,
            peak_bits: None,
            frame_us: None,
            refused: None,
            frame_refused: None,
        }
    }
}

/// `--shard K/N`: the K-th (from 1) of N contiguous slices of the row list.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// Reads `K/N` (1 ≤ K ≤ N).
    pub fn parse(text: &str) -> Result<Shard, String> {
        let (k, n) = text
            .split_once('/')
            .ok_or_else(|| format!("`{text}` is not K/N"))?;
        let parse = |s: &str| {
            s.trim()
                .parse::<usize>()
                .map_err(|_| format!("`{text}`: `{s}` is not a whole number"))
        };
        let (index, count) = (parse(k)?, parse(n)?);
        if count == 0 || index == 0 || index > count {
            return Err(format!("`{text}`: K must be 1 to N, and N at least 1"));
        }
        Ok(Shard { index, count })
    }

    /// The slice of `total` rows this shard runs: `[(K−1)·T/N, K·T/N)`.
    pub fn range(&self, total: usize) -> std::ops::Range<usize> {
        let at = |k: usize| k * total / self.count;
        at(self.index - 1)..at(self.index)
    }
}

/// One (shader, machine) of the sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Row {
    pub shader: String,
    pub memory_bits: u32,
    /// `WxH`.
    pub array: String,
    pub renderers: u32,
    pub backing_store: bool,
    pub output_bits: u32,
    /// The shader's program on this machine: clocks per region, backing-store blocks its
    /// spills use and the most on-chip bits live (`None` where refused).
    pub clocks: Option<u64>,
    pub spill_blocks: Option<u32>,
    pub peak_bits: Option<u32>,
    /// The scene's modeled frame time with every material shaded by this shader (`None`
    /// where the frame is refused).
    pub frame_us: Option<f64>,
    /// The code that refused the shader's program on this machine.
    pub refused: Option<String>,
    /// The code that refused the frame: the program on the machine less the frame's own
    /// bits (E1203 when they leave no memory; the compiler's code otherwise), or the saved
    /// G-buffer the backing store cannot hold (E1205: every frame without a store).
    pub frame_refused: Option<String>,
}

/// A sweep, or one shard of it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sweep {
    #[serde(flatten)]
    pub plan: Plan,
    /// Rows in the whole sweep.
    pub rows_total: usize,
    /// The shard these rows are (`None`: the whole sweep).
    pub shard: Option<Shard>,
    pub rows: Vec<Row>,
}

/// The scene a sweep times, laid out once per array size.
pub struct SceneCoverage<'a> {
    pub scene: &'a Scene,
    /// The view the scene's camera gives (the shading passes compile for it).
    pub view: View,
    pub triangles: usize,
    pub pixels: usize,
    /// Per array of the plan that some row uses: whether each region has a covered pixel.
    covered: HashMap<usize, Vec<bool>>,
}

impl<'a> SceneCoverage<'a> {
    /// Rasterizes `scene` (the CPU reference) for each array of `plan` in `arrays`.
    pub fn new(scene: &'a Scene, plan: &Plan, arrays: &[usize]) -> Result<Self, String> {
        let mut covered = HashMap::new();
        let mut first: Option<Geometry> = None;
        for &a in arrays {
            let (w, h) = parse_array(&plan.axes.arrays[a]).map_err(|e| e.to_string())?;
            let geometry = Geometry::build(scene, w, h).map_err(|e| e.to_string())?;
            let flags: Vec<bool> = (0..geometry.regions.count())
                .into_par_iter()
                .map(|k| rasterize_region(&geometry, k).covered() > 0)
                .collect();
            covered.insert(a, flags);
            first.get_or_insert(geometry);
        }
        let geometry = match first {
            Some(g) => g,
            None => Geometry::build(scene, 128, 128).map_err(|e| e.to_string())?,
        };
        let view = geometry.camera.view;
        Ok(SceneCoverage {
            scene,
            view,
            triangles: geometry.triangles,
            pixels: view.width as usize * view.height as usize,
            covered,
        })
    }
}

impl SceneCoverage<'_> {
    /// Per region of the plan's array `array`, whether a pixel is covered (`None`: an array
    /// this coverage was not made for).
    pub fn regions(&self, array: usize) -> Option<&[bool]> {
        self.covered.get(&array).map(Vec::as_slice)
    }
}

/// The first error's code of a refusal.
fn first_code(d: &Diagnostics) -> String {
    d.iter()
        .find(|d| d.is_error())
        .map_or_else(|| "error".to_string(), |d| d.code.as_str().to_string())
}

/// A frame's clocks per region that do not depend on the array: the saved G-buffer's store
/// (every region) and, where a pixel is covered, the enable, the pass and its readout.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameCosts {
    pub store: u64,
    pub select: u64,
    pub shade: u64,
    pub readout: u64,
}

impl FrameCosts {
    /// The clocks of a region, covered or not.
    pub fn region(&self, covered: bool) -> RegionClocks {
        if covered {
            RegionClocks {
                raster: None,
                shade: self.shade,
                select: self.select,
                transfer: self.store + self.readout,
            }
        } else {
            RegionClocks {
                transfer: self.store,
                ..RegionClocks::default()
            }
        }
    }
}

/// The frame of `materials` scene materials all shaded by `material` on `machine` for
/// `view`, as the machine frame sets it up (docs/frames.md): the program on the machine
/// less the frame's own bits, one pass for every material id, the G-buffer saved to the
/// store. The refusal's code when the frame cannot be made.
pub fn frame_costs(
    material: &FrameMaterial,
    materials: usize,
    machine: &Machine,
    view: &View,
    target: Accuracy,
) -> Result<FrameCosts, String> {
    let layout = FrameLayout::new(machine, materials);
    let reduced = reserved_machine(machine, layout.reserved)
        .map_err(|_| Code::ReserveTooLarge.as_str().to_string())?;
    let program = compile_machine_textured(
        &material.surface,
        &material.binding,
        &material.textures,
        &reduced,
        view,
        target,
    )
    .map_err(|d| first_code(&d))?;
    let g_bits = u32::from(program.gbuffer.on_chip_end());
    let collision = || Code::StoreBlockCollision.as_str().to_string();
    // One pass: no other pass's spills can overwrite its G-buffer blocks, so none is copied.
    let saved = SavedGBuffer::new(machine, g_bits, u32::from(layout.depth_start), &[])
        .ok_or_else(collision)?;
    let out_bits: usize = program.outputs.iter().map(|o| o.bits.len()).sum();
    let shade = program.stats.clocks;
    let pass = PassProgram {
        group: 0,
        program: std::sync::Arc::new(program),
        materials: (0..materials).collect(),
        surface: material.surface.name.clone(),
    };
    check_blocks(std::slice::from_ref(&pass), &saved).map_err(|_| collision())?;
    let ids: Vec<u32> = (1..=materials as u32).collect();
    Ok(FrameCosts {
        store: machine.program_clocks(&saved.store()),
        select: machine.program_clocks(&select_program(&layout, &ids)),
        shade,
        readout: readout_clocks(machine, out_bits),
    })
}

/// A library shader as the sweep runs it: its name and the material of its defaults.
pub struct SweepShader {
    pub name: String,
    pub material: FrameMaterial,
}

impl SweepShader {
    /// The shader `name` shading `surface` at its defaults; an error names a uniform
    /// without a default.
    pub fn new(name: String, surface: &Surface) -> Result<SweepShader, String> {
        let material = FrameMaterial::with_defaults(&name, surface).map_err(|d| {
            format!(
                "`{name}`: {}",
                d.iter()
                    .next()
                    .map_or("cannot be bound".into(), |d| d.message.clone())
            )
        })?;
        Ok(SweepShader { name, material })
    }
}

/// The shader's own program on a machine at `target`.
fn own_program(
    shader: &SweepShader,
    machine: &Machine,
    target: Accuracy,
) -> Result<MachineProgram, String> {
    let m = &shader.material;
    compile_machine_textured(
        &m.surface,
        &m.binding,
        &m.textures,
        machine,
        &View::default(),
        target,
    )
    .map_err(|d| first_code(&d))
}

/// Runs the rows of `plan` that `shard` picks (all without one), `shaders` in the plan's
/// order, timing frames of `coverage`'s scene. `done(rows finished, rows)` is called as
/// groups of rows finish, from the worker threads.
pub fn run(
    plan: &Plan,
    shard: Option<Shard>,
    shaders: &[SweepShader],
    scene: &Scene,
    done: &(dyn Fn(usize, usize) + Sync),
) -> Result<Sweep, String> {
    let keys = plan.keys();
    let total = keys.len();
    let range = shard.map_or(0..total, |s| s.range(total));
    let mine = &keys[range];
    let mut arrays: Vec<usize> = mine.iter().map(|k| k.array).collect();
    arrays.sort_unstable();
    arrays.dedup();
    let coverage = SceneCoverage::new(scene, plan, &arrays)?;
    // Keys that share a program, in order: each group compiles once.
    let mut groups: Vec<Vec<Key>> = Vec::new();
    for k in mine {
        let same = |g: &Vec<Key>| {
            let f = g[0];
            (f.shader, f.bits, f.backing_store, f.output_bits)
                == (k.shader, k.bits, k.backing_store, k.output_bits)
        };
        match groups.last_mut() {
            Some(g) if same(g) => g.push(*k),
            _ => groups.push(vec![*k]),
        }
    }
    let finished = AtomicUsize::new(0);
    let rows: Vec<Result<Vec<Row>, String>> = groups
        .par_iter()
        .map(|group| {
            let rows = run_group(plan, group, shaders, &coverage);
            let n = finished.fetch_add(group.len(), Ordering::Relaxed) + group.len();
            done(n, mine.len());
            rows
        })
        .collect();
    let mut out = Vec::with_capacity(mine.len());
    for r in rows {
        out.extend(r?);
    }
    Ok(Sweep {
        plan: plan.clone(),
        rows_total: total,
        shard,
        rows: out,
    })
}

/// The rows of keys that share a shader, memory, store and output bits.
fn run_group(
    plan: &Plan,
    group: &[Key],
    shaders: &[SweepShader],
    coverage: &SceneCoverage,
) -> Result<Vec<Row>, String> {
    let first = group[0];
    let shader = &shaders[first.shader];
    let target = Accuracy {
        output_bits: u8::try_from(first.output_bits)
            .map_err(|_| format!("output bits {} is not 1 to 16", first.output_bits))?,
        ..Accuracy::default()
    };
    let machine = plan.machine_of(&first)?;
    let own = own_program(shader, &machine, target);
    let costs = frame_costs(
        &shader.material,
        coverage.scene.materials.len(),
        &machine,
        &coverage.view,
        target,
    );
    let mut rows = Vec::with_capacity(group.len());
    for key in group {
        let mut row = plan.row(key);
        match &own {
            Ok(mp) => {
                row.clocks = Some(mp.stats.clocks);
                row.spill_blocks = Some(mp.stats.spill_blocks);
                row.peak_bits = Some(mp.stats.peak_bits);
            }
            Err(code) => row.refused = Some(code.clone()),
        }
        match &costs {
            Ok(c) => {
                let m = plan.machine_of(key)?;
                let clocks: Vec<RegionClocks> = coverage.covered[&key.array]
                    .iter()
                    .map(|&covered| c.region(covered))
                    .collect();
                let t = timing::frame_time(&m, &clocks, coverage.triangles, coverage.pixels);
                row.frame_us = Some(t.frame_us);
            }
            Err(code) => row.frame_refused = Some(code.clone()),
        }
        rows.push(row);
    }
    Ok(rows)
}

/// Why shards do not join into one sweep.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MergeError {
    #[error("no sweep files to merge")]
    Empty,
    #[error("{file} is not a sweep's JSON: {message}")]
    NotASweep { file: String, message: String },
    #[error("{file} is of another sweep than {first}: its {what} differ")]
    OtherSweep {
        file: String,
        first: String,
        what: &'static str,
    },
    #[error("{file} holds a row the sweep does not have: {row}")]
    Foreign { file: String, row: String },
    #[error("the row {row} is in both {first} and {second}")]
    Duplicate {
        row: String,
        first: String,
        second: String,
    },
    #[error("{missing} of the sweep's {total} rows are in no file, the first: {row}")]
    Missing {
        missing: usize,
        total: usize,
        row: String,
    },
}

/// What names a row in messages.
fn describe(row: &Row) -> String {
    format!(
        "{} at {} bits, store {}, {}-bit output, {}, {} renderers",
        row.shader,
        row.memory_bits,
        if row.backing_store { "on" } else { "off" },
        row.output_bits,
        row.array,
        row.renderers
    )
}

/// Reads one sweep file's text.
pub fn parse(file: &str, text: &str) -> Result<Sweep, MergeError> {
    serde_json::from_str(text).map_err(|e| MergeError::NotASweep {
        file: file.to_string(),
        message: e.to_string(),
    })
}

/// Joins sweeps (each `(file name, sweep)`) that are slices of one: the same plan, every row
/// of it exactly once. The result is the whole sweep, rows in its order, as a run without
/// `--shard` gives it.
pub fn merge(parts: &[(String, Sweep)]) -> Result<Sweep, MergeError> {
    let Some((first_file, first)) = parts.first() else {
        return Err(MergeError::Empty);
    };
    let keys = first.plan.keys();
    let mut slot: HashMap<String, usize> = HashMap::new();
    for (i, k) in keys.iter().enumerate() {
        slot.insert(describe(&first.plan.row(k)), i);
    }
    let mut rows: Vec<Option<(Row, &str)>> = vec![None; keys.len()];
    for (file, part) in parts {
        let other = |what| MergeError::OtherSweep {
            file: file.clone(),
            first: first_file.clone(),
            what,
        };
        if part.plan.scene != first.plan.scene {
            return Err(other("scenes"));
        }
        if part.plan.machine != first.plan.machine {
            return Err(other("base machines"));
        }
        if part.plan.shaders != first.plan.shaders {
            return Err(other("shaders"));
        }
        if part.plan.axes != first.plan.axes {
            return Err(other("axes"));
        }
        if part.rows_total != keys.len() {
            return Err(other("row counts"));
        }
        for row in &part.rows {
            let name = describe(row);
            let Some(&i) = slot.get(&name) else {
                return Err(MergeError::Foreign {
                    file: file.clone(),
                    row: name,
                });
            };
            if let Some((_, seen)) = &rows[i] {
                return Err(MergeError::Duplicate {
                    row: name,
                    first: seen.to_string(),
                    second: file.clone(),
                });
            }
            rows[i] = Some((row.clone(), file));
        }
    }
    let missing: Vec<usize> = (0..keys.len()).filter(|&i| rows[i].is_none()).collect();
    if let Some(&i) = missing.first() {
        return Err(MergeError::Missing {
            missing: missing.len(),
            total: keys.len(),
            row: describe(&first.plan.row(&keys[i])),
        });
    }
    Ok(Sweep {
        plan: first.plan.clone(),
        rows_total: keys.len(),
        shard: None,
        rows: rows.into_iter().flatten().map(|(r, _)| r).collect(),
    })
}

/// The headline for one shader at one output precision: the smallest swept memory whose
/// program does not spill, and what each smaller memory costs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fit {
    pub shader: String,
    pub output_bits: u32,
    /// The smallest memory with no spill blocks (`None`: it spills or is refused at every
    /// memory swept).
    pub fits_bits: Option<u32>,
    pub fits_clocks: Option<u64>,
    pub fits_frame_us: Option<f64>,
    /// The memories below it: (bits, clocks, frame µs, spill blocks, refused).
    pub below: Vec<Below>,
}

/// A memory below the fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Below {
    pub memory_bits: u32,
    pub clocks: Option<u64>,
    pub spill_blocks: Option<u32>,
    pub frame_us: Option<f64>,
    pub refused: Option<String>,
}

/// Per shader and output precision, the smallest memory that fits and what less costs,
/// from the rows with the backing store on at one array and renderer count (the plot's:
/// 128×128 and 16 when swept, else the first of each).
pub fn fits(sweep: &Sweep) -> Vec<Fit> {
    let (array, renderers) = plot_machine(&sweep.plan.axes);
    let mut out = Vec::new();
    for shader in &sweep.plan.shaders {
        for &ob in &sweep.plan.axes.output_bits {
            let mut rows: Vec<&Row> = sweep
                .rows
                .iter()
                .filter(|r| {
                    &r.shader == shader
                        && r.output_bits == ob
                        && r.backing_store
                        && r.array == array
                        && r.renderers == renderers
                })
                .collect();
            if rows.is_empty() {
                continue;
            }
            rows.sort_by_key(|r| r.memory_bits);
            let fit = rows
                .iter()
                .find(|r| r.refused.is_none() && r.spill_blocks == Some(0));
            let below = rows
                .iter()
                .filter(|r| fit.is_none_or(|f| r.memory_bits < f.memory_bits))
                .map(|r| Below {
                    memory_bits: r.memory_bits,
                    clocks: r.clocks,
                    spill_blocks: r.spill_blocks,
                    frame_us: r.frame_us,
                    refused: r.refused.clone(),
                })
                .collect();
            out.push(Fit {
                shader: shader.clone(),
                output_bits: ob,
                fits_bits: fit.map(|r| r.memory_bits),
                fits_clocks: fit.and_then(|r| r.clocks),
                fits_frame_us: fit.and_then(|r| r.frame_us),
                below,
            });
        }
    }
    out
}

/// The array and renderer count the plot and the headline show: Pixel-Planes 5's where
/// swept, else the first of each axis.
pub fn plot_machine(axes: &Axes) -> (String, u32) {
    let array = if axes.arrays.iter().any(|a| a == "128x128") {
        "128x128".to_string()
    } else {
        axes.arrays.first().cloned().unwrap_or_default()
    };
    let renderers = if axes.renderers.contains(&16) {
        16
    } else {
        axes.renderers.first().copied().unwrap_or(16)
    };
    (array, renderers)
}

/// The plot's background, ink and frame, as the other pictures have them.
const PLOT_BACKGROUND: image::Rgb<u8> = crate::validate::diff::BACKGROUND;
const PLOT_FRAME: image::Rgb<u8> = image::Rgb([90, 90, 90]);

/// One colour per shader line, told apart on the dark background (cycled past ten).
const LINE_COLOURS: [image::Rgb<u8>; 10] = [
    image::Rgb([230, 90, 80]),
    image::Rgb([90, 170, 240]),
    image::Rgb([240, 200, 60]),
    image::Rgb([110, 210, 120]),
    image::Rgb([200, 120, 230]),
    image::Rgb([250, 150, 60]),
    image::Rgb([80, 220, 210]),
    image::Rgb([240, 120, 180]),
    image::Rgb([170, 170, 170]),
    image::Rgb([160, 200, 90]),
];

/// The plot's size in pixels.
pub const PLOT_SIZE: (u32, u32) = (880, 520);

/// The rows the plot shows: the backing store on (off when only that is swept), 8-bit
/// output (else the first swept), the array and renderers of [`plot_machine`].
fn plotted<'s>(sweep: &'s Sweep, shader: &str) -> Vec<&'s Row> {
    let axes = &sweep.plan.axes;
    let (array, renderers) = plot_machine(axes);
    let store = axes.backing_store.contains(&true) || axes.backing_store.is_empty();
    let ob = if axes.output_bits.contains(&8) {
        8
    } else {
        axes.output_bits.first().copied().unwrap_or(8)
    };
    let mut rows: Vec<&Row> = sweep
        .rows
        .iter()
        .filter(|r| {
            r.shader == shader
                && r.backing_store == store
                && r.output_bits == ob
                && r.array == array
                && r.renderers == renderers
        })
        .collect();
    rows.sort_by_key(|r| r.memory_bits);
    rows
}

/// The plot of `--plot`: the scene's frame time against memory bits per processor, one line
/// per shader through its memories (a refused frame leaves a gap), at one machine otherwise
/// (named in the caption), with ticked axes and a key of the shaders.
pub fn plot(sweep: &Sweep) -> image::RgbImage {
    use crate::picture::legend::{INK, nice_ticks, number};
    use crate::picture::{Canvas, Rect};
    let (w, h) = PLOT_SIZE;
    let mut c = Canvas::new(w, h, PLOT_BACKGROUND);
    let area = Rect::new(80, 40, w - 80 - 190, h - 40 - 70);
    let lines: Vec<(&String, Vec<&Row>)> = sweep
        .plan
        .shaders
        .iter()
        .map(|s| (s, plotted(sweep, s)))
        .collect();
    let bits = &sweep.plan.axes.bits;
    let (lo, hi) = (
        bits.iter().copied().min().unwrap_or(0),
        bits.iter().copied().max().unwrap_or(1),
    );
    let top = lines
        .iter()
        .flat_map(|(_, rows)| rows.iter().filter_map(|r| r.frame_us))
        .fold(0.0f64, f64::max);
    let ticks = nice_ticks(top * 1.05, 6);
    let y_top = ticks
        .last()
        .copied()
        .filter(|&t| t >= top)
        .unwrap_or(top)
        .max(1.0);
    let x_of = |b: u32| {
        let span = f64::from(hi.saturating_sub(lo).max(1));
        area.x + ((f64::from(b.saturating_sub(lo)) / span) * f64::from(area.w - 1)).round() as i64
    };
    let y_of = |us: f64| area.bottom() - 1 - ((us / y_top) * f64::from(area.h - 1)).round() as i64;
    c.outline(area, PLOT_FRAME);
    for &t in &ticks {
        let y = y_of(t);
        c.fill(Rect::new(area.x - 5, y, 5, 1), INK);
        let label = number(t);
        let lw = crate::picture::font::text_width(&label, 1);
        c.text(area.x - 8 - i64::from(lw), y - 4, &label, 1, INK);
    }
    for &b in bits {
        let x = x_of(b);
        c.fill(Rect::new(x, area.bottom(), 1, 5), INK);
        let label = b.to_string();
        let lw = crate::picture::font::text_width(&label, 1);
        c.text(x - i64::from(lw) / 2, area.bottom() + 8, &label, 1, INK);
    }
    c.text(
        area.x,
        area.bottom() + 24,
        "memory bits per pixel processor",
        1,
        INK,
    );
    c.text(area.x - 70, area.y - 16, "frame us", 1, INK);
    let (array, renderers) = plot_machine(&sweep.plan.axes);
    let title = format!("{}: modeled frame time against memory", sweep.plan.scene);
    c.text(area.x, 8, &Canvas::fit(&title, w - 100, 1), 1, INK);
    let store =
        sweep.plan.axes.backing_store.contains(&true) || sweep.plan.axes.backing_store.is_empty();
    let caption = format!(
        "backing store {}, {array} array, {renderers} renderers; a gap: the frame is refused",
        if store { "on" } else { "off" }
    );
    c.text(
        area.x,
        area.bottom() + 40,
        &Canvas::fit(&caption, w - 100, 1),
        1,
        INK,
    );
    let key_x = area.right() + 20;
    for (i, (name, rows)) in lines.iter().enumerate() {
        let colour = LINE_COLOURS[i % LINE_COLOURS.len()];
        let mut last: Option<(i64, i64)> = None;
        for r in rows {
            match r.frame_us {
                Some(us) => {
                    let p = (x_of(r.memory_bits), y_of(us));
                    if let Some(q) = last {
                        c.line(q, p, colour);
                    }
                    c.fill(Rect::new(p.0 - 2, p.1 - 2, 5, 5), colour);
                    last = Some(p);
                }
                None => last = None,
            }
        }
        let y = area.y + 4 + i as i64 * 16;
        c.fill(Rect::new(key_x, y, 14, 8), colour);
        c.text(key_x + 20, y, &Canvas::fit(name, 150, 1), 1, INK);
    }
    c.into_image()
}
