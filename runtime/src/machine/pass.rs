//! A shading pass on the simulator: writes one region's G-buffer into pixel memory by the
//! compiled program's layout, runs the [`MachineProgram`], and reads the stored output
//! codes back (G-buffer fields the program reloads from the backing store are stored there
//! first, block by block through the top of memory, as the geometry pass would). The inputs
//! are the raw fixed-point integers the geometry pass would store ([`RawInputs`], one per
//! pixel in row-major order: what `analysis::fixed` quantizes), so the exact evaluator, given the same raws, must produce the same codes bit for bit.

use ppsl_compiler::analysis::RawInputs;
use ppsl_compiler::back::pxpl::{GBufferEntry, MachineProgram};
use ppsl_compiler::target::isa::{Instr, Program};

use super::{SimError, Simulator};

/// Loads every G-buffer field of `program` for every pixel of `sim`'s region.
/// `pixels[p]` is pixel `p` (row-major); missing pixels get zeros.
pub fn load_gbuffer(
    sim: &mut Simulator,
    program: &MachineProgram,
    pixels: &[RawInputs],
) -> Result<(), SimError> {
    let n = sim.machine().pixels();
    let values = |e: &GBufferEntry| -> Vec<i64> {
        (0..n)
            .map(|p| {
                pixels
                    .get(p)
                    .and_then(|raw| raw.leaves.get(e.value.index()))
                    .and_then(|l| l.get(e.component))
                    .copied()
                    .unwrap_or(0)
            })
            .collect()
    };
    // Fields the program reloads from the backing store: the geometry pass writes each block
    // through the top of memory and stores it, before the on-chip fields.
    let top = sim.machine().memory_bits - sim.machine().block_bits;
    let mut blocks: Vec<u16> = program
        .gbuffer
        .entries
        .iter()
        .filter_map(|e| e.block)
        .collect();
    blocks.sort_unstable();
    blocks.dedup();
    for block in blocks {
        for e in program
            .gbuffer
            .entries
            .iter()
            .filter(|e| e.block == Some(block))
        {
            sim.write_field(top + u32::from(e.start), u32::from(e.width), &values(e))?;
        }
        let mut store = Program::new();
        store.instrs.push(Instr::StoreBlock {
            base: top as u16,
            block,
        });
        sim.run(&store)?;
    }
    for e in program.gbuffer.entries.iter().filter(|e| e.block.is_none()) {
        sim.write_field(u32::from(e.start), u32::from(e.width), &values(e))?;
    }
    Ok(())
}

/// The stored codes of every output channel (outer: channel in the program's order; inner:
/// pixel, row-major).
pub fn read_outputs(sim: &Simulator, program: &MachineProgram) -> Result<Vec<Vec<u32>>, SimError> {
    program
        .outputs
        .iter()
        .map(|o| {
            let bits: Vec<Vec<i64>> = o
                .bits
                .iter()
                .map(|&b| sim.read_field(u32::from(b), 1, false))
                .collect::<Result<_, _>>()?;
            let n = sim.machine().pixels();
            Ok((0..n)
                .map(|p| {
                    bits.iter()
                        .enumerate()
                        .map(|(i, plane)| (plane[p] as u32 & 1) << i)
                        .sum()
                })
                .collect())
        })
        .collect()
}

/// Loads the G-buffer, runs the pass and reads the outputs; returns the codes and the clocks.
pub fn shade_region(
    sim: &mut Simulator,
    program: &MachineProgram,
    pixels: &[RawInputs],
) -> Result<(Vec<Vec<u32>>, u64), SimError> {
    load_gbuffer(sim, program, pixels)?;
    let clocks = sim.run(&program.program)?;
    Ok((read_outputs(sim, program)?, clocks))
}
