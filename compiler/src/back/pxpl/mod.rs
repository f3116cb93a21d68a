//! The microcode backend for the modeled Pixel-Planes 5: a surface, one binding of its
//! uniforms, a machine and a view → a checked [`MachineProgram`].
//!
//! Pipeline: [`specialize`] (uniform work folded: it costs no PE clocks) → [`eye`] (`I`
//! derived from the QEE's eye-ray slopes and `P` from them and `depth`, where read; `P` is
//! loaded instead, with warning W0900, when a 32-bit `depth` cannot meet the target) →
//! analysis (formats, bounds) → [`lower`] (a program over virtual bit fields) → [`spill`] (block moves to the
//! backing store, only when memory does not suffice) → [`alloc`] (physical bits by
//! lifetime) → [`check`] (bit-level re-verification, always run) → [`emit`] (listing with
//! source lines, stats, G-buffer layout, memory map, per-line profile).
//!
//! The bit-serial primitives are one set, [`serial`] (a general `routines` library on
//! physical fields once overlapped it; its cheaper algorithms were folded in and the rest
//! removed); `tests/tests/serial/` runs them on the simulator against exact arithmetic.

pub mod alloc;
pub mod check;
pub mod emit;
pub mod eye;
pub mod gbuffer;
pub mod lower;
pub mod perspective;
pub mod recip;
pub mod serial;
pub mod spill;
pub mod texture;
mod transcendental;
pub mod vprog;

#[cfg(test)]
pub mod fixtures;
#[cfg(test)]
mod tests;

pub use emit::{LineProfile, OutputStat, Stats};
pub use gbuffer::{GBufferEntry, GBufferLayout};

use crate::analysis::{Plan, Target, analyze_variants};
use crate::diag::{Code, Diagnostic, Diagnostics};
use crate::ir::binding::{Binding, specialize};
use crate::ir::{Input, Surface, View};
use crate::target::Machine;
use crate::target::isa::Program;

/// Where one stored output channel lives after the program ran.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputLayout {
    pub name: String,
    pub component: usize,
    /// Physical memory bits, least significant first (contiguous in practice).
    pub bits: Vec<u16>,
}

impl OutputLayout {
    /// The first bit when the field is one run.
    pub fn start(&self) -> Option<u16> {
        let first = *self.bits.first()?;
        self.bits
            .iter()
            .enumerate()
            .all(|(i, &b)| b as usize == first as usize + i)
            .then_some(first)
    }
}

/// A compiled shading pass.
#[derive(Debug, Clone)]
pub struct MachineProgram {
    pub program: Program,
    pub plan: Plan,
    pub gbuffer: GBufferLayout,
    pub outputs: Vec<OutputLayout>,
    pub stats: Stats,
    /// Per instruction: bits live there (for the memory map).
    pub live_bits: Vec<u32>,
    /// Which lowered field holds which bits when (for the memory map picture).
    pub memmap: emit::MemMap,
    pub profile: Vec<LineProfile>,
    /// `(first instruction, span)` of the code of each source span.
    pub origins: Vec<(u32, crate::span::Span)>,
    pub warnings: Diagnostics,
    /// How the surface's perspective varyings became G-buffer numerators, denominator and
    /// derivative numerators ([`perspective`]); the identity when it has none.
    pub perspective: perspective::Expansion,
}

/// Compiles `surface` for one binding of its uniforms on `machine`.
pub fn compile_machine(
    surface: &Surface,
    binding: &Binding,
    machine: &Machine,
    view: &View,
    target: Target,
) -> Result<MachineProgram, Diagnostics> {
    let specialized = specialize(surface, binding);
    if let Some(d) = texture::refuse(&specialized) {
        return Err(d.into());
    }
    let derived = eye::derive(&specialized, view, eye::Derive::Both, &target.domain);
    match compile_derived(&derived, machine, view, target) {
        // `P` from a 32-bit depth is too coarse for this output: the geometry pass loads it.
        Err(e)
            if eye::reads(&specialized, Input::Position)
                && e.iter().any(|d| d.code == Code::PrecisionUnreachable) =>
        {
            let loaded = eye::derive(
                &specialized,
                view,
                eye::Derive::IncidentOnly,
                &target.domain,
            );
            let mut mp = compile_derived(&loaded, machine, view, target)?;
            if let Some(span) = eye::first_read(&specialized, Input::Position) {
                let why = e.iter().find(|d| d.code == Code::PrecisionUnreachable);
                let mut w = Diagnostic::new(
                    Code::PositionLoaded,
                    span,
                    "`P` is loaded by the geometry pass, not derived on the machine: computed from the QEE's eye-ray slopes and `depth` (one QEE word each, at most 32 bits) it would miss the output's target",
                )
                .with_label("loaded from the G-buffer");
                if let Some(why) = why {
                    w = w.with_note(format!("derived, {}", why.message));
                }
                mp.warnings.push(w);
            }
            Ok(mp)
        }
        result => result,
    }
}

/// The backend from a specialized surface whose `P`/`I` are derived where they can be.
fn compile_derived(
    specialized: &Surface,
    machine: &Machine,
    view: &View,
    target: Target,
) -> Result<MachineProgram, Diagnostics> {
    let specialized = recip::divisions_by_constants(specialized);
    let (expanded, expansion) = perspective::expand(&specialized);
    // The fraction-bit search is a heuristic whose spills it cannot see: every variant it
    // offers is compiled and the program with the fewest clocks kept (the first on ties;
    // the first's error when none compiles).
    let plans = analyze_variants(&expanded, view, target, &expansion.facts)?;
    let mut best: Option<MachineProgram> = None;
    let mut first_err = None;
    for plan in plans {
        match compile_plan(plan, machine) {
            Ok(mp) => {
                if best
                    .as_ref()
                    .is_none_or(|b| mp.stats.clocks < b.stats.clocks)
                {
                    best = Some(mp);
                }
            }
            Err(e) => {
                first_err.get_or_insert(e);
            }
        }
    }
    let Some(mut mp) = best else {
        return Err(first_err.unwrap_or_default());
    };
    mp.perspective = expansion;
    Ok(mp)
}

/// The backend after analysis.
pub fn compile_plan(plan: Plan, machine: &Machine) -> Result<MachineProgram, Diagnostics> {
    let mut lowered = lower::lower(&plan).map_err(Diagnostics::from)?;
    let alloc = alloc::allocate_spilling(&mut lowered.vprog, machine)
        .map_err(|oom| Diagnostics::from(oom.to_diagnostic()))?;
    if let Err(e) = check::check(&lowered.vprog, &alloc, machine) {
        // A checker failure is a compiler bug; report it rather than emit a wrong program.
        return Err(Diagnostic::new(
            Code::OutOfMemory,
            plan.surface.span,
            format!("internal error: the allocated program failed its bit-level check: {e}"),
        )
        .into());
    }
    let gbuffer = gbuffer::layout(&plan, &lowered, &alloc);
    let outputs = lowered
        .outputs
        .iter()
        .map(|o| OutputLayout {
            name: o.name.clone(),
            component: o.component,
            bits: alloc.placement[o.field].clone(),
        })
        .collect();
    Ok(emit::finish(
        plan, machine, lowered, alloc, gbuffer, outputs,
    ))
}
