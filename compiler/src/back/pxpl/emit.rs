//! Emission: the finished [`MachineProgram`] — its statistics (docs/cli.md's `stats` fields), the
//! listing (the assembler's text form, re-assemblable, with each source line as a comment
//! before its code), the data of the memory map, and per-source-span clocks, bits and cost
//! floor ([`super::floor`]) for `ppsl profile`.

use std::fmt::Write as _;

use super::alloc::Allocation;
use super::floor::{FloorKind, FloorOp, ratio};
use super::gbuffer::GBufferLayout;
use super::lower::Lowered;
use super::{MachineProgram, OutputLayout};
use crate::analysis::Plan;
use crate::arch::Machine;
use crate::arch::asm::format_program;
use crate::arch::isa::{Instr, Note, NoteKind, Program};
use crate::span::{FileId, SourceMap, Span};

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
    /// Clocks on the machine compiled for.
    pub clocks: u64,
    /// Clocks of this program with each transfer stalling the array (`overlap_transfers`
    /// false).
    pub clocks_serial: u64,
    /// Clocks with transfers overlapped, its transfers placed for that ([`super::transfers`]).
    pub clocks_overlapped: u64,
    pub microseconds: f64,
    pub memory_bits: u32,
    pub peak_bits: u32,
    pub gbuffer_bits: u32,
    pub spill_blocks: u32,
    pub warnings: usize,
    pub outputs: Vec<OutputStat>,
    pub instructions: usize,
    /// The cost floor of the program's operations ([`super::floor`]).
    pub floor_clocks: u64,
    /// Per operation kind, in the floor's order of kinds: `(name, operations, their floor)`.
    pub floor_by_kind: Vec<(&'static str, usize, u64)>,
}

impl Stats {
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "surface": self.surface,
            "clocks": self.clocks,
            "clocks_serial_transfers": self.clocks_serial,
            "clocks_overlapped_transfers": self.clocks_overlapped,
            "microseconds": self.microseconds,
            "memory_bits": self.memory_bits,
            "peak_bits": self.peak_bits,
            "gbuffer_bits": self.gbuffer_bits,
            "spill_blocks": self.spill_blocks,
            "warnings": self.warnings,
            "instructions": self.instructions,
            "floor_clocks": self.floor_clocks,
            "floor_ratio": ratio(self.clocks, self.floor_clocks),
            "floor_by_kind": self.floor_by_kind.iter().map(|(kind, ops, floor)| serde_json::json!({
                "kind": kind, "operations": ops, "floor_clocks": floor,
            })).collect::<Vec<_>>(),
            "outputs": self.outputs.iter().map(|o| serde_json::json!({
                "name": o.name, "bits": o.bits, "error_bound_lsb": o.error_bound_lsb,
            })).collect::<Vec<_>>(),
        })
    }

    pub fn to_text(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(out, "surface       {}", self.surface);
        let _ = writeln!(out, "clocks        {}", self.clocks);
        let _ = writeln!(
            out,
            "transfers     serial {}, overlapped {}",
            self.clocks_serial, self.clocks_overlapped
        );
        let _ = writeln!(out, "microseconds  {:.2}", self.microseconds);
        let _ = writeln!(out, "memory_bits   {}", self.memory_bits);
        let _ = writeln!(out, "peak_bits     {}", self.peak_bits);
        let _ = writeln!(out, "gbuffer_bits  {}", self.gbuffer_bits);
        let _ = writeln!(out, "spill_blocks  {}", self.spill_blocks);
        let _ = writeln!(out, "warnings      {}", self.warnings);
        let _ = writeln!(
            out,
            "floor         {} ({})",
            self.floor_clocks,
            ratio_text(ratio(self.clocks, self.floor_clocks))
        );
        for (kind, ops, floor) in &self.floor_by_kind {
            let _ = writeln!(
                out,
                "floor_kind    {kind}: {}, floor {floor}",
                crate::diag::plural(*ops as u64, "operation")
            );
        }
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

/// `actual / floor` as reports show it: `2.41× floor`, or `no floor` for a zero floor.
pub fn ratio_text(r: Option<f64>) -> String {
    match r {
        Some(r) => format!("{r:.2}× floor"),
        None => "no floor".to_string(),
    }
}

/// Clocks, the most live bits and the cost floor of the code from one source span.
#[derive(Debug, Clone, PartialEq)]
pub struct LineProfile {
    pub span: Span,
    pub clocks: u64,
    pub peak_bits: u32,
    /// The floor of the span's operations ([`super::floor`]).
    pub floor: u64,
    /// The span's operations in the order emitted, each with its floor.
    pub ops: Vec<(FloorKind, u64)>,
}

impl LineProfile {
    fn new(span: Span) -> LineProfile {
        LineProfile {
            span,
            clocks: 0,
            peak_bits: 0,
            floor: 0,
            ops: Vec::new(),
        }
    }
}

/// The per-span profile: clocks and peak bits of each span's instructions, and the floor of
/// its operations — those the lowering recorded and the block moves of the spilled program.
fn line_profile(
    origins: &[(u32, Span)],
    program: &Program,
    live_bits: &[u32],
    floors: &[FloorOp],
    machine: &Machine,
) -> Vec<LineProfile> {
    let mut profile: Vec<LineProfile> = Vec::new();
    fn entry(profile: &mut Vec<LineProfile>, span: Span) -> &mut LineProfile {
        let i = match profile.iter().position(|p| p.span == span) {
            Some(i) => i,
            None => {
                profile.push(LineProfile::new(span));
                profile.len() - 1
            }
        };
        &mut profile[i]
    }
    let mut ops: Vec<(Span, FloorKind)> = floors.iter().map(|o| (o.span, o.kind)).collect();
    // What each instruction costs where it stands: on the overlapped machine a transfer's
    // clocks are those the code waits for it.
    let in_place = machine.clocks_in_place(program);
    for (i, &(at, span)) in origins.iter().enumerate() {
        let end = origins
            .get(i + 1)
            .map_or(program.instrs.len(), |n| n.0 as usize);
        let range = at as usize..end;
        let code = &program.instrs[range.clone()];
        let clocks: u64 = in_place[range.clone()].iter().sum();
        let peak = live_bits[range].iter().copied().max().unwrap_or(0);
        let e = entry(&mut profile, span);
        e.clocks += clocks;
        e.peak_bits = e.peak_bits.max(peak);
        let moves = code
            .iter()
            .filter(|x| matches!(x, Instr::StoreBlock { .. } | Instr::LoadBlock { .. }))
            .count();
        ops.extend(std::iter::repeat_n((span, FloorKind::Spill), moves));
    }
    for (span, kind) in ops {
        let e = entry(&mut profile, span);
        let c = kind.clocks(machine);
        e.floor += c;
        e.ops.push((kind, c));
    }
    profile
}

/// The floor per kind of operation: `(name, operations, floor)`, kinds in their order.
fn floor_by_kind(profile: &[LineProfile]) -> Vec<(&'static str, usize, u64)> {
    let mut out: Vec<(&'static str, usize, u64)> = Vec::new();
    let mut kinds: Vec<(FloorKind, u64)> =
        profile.iter().flat_map(|p| p.ops.iter().copied()).collect();
    kinds.sort();
    for (k, c) in kinds {
        match out.iter_mut().find(|o| o.0 == k.name()) {
            Some(o) => {
                o.1 += 1;
                o.2 += c;
            }
            None => out.push((k.name(), 1, c)),
        }
    }
    out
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
    // Transfers placed for the overlapped machine; the serial one counts the same clocks in
    // either order, so its figure is this program's too.
    let moves = program
        .instrs
        .iter()
        .any(|i| matches!(i, Instr::StoreBlock { .. } | Instr::LoadBlock { .. }));
    let schedule = moves.then(|| super::transfers::schedule(&program, machine));
    let serial = Machine {
        overlap_transfers: false,
        ..machine.clone()
    };
    let overlapped = Machine {
        overlap_transfers: true,
        ..machine.clone()
    };
    let clocks_overlapped = match &schedule {
        Some(s) => overlapped.program_clocks(&Program {
            instrs: s.permute(&program.instrs),
            ..program.clone()
        }),
        None => overlapped.program_clocks(&program),
    };
    let mut live_bits = alloc.live_bits.clone();
    let mut origins = v.origins.clone();
    // Where each instruction of the lowered program now stands.
    let mut new_pos: Vec<usize> = (0..program.instrs.len()).collect();
    if machine.overlap_transfers
        && let Some(s) = &schedule
    {
        program.instrs = s.permute(&program.instrs);
        live_bits = s.permute(&live_bits);
        origins = super::transfers::remap_origins(&origins, s);
        new_pos = s.new_positions();
    }
    let at = |p: usize| new_pos.get(p).copied().unwrap_or(p);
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
                let b = at(lt.birth[f]?);
                let deaths = (field.start..field.start + field.width)
                    .map(|bit| at(lt.death[bit as usize]))
                    .collect();
                Some((field.name.clone(), alloc.placement[f].clone(), b, deaths))
            })
            .collect(),
    };
    let profile = line_profile(&origins, &program, &live_bits, &lowered.floors, machine);
    let stats = Stats {
        surface: plan.surface.name.clone(),
        clocks,
        clocks_serial: serial.program_clocks(&program),
        clocks_overlapped,
        microseconds: clocks as f64 / machine.clock_mhz,
        memory_bits: machine.memory_bits,
        peak_bits: alloc.peak_bits,
        gbuffer_bits: gbuffer.bits,
        // Blocks the program stores, and those the geometry pass stores for it.
        spill_blocks: (program
            .instrs
            .iter()
            .filter(|i| matches!(i, Instr::StoreBlock { .. }))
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
        floor_clocks: profile.iter().map(|p| p.floor).sum(),
        floor_by_kind: floor_by_kind(&profile),
    };
    origins.dedup_by_key(|o| o.1);
    MachineProgram {
        perspective: super::perspective::Expansion::identity(plan.surface.params.len()),
        textures: Default::default(),
        live_bits,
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

/// One source line's sums in the profile: clocks, peak bits, floor, and the operation with
/// the largest floor there.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct LineCost {
    clocks: u64,
    bits: u32,
    floor: u64,
    top: Option<(u64, FloorKind)>,
}

impl MachineProgram {
    /// Clocks, peak bits and floor per `(file, 1-based line)`.
    fn per_line(&self, sources: &SourceMap) -> std::collections::BTreeMap<(u32, usize), LineCost> {
        let mut lines = std::collections::BTreeMap::new();
        for p in &self.profile {
            if (p.span.file.0 as usize) >= sources.files().count() {
                continue;
            }
            let file = sources.get(p.span.file);
            let (line, _) = file.line_col(p.span.start as usize);
            let e: &mut LineCost = lines.entry((p.span.file.0, line)).or_default();
            e.clocks += p.clocks;
            e.bits = e.bits.max(p.peak_bits);
            e.floor += p.floor;
            for &(k, c) in &p.ops {
                if e.top.is_none_or(|(t, _)| c > t) {
                    e.top = Some((c, k));
                }
            }
        }
        lines
    }

    /// The annotated source of file `main` for `ppsl profile`: each line with the clocks
    /// of its code, their share, the floor of its operations and the ratio, the most bits
    /// live there and its costliest operation by floor; then the lines of other files
    /// (imported functions) that made code, and what no line accounts for.
    pub fn profile_text(&self, sources: &SourceMap, main: FileId) -> String {
        let lines = self.per_line(sources);
        let total = self.stats.clocks.max(1);
        let mut out = String::new();
        let file = sources.get(main);
        let _ = writeln!(
            out,
            "{}: surface `{}`, {} clocks ({:.1} µs), floor {} ({}), {} bits peak of {}",
            file.name,
            self.stats.surface,
            self.stats.clocks,
            self.stats.microseconds,
            self.stats.floor_clocks,
            ratio_text(ratio(self.stats.clocks, self.stats.floor_clocks)),
            self.stats.peak_bits,
            self.stats.memory_bits
        );
        let _ = writeln!(
            out,
            " clocks      %   floor  ratio  bits | line                       (costliest operation)"
        );
        let row = |out: &mut String, cost: Option<&LineCost>, label: String, text: &str| {
            let _ = match cost {
                Some(c) => {
                    let r = ratio(c.clocks, c.floor)
                        .map_or("     -".to_string(), |r| format!("{r:>6.2}"));
                    let top = c
                        .top
                        .map_or(String::new(), |(_, k)| format!("  ({})", k.describe()));
                    writeln!(
                        out,
                        "{:>7} {:>5.1}% {:>7} {r} {:>5} | {label} {text}{top}",
                        c.clocks,
                        100.0 * c.clocks as f64 / total as f64,
                        c.floor,
                        c.bits,
                    )
                }
                None => writeln!(out, "{:>35} | {label} {text}", ""),
            };
        };
        for (i, text) in file.text.lines().enumerate() {
            let line = i + 1;
            row(
                &mut out,
                lines.get(&(main.0, line)),
                format!("{line:>4}"),
                text,
            );
        }
        let others: Vec<_> = lines.iter().filter(|((f, _), _)| *f != main.0).collect();
        if !others.is_empty() {
            let _ = writeln!(out, "in other files:");
            for (&(f, line), cost) in others {
                let other = sources.get(FileId(f));
                let text = other.text.lines().nth(line - 1).unwrap_or("");
                row(
                    &mut out,
                    Some(cost),
                    format!("{}:{line}", other.name),
                    text.trim(),
                );
            }
        }
        let attributed: u64 = lines.values().map(|c| c.clocks).sum();
        if attributed < self.stats.clocks {
            let _ = writeln!(
                out,
                "{:>7} {:>5.1}%                      | (the pass's own setup: enables, output stores)",
                self.stats.clocks - attributed,
                100.0 * (self.stats.clocks - attributed) as f64 / total as f64
            );
        }
        out
    }
}
