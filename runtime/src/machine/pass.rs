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
    for e in &program.gbuffer.entries {
        let values: Vec<i64> = (0..n)
            .map(|p| {
                pixels
                    .get(p)
                    .and_then(|raw| raw.leaves.get(e.value.index()))
                    .and_then(|l| l.get(e.component))
                    .copied()
                    .unwrap_or(0)
            })
            .collect();
        sim.write_field(u32::from(e.start), u32::from(e.width), &values)?;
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
