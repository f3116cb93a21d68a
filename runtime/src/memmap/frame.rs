//! The memory map of a frame (`ppsl render SCENE.toml --emit memmap`): the frame's
//! pixel-memory contract as text and as a picture. Per pixel, bits `[208 − R, 208)` are the
//! frame's own (the z-buffer and the material id, which no pass touches: each is compiled for
//! the machine less them); the materials' G-buffers share `[0, G)` (a pixel holds one
//! material), saved to blocks at the top of the backing store after the geometry pass and
//! reloaded before each later pass; fields a layout keeps in the backing store sit in their
//! blocks; the loaded `P` is made once per region by the geometry pass. Each pass's column
//! shows the bits its program touches and its G-buffer fields.

use std::fmt::Write as _;

use image::{Rgb, RgbImage};
use ppsl_compiler::arch::Machine;
use ppsl_compiler::arch::isa::Instr;
use ppsl_compiler::back::pxpl::GBufferEntry;

use super::{bit_ticks, color_of};
use crate::frame::machine::FramePasses;
use crate::frame::material::FrameMaterial;
use crate::machine::raster::FrameLayout;
use crate::picture::font::text_width;
use crate::picture::legend::INK;
use crate::picture::{Canvas, Rect};

/// One shading pass's part of the contract.
#[derive(Debug, Clone, PartialEq)]
pub struct FramePass {
    pub surface: String,
    pub materials: Vec<String>,
    /// Its clocks per region, and the most bits live at once.
    pub clocks: u64,
    pub peak_bits: u32,
    /// Per memory bit, whether its program reads or writes it (none of the reserve's).
    pub touched: Vec<bool>,
    /// The backing-store blocks its program moves (spills and stored G-buffer fields).
    pub blocks: Vec<u16>,
    pub fields: Vec<GBufferEntry>,
}

/// A frame's memory contract.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameMemMap {
    pub title: String,
    pub memory_bits: u32,
    pub block_bits: u32,
    pub layout: FrameLayout,
    /// G, and the blocks (with the first memory bit each saves) the G-buffer is saved to.
    pub gbuffer_bits: u32,
    pub saved: Vec<(u16, u16)>,
    pub passes: Vec<FramePass>,
}

impl FrameMemMap {
    /// The map of `passes` (a frame of `materials` on `machine`), titled `title`.
    pub fn of(
        title: &str,
        passes: &FramePasses,
        materials: &[FrameMaterial],
        machine: &Machine,
    ) -> FrameMemMap {
        let bits = machine.memory_bits as usize;
        let maps = passes
            .passes
            .iter()
            .map(|p| {
                let mut touched = vec![false; bits];
                for b in crate::machine::raster::place::touched(&p.program.program) {
                    if let Some(t) = touched.get_mut(usize::from(b)) {
                        *t = true;
                    }
                }
                let mut blocks: Vec<u16> = p
                    .program
                    .program
                    .instrs
                    .iter()
                    .filter_map(|i| match i {
                        Instr::StoreBlock { block, .. } | Instr::LoadBlock { block, .. } => {
                            Some(*block)
                        }
                        _ => None,
                    })
                    .collect();
                blocks.sort_unstable();
                blocks.dedup();
                FramePass {
                    surface: p.surface.clone(),
                    materials: p
                        .materials
                        .iter()
                        .filter_map(|&m| materials.get(m).map(|m| m.name.clone()))
                        .collect(),
                    clocks: machine.program_clocks(&p.program.program),
                    peak_bits: p.program.stats.peak_bits,
                    touched,
                    blocks,
                    fields: p.program.gbuffer.entries.clone(),
                }
            })
            .collect();
        FrameMemMap {
            title: title.to_string(),
            memory_bits: machine.memory_bits,
            block_bits: machine.block_bits,
            layout: passes.layout,
            gbuffer_bits: passes.saved.bits,
            saved: passes
                .saved
                .blocks
                .iter()
                .copied()
                .zip(passes.saved.bases.iter().copied())
                .collect(),
            passes: maps,
        }
    }

    /// The text form.
    pub fn to_text(&self) -> String {
        let l = &self.layout;
        let mut out = format!(
            "; frame memory map of {}: {} bits per pixel, {} passes\n",
            self.title,
            self.memory_bits,
            self.passes.len()
        );
        let _ = writeln!(
            out,
            "reserve  m{:<4} {:>3} bits  the frame's own: no pass touches them",
            l.depth_start, l.reserved
        );
        let _ = writeln!(
            out,
            "  z-buffer     m{:<4} {:>2} bits  the visible depth code (background all ones)",
            l.depth_start, l.depth_bits
        );
        let _ = writeln!(
            out,
            "  material id  m{:<4} {:>2} bits  0 background, material index + 1",
            l.material_start, l.material_bits
        );
        let saved: Vec<String> = self
            .saved
            .iter()
            .map(|(b, base)| format!("{b} (m{base})"))
            .collect();
        let _ = writeln!(
            out,
            "G-buffer m0    {:>3} bits  shared by every material, saved after the geometry \
             pass to blocks {} and reloaded before each later pass",
            self.gbuffer_bits,
            if saved.is_empty() {
                "(none)".to_string()
            } else {
                saved.join(", ")
            }
        );
        for (i, p) in self.passes.iter().enumerate() {
            let used = p.touched.iter().filter(|&&t| t).count();
            let top = p.touched.iter().rposition(|&t| t).map_or(0, |b| b + 1);
            let _ = writeln!(
                out,
                "pass {} `{}` ({}): {} clocks per region, peak {} bits, touches {used} bits \
                 of [0, {top}){}",
                i + 1,
                p.surface,
                p.materials.join(", "),
                p.clocks,
                p.peak_bits,
                if p.blocks.is_empty() {
                    String::new()
                } else {
                    format!(
                        ", moves blocks {}",
                        p.blocks
                            .iter()
                            .map(|b| b.to_string())
                            .collect::<Vec<_>>()
                            .join(", ")
                    )
                }
            );
            for e in &p.fields {
                let place = match e.block {
                    Some(b) => format!("block {b} bit {}", e.start),
                    None => format!("m{}", e.start),
                };
                let _ = writeln!(
                    out,
                    "  {:<10} {place:<16} {:>2} bits  {}{}",
                    e.name,
                    e.width,
                    e.format,
                    if e.builtin {
                        "  (loaded P: made per region by the geometry pass)"
                    } else {
                        ""
                    }
                );
            }
        }
        out
    }

    /// The picture: memory bits down, one column for the frame's contract, then one per
    /// pass (the bits its program touches shaded, its on-chip fields coloured and named, its
    /// block fields listed under the column).
    pub fn draw(&self) -> RgbImage {
        const ROWS: u32 = 3;
        const COL: u32 = 150;
        const GAP: u32 = 16;
        const LEFT: u32 = 48;
        const TOP: u32 = 48;
        let bg = Rgb([24, 24, 28]);
        let free = Rgb([40, 40, 48]);
        let used_c = Rgb([78, 78, 92]);
        let reserve_c = [Rgb([200, 90, 60]), Rgb([220, 180, 60])];
        let gbuf_c = Rgb([70, 110, 170]);
        let lines = self
            .passes
            .iter()
            .map(|p| p.fields.iter().filter(|e| e.block.is_some()).count())
            .max()
            .unwrap_or(0) as u32;
        let plot_h = self.memory_bits * ROWS;
        let cols = 1 + self.passes.len() as u32;
        let width = LEFT + cols * (COL + GAP) + 8;
        let height = TOP + plot_h + 40 + 10 * (lines + 1);
        let mut c = Canvas::new(width, height, bg);
        c.text(
            12,
            12,
            &Canvas::fit(
                &format!(
                    "{}: the frame's pixel memory ({} bits), reserve {} bits",
                    self.title, self.memory_bits, self.layout.reserved
                ),
                width - 24,
                1,
            ),
            1,
            INK,
        );
        let y_of = |bit: u32| i64::from(TOP + bit * ROWS);
        let band = |c: &mut Canvas, x: i64, start: u32, bits: u32, color: Rgb<u8>| {
            c.fill(Rect::new(x, y_of(start), COL, bits * ROWS), color);
        };
        let name_on = |c: &mut Canvas, x: i64, start: u32, bits: u32, name: &str| {
            if bits * ROWS >= 8 && text_width(name, 1) + 4 <= COL {
                let y = y_of(start) + i64::from((bits * ROWS - 8) / 2);
                c.text(x + 3, y, name, 1, Rgb([16, 16, 16]));
            }
        };
        let l = &self.layout;
        for col in 0..cols {
            let x = i64::from(LEFT + col * (COL + GAP));
            c.fill(Rect::new(x, y_of(0), COL, plot_h), free);
            band(
                &mut c,
                x,
                u32::from(l.depth_start),
                u32::from(l.depth_bits),
                reserve_c[0],
            );
            band(
                &mut c,
                x,
                u32::from(l.material_start),
                u32::from(l.material_bits),
                reserve_c[1],
            );
            let head = if col == 0 {
                "frame".to_string()
            } else {
                let p = &self.passes[col as usize - 1];
                format!("pass {}: {}", col, p.surface)
            };
            c.text(x, i64::from(TOP) - 14, &Canvas::fit(&head, COL, 1), 1, INK);
        }
        // The frame's column: the shared G-buffer and the reserve, named.
        let x0 = i64::from(LEFT);
        band(&mut c, x0, 0, self.gbuffer_bits, gbuf_c);
        name_on(&mut c, x0, 0, self.gbuffer_bits.min(20), "G-buffer [0, G)");
        name_on(
            &mut c,
            x0,
            u32::from(l.depth_start),
            u32::from(l.depth_bits),
            "z-buffer",
        );
        let saved = format!("saved: {} blocks", self.saved.len());
        c.text(x0, i64::from(TOP + plot_h + 8), &saved, 1, INK);
        for (k, p) in self.passes.iter().enumerate() {
            let x = i64::from(LEFT + (k as u32 + 1) * (COL + GAP));
            for (bit, &t) in p.touched.iter().enumerate() {
                if t {
                    c.fill(Rect::new(x, y_of(bit as u32), COL, ROWS), used_c);
                }
            }
            let mut below = 0;
            for (i, e) in p.fields.iter().enumerate() {
                match e.block {
                    None => {
                        let color = color_of(i);
                        let inner = Rect::new(x + 8, y_of(u32::from(e.start)), COL - 16, {
                            u32::from(e.width) * ROWS
                        });
                        c.fill(inner, color);
                        name_on(
                            &mut c,
                            x + 8,
                            u32::from(e.start),
                            u32::from(e.width),
                            &e.name,
                        );
                    }
                    Some(b) => {
                        let text = format!("{}: block {b}", e.name);
                        c.text(
                            x,
                            i64::from(TOP + plot_h + 8 + 10 * below),
                            &Canvas::fit(&text, COL, 1),
                            1,
                            INK,
                        );
                        below += 1;
                    }
                }
            }
        }
        for bit in bit_ticks(self.memory_bits) {
            let label = bit.to_string();
            c.text(
                i64::from(LEFT) - 6 - i64::from(text_width(&label, 1)),
                y_of(bit) - 3,
                &label,
                1,
                INK,
            );
        }
        let key_y = i64::from(height) - 14;
        let mut kx = 12i64;
        for (color, name) in [
            (reserve_c[0], "z-buffer"),
            (reserve_c[1], "material id"),
            (gbuf_c, "shared G-buffer"),
            (used_c, "bits a pass touches"),
            (free, "untouched"),
        ] {
            c.fill(Rect::new(kx, key_y, 10, 8), color);
            kx += 14;
            c.text(kx, key_y, name, 1, INK);
            kx += i64::from(text_width(name, 1)) + 16;
        }
        c.into_image()
    }
}
