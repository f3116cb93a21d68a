//! Emission: the finished [`MachineProgram`] — its statistics (docs/cli.md's `stats` fields), the
//! listing (the assembler's text form, re-assemblable, with each source line as a comment
//! before its code), the data of the memory map, and per-source-span clocks and bits for
//! `ppsl profile`.

use std::fmt::Write as _;

use super::alloc::Allocation;
use super::gbuffer::GBufferLayout;
use super::lower::Lowered;
use super::{MachineProgram, OutputLayout};
use crate::analysis::Plan;
use crate::arch::Machine;
use crate::arch::asm::format_program;
use crate::arch::isa::{Note, NoteKind, Program};
use crate::span::{SourceMap, Span};

/// One output's entry in the stats.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputStat {
    pub name: String,
    pub bits: u8,
    pub error_bound_lsb: f64,
}

/// docs/cli.md's `stats` fields.
#[derive(Debug, Clone, PartialEq)]
pub struct Stats {
    pub surface: String,
    pub clocks: u64,
    pub microseconds: f64,
    pub memory_bits: u32,
    pub peak_bits: u32,
    pub gbuffer_bits: u32,
    pub spill_blocks: u32,
    pub warnings: usize,
    pub outputs: Vec<OutputStat>,
    pub instructions: usize,
}

impl Stats {
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "surface": self.surface,
            "clocks": self.clocks,
            "microseconds": self.microseconds,
            "memory_bits": self.memory_bits,
            "peak_bits": self.peak_bits,
            "gbuffer_bits": self.gbuffer_bits,
            "spill_blocks": self.spill_blocks,
            "warnings": self.warnings,
            "instructions": self.instructions,
            "outputs": self.outputs.iter().map(|o| serde_json::json!({
                "name": o.name, "bits": o.bits, "error_bound_lsb": o.error_bound_lsb,
            })).collect::<Vec<_>>(),
        })
    }

    pub fn to_text(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(out, "surface       {}", self.surface);
        let _ = writeln!(out, "clocks        {}", self.clocks);
        let _ = writeln!(out, "microseconds  {:.2}", self.microseconds);
        let _ = writeln!(out, "memory_bits   {}", self.memory_bits);
        let _ = writeln!(out, "peak_bits     {}", self.peak_bits);
        let _ = writeln!(out, "gbuffer_bits  {}", self.gbuffer_bits);
        let _ = writeln!(out, "spill_blocks  {}", self.spill_blocks);
        let _ = writeln!(out, "warnings      {}", self.warnings);
        for o in &self.outputs {
            let _ = writeln!(
                out,
                "output        {} ({}, bound {:.3} LSB)",
                o.name,
                crate::diag::plural(o.bits, "bit"),
                o.error_bound_lsb
            );
        }
        out
    }
}

/// What the memory map shows: per lowered field its bits and lifetime.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MemMap {
    pub instructions: usize,
    pub memory_bits: u32,
    /// `(name, physical bits, birth, death per bit)`.
    pub fields: Vec<(String, Vec<u16>, usize, Vec<usize>)>,
}

/// Clocks and the most live bits of the code from one source span.
#[derive(Debug, Clone, PartialEq)]
pub struct LineProfile {
    pub span: Span,
    pub clocks: u64,
    pub peak_bits: u32,
}

/// Assembles the [`MachineProgram`].
pub fn finish(
    plan: Plan,
    machine: &Machine,
    lowered: Lowered,
    alloc: Allocation,
    gbuffer: GBufferLayout,
    outputs: Vec<OutputLayout>,
) -> MachineProgram {
    let v = &lowered.vprog;
    let mut program = alloc.program.clone();
    program.notes.clear();
    program.fields = gbuffer
        .entries
        .iter()
        .filter(|e| e.block.is_none())
        .map(|e| crate::arch::isa::Field {
            name: e.name.replace('.', "_"),
            start: e.start,
            width: e.width,
            signed: e.format.signed,
        })
        .collect();
    for o in &outputs {
        if let Some(start) = o.start() {
            program.fields.push(crate::arch::isa::Field {
                name: o.name.clone(),
                start,
                width: o.bits.len() as u16,
                signed: false,
            });
        }
    }
    let clocks = machine.program_clocks(&program);
    let lt = super::liveness::lifetimes(v);
    let memmap = MemMap {
        instructions: program.instrs.len(),
        memory_bits: machine.memory_bits,
        fields: v
            .fields
            .iter()
            .enumerate()
            .filter_map(|(f, field)| {
                let b = lt.birth[f]?;
                let deaths = (field.start..field.start + field.width)
                    .map(|bit| lt.death[bit as usize])
                    .collect();
                Some((field.name.clone(), alloc.placement[f].clone(), b, deaths))
            })
            .collect(),
    };
    // Per origin span: clocks and peak bits.
    let mut profile: Vec<LineProfile> = Vec::new();
    for (i, &(at, span)) in v.origins.iter().enumerate() {
        let end = v
            .origins
            .get(i + 1)
            .map_or(program.instrs.len(), |n| n.0 as usize);
        let range = at as usize..end;
        let clocks: u64 = program.instrs[range.clone()]
            .iter()
            .map(|x| machine.instr_clocks(x))
            .sum();
        let peak = alloc.live_bits[range].iter().copied().max().unwrap_or(0);
        match profile.iter_mut().find(|p| p.span == span) {
            Some(p) => {
                p.clocks += clocks;
                p.peak_bits = p.peak_bits.max(peak);
            }
            None => profile.push(LineProfile {
                span,
                clocks,
                peak_bits: peak,
            }),
        }
    }
    let stats = Stats {
        surface: plan.surface.name.clone(),
        clocks,
        microseconds: clocks as f64 / machine.clock_mhz,
        memory_bits: machine.memory_bits,
        peak_bits: alloc.peak_bits,
        gbuffer_bits: gbuffer.bits,
        // Blocks the program stores, and those the geometry pass stores for it.
        spill_blocks: (program
            .instrs
            .iter()
            .filter(|i| matches!(i, crate::arch::isa::Instr::StoreBlock { .. }))
            .count()
            + v.prestored.len()) as u32,
        warnings: plan.warnings.warning_count(),
        outputs: outputs
            .iter()
            .map(|o| OutputStat {
                name: o.name.clone(),
                bits: o.bits.len() as u8,
                error_bound_lsb: plan
                    .output
                    .lsb
                    .get(o.component)
                    .copied()
                    .unwrap_or(f64::NAN),
            })
            .collect(),
        instructions: program.instrs.len(),
    };
    let mut origins = v.origins.clone();
    origins.dedup_by_key(|o| o.1);
    MachineProgram {
        perspective: super::perspective::Expansion::identity(plan.surface.params.len()),
        textures: Default::default(),
        live_bits: alloc.live_bits.clone(),
        program,
        warnings: plan.warnings.clone(),
        plan,
        gbuffer,
        outputs,
        stats,
        memmap,
        profile,
        origins,
    }
}

impl MachineProgram {
    /// The listing: the program's text form with each source line as a comment before the
    /// code that computes it (when the sources are at hand).
    pub fn listing(&self, sources: Option<&SourceMap>) -> String {
        let mut p: Program = self.program.clone();
        let mut notes = vec![Note {
            at: 0,
            kind: NoteKind::Comment(format!(
                "surface {}: {} clocks, {} bits peak, G-buffer {} bits",
                self.stats.surface, self.stats.clocks, self.stats.peak_bits, self.gbuffer.bits
            )),
        }];
        let mut last_line = None;
        for &(at, span) in &self.origins {
            let text = match sources {
                Some(map) if (span.file.0 as usize) < map.files().count() => {
                    let file = map.get(span.file);
                    let (line, _) = file.line_col(span.start as usize);
                    if last_line == Some((span.file, line)) {
                        continue;
                    }
                    last_line = Some((span.file, line));
                    let src = file.text.lines().nth(line.saturating_sub(1)).unwrap_or("");
                    format!("{}:{line}: {}", file.name, src.trim())
                }
                _ => format!("source bytes {}..{}", span.start, span.end),
            };
            notes.push(Note {
                at,
                kind: NoteKind::Comment(text),
            });
        }
        notes.sort_by_key(|n| n.at);
        p.notes = notes;
        format_program(&p)
    }
}
