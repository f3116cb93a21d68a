//! A shading pass on the simulator: writes one region's G-buffer into pixel memory by the
//! compiled program's layout, runs the [`MachineProgram`], and reads the stored output
//! codes back (G-buffer fields the program reloads from the backing store are stored there
//! first, block by block through the top of memory, as the geometry pass would). The inputs
//! are the raw fixed-point integers the geometry pass would store ([`RawInputs`], one per
//! pixel in row-major order: what `analysis::fixed` quantizes), so the exact evaluator, given the same raws, must produce the same codes bit for bit.

use ppsl_compiler::analysis::RawInputs;
use ppsl_compiler::arch::isa::{Instr, Program};
use ppsl_compiler::back::pxpl::MachineProgram;

use super::{SimError, Simulator};

/// Loads every G-buffer field of `program` for every pixel of `sim`'s region.
/// `pixels[p]` is pixel `p` (row-major); missing pixels get zeros.
pub fn load_gbuffer(
    sim: &mut Simulator,
    program: &MachineProgram,
    pixels: &[RawInputs],
) -> Result<(), SimError> {
    let n = sim.machine().pixels();
    let values: Vec<Vec<i64>> = program
        .gbuffer
        .entries
        .iter()
        .map(|e| {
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
        })
        .collect();
    // The fields in one place (a backing-store block, or on-chip memory when `None`), at
    // their addresses offset by `base`.
    let fields_of = |block: Option<u16>, base: u32| -> Vec<(u32, u32, &[i64])> {
        program
            .gbuffer
            .entries
            .iter()
            .zip(&values)
            .filter(|(e, _)| e.block == block)
            .map(|(e, v)| (base + u32::from(e.start), u32::from(e.width), &v[..]))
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
        sim.write_fields(&fields_of(Some(block), top))?;
        let mut store = Program::new();
        store.instrs.push(Instr::StoreBlock {
            base: top as u16,
            block,
        });
        sim.run(&store)?;
    }
    sim.write_fields(&fields_of(None, 0))
}

/// The stored codes of every output channel (outer: channel in the program's order; inner:
/// pixel, row-major). The channels' bits are gathered 64 at a time ([`Simulator::read_bits`]).
pub fn read_outputs(sim: &Simulator, program: &MachineProgram) -> Result<Vec<Vec<u32>>, SimError> {
    let bits: Vec<u32> = program
        .outputs
        .iter()
        .flat_map(|o| o.bits.iter().map(|&b| u32::from(b)))
        .collect();
    let n = sim.machine().pixels();
    let mut codes: Vec<Vec<u32>> = program.outputs.iter().map(|_| vec![0; n]).collect();
    // Which channel and code bit each gathered bit is.
    let places: Vec<(usize, usize)> = program
        .outputs
        .iter()
        .enumerate()
        .flat_map(|(ch, o)| (0..o.bits.len()).map(move |i| (ch, i)))
        .collect();
    for (group, places) in bits.chunks(64).zip(places.chunks(64)) {
        let words = sim.read_bits(group)?;
        for (j, &(ch, i)) in places.iter().enumerate() {
            if i >= 32 {
                continue; // a code has at most 32 bits
            }
            for (code, &w) in codes[ch].iter_mut().zip(&words) {
                *code |= ((w >> j & 1) as u32) << i;
            }
        }
    }
    Ok(codes)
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
