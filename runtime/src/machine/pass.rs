//! A shading pass on the simulator: writes one region's G-buffer into pixel memory by the
//! compiled program's layout, runs the [`MachineProgram`], and reads the stored output
//! codes back. The inputs are the raw fixed-point integers the geometry pass would store
//! ([`RawInputs`], one per pixel in row-major order: what `analysis::fixed` quantizes), so
//! the exact evaluator, given the same raws, must produce the same codes bit for bit.

use ppsl_compiler::analysis::RawInputs;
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
    let fields: Vec<(u32, u32, &[i64])> = program
        .gbuffer
        .entries
        .iter()
        .zip(&values)
        .map(|(e, v)| (u32::from(e.start), u32::from(e.width), &v[..]))
        .collect();
    sim.write_fields(&fields)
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
