//! `ppsl bench sim`: how fast the simulator runs microcode, against docs/design.md's yardstick
//! loop (for each instruction, combine two planes into a third over a region's words) over
//! the same memory and the same instruction count, measured in the same run.
//!
//! The program measured is docs/language.md's Phong pass (`shaders/phong.ppsl`, embedded) as the
//! microcode backend compiles it for the machine at the uniforms' defaults. Should that fail
//! (a machine too small for it), a stand-in is measured instead: a fixed mix typical of
//! arithmetic (adds with carries, subtract-compares, masked moves, enable updates, QEE reads)
//! sized like the paper's 18,480-clock Phong pass.
//!
//! The frame figure is a whole shading pass per region, as the machine would run it: write the
//! region's G-buffer fields, run the program, read the output codes, for every region of the
//! screen, with one simulator per thread that the regions stream through (each takes the
//! next region left).

use std::hint::black_box;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use ppsl_compiler::Compilation;
use ppsl_compiler::analysis::{Accuracy, RawInputs, quantize_inputs};
use ppsl_compiler::arch::Machine;
use ppsl_compiler::arch::isa::{Alu, Dst, Instr, Program, QeeLoad, SrcB, tt};
use ppsl_compiler::back::pxpl::{MachineProgram, compile_machine_textured};
use ppsl_compiler::diag::Diagnostics;
use ppsl_compiler::interp::{InputLayout, InputSampler};
use ppsl_compiler::ir::binding::Binding;
use ppsl_compiler::ir::{ParamKind, Surface, View};
use rayon::prelude::*;
use serde::Serialize;

use crate::machine::pass::read_outputs;
use crate::machine::{DecodedProgram, SimError, Simulator};

/// docs/language.md's Phong, the program measured.
pub const PHONG_SOURCE: &str = include_str!("../../../shaders/phong.ppsl");

/// Clocks of the paper's Phong pass (one infinite light + ambient) per region.
pub const PHONG_CLOCKS: u64 = 18_480;

/// The figures `ppsl bench sim` reports.
#[derive(Debug, Clone, Serialize)]
pub struct SimBench {
    /// What was measured.
    pub program: String,
    /// Whether that is the compiled Phong pass (else the stand-in mix).
    pub phong: bool,
    /// Operations in the program (ALU instructions plus controller operations).
    pub instructions: usize,
    /// Clocks of the program on the model.
    pub clocks: u64,
    /// Simulated instructions per second on one region, one thread.
    pub instructions_per_s: f64,
    /// Instructions per second of the yardstick loop, one thread.
    pub bitplane_limit_per_s: f64,
    /// `instructions_per_s / bitplane_limit_per_s`.
    pub ratio: f64,
    /// Pixel-bit operations per second (instructions × pixels of a region), one thread.
    pub pixel_bit_ops_per_s: f64,
    /// Wall time to shade a full frame's regions on all cores (G-buffer writes, the
    /// program, output reads per region).
    pub phong_frame_ms: f64,
    /// Of that frame, the G-buffer writes and output reads alone (no program run).
    pub frame_io_ms: f64,
    /// Regions in the frame.
    pub regions: u32,
    /// Threads used for the frame.
    pub threads: usize,
}

/// The stand-in instruction mix: repeated groups of 16-bit arithmetic over rotating memory
/// addresses until the program has at least `clocks` clocks.
pub fn stand_in_mix(m: &Machine, clocks: u64) -> Program {
    let n = 16u16.min((m.memory_bits / 8) as u16).max(1);
    let span = (m.memory_bits as u16).saturating_sub(3 * n + 2).max(1);
    let mut p = Program::new();
    let mut group = 0u16;
    let mut total = 0u64;
    while total < clocks {
        let x = (group * 7) % span;
        let y = (x + n) % span;
        let z = (x + 2 * n) % span;
        let flag = 3 * n + (group % 2);
        let flag = flag.min(m.memory_bits as u16 - 1);
        p.comment(format!(
            "group {group}: z = x + y; where x >= y: y = z; QEE to x"
        ));
        // z = x + y (masked adds with carry).
        p.alu(Alu::new(
            tt::ZERO,
            tt::ZERO,
            Dst::None,
            0,
            SrcB::Const(false),
        ));
        for i in 0..n {
            p.alu(Alu::new(
                tt::SUM,
                tt::CARRY,
                Dst::Mem(z + i),
                x + i,
                SrcB::Mem(y + i),
            ));
        }
        // Compare x >= y (subtract with no destination), carry to a flag, enable on it.
        p.alu(Alu::new(
            tt::ZERO,
            tt::ONE,
            Dst::None,
            0,
            SrcB::Const(false),
        ));
        for i in 0..n {
            p.alu(Alu::new(
                tt::DIFF,
                tt::NO_BORROW,
                Dst::None,
                x + i,
                SrcB::Mem(y + i),
            ));
        }
        p.alu(Alu::new(
            tt::C,
            tt::C,
            Dst::Mem(flag),
            0,
            SrcB::Const(false),
        ));
        p.alu(Alu::new(
            tt::A,
            tt::C,
            Dst::Enable,
            flag,
            SrcB::Const(false),
        ));
        // Masked moves y = z, then everything enabled again.
        for i in 0..n {
            p.alu(Alu::new(
                tt::A,
                tt::C,
                Dst::Mem(y + i),
                z + i,
                SrcB::Const(false),
            ));
        }
        p.alu(Alu::new(tt::B, tt::C, Dst::Enable, 0, SrcB::Const(true)).unmasked());
        // Every fourth group: a QEE expression into x.
        if group.is_multiple_of(4) {
            p.load_qee(QeeLoad::linear(3, -5, i64::from(group), n as u8));
            for i in 0..n {
                p.alu(Alu::new(tt::B, tt::C, Dst::Mem(x + i), 0, SrcB::Qee));
            }
        }
        group += 1;
        total = m.program_clocks(&p);
    }
    p
}

/// The yardstick: for each ALU instruction of `program`, `M[d] = M[a] ^ M[b]` over the
/// region's words (plane-major memory, the same size as the simulator's).
fn yardstick(planes: &mut [u64], words: usize, ops: &[(usize, usize, usize)]) {
    for &(a, b, d) in ops {
        let (a, b, d) = black_box((a * words, b * words, d * words));
        for i in 0..words {
            planes[d + i] = planes[a + i] ^ planes[b + i];
        }
    }
}

/// The Phong pass compiled for `machine` (uniforms at their defaults, 8-bit output), or why
/// not.
pub fn phong_program(machine: &Machine) -> Result<MachineProgram, crate::Error> {
    phong_compiled(machine).map(|(_, mp)| mp)
}

/// [`phong_program`] with the compilation it came from (its sources map the program's
/// spans to lines).
pub fn phong_compiled(machine: &Machine) -> Result<(Compilation, MachineProgram), crate::Error> {
    let c = ppsl_compiler::compile_source("phong.ppsl", PHONG_SOURCE);
    first_surface_at_defaults(c, machine, "the embedded Phong")
}

/// The machine program of `surface` at `binding` for the default view and target, its
/// texture parameters given the default test texture (the paper's 64×64), as `ppsl build`
/// gives them.
pub fn compile_at_defaults(
    surface: &Surface,
    binding: &Binding,
    machine: &Machine,
) -> Result<MachineProgram, Diagnostics> {
    let table = crate::textures::table(surface, binding, &[]);
    compile_machine_textured(
        surface,
        binding,
        &table,
        machine,
        &View::default(),
        Accuracy::default(),
    )
}

/// The machine program of a compilation's first surface at its uniforms' defaults
/// ([`compile_at_defaults`]), with the compilation; or why not (`what` names the shader in
/// the error).
pub fn first_surface_at_defaults(
    c: Compilation,
    machine: &Machine,
    what: &str,
) -> Result<(Compilation, MachineProgram), crate::Error> {
    let Some(surface) = c.module.as_ref().and_then(|m| m.surfaces.first()) else {
        return Err(crate::Error::Compile {
            what: what.to_string(),
            diagnostics: c.diagnostics,
            sources: Box::new(c.sources),
        });
    };
    let binding = Binding::new(surface, &[]).map_err(|errors| crate::Error::Binding {
        what: what.to_string(),
        errors,
    })?;
    match compile_at_defaults(surface, &binding, machine) {
        Ok(mp) => Ok((c, mp)),
        Err(diagnostics) => Err(crate::Error::Refused {
            what: what.to_string(),
            diagnostics,
            sources: Box::new(c.sources),
        }),
    }
}

/// A region's G-buffer fields: `(start bit, width, value per pixel)`.
type Fields = Vec<(u32, u32, Vec<i64>)>;

/// One region of random Phong inputs (within the declared ranges), field by field as the
/// geometry pass leaves them in pixel memory.
fn region_fields(mp: &MachineProgram, machine: &Machine) -> Fields {
    let raws = region_inputs(mp, machine);
    mp.gbuffer
        .entries
        .iter()
        .map(|e| {
            let values = raws
                .iter()
                .map(|raw| {
                    raw.leaves
                        .get(e.value.index())
                        .and_then(|l| l.get(e.component))
                        .copied()
                        .unwrap_or(0)
                })
                .collect();
            (u32::from(e.start), u32::from(e.width), values)
        })
        .collect()
}

/// One region of random Phong inputs (within the declared ranges) as the G-buffer holds them.
fn region_inputs(mp: &MachineProgram, machine: &Machine) -> Vec<RawInputs> {
    let plan = &mp.plan;
    let sampler = InputSampler::new(&plan.surface, plan.view);
    let layout = InputLayout::of(&plan.surface);
    sampler
        .random_many(7, machine.pixels())
        .iter()
        .map(|s| {
            let params = plan
                .surface
                .params
                .iter()
                .enumerate()
                .map(
                    |(id, q)| match layout.varying_offsets.get(id).copied().flatten() {
                        Some(off) if q.kind == ParamKind::Varying => {
                            s.varyings[off..off + q.ty.components()].to_vec()
                        }
                        _ => Vec::new(),
                    },
                )
                .collect();
            let px = ppsl_compiler::analysis::RealInputs {
                params,
                screen: s.screen,
                depth: s.depth,
                samples: Vec::new(),
            };
            quantize_inputs(plan, &px)
        })
        .collect()
}

/// One whole frame's shading pass: every region streams through one of `sims` (one per
/// thread): its G-buffer written, the program run (when `code` is given), its outputs read.
fn shade_frame(
    sims: &mut [Simulator],
    machine: &Machine,
    mp: Option<&MachineProgram>,
    code: Option<&DecodedProgram>,
    fields: &Fields,
) -> Result<(), SimError> {
    let regions = machine.regions() as usize;
    let across = machine.screen_width.div_ceil(machine.array_width).max(1);
    // Each simulator takes the next region not yet taken, so a thread the operating system
    // holds back does not leave the other idle at the end of a fixed share.
    let next = AtomicUsize::new(0);
    let fields: Vec<(u32, u32, &[i64])> = fields.iter().map(|(s, w, v)| (*s, *w, &v[..])).collect();
    sims.par_iter_mut()
        .try_for_each(|sim| -> Result<(), SimError> {
            loop {
                let r = next.fetch_add(1, Ordering::Relaxed);
                if r >= regions {
                    break;
                }
                let r = r as u32;
                sim.set_origin(
                    i64::from(r % across * machine.array_width),
                    i64::from(r / across * machine.array_height),
                );
                sim.write_fields(&fields)?;
                if let Some(code) = code {
                    black_box(sim.run_code(code)?);
                }
                if let Some(mp) = mp {
                    black_box(read_outputs(sim, mp)?);
                }
            }
            Ok(())
        })
}

/// The simulator's instructions per second on `program` (decoded as `code`) over one region
/// on one thread, and the yardstick loop's on the same operations: the best of alternating
/// runs lasting at least `min_time` together.
pub fn speeds(
    program: &Program,
    code: &DecodedProgram,
    machine: &Machine,
    min_time: Duration,
) -> (f64, f64) {
    let n_instr = program.instrs.len();
    let words = machine.pixels().div_ceil(64);
    let mut planes = vec![0u64; machine.memory_bits as usize * words];
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    for w in planes.iter_mut() {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        *w = seed;
    }
    let mem_b = |b: SrcB, a: u16| match b {
        SrcB::Mem(b) => b,
        _ => a,
    };
    let mem_d = |d: Dst, a: u16| match d {
        Dst::Mem(d) => d,
        _ => a,
    };
    // Same instruction count: every operation of the program, with its addresses.
    let ops: Vec<(usize, usize, usize)> = program
        .instrs
        .iter()
        .map(|i| match i {
            Instr::Alu(alu) => (
                alu.a as usize,
                mem_b(alu.b, alu.a) as usize,
                mem_d(alu.d, alu.a) as usize,
            ),
            Instr::StoreBlock { base, .. } | Instr::LoadBlock { base, .. } => {
                (*base as usize, *base as usize, *base as usize)
            }
            Instr::LoadQee(_) => (0, 0, 0),
        })
        .collect();

    // Alternate the two, one whole program each, and keep each one's best time: on a shared
    // machine the best of many runs is the least disturbed measurement of both.
    let mut sim = Simulator::new(machine);
    let mut best_sim = f64::INFINITY;
    let mut best_yard = f64::INFINITY;
    let start = Instant::now();
    let mut rounds = 0;
    while rounds < 5 || start.elapsed() < min_time {
        let t = Instant::now();
        let _ = black_box(sim.run_code(black_box(code)));
        best_sim = best_sim.min(t.elapsed().as_secs_f64());
        let t = Instant::now();
        yardstick(black_box(&mut planes), words, black_box(&ops));
        best_yard = best_yard.min(t.elapsed().as_secs_f64());
        rounds += 1;
    }
    black_box(&planes);
    (n_instr as f64 / best_sim, n_instr as f64 / best_yard)
}

/// Runs the benchmark on `machine` (each timing lasts at least `min_time`).
pub fn run(machine: &Machine, min_time: Duration) -> Result<SimBench, SimError> {
    let phong = phong_program(machine);
    let (program, label) = match &phong {
        Ok(mp) => (
            mp.program.clone(),
            format!(
                "the Phong pass of docs/language.md (shaders/phong.ppsl, uniforms at their defaults, 8-bit output) as compiled for this machine: {} clocks",
                mp.stats.clocks
            ),
        ),
        Err(why) => {
            let p = stand_in_mix(machine, PHONG_CLOCKS);
            let clocks = machine.program_clocks(&p);
            (
                p,
                format!(
                    "stand-in mix (adds with carry, compares, masked moves, enable updates, QEE reads) of {clocks} clocks, sized like the paper's {PHONG_CLOCKS}-clock Phong pass, because Phong does not compile here ({why})"
                ),
            )
        }
    };
    let phong = phong.ok();
    let code = DecodedProgram::new(machine, &program)?;
    let n_instr = program.instrs.len();
    let (instructions_per_s, bitplane_limit_per_s) = speeds(&program, &code, machine, min_time);

    // The frame: one simulator per thread, the regions streamed through them.
    let regions = machine.regions();
    let threads = rayon::current_num_threads().max(1);
    let mut sims: Vec<Simulator> = (0..threads.min(regions as usize).max(1))
        .map(|_| Simulator::new(machine))
        .collect();
    let fields = phong
        .as_ref()
        .map(|mp| region_fields(mp, machine))
        .unwrap_or_default();
    let mp = phong.as_ref();
    shade_frame(&mut sims, machine, mp, Some(&code), &fields)?; // warm up (page in memory)
    let mut phong_frame_ms = f64::INFINITY;
    let mut frame_io_ms = f64::INFINITY;
    for _ in 0..5 {
        let t = Instant::now();
        shade_frame(&mut sims, machine, mp, Some(&code), &fields)?;
        phong_frame_ms = phong_frame_ms.min(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        shade_frame(&mut sims, machine, mp, None, &fields)?;
        frame_io_ms = frame_io_ms.min(t.elapsed().as_secs_f64() * 1e3);
    }

    Ok(SimBench {
        program: label,
        phong: mp.is_some(),
        instructions: n_instr,
        clocks: code.clocks(),
        instructions_per_s,
        bitplane_limit_per_s,
        ratio: instructions_per_s / bitplane_limit_per_s,
        pixel_bit_ops_per_s: instructions_per_s * machine.pixels() as f64,
        phong_frame_ms,
        frame_io_ms,
        regions,
        threads: sims.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phong_compiles_on_pixel_planes_5_and_not_on_a_tiny_machine() {
        let mp = phong_program(&Machine::default()).expect("Phong on the machine");
        assert_eq!(
            mp.stats.clocks,
            Machine::default().program_clocks(&mp.program)
        );
        let tiny = Machine {
            memory_bits: 20,
            ..Machine::default()
        };
        assert!(phong_program(&tiny).is_err());
    }

    #[test]
    fn stand_in_mix_is_valid_and_phong_sized() {
        for m in [
            Machine::default(),
            Machine {
                memory_bits: 20,
                ..Machine::default()
            },
        ] {
            let p = stand_in_mix(&m, PHONG_CLOCKS);
            p.validate(&m).unwrap();
            let clocks = m.program_clocks(&p);
            assert!(
                (PHONG_CLOCKS..PHONG_CLOCKS + 200).contains(&clocks),
                "{clocks}"
            );
        }
    }
}
