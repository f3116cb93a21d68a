//! The memory map picture (`ppsl build --emit memmap`): pixel memory of a compiled shading
//! pass over time. Memory bits 0 … `memory_bits` run down the vertical axis, clocks across
//! the horizontal one (each instruction as wide as the clocks it costs), both ticked and
//! numbered; each value's bits are drawn in its own colour while the value is live, with the
//! names of the larger values written on their bands. Spill traffic (backing-store block
//! stores and loads) is marked on a strip above the plot and over the bits it moves; the
//! source lines run as a strip under the clock axis (each the code of its first instruction
//! on, numbered, with its text where there is room); a key explains the colours.

pub mod frame;

use image::{Rgb, RgbImage};
use ppsl_compiler::arch::Machine;
use ppsl_compiler::arch::isa::Instr;
use ppsl_compiler::back::pxpl::MachineProgram;
use ppsl_compiler::back::pxpl::emit::MemMap;
use ppsl_compiler::span::SourceMap;

use crate::picture::font::text_width;
use crate::picture::legend::{INK, nice_ticks};
use crate::picture::{Canvas, Rect};

/// The widest plot, in pixels: longer programs put several clocks in one column.
pub const MAX_COLUMNS: u32 = 1200;
/// The narrowest plot: shorter programs give each clock several columns.
pub const MIN_COLUMNS: u32 = 600;
/// Rows of pixels per memory bit.
pub const ROWS_PER_BIT: u32 = 3;

const BACKGROUND: Rgb<u8> = Rgb([24, 24, 28]);
/// The plot's own background: memory that holds nothing.
const FREE: Rgb<u8> = Rgb([40, 40, 48]);
const STORE: Rgb<u8> = Rgb([255, 70, 70]);
const LOAD: Rgb<u8> = Rgb([70, 200, 255]);
const LABEL: Rgb<u8> = Rgb([16, 16, 16]);
const STRIP: [Rgb<u8>; 2] = [Rgb([70, 70, 84]), Rgb([96, 96, 112])];

const LEFT: u32 = 56;
const RIGHT: u32 = 24;
/// Title, then the bit axis's name, then the spill strip.
const TOP: u32 = 56;
/// The spill strip above the plot.
const SPILL_STRIP: u32 = 8;
const STRIP_H: u32 = 14;

/// One spill instruction: the clock it starts at, whether it stores, the first bit and the
/// bits it moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Spill {
    pub clock: u64,
    pub store: bool,
    pub base: u32,
    pub bits: u32,
}

/// What the picture shows, in clocks: gathered from a compiled pass by [`Timeline::of`].
#[derive(Debug, Clone, PartialEq)]
pub struct Timeline {
    /// The clock each instruction starts at, then the program's total.
    pub starts: Vec<u64>,
    pub spills: Vec<Spill>,
    /// `(first clock, label)` of each source line's code, in program order.
    pub lines: Vec<(u64, String)>,
    pub title: String,
}

impl Timeline {
    /// The clocks, spills and source lines of `mp` on `machine`, with the lines' text from
    /// `sources` when given.
    pub fn of(mp: &MachineProgram, machine: &Machine, sources: Option<&SourceMap>) -> Timeline {
        let mut starts = Vec::with_capacity(mp.program.instrs.len() + 1);
        let mut spills = Vec::new();
        let mut at = 0u64;
        for instr in &mp.program.instrs {
            starts.push(at);
            match *instr {
                Instr::StoreBlock { base, .. } | Instr::LoadBlock { base, .. } => {
                    spills.push(Spill {
                        clock: at,
                        store: matches!(instr, Instr::StoreBlock { .. }),
                        base: u32::from(base),
                        bits: machine.block_bits,
                    })
                }
                _ => {}
            }
            at += machine.instr_clocks(instr);
        }
        starts.push(at);
        let mut lines: Vec<(u64, String)> = Vec::new();
        let mut last = None;
        for &(first, span) in &mp.origins {
            let clock = starts.get(first as usize).copied().unwrap_or(at);
            let label = match sources {
                Some(map) if (span.file.0 as usize) < map.files().count() => {
                    let file = map.get(span.file);
                    let (line, _) = file.line_col(span.start as usize);
                    if last == Some((span.file, line)) {
                        continue;
                    }
                    last = Some((span.file, line));
                    let text = file.text.lines().nth(line.saturating_sub(1)).unwrap_or("");
                    // Lines of imported files say which file they are in.
                    if span.file.0 == 0 {
                        format!("{line}: {}", text.trim())
                    } else {
                        let name = std::path::Path::new(&file.name)
                            .file_name()
                            .map_or(file.name.clone(), |n| n.to_string_lossy().into_owned());
                        format!("{name}:{line}: {}", text.trim())
                    }
                }
                _ => format!("@{}", span.start),
            };
            lines.push((clock, label));
        }
        let title = format!(
            "memory map of `{}`: {} clocks, {} of {} bits at the peak, {} spill blocks",
            mp.stats.surface, at, mp.stats.peak_bits, machine.memory_bits, mp.stats.spill_blocks
        );
        Timeline {
            starts,
            spills,
            lines,
            title,
        }
    }

    /// The program's clocks.
    pub fn total(&self) -> u64 {
        self.starts.last().copied().unwrap_or(0)
    }
}

/// Where the picture's parts go.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Layout {
    pub width: u32,
    pub height: u32,
    /// Bits × clocks.
    pub plot: Rect,
    pub spill_strip: Rect,
    pub source_strip: Rect,
    /// The top-left of the key.
    pub key: (i64, i64),
}

impl Layout {
    /// The layout of a map of `memory_bits` over `clocks`.
    pub fn new(memory_bits: u32, clocks: u64) -> Layout {
        let columns = clocks.clamp(u64::from(MIN_COLUMNS), u64::from(MAX_COLUMNS)) as u32;
        let rows = memory_bits.max(1) * ROWS_PER_BIT;
        let spill_strip = Rect::new(i64::from(LEFT), i64::from(TOP), columns, SPILL_STRIP);
        let plot = Rect::new(i64::from(LEFT), spill_strip.bottom() + 2, columns, rows);
        // Ticks and numbers under the plot, the axis's name, then the source strip.
        let source_strip = Rect::new(plot.x, plot.bottom() + 6 + 12 + 14, columns, STRIP_H);
        let key = (i64::from(LEFT), source_strip.bottom() + 14);
        Layout {
            width: LEFT + columns + RIGHT,
            height: (key.1 + 10 + 16) as u32,
            plot,
            spill_strip,
            source_strip,
            key,
        }
    }

    /// The column where `clock` (of `total`) begins.
    pub fn x_of(&self, clock: u64, total: u64) -> i64 {
        let t = total.max(1);
        self.plot.x + (u128::from(clock.min(t)) * u128::from(self.plot.w) / u128::from(t)) as i64
    }

    /// The first row of memory bit `bit`.
    pub fn y_of(&self, bit: u32) -> i64 {
        self.plot.y + i64::from(bit * ROWS_PER_BIT)
    }
}

/// Draws the map of `mp` on `machine` (source lines from `sources`).
pub fn render(mp: &MachineProgram, machine: &Machine, sources: Option<&SourceMap>) -> RgbImage {
    draw(&mp.memmap, &Timeline::of(mp, machine, sources))
}

/// Draws `map` over `timeline`.
pub fn draw(map: &MemMap, timeline: &Timeline) -> RgbImage {
    let total = timeline.total();
    let l = Layout::new(map.memory_bits, total);
    let mut c = Canvas::new(l.width, l.height, BACKGROUND);
    c.text(
        16,
        16,
        &Canvas::fit(&timeline.title, l.width - 32, 1),
        1,
        INK,
    );
    c.fill(l.plot, FREE);
    // Bands: a bit's columns from the clock its value is born at to the end of the
    // instruction where it dies.
    let clock_at = |i: usize| timeline.starts.get(i).copied().unwrap_or(total);
    let mut bands: Vec<(usize, u32, u32, i64, i64)> = Vec::new();
    for (index, (_, bits, birth, deaths)) in map.fields.iter().enumerate() {
        let color = color_of(index);
        let x0 = l.x_of(clock_at(*birth), total);
        for (&bit, &death) in bits.iter().zip(deaths) {
            if u32::from(bit) >= map.memory_bits {
                continue;
            }
            let x1 = l.x_of(clock_at(death + 1), total).max(x0 + 1);
            let y = l.y_of(u32::from(bit));
            c.fill(Rect::new(x0, y, (x1 - x0) as u32, ROWS_PER_BIT), color);
        }
        if let Some((start, len, end)) = longest_run(bits, deaths, map.memory_bits) {
            let x1 = l.x_of(clock_at(end + 1), total);
            bands.push((index, start, len, x0, x1));
        }
    }
    // Names on the larger bands (most area first), where the name fits and meets no other.
    bands.sort_by_key(|&(i, _, len, x0, x1)| (std::cmp::Reverse(i64::from(len) * (x1 - x0)), i));
    let mut taken: Vec<Rect> = Vec::new();
    for (index, start, len, x0, x1) in bands {
        let name = &map.fields[index].0;
        let (w, h) = (text_width(name, 1) + 4, 8);
        if len * ROWS_PER_BIT < h || (x1 - x0) < i64::from(w) {
            continue;
        }
        let y = l.y_of(start) + i64::from((len * ROWS_PER_BIT - h) / 2);
        let r = Rect::new(x0 + 2, y, w, h);
        if taken.iter().any(|t| overlaps(t, &r)) {
            continue;
        }
        c.text(r.x, r.y, name, 1, LABEL);
        taken.push(r);
    }
    // Spills: a mark on the strip and over the bits moved.
    for s in &timeline.spills {
        let color = if s.store { STORE } else { LOAD };
        let x = l.x_of(s.clock, total);
        c.fill(Rect::new(x, l.spill_strip.y, 2, l.spill_strip.h), color);
        let top = s.base.min(map.memory_bits);
        let bottom = (s.base + s.bits).min(map.memory_bits);
        if bottom > top {
            c.fill(
                Rect::new(x, l.y_of(top), 2, (bottom - top) * ROWS_PER_BIT),
                color,
            );
        }
    }
    c.outline(
        Rect::new(l.plot.x - 1, l.plot.y - 1, l.plot.w + 2, l.plot.h + 2),
        Rgb([90, 90, 90]),
    );
    c.text(8, l.spill_strip.y - 4, "spill", 1, INK);
    axes(&mut c, &l, map.memory_bits, total);
    source_strip(&mut c, &l, timeline, total);
    key(&mut c, &l);
    c.into_image()
}

/// The bit axis's tick values (every 16 bits, or 8 for small memories, and the last bit).
pub fn bit_ticks(memory_bits: u32) -> Vec<u32> {
    let step = if memory_bits > 64 { 16 } else { 8 };
    let mut t: Vec<u32> = (0..memory_bits).step_by(step as usize).collect();
    if memory_bits > 0 && t.last() != Some(&(memory_bits - 1)) && memory_bits % step != 1 {
        t.push(memory_bits);
    }
    t
}

/// The clock axis's tick values: round numbers, about eight.
pub fn clock_ticks(total: u64) -> Vec<u64> {
    nice_ticks(total.max(1) as f64, 8)
        .into_iter()
        .map(|v| v.round() as u64)
        .collect()
}

fn axes(c: &mut Canvas, l: &Layout, memory_bits: u32, total: u64) {
    for bit in bit_ticks(memory_bits) {
        let y = l.y_of(bit);
        c.fill(Rect::new(l.plot.x - 6, y, 5, 1), INK);
        let label = bit.to_string();
        c.text(
            l.plot.x - 8 - i64::from(text_width(&label, 1)),
            y - 3,
            &label,
            1,
            INK,
        );
    }
    c.text(8, i64::from(TOP) - 24, "bit", 1, INK);
    let y = l.plot.bottom() + 1;
    for clock in clock_ticks(total) {
        let x = l.x_of(clock, total);
        c.fill(Rect::new(x, y, 1, 5), INK);
        let label = clock.to_string();
        let w = i64::from(text_width(&label, 1));
        let lx = (x - w / 2).clamp(0, i64::from(l.width) - w);
        c.text(lx, y + 6, &label, 1, INK);
    }
    let name = "clocks";
    let w = i64::from(text_width(name, 1));
    c.text(
        l.plot.x + i64::from(l.plot.w) / 2 - w / 2,
        y + 6 + 12,
        name,
        1,
        INK,
    );
}

fn source_strip(c: &mut Canvas, l: &Layout, timeline: &Timeline, total: u64) {
    c.text(8, l.source_strip.y + 3, "line", 1, INK);
    for (i, (clock, label)) in timeline.lines.iter().enumerate() {
        let x0 = l.x_of(*clock, total);
        let next = timeline.lines.get(i + 1).map_or(total, |n| n.0);
        let x1 = l.x_of(next, total).max(x0 + 1);
        let w = (x1 - x0) as u32;
        let r = Rect::new(x0, l.source_strip.y, w, l.source_strip.h);
        c.fill(r, STRIP[i % 2]);
        // The line's number and as much of its text as fits; nothing where even the
        // number does not.
        let room = w.saturating_sub(4);
        let number = label.split(':').next().unwrap_or(label);
        let shown = if text_width(label, 1) <= room {
            label.clone()
        } else if text_width(number, 1) <= room {
            Canvas::fit(label, room, 1)
        } else {
            continue;
        };
        c.text(x0 + 2, r.y + 3, &shown, 1, INK);
    }
}

fn key(c: &mut Canvas, l: &Layout) {
    let mut x = l.key.0;
    let y = l.key.1;
    let items: [(Rgb<u8>, &str); 4] = [
        (
            color_of(0),
            "a value's bits while live (names on the larger)",
        ),
        (FREE, "free"),
        (STORE, "spill: block stored"),
        (LOAD, "spill: block loaded"),
    ];
    for (color, label) in items {
        c.fill(Rect::new(x, y, 10, 10), color);
        x += 16 + i64::from(c.text(x + 16, y + 1, label, 1, INK)) + 16;
    }
}

/// A field's longest run of consecutive bits below `memory_bits`: its first bit, its length
/// and the instruction where its first bit to die dies.
fn longest_run(bits: &[u16], deaths: &[usize], memory_bits: u32) -> Option<(u32, u32, usize)> {
    let mut best: Option<(u32, u32, usize)> = None;
    let mut i = 0;
    while i < bits.len() {
        let mut j = i + 1;
        while j < bits.len() && bits[j] == bits[j - 1] + 1 && u32::from(bits[j]) < memory_bits {
            j += 1;
        }
        if u32::from(bits[i]) < memory_bits {
            let len = (j - i) as u32;
            let end = deaths
                .get(i..j.min(deaths.len()))
                .and_then(|d| d.iter().copied().min())
                .unwrap_or(0);
            if best.is_none_or(|b| len > b.1) {
                best = Some((u32::from(bits[i]), len, end));
            }
        }
        i = j;
    }
    best
}

fn overlaps(a: &Rect, b: &Rect) -> bool {
    a.x < b.right() && b.x < a.right() && a.y < b.bottom() && b.y < a.bottom()
}

/// Distinct, bright colors for successive values: hues spaced by the golden angle.
pub(crate) fn color_of(index: usize) -> Rgb<u8> {
    let hue = (index as f64 * 0.618_033_988_75).fract() * 6.0;
    let (s, v) = (0.6, 0.95);
    let c = v * s;
    let x = c * (1.0 - (hue % 2.0 - 1.0).abs());
    let (r, g, b) = match hue as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    let byte = |f: f64| ((f + m) * 255.0).round() as u8;
    Rgb([byte(r), byte(g), byte(b)])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `n` one-clock instructions, with `lines` as the source strip.
    fn timeline(n: u64, spills: Vec<Spill>, lines: Vec<(u64, String)>) -> Timeline {
        Timeline {
            starts: (0..=n).collect(),
            spills,
            lines,
            title: "t".into(),
        }
    }

    #[test]
    fn the_axes_are_ticked_at_round_numbers() {
        assert_eq!(
            bit_ticks(208),
            vec![0, 16, 32, 48, 64, 80, 96, 112, 128, 144, 160, 176, 192, 208]
        );
        assert_eq!(bit_ticks(40), vec![0, 8, 16, 24, 32, 40]);
        assert_eq!(
            clock_ticks(7674),
            vec![0, 1000, 2000, 3000, 4000, 5000, 6000, 7000]
        );
        assert_eq!(clock_ticks(279), vec![0, 50, 100, 150, 200, 250]);
        let l = Layout::new(208, 7674);
        assert_eq!(l.plot, Rect::new(56, 66, 1200, 624));
        assert_eq!(l.x_of(0, 7674), 56);
        assert_eq!(l.x_of(7674, 7674), 56 + 1200);
        assert_eq!(l.x_of(1000, 7674), 56 + 156);
        assert_eq!(l.y_of(16), 66 + 48);
        // A short program is stretched to the narrowest plot.
        assert_eq!(Layout::new(16, 100).plot.w, MIN_COLUMNS);
        assert_eq!(Layout::new(16, 100).x_of(50, 100), 56 + 300);
        // The tick marks are drawn where the layout says.
        let map = MemMap {
            instructions: 7674,
            memory_bits: 208,
            fields: vec![],
        };
        let img = draw(&map, &timeline(7674, vec![], vec![]));
        let ink = |x: i64, y: i64| *img.get_pixel(x as u32, y as u32) == INK;
        assert!(ink(l.x_of(1000, 7674), l.plot.bottom() + 2));
        assert!(!ink(l.x_of(1000, 7674) + 2, l.plot.bottom() + 2));
        assert!(ink(l.plot.x - 3, l.y_of(16)));
        assert!(!ink(l.plot.x - 3, l.y_of(16) + 2));
    }

    #[test]
    fn live_bits_are_coloured_and_dead_ones_are_not() {
        let map = MemMap {
            instructions: 10,
            memory_bits: 4,
            fields: vec![
                ("a".into(), vec![0, 1], 0, vec![4, 9]),
                ("b".into(), vec![2], 5, vec![9]),
            ],
        };
        let img = draw(&map, &timeline(10, vec![], vec![]));
        let l = Layout::new(4, 10);
        // 60 columns per clock: instruction `i` covers columns [60·i, 60·(i+1)).
        let at = |clock: u64, bit: u32| {
            *img.get_pixel((l.x_of(clock, 10) + 30) as u32, l.y_of(bit) as u32)
        };
        assert_eq!(at(0, 0), color_of(0));
        assert_eq!(at(4, 0), color_of(0), "bit 0 lives through instruction 4");
        assert_eq!(at(5, 0), FREE, "and dies there");
        assert_eq!(at(9, 1), color_of(0));
        assert_eq!(at(4, 2), FREE, "b is born at 5");
        assert_eq!(at(5, 2), color_of(1));
        assert_eq!(at(3, 3), FREE, "bit 3 is never used");
    }

    #[test]
    fn a_large_value_has_its_name_on_its_band_and_a_small_one_has_none() {
        let map = MemMap {
            instructions: 600,
            memory_bits: 32,
            fields: vec![
                ("big".into(), (0..8).collect(), 0, vec![599; 8]),
                ("tiny".into(), vec![20], 0, vec![599]),
            ],
        };
        let img = draw(&map, &timeline(600, vec![], vec![]));
        let l = Layout::new(32, 600);
        let inked = |bits: std::ops::Range<u32>| {
            (l.plot.x..l.plot.right()).any(|x| {
                (l.y_of(bits.start)..l.y_of(bits.end))
                    .any(|y| *img.get_pixel(x as u32, y as u32) == LABEL)
            })
        };
        assert!(inked(0..8), "`big` is written on its band");
        assert!(!inked(20..21), "one bit is too thin for a name");
    }

    #[test]
    fn spills_are_marked_on_the_strip_and_over_the_bits_they_move() {
        let map = MemMap {
            instructions: 1000,
            memory_bits: 64,
            fields: vec![],
        };
        let spills = vec![
            Spill {
                clock: 100,
                store: true,
                base: 32,
                bits: 32,
            },
            Spill {
                clock: 700,
                store: false,
                base: 32,
                bits: 32,
            },
        ];
        let img = draw(&map, &timeline(1000, spills, vec![]));
        let l = Layout::new(64, 1000);
        let at = |x: i64, y: i64| *img.get_pixel(x as u32, y as u32);
        assert_eq!(at(l.x_of(100, 1000), l.spill_strip.y), STORE);
        assert_eq!(at(l.x_of(100, 1000), l.y_of(40)), STORE);
        assert_eq!(
            at(l.x_of(100, 1000), l.y_of(10)),
            FREE,
            "bits outside the block"
        );
        assert_eq!(at(l.x_of(700, 1000), l.y_of(63)), LOAD);
    }

    #[test]
    fn a_compiled_pass_has_its_source_lines_on_the_strip() {
        let src = "surface s(varying q: float in [0, 1], varying r: float in [0, 1]) -> float {\n\
                   let a = q * r;\n\
                   let b = a * a + q;\n\
                   return b * 0.5;\n}";
        let c = ppsl_compiler::driver::compile_source("t.ppsl", src);
        let surface = c.module.as_ref().expect("compiles").surfaces[0].clone();
        let binding = ppsl_compiler::ir::binding::Binding::new(&surface, &[]).expect("defaults");
        let machine = Machine::default();
        let mp = ppsl_compiler::back::pxpl::compile_machine(
            &surface,
            &binding,
            &machine,
            &ppsl_compiler::ir::View::default(),
            ppsl_compiler::analysis::Accuracy::default(),
        )
        .expect("machine program");
        let t = Timeline::of(&mp, &machine, Some(&c.sources));
        assert_eq!(t.total(), mp.stats.clocks);
        let labels: Vec<&str> = t.lines.iter().map(|(_, s)| s.as_str()).collect();
        assert!(labels.contains(&"2: let a = q * r;"), "{labels:?}");
        assert!(
            t.lines.windows(2).all(|w| w[0].0 <= w[1].0),
            "in clock order"
        );
        let img = render(&mp, &machine, Some(&c.sources));
        let l = Layout::new(machine.memory_bits, t.total());
        assert_eq!((img.width(), img.height()), (l.width, l.height));
        let strip = l.source_strip;
        let text = (strip.x..strip.right())
            .any(|x| (strip.y..strip.bottom()).any(|y| *img.get_pixel(x as u32, y as u32) == INK));
        assert!(text, "the strip has its labels");
    }
}
