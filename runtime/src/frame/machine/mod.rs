//! Frames on the modeled Pixel-Planes 5 (docs/frames.md): per region, the geometry pass
//! (the machine's microcode, `crate::machine::raster`, or the CPU reference's G-buffer
//! written into pixel memory, [`reference`]) leaves the G-buffer, the depth code and the
//! material id in pixel memory; the G-buffer is saved to the top blocks of the backing store;
//! then one shading pass per (shader, binding) present in the region ([`programs`]) runs under
//! the enable of its material ids, the G-buffer reloaded before each but the first, and its
//! output codes are read back into the frame ([`region`]). Regions run in parallel (rayon),
//! each on a simulator of its own made when it starts (8 MB of backing store each: never all
//! at once). The frame time is modeled from the programs' static clocks ([`timing`]).

pub mod programs;
pub mod reference;
pub mod region;
pub mod timing;

use std::collections::HashSet;
use std::time::Instant;

use ppsl_compiler::analysis::{Accuracy, RawInputs, RealInputs};
use ppsl_compiler::arch::Machine;
use ppsl_compiler::arch::isa::Instr;
use ppsl_compiler::back::pxpl::{MachineProgram, ReserveError, reserved_machine};
use ppsl_compiler::ir::{Expr, Input};
use rayon::prelude::*;

use super::{Frame, FrameError, FrameOptions, FrameStats, PassStats, Prepared};
use crate::frame::material::FrameMaterial;
use crate::machine::pass::read_outputs;
use crate::machine::raster::{FrameLayout, GeometryError, RasterMaterial, geometry_program};
use crate::machine::{DecodedProgram, SimError, Simulator};
use crate::raster::NONE;
use crate::scene::Scene;
use crate::validate::machine::MachineJudge;
pub use programs::{PassProgram, ProgramCache, Refused};
pub use region::{SavedGBuffer, select_program};
pub use timing::{FrameTime, RegionClocks};

/// Where a machine frame's G-buffer comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum GeometrySource {
    /// The geometry pass on the machine (`machine::raster::geometry_program`).
    #[default]
    Microcode,
    /// The CPU reference rasterizer's G-buffer written into pixel memory ([`reference`]).
    Reference,
}

impl GeometrySource {
    pub fn name(self) -> &'static str {
        match self {
            GeometrySource::Microcode => "microcode",
            GeometrySource::Reference => "reference",
        }
    }
}

/// How a machine frame is made.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MachineOptions {
    pub geometry: GeometrySource,
    /// The order of a region's passes: groups by their rank here (a group missing comes after,
    /// by index); empty: by group index.
    pub pass_order: Vec<usize>,
    /// Judge every shaded pixel against the oracles on the machine's decoded G-buffer
    /// (`validate SCENE`).
    pub judge: bool,
}

/// One shading pass of a machine frame.
#[derive(Debug, Clone, PartialEq)]
pub struct MachinePassStats {
    pub surface: String,
    pub materials: Vec<String>,
    /// The program's clocks (one region).
    pub clocks: u64,
    /// Setting its enable from the material ids (one region).
    pub select_clocks: u64,
    /// Its G-buffer's bits.
    pub gbuffer_bits: u32,
    /// Regions it ran in, and pixels it shaded.
    pub regions: usize,
    pub pixels: usize,
}

/// The modeled machine's figures for one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct MachineStats {
    pub geometry: GeometrySource,
    /// R: the frame's own bits at the top of memory, and where they are.
    pub reserved_bits: u32,
    pub layout: FrameLayout,
    /// G: the G-buffer bits `[0, G)` saved after the geometry pass, and the store blocks.
    pub gbuffer_bits: u32,
    pub saved_blocks: Vec<u16>,
    pub passes: Vec<MachinePassStats>,
    /// Per region, its clocks per stage.
    pub regions: Vec<RegionClocks>,
    pub time: FrameTime,
    /// Wall ms: compiling the passes (or finding them cached), and simulating the regions.
    pub compile_ms: f64,
    pub simulate_ms: f64,
}

/// One shaded pixel judged against the oracles (with [`MachineOptions::judge`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PixelCheck {
    /// Frame pixel index (row-major).
    pub pixel: usize,
    /// The pass (index into [`MachineStats::passes`]).
    pub pass: usize,
    /// The simulator's codes equal the exact evaluator's on the decoded G-buffer.
    pub exact: bool,
    pub marginal: bool,
    pub out_of_domain: bool,
    /// Some channel is farther from the f64 interpreter than the stated bound.
    pub violates: bool,
    /// The largest channel error against the interpreter, in LSBs.
    pub error_lsb: f64,
    /// The decoded G-buffer differs from the CPU reference's quantized inputs (fields
    /// differing, and the largest difference in raw LSBs).
    pub fields_differing: u32,
    pub max_field_diff: u64,
    /// How far the f64 interpreter's codes move, in output LSBs, between the CPU reference's
    /// inputs and the machine's decoded G-buffer (0 where they are equal): a shader that is
    /// steep or discontinuous there (a checker's edge) turns a field within its bound into a
    /// larger difference from the JIT frame, which reads the CPU's inputs.
    pub input_shift_lsb: f64,
}

/// Why a machine frame cannot be made.
#[derive(Debug, Clone, thiserror::Error)]
pub enum MachineFrameError {
    #[error(transparent)]
    Frame(#[from] FrameError),
    #[error("the frame's own bits: {0}")]
    Reserve(#[from] ReserveError),
    #[error("material `{}` (surface `{}`) does not compile on the machine less the frame's reserved bits", .0.material, .0.surface)]
    Refused(Box<Refused>),
    #[error("{0}")]
    Collision(String),
    #[error("region {region}: {error}")]
    Geometry { region: usize, error: GeometryError },
    #[error("the simulator could not run the frame: {0}")]
    Sim(#[from] SimError),
}

/// A machine frame: the picture and, with judging, every shaded pixel's verdict.
#[derive(Debug, Clone)]
pub struct MachineFrame {
    pub frame: Frame,
    pub checks: Vec<PixelCheck>,
}

/// What every region's run shares.
struct Context<'a> {
    prepared: &'a Prepared<'a>,
    machine: &'a Machine,
    layout: FrameLayout,
    passes: &'a [PassProgram],
    decoded: Vec<DecodedProgram>,
    judges: Vec<Option<MachineJudge<'a>>>,
    /// Per material, its pass.
    pass_of: Vec<usize>,
    saved: SavedGBuffer,
    options: &'a MachineOptions,
    frame_options: &'a FrameOptions,
    background: [u8; 3],
}

/// One region after its passes.
struct RegionOut {
    rgb: Vec<u8>,
    material: Vec<u32>,
    depth: Vec<u32>,
    /// Per pass run, (pass, pixels).
    passes: Vec<(usize, usize)>,
    clocks: RegionClocks,
    checks: Vec<PixelCheck>,
}

/// The frame's memory contract and its shading passes: the frame's own bits, each group's
/// program (compiled for `view` on the machine less the reserve, or from `cache`) and the
/// blocks the G-buffer is saved to after the geometry pass.
pub struct FramePasses {
    pub layout: FrameLayout,
    pub passes: Vec<PassProgram>,
    pub saved: SavedGBuffer,
}

/// The [`FramePasses`] of a frame of `materials` (grouped by `group_of`) seen with `view`.
pub fn frame_passes(
    materials: &[FrameMaterial],
    group_of: &[usize],
    view: &ppsl_compiler::ir::View,
    machine: &Machine,
    options: &FrameOptions,
    cache: &ProgramCache,
) -> Result<FramePasses, MachineFrameError> {
    let layout = FrameLayout::new(machine, materials.len());
    let reduced = reserved_machine(machine, layout.reserved)?;
    let target = Accuracy {
        output_bits: options.output_bits as u8,
        ..Accuracy::default()
    };
    let used = vec![true; materials.len()];
    let passes = programs::passes(materials, group_of, &used, view, &reduced, target, cache)
        .map_err(MachineFrameError::Refused)?;
    let limit = u32::from(layout.depth_start);
    let g_bits = passes
        .iter()
        .map(|p| u32::from(p.program.gbuffer.on_chip_end()))
        .max()
        .unwrap_or(0);
    // The passes' G-buffer blocks some other pass stores into: the frame keeps copies.
    let mut pass_blocks: Vec<u16> = Vec::new();
    for p in &passes {
        for b in p.program.gbuffer.entries.iter().filter_map(|e| e.block) {
            let clobbered = passes
                .iter()
                .any(|q| q.group != p.group && blocks_of(&q.program, true).contains(&b));
            if clobbered && !pass_blocks.contains(&b) {
                pass_blocks.push(b);
            }
        }
    }
    pass_blocks.sort_unstable();
    let saved = SavedGBuffer::new(machine, g_bits, limit, &pass_blocks).ok_or_else(|| {
        MachineFrameError::Collision(format!(
            "the G-buffer's {g_bits} bits and {} pass blocks do not fit the backing store's blocks below the reserve",
            pass_blocks.len()
        ))
    })?;
    check_blocks(&passes, &saved)?;
    Ok(FramePasses {
        layout,
        passes,
        saved,
    })
}

/// Renders `scene` on the modeled machine (`materials` indexed like the scene's), on the
/// current rayon pool.
pub fn render(
    scene: &Scene,
    materials: &[FrameMaterial],
    options: &FrameOptions,
    machine: &Machine,
    machine_options: &MachineOptions,
    cache: &ProgramCache,
) -> Result<MachineFrame, MachineFrameError> {
    let start = Instant::now();
    let prepared = super::prepare(scene, materials, options)?;
    let geometry_ms = super::ms(start);
    let compile_start = Instant::now();
    let view = prepared.geometry.camera.view;
    let FramePasses {
        layout,
        passes,
        saved,
    } = frame_passes(
        materials,
        &prepared.group_of,
        &view,
        machine,
        options,
        cache,
    )?;
    let compile_ms = super::ms(compile_start);
    let group_of = &prepared.group_of;
    let pass_of: Vec<usize> = group_of
        .iter()
        .map(|g| passes.iter().position(|p| p.group == *g).unwrap_or(0))
        .collect();
    let decoded = passes
        .iter()
        .map(|p| DecodedProgram::new(machine, &p.program.program))
        .collect::<Result<Vec<_>, _>>()?;
    let judges = passes
        .iter()
        .map(|p| {
            machine_options
                .judge
                .then(|| MachineJudge::new(&p.program))
                .flatten()
        })
        .collect();
    let ctx = Context {
        prepared: &prepared,
        machine,
        layout,
        passes: &passes,
        decoded,
        judges,
        pass_of,
        saved,
        options: machine_options,
        frame_options: options,
        background: super::options_background(scene, options.output_bits),
    };
    let sim_start = Instant::now();
    // Every region's outcome, then the first error in region order: which region a refused
    // frame names does not depend on the threads.
    let regions: Vec<Result<RegionOut, MachineFrameError>> = (0..prepared.geometry.regions.count())
        .into_par_iter()
        .map(|k| run_region(&ctx, k))
        .collect();
    let regions: Vec<RegionOut> = regions.into_iter().collect::<Result<_, _>>()?;
    let simulate_ms = super::ms(sim_start);

    let view = prepared.geometry.camera.view;
    let (width, height) = (view.width, view.height);
    let mut rgb = vec![0u8; width as usize * height as usize * 3];
    let mut material = vec![NONE; width as usize * height as usize];
    let mut depth = vec![u32::MAX; width as usize * height as usize];
    let mut pass_counts = vec![(0usize, 0usize); passes.len()];
    let mut checks = Vec::new();
    for (k, out) in regions.iter().enumerate() {
        let r = prepared.rasters[k].rect;
        let w = r.width();
        for row in 0..r.height() {
            let y = r.y0 as usize + row;
            let o = y * width as usize + r.x0 as usize;
            rgb[o * 3..(o + w) * 3].copy_from_slice(&out.rgb[row * w * 3..(row + 1) * w * 3]);
            material[o..o + w].copy_from_slice(&out.material[row * w..(row + 1) * w]);
            depth[o..o + w].copy_from_slice(&out.depth[row * w..(row + 1) * w]);
        }
        for &(p, n) in &out.passes {
            pass_counts[p].0 += 1;
            pass_counts[p].1 += n;
        }
        checks.extend_from_slice(&out.checks);
    }
    let clocks: Vec<RegionClocks> = regions.iter().map(|r| r.clocks).collect();
    let time = timing::frame_time(
        machine,
        &clocks,
        prepared.geometry.triangles,
        width as usize * height as usize,
    );
    let pass_stats: Vec<MachinePassStats> = passes
        .iter()
        .zip(&pass_counts)
        .map(|(p, &(regions, pixels))| MachinePassStats {
            surface: p.surface.clone(),
            materials: p
                .materials
                .iter()
                .map(|&m| materials[m].name.clone())
                .collect(),
            clocks: p.program.stats.clocks,
            select_clocks: machine.program_clocks(&select_program(&layout, &ids(p))),
            gbuffer_bits: p.program.gbuffer.bits,
            regions,
            pixels,
        })
        .collect();
    let stats = FrameStats {
        width,
        height,
        regions: prepared.geometry.regions.count(),
        triangles: prepared.geometry.triangles,
        primitives: prepared.geometry.primitives.len(),
        covered_pixels: material.iter().filter(|&&m| m != NONE).count(),
        passes: pass_stats
            .iter()
            .filter(|p| p.regions > 0)
            .map(|p| PassStats {
                surface: p.surface.clone(),
                materials: p.materials.clone(),
                regions: p.regions,
                pixels: p.pixels,
            })
            .collect(),
        length_violations: super::length_violations(scene, materials, &prepared.geometry),
        geometry_ms,
        setup_ms: prepared.setup_ms,
        raster_ms: prepared.raster_ms,
        gbuffer_ms: 0.0,
        shading_ms: simulate_ms + compile_ms,
        jit_compile_ms: 0.0,
        machine: Some(MachineStats {
            geometry: machine_options.geometry,
            reserved_bits: layout.reserved,
            layout,
            gbuffer_bits: ctx.saved.bits,
            saved_blocks: ctx.saved.blocks.clone(),
            passes: pass_stats,
            regions: clocks,
            time,
            compile_ms,
            simulate_ms,
        }),
    };
    Ok(MachineFrame {
        frame: Frame {
            width,
            height,
            rgb,
            material,
            depth,
            stats,
        },
        checks,
    })
}

/// The material ids a pass shades.
fn ids(pass: &PassProgram) -> Vec<u32> {
    pass.materials.iter().map(|&m| m as u32 + 1).collect()
}

/// The store blocks a program moves (`stores`: only those it writes).
fn blocks_of(program: &MachineProgram, stores: bool) -> HashSet<u16> {
    program
        .program
        .instrs
        .iter()
        .filter_map(|i| match *i {
            Instr::StoreBlock { block, .. } => Some(block),
            Instr::LoadBlock { block, .. } if !stores => Some(block),
            _ => None,
        })
        .collect()
}

/// Refuses a frame whose passes' backing-store blocks collide with the blocks the frame
/// keeps (its saved G-buffer and its copies of the passes' G-buffer blocks).
pub fn check_blocks(passes: &[PassProgram], saved: &SavedGBuffer) -> Result<(), MachineFrameError> {
    let reserved: HashSet<u16> = saved.reserved_blocks().into_iter().collect();
    for p in passes {
        let mut used = blocks_of(&p.program, false);
        used.extend(p.program.gbuffer.entries.iter().filter_map(|e| e.block));
        if let Some(b) = used.intersection(&reserved).min() {
            return Err(MachineFrameError::Collision(format!(
                "pass `{}` uses store block {b}, which holds the frame's saved G-buffer",
                p.surface
            )));
        }
    }
    Ok(())
}

/// The passes present in a region (materials seen), in the options' order.
fn ordered_passes(ctx: &Context, present: &[bool]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..ctx.passes.len()).filter(|&p| present[p]).collect();
    let rank = |p: usize| {
        let g = ctx.passes[p].group;
        (
            ctx.options
                .pass_order
                .iter()
                .position(|&x| x == g)
                .unwrap_or(usize::MAX),
            g,
        )
    };
    order.sort_by_key(|&p| rank(p));
    order
}

/// The geometry pass, the passes and the readout of region `k`.
fn run_region(ctx: &Context, k: usize) -> Result<RegionOut, MachineFrameError> {
    let machine = ctx.machine;
    let prepared = ctx.prepared;
    let layout = &ctx.layout;
    let rect = prepared.rasters[k].rect;
    let (w, n) = (rect.width(), rect.area());
    let aw = machine.array_width as usize;
    let sim_pixel = |i: usize| (i / w) * aw + i % w;
    let mut sim = Simulator::new(machine);
    sim.set_origin(rect.x0, rect.y0);
    let program_of: Vec<Option<&MachineProgram>> = ctx
        .pass_of
        .iter()
        .map(|&p| ctx.passes.get(p).map(|p| &*p.program))
        .collect();
    let raster = match ctx.options.geometry {
        GeometrySource::Reference => {
            reference::write_region(&mut sim, prepared, k, &program_of, layout)?;
            None
        }
        GeometrySource::Microcode => {
            let materials: Vec<RasterMaterial> = prepared
                .materials
                .iter()
                .zip(&program_of)
                .filter_map(|(material, p)| {
                    Some(RasterMaterial {
                        program: (*p)?,
                        material,
                    })
                })
                .collect();
            let gp = geometry_program(
                &prepared.geometry,
                k,
                prepared.scene,
                &materials,
                layout,
                machine,
            )
            .map_err(|error| MachineFrameError::Geometry { region: k, error })?;
            sim.run(&gp.program)?;
            Some(gp.clocks)
        }
    };
    // What the machine holds after the geometry pass: its material ids and depth codes.
    let ids = sim.read_field(
        u32::from(layout.material_start),
        u32::from(layout.material_bits),
        false,
    )?;
    let depths = sim.read_field(
        u32::from(layout.depth_start),
        u32::from(layout.depth_bits),
        false,
    )?;
    let mut material = vec![NONE; n];
    let mut depth = vec![u32::MAX; n];
    let mut present = vec![false; ctx.passes.len()];
    for i in 0..n {
        let p = sim_pixel(i);
        let id = ids[p] as usize;
        if id == 0 {
            continue;
        }
        let m = id - 1;
        let Some(&pass) = ctx.pass_of.get(m) else {
            return Err(SimError::Inspect(format!(
                "region {k}: pixel {i} holds material id {id}, beyond the scene's materials"
            ))
            .into());
        };
        material[i] = m as u32;
        depth[i] = depths[p] as u32;
        present[pass] = true;
    }
    let decoded = if ctx.options.judge {
        Some(decode_gbuffer(ctx, &sim, k, &material, &depth)?)
    } else {
        None
    };
    let mut clocks = RegionClocks {
        raster,
        ..RegionClocks::default()
    };
    let store = ctx.saved.store();
    sim.run(&store)?;
    clocks.transfer += machine.program_clocks(&store);
    let mut rgb = Vec::with_capacity(n * 3);
    for _ in 0..n {
        rgb.extend_from_slice(&ctx.background);
    }
    let mut passes_run = Vec::new();
    let mut checks = Vec::new();
    let bits = ctx.frame_options.output_bits;
    for (j, &pi) in ordered_passes(ctx, &present).iter().enumerate() {
        let pass = &ctx.passes[pi];
        // The first pass finds the G-buffer as the geometry pass left it, unless copying
        // the passes' blocks went through the window.
        if j > 0 || !ctx.saved.copies.is_empty() {
            let blocks: Vec<u16> = if j > 0 {
                pass.program
                    .gbuffer
                    .entries
                    .iter()
                    .filter_map(|e| e.block)
                    .collect()
            } else {
                Vec::new()
            };
            let reload = ctx.saved.reload(&blocks);
            sim.run(&reload)?;
            clocks.transfer += machine.program_clocks(&reload);
        }
        let select = select_program(layout, &self::ids(pass));
        sim.run(&select)?;
        clocks.select += machine.program_clocks(&select);
        clocks.shade += sim.run_code(&ctx.decoded[pi])?;
        let codes = read_outputs(&sim, &pass.program)?;
        let out_bits: usize = pass.program.outputs.iter().map(|o| o.bits.len()).sum();
        clocks.transfer += region::readout_clocks(machine, out_bits);
        let mut shaded = 0;
        for i in 0..n {
            let m = material[i];
            if m == NONE || ctx.pass_of[m as usize] != pi {
                continue;
            }
            shaded += 1;
            let p = sim_pixel(i);
            let byte = |c: usize| super::to_byte(codes[c][p], bits);
            let px = if codes.len() == 1 {
                let v = byte(0);
                [v, v, v]
            } else {
                [byte(0), byte(1), byte(2)]
            };
            rgb[i * 3..i * 3 + 3].copy_from_slice(&px);
            if let (Some(judge), Some(decoded)) = (&ctx.judges[pi], &decoded)
                && let Some((real, raw, diff, cpu)) = &decoded[i]
            {
                let v = judge.judge(real, raw, &codes, p);
                let input_shift_lsb = cpu
                    .as_ref()
                    .map_or(0.0, |cpu| judge.oracle_shift_lsb(cpu, real));
                let frame_pixel = (rect.y0 as usize + i / w)
                    * prepared.geometry.camera.view.width as usize
                    + rect.x0 as usize
                    + i % w;
                checks.push(PixelCheck {
                    pixel: frame_pixel,
                    pass: pi,
                    exact: v.exact,
                    marginal: v.marginal,
                    out_of_domain: v.out_of_domain,
                    violates: v.violates(judge.plan()),
                    error_lsb: v.error_lsb.iter().copied().fold(0.0, f64::max),
                    fields_differing: diff.0,
                    max_field_diff: diff.1,
                    input_shift_lsb,
                });
            }
        }
        passes_run.push((pi, shaded));
    }
    Ok(RegionOut {
        rgb,
        material,
        depth,
        passes: passes_run,
        clocks,
        checks,
    })
}

/// A decoded pixel: the oracles' inputs, the raws, (fields differing from the CPU
/// reference, largest raw difference), and the CPU reference's own inputs where its fields
/// differ.
type Decoded = Option<(RealInputs, RawInputs, (u32, u64), Option<RealInputs>)>;

/// Per region pixel: the G-buffer the machine holds after the geometry pass, decoded by the
/// visible material's layout into the oracles' inputs (screen: the pixel's centre, which the
/// QEE delivers), and compared with the CPU reference's quantized inputs.
fn decode_gbuffer(
    ctx: &Context,
    sim: &Simulator,
    k: usize,
    material: &[u32],
    depth: &[u32],
) -> Result<Vec<Decoded>, SimError> {
    let prepared = ctx.prepared;
    let rect = prepared.rasters[k].rect;
    let w = rect.width();
    let aw = ctx.machine.array_width as usize;
    let bb = ctx.machine.block_bits;
    // Every field of every pass present, read once for the whole region.
    let mut fields: Vec<Vec<Vec<i64>>> = Vec::with_capacity(ctx.passes.len());
    let present: HashSet<usize> = material
        .iter()
        .filter(|&&m| m != NONE)
        .map(|&m| ctx.pass_of[m as usize])
        .collect();
    for (pi, pass) in ctx.passes.iter().enumerate() {
        if !present.contains(&pi) {
            fields.push(Vec::new());
            continue;
        }
        let mut f = Vec::new();
        for e in &pass.program.gbuffer.entries {
            let (start, width, signed) = (u32::from(e.start), u32::from(e.width), e.format.signed);
            f.push(match e.block {
                None => sim.read_field(start, width, signed)?,
                Some(b) => sim.read_store_field(u32::from(b) * bb + start, width, signed)?,
            });
        }
        fields.push(f);
    }
    let mut out = Vec::with_capacity(rect.area());
    for (i, &m) in material.iter().enumerate() {
        if m == NONE {
            out.push(None);
            continue;
        }
        let pi = ctx.pass_of[m as usize];
        let program = &ctx.passes[pi].program;
        let plan = &program.plan;
        let p = (i / w) * aw + i % w;
        let (x, y) = (rect.x0 + (i % w) as i64, rect.y0 + (i / w) as i64);
        let mut real = RealInputs {
            params: plan
                .surface
                .params
                .iter()
                .map(|param| vec![0.0; param.ty.components()])
                .collect(),
            screen: [x as f64 + 0.5, y as f64 + 0.5],
            // The z-buffer's code, unless the shader reads `depth` in a field of its own.
            depth: crate::raster::setup::depth_of_code(depth[i]),
            samples: Vec::new(),
        };
        for (e, values) in program.gbuffer.entries.iter().zip(&fields[pi]) {
            let v = e.format.value(values[p]);
            match plan.surface.values[e.value].expr {
                Expr::Param(id) => {
                    if let Some(c) = real.params.get_mut(id).and_then(|c| c.get_mut(e.component)) {
                        *c = v;
                    }
                }
                Expr::Input(Input::Depth) => real.depth = v,
                _ => {}
            }
        }
        let mut raw = ppsl_compiler::analysis::quantize_inputs(plan, &real);
        // The exact evaluator takes the machine's raws themselves.
        for (e, values) in program.gbuffer.entries.iter().zip(&fields[pi]) {
            if let Some(c) = raw
                .leaves
                .get_mut(e.value.index())
                .and_then(|l| l.get_mut(e.component))
            {
                *c = values[p];
            }
        }
        // The CPU reference's raws of the same pixel, where the CPU shows the same material.
        let mut diff = (0u32, 0u64);
        let mut cpu_inputs = None;
        if let Some((cm, data)) = prepared.pixel(k, i)
            && cm == m as usize
        {
            let primitive =
                &prepared.geometry.primitives[prepared.rasters[k].primitive[i] as usize];
            let q = crate::raster::varyings::perspective_denominator(primitive, x, y);
            let cpu = reference::real_inputs(program, &data, q);
            let want = ppsl_compiler::analysis::quantize_inputs(plan, &cpu);
            for (e, values) in program.gbuffer.entries.iter().zip(&fields[pi]) {
                let w = want
                    .leaves
                    .get(e.value.index())
                    .and_then(|l| l.get(e.component))
                    .copied()
                    .unwrap_or(0);
                let d = values[p].abs_diff(w);
                if d > 0 {
                    diff.0 += 1;
                    diff.1 = diff.1.max(d);
                }
            }
            if diff.0 > 0 {
                cpu_inputs = Some(cpu);
            }
        }
        out.push(Some((real, raw, diff, cpu_inputs)));
    }
    Ok(out)
}
