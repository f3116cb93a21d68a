//! The reference geometry source: the CPU reference frame's G-buffer written into pixel
//! memory exactly as `machine::raster::geometry_program` promises to leave it — per visible
//! pixel its material's fields quantized to the program's formats (`analysis::fixed`: the
//! raws the exact evaluator takes), on-chip fields at their bits `[0, G)` and backing-store
//! fields in their blocks, the depth code and the material id at the [`FrameLayout`]'s
//! places (all ones and 0 for the background). It stands in for the geometry pass on the
//! machine, and it is what `validate SCENE` compares the machine's decoded G-buffer with.

use ppsl_compiler::analysis::{RawInputs, RealInputs, quantize_inputs};
use ppsl_compiler::arch::isa::{Instr, Program};
use ppsl_compiler::back::pxpl::MachineProgram;
use ppsl_compiler::back::pxpl::perspective::{DEPTH_RATIO, DERIVATIVE_BOUND};

use crate::frame::Prepared;
use crate::machine::raster::FrameLayout;
use crate::machine::{SimError, Simulator};
use crate::raster::varyings::perspective_denominator;

/// The raws the geometry pass stores for one pixel shaded by `program`, from the CPU
/// reference's inputs of that pixel. Perspective varyings become the program's numerators
/// `u·q`, denominator `q` and derivative numerators `∂u·q²/SLOPE_SCALE` with `q` the one
/// the CPU divided by (`q` given: a triangle's band-scaled denominator); for a sphere,
/// whose values are exact, the largest `q ≤ 1` that keeps every `|∂u|·q²` within the
/// derivative bound (at least 1/4, since the sphere's derivatives are clamped to 0.16).
pub fn raws(
    program: &MachineProgram,
    pixel: &crate::frame::gbuffer::PixelData,
    q: Option<f64>,
) -> RawInputs {
    quantize_inputs(&program.plan, &real_inputs(program, pixel, q))
}

/// The oracles' inputs of the CPU reference's pixel, before quantization ([`raws`]).
pub fn real_inputs(
    program: &MachineProgram,
    pixel: &crate::frame::gbuffer::PixelData,
    q: Option<f64>,
) -> RealInputs {
    let plan = &program.plan;
    let expansion = &program.perspective;
    let q = q.unwrap_or_else(|| {
        let steepest = pixel.derivatives.iter().fold(0.0f64, |m, d| m.max(d.abs()));
        if steepest > 0.0 {
            (DERIVATIVE_BOUND / steepest)
                .sqrt()
                .clamp(1.0 / DEPTH_RATIO, 1.0)
        } else {
            1.0
        }
    });
    let params = expansion.params_at(
        &plan.surface,
        &pixel.varyings,
        &pixel.derivatives,
        q,
        Some(DERIVATIVE_BOUND),
    );
    RealInputs {
        params,
        screen: pixel.screen,
        depth: pixel.depth,
        samples: Vec::new(),
    }
}

/// One region's memory after the reference geometry pass, before it is written: per
/// simulator pixel, the on-chip G-buffer bits (64 a word) and per store block its bits.
struct Image {
    words: usize,
    memory: Vec<u64>,
    blocks: Vec<(u16, Vec<u64>)>,
}

impl Image {
    fn set(&mut self, pixel: usize, start: u32, width: u32, raw: i64) {
        for b in 0..width {
            if raw >> b.min(63) & 1 == 1 {
                let bit = (start + b) as usize;
                self.memory[pixel * self.words + bit / 64] |= 1 << (bit % 64);
            }
        }
    }

    fn set_block(
        &mut self,
        pixel: usize,
        pixels: usize,
        block: u16,
        start: u32,
        width: u32,
        raw: i64,
    ) {
        let slot = match self.blocks.iter().position(|(b, _)| *b == block) {
            Some(s) => s,
            None => {
                self.blocks.push((block, vec![0; pixels]));
                self.blocks.len() - 1
            }
        };
        let mask = if width >= 64 { !0 } else { (1u64 << width) - 1 };
        self.blocks[slot].1[pixel] |= ((raw as u64) & mask) << start;
    }
}

/// Writes region `k` of `prepared` into `sim` (zeroed, origin at the region's first pixel)
/// as the geometry pass would: `program_of[m]` is material `m`'s program. The simulator's
/// pixels are the array's, row-major; a region smaller than the array (at the screen's edge)
/// fills its top-left corner. Returns the raws written per region pixel (row-major over the
/// region; `None` for the background).
pub fn write_region(
    sim: &mut Simulator,
    prepared: &Prepared<'_>,
    k: usize,
    program_of: &[Option<&MachineProgram>],
    layout: &FrameLayout,
) -> Result<Vec<Option<(usize, RawInputs)>>, SimError> {
    let machine = sim.machine().clone();
    let n = machine.pixels();
    let aw = machine.array_width as usize;
    let rect = prepared.rasters[k].rect;
    let w = rect.width();
    let limit = u32::from(layout.depth_start);
    let words = limit.div_ceil(64) as usize;
    let mut image = Image {
        words,
        memory: vec![0; n * words],
        blocks: Vec::new(),
    };
    let mut depth = vec![(1i64 << layout.depth_bits) - 1; n];
    let mut material = vec![0i64; n];
    let mut written = Vec::with_capacity(rect.area());
    for i in 0..rect.area() {
        let p = (i / w) * aw + i % w;
        let Some((m, data)) = prepared.pixel(k, i) else {
            written.push(None);
            continue;
        };
        let Some(program) = program_of.get(m).copied().flatten() else {
            written.push(None);
            continue;
        };
        let primitive = &prepared.geometry.primitives[prepared.rasters[k].primitive[i] as usize];
        let (x, y) = (rect.x0 + (i % w) as i64, rect.y0 + (i / w) as i64);
        let raw = raws(program, &data, perspective_denominator(primitive, x, y));
        for e in &program.gbuffer.entries {
            let value = raw
                .leaves
                .get(e.value.index())
                .and_then(|l| l.get(e.component))
                .copied()
                .unwrap_or(0);
            match e.block {
                None => image.set(p, u32::from(e.start), u32::from(e.width), value),
                Some(b) => image.set_block(p, n, b, u32::from(e.start), u32::from(e.width), value),
            }
        }
        depth[p] = i64::from(prepared.rasters[k].depth[i]) & ((1i64 << layout.depth_bits) - 1);
        material[p] = m as i64 + 1;
        written.push(Some((m, raw)));
    }
    // Fields kept in the backing store: each block written through the window just below the
    // reserve and stored (before the on-chip fields, which the window may overlap).
    let block_bits = machine.block_bits;
    if !image.blocks.is_empty() {
        if block_bits > 64 || block_bits > limit {
            return Err(SimError::Inspect(format!(
                "a {block_bits}-bit block cannot be written below a {limit}-bit G-buffer limit"
            )));
        }
        let window = limit - block_bits;
        for (block, values) in &image.blocks {
            let values: Vec<i64> = values.iter().map(|&v| v as i64).collect();
            sim.write_field(window, block_bits, &values)?;
            let mut store = Program::new();
            store.instrs.push(Instr::StoreBlock {
                base: window as u16,
                block: *block,
            });
            sim.run(&store)?;
        }
    }
    // The on-chip image, 64 bits at a time, then the frame's own fields.
    let mut fields: Vec<(u32, u32, Vec<i64>)> = (0..words)
        .map(|wi| {
            let start = wi as u32 * 64;
            let width = (limit - start).min(64);
            let values = (0..n)
                .map(|p| image.memory[p * words + wi] as i64)
                .collect();
            (start, width, values)
        })
        .collect();
    fields.push((
        u32::from(layout.depth_start),
        u32::from(layout.depth_bits),
        depth,
    ));
    fields.push((
        u32::from(layout.material_start),
        u32::from(layout.material_bits),
        material,
    ));
    let refs: Vec<(u32, u32, &[i64])> = fields.iter().map(|(s, w, v)| (*s, *w, &v[..])).collect();
    sim.write_fields(&refs)?;
    Ok(written)
}
