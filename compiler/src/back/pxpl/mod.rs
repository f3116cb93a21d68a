//! The microcode backend for the modeled Pixel-Planes 5: a surface, one binding of its
//! uniforms, a machine and a view → a checked [`MachineProgram`].
//!
//! Pipeline: [`specialize`] (uniform work folded: it costs no PE clocks) → analysis (formats,
//! bounds) → [`lower`] (a program over virtual bit fields) → [`spill`] (block moves to the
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

use std::sync::Arc;

use crate::analysis::{Plan, Target, analyze_textured};
use crate::diag::{Code, Diagnostic, Diagnostics};
use crate::interp::{MipTexture, TextureTable};
use crate::ir::binding::{Binding, specialize};
use crate::ir::{Surface, View};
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
    /// The textures the program's constants came from, indexed like the default binding of
    /// the plan's surface (its texture parameters in order): what the f64 oracle samples.
    pub textures: TextureTable,
}

/// Compiles `surface` for one binding of its uniforms on `machine`.
pub fn compile_machine(
    surface: &Surface,
    binding: &Binding,
    machine: &Machine,
    view: &View,
    target: Target,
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
    target: Target,
) -> Result<MachineProgram, Diagnostics> {
    let (plan, expansion) = machine_plan(surface, binding, textures, view, target)?;
    let table = TextureTable {
        textures: plan
            .surface
            .params
            .iter()
            .enumerate()
            .filter(|(_, p)| {
                p.ty == crate::ir::Type::Texture && p.kind == crate::ir::ParamKind::Uniform
            })
            .map(|(p, _)| {
                let id = match expansion.sources.get(p) {
                    Some(perspective::Source::Same(orig)) => binding.texture(*orig),
                    _ => None,
                };
                id.and_then(|id| textures.textures.get(id.0 as usize).cloned())
                    .unwrap_or_else(|| MipTexture::test_pattern(1, 1))
            })
            .collect(),
    };
    let mut mp = compile_plan(plan, machine)?;
    mp.perspective = expansion;
    mp.textures = table;
    Ok(mp)
}

/// The plan [`compile_machine_textured`] compiles: the surface specialized to the binding,
/// constant divisors as reciprocal products, perspective varyings expanded, then analysis
/// with the bound textures.
pub fn machine_plan(
    surface: &Surface,
    binding: &Binding,
    textures: &TextureTable,
    view: &View,
    target: Target,
) -> Result<(Plan, perspective::Expansion), Diagnostics> {
    let specialized = specialize(surface, binding);
    let specialized = recip::divisions_by_constants(&specialized);
    let (expanded, expansion) = perspective::expand(&specialized);
    let bound: Vec<Option<Arc<MipTexture>>> = (0..expanded.params.len())
        .map(|p| {
            let id = match expansion.sources.get(p) {
                Some(perspective::Source::Same(orig)) => binding.texture(*orig)?,
                _ => return None,
            };
            textures.textures.get(id.0 as usize).cloned().map(Arc::new)
        })
        .collect();
    if let Some(d) = texture::unbound(&expanded, &bound) {
        return Err(d.into());
    }
    let plan = analyze_textured(&expanded, view, target, &bound)?;
    Ok((plan, expansion))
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
