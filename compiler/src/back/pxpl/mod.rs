//! The microcode backend for the modeled Pixel-Planes 5: a surface, one binding of its
//! uniforms, a machine and a view → a checked [`MachineProgram`].
//!
//! Pipeline: [`specialize`] (uniform work folded: it costs no PE clocks) → [`eye`] (`I`
//! derived from the QEE's eye-ray slopes and `P` from them and `depth`, where read; `P` is
//! loaded instead, with warning W0900, when a 32-bit `depth` cannot meet the target) →
//! analysis (formats, bounds) → [`lower`] (a program over virtual bit fields) → [`spill`] (block moves to the
//! backing store, only when memory does not suffice) → [`alloc`] (physical bits by
//! lifetime) → [`check`] (bit-level re-verification, always run) → [`emit`] (listing with
//! source lines, stats, G-buffer layout, memory map, per-line profile). When analysis
//! offers several plans, each is lowered, spilled and checked on a thread of its own and the
//! fewest clocks kept, first on ties (`compile_plans`).
//!
//! The bit-serial primitives are one set, [`serial`] (a general `routines` library on
//! physical fields once overlapped it; its cheaper algorithms were folded in and the rest
//! removed); `tests/tests/serial/` runs them on the simulator against exact arithmetic.

pub mod alloc;
pub mod check;
pub mod decided;
pub mod emit;
pub mod eye;
pub mod floor;
pub mod gbuffer;
pub mod liveness;
pub mod lower;
pub mod perspective;
pub mod recip;
pub mod serial;
pub mod spill;
pub mod texture;
pub mod transfers;
pub mod vprog;

#[cfg(test)]
mod tests;

pub use emit::{LineProfile, OutputStat, Stats};
pub use gbuffer::{GBufferEntry, GBufferLayout};

use std::sync::Arc;

use crate::analysis::{Accuracy, Plan, analyze_variants, analyze_with};
use crate::arch::Machine;
use crate::arch::isa::Program;
use crate::diag::{Code, Diagnostic, Diagnostics};
use crate::interp::{MipTexture, TextureTable};
use crate::ir::binding::Binding;
use crate::ir::specialize::specialize;
use crate::ir::validate::validate;
use crate::ir::{Input, Surface, View};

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
    /// The textures the program's constants came from, indexed like the default binding of
    /// the plan's surface (its texture parameters in order): what the f64 oracle samples.
    pub textures: TextureTable,
}

/// Compiles `surface` for one binding of its uniforms on `machine`. IR that breaks an
/// invariant is refused (E1300, [`validate`]), as every public entry of the backends does.
pub fn compile_machine(
    surface: &Surface,
    binding: &Binding,
    machine: &Machine,
    view: &View,
    target: Accuracy,
) -> Result<MachineProgram, Diagnostics> {
    compile_machine_textured(
        surface,
        binding,
        &TextureTable::default(),
        machine,
        view,
        target,
    )
}

/// [`compile_machine`] with the pass's textures: the binding's texture ids index `textures`,
/// whose texels become constants of the program (a `sample` of a texture missing from the
/// table is an error).
pub fn compile_machine_textured(
    surface: &Surface,
    binding: &Binding,
    textures: &TextureTable,
    machine: &Machine,
    view: &View,
    target: Accuracy,
) -> Result<MachineProgram, Diagnostics> {
    validate(surface).map_err(Diagnostic::from)?;
    let specialized = specialize(surface, binding);
    let pass = Pass {
        binding,
        textures,
        view,
        target,
    };
    let derived = eye::derive(&specialized, view, eye::Derive::Both, &target.domain);
    match compile_derived(&derived, &pass, machine) {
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
            let mut mp = compile_derived(&loaded, &pass, machine)?;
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

/// Why a machine cannot give up `reserve` bits.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "reserving {reserve} of the machine's {memory_bits} memory bits leaves {left}: a shading pass needs at least one bit"
)]
pub struct ReserveError {
    pub reserve: u32,
    pub memory_bits: u32,
    pub left: u32,
}

/// The machine a frame's material is compiled for: `machine` less the top `reserve` bits of
/// pixel memory (`ppsl build --reserve R`). A program made for it and validated against it
/// ([`Program::validate`]) never reads or writes `[memory_bits − reserve, memory_bits)`, and
/// its spill window (the top `block_bits` of the memory it has) sits below the reserve, so
/// the frame's own bits there survive every pass. Everything else (clock, store, QEE) is
/// `machine`'s.
pub fn reserved_machine(machine: &Machine, reserve: u32) -> Result<Machine, ReserveError> {
    let left = machine.memory_bits.saturating_sub(reserve);
    if left == 0 {
        return Err(ReserveError {
            reserve,
            memory_bits: machine.memory_bits,
            left,
        });
    }
    Ok(Machine {
        memory_bits: left,
        ..machine.clone()
    })
}

/// What a machine program is made for besides its surface.
struct Pass<'a> {
    binding: &'a Binding,
    textures: &'a TextureTable,
    view: &'a View,
    target: Accuracy,
}

/// The backend from a specialized surface whose `P`/`I` are derived where they can be.
fn compile_derived(
    specialized: &Surface,
    pass: &Pass,
    machine: &Machine,
) -> Result<MachineProgram, Diagnostics> {
    let Expanded {
        surface: expanded,
        expansion,
        bound,
    } = expand(specialized, pass)?;
    // The fraction-bit search is a heuristic whose spills it cannot see: every variant it
    // offers is compiled and the program with the fewest clocks kept (the first on ties;
    // the first's error when none compiles).
    let plans = analyze_variants(&expanded, pass.view, pass.target, &expansion.facts, &bound)?;
    let mut best: Option<MachineProgram> = None;
    let mut first_err = None;
    for result in compile_plans(plans, machine) {
        match result {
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
    mp.textures = oracle_textures(&expanded, &expansion, pass);
    mp.perspective = expansion;
    Ok(mp)
}

/// [`compile_plan`] of each plan, in the plans' order. The plans are independent and each
/// costs as much as the rest of the compile together (lowering, spilling, checking), so they
/// are compiled on threads of their own; the choice among them stays the caller's, in order,
/// so the program made does not depend on which finishes first.
fn compile_plans(plans: Vec<Plan>, machine: &Machine) -> Vec<Result<MachineProgram, Diagnostics>> {
    if plans.len() < 2 {
        return plans
            .into_iter()
            .map(|p| compile_plan(p, machine))
            .collect();
    }
    std::thread::scope(|s| {
        let handles: Vec<_> = plans
            .into_iter()
            .map(|plan| s.spawn(move || compile_plan(plan, machine)))
            .collect();
        handles
            .into_iter()
            // A panic in a plan's compile is the same bug it would be on this thread.
            .map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
            .collect()
    })
}

/// A surface ready for analysis.
struct Expanded {
    surface: Surface,
    expansion: perspective::Expansion,
    /// The textures bound to the surface's parameters, by parameter index.
    bound: Vec<Option<Arc<MipTexture>>>,
}

/// A specialized surface's rewrites before analysis: constant divisors as reciprocal
/// products, perspective varyings expanded; and the textures bound to the expanded surface's
/// parameters (an unbound `sample` is an error).
fn expand(specialized: &Surface, pass: &Pass) -> Result<Expanded, Diagnostics> {
    let specialized = decided::fold(specialized, pass.view, &pass.target.domain);
    let specialized = recip::divisions_by_constants(&specialized);
    let (expanded, expansion) = perspective::expand(&specialized);
    let bound: Vec<Option<Arc<MipTexture>>> = (0..expanded.params.len())
        .map(|p| {
            let id = match expansion.sources.get(p) {
                Some(perspective::Source::Same(orig)) => pass.binding.texture(*orig)?,
                _ => return None,
            };
            pass.textures
                .textures
                .get(id.0 as usize)
                .cloned()
                .map(Arc::new)
        })
        .collect();
    if let Some(d) = texture::unbound(&expanded, &bound) {
        return Err(d.into());
    }
    Ok(Expanded {
        surface: expanded,
        expansion,
        bound,
    })
}

/// The textures of the expanded surface's texture parameters in order (what the f64 oracle
/// samples).
fn oracle_textures(
    expanded: &Surface,
    expansion: &perspective::Expansion,
    pass: &Pass,
) -> TextureTable {
    TextureTable {
        textures: expanded
            .params
            .iter()
            .enumerate()
            .filter(|(_, p)| {
                p.ty == crate::ir::Type::Texture && p.kind == crate::ir::ParamKind::Uniform
            })
            .map(|(p, _)| {
                let id = match expansion.sources.get(p) {
                    Some(perspective::Source::Same(orig)) => pass.binding.texture(*orig),
                    _ => None,
                };
                id.and_then(|id| pass.textures.textures.get(id.0 as usize).cloned())
                    .unwrap_or_else(|| MipTexture::test_pattern(1, 1))
            })
            .collect(),
    }
}

/// The plan of the first fraction-bit search [`compile_machine_textured`] tries: the surface
/// specialized to the binding, `P`/`I` derived, constant divisors as reciprocal products,
/// perspective varyings expanded, then analysis with the bound textures.
pub fn machine_plan(
    surface: &Surface,
    binding: &Binding,
    textures: &TextureTable,
    view: &View,
    target: Accuracy,
) -> Result<(Plan, perspective::Expansion), Diagnostics> {
    validate(surface).map_err(Diagnostic::from)?;
    let pass = Pass {
        binding,
        textures,
        view,
        target,
    };
    let specialized = specialize(surface, binding);
    let derived = eye::derive(&specialized, view, eye::Derive::Both, &target.domain);
    let Expanded {
        surface: expanded,
        expansion,
        bound,
    } = expand(&derived, &pass)?;
    let plan = analyze_with(&expanded, view, target, &expansion.facts, &bound)?;
    Ok((plan, expansion))
}

/// Maps `v` onto `machine`'s memory: allocation, and when its peak exceeds memory, spilling
/// to the backing store ([`spill`]) and allocation of the spilled program, which then
/// replaces `v`.
pub fn allocate_spilling(
    v: &mut vprog::VProgram,
    machine: &Machine,
) -> Result<alloc::Allocation, Box<alloc::OutOfMemory>> {
    match alloc::allocate(v, machine) {
        Ok(a) => Ok(a),
        Err(oom) => {
            let failed = Box::new(alloc::OutOfMemory {
                spilled: true,
                ..*oom
            });
            let spilled = spill::spill(v, machine).ok_or(failed.clone())?;
            let a = alloc::allocate(&spilled, machine).map_err(|_| failed)?;
            *v = spilled;
            Ok(a)
        }
    }
}

/// The backend after analysis.
pub fn compile_plan(plan: Plan, machine: &Machine) -> Result<MachineProgram, Diagnostics> {
    let mut lowered = lower::lower(&plan).map_err(Diagnostics::from)?;
    let alloc = allocate_spilling(&mut lowered.vprog, machine)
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
