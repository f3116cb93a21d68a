//! The G-buffer layout: which inputs the geometry pass must write into pixel memory before
//! the shading pass, where (bit offsets) and in which fixed-point format. Only the inputs the
//! shader reads appear; `screen` is not among them (the QEE delivers it). The layout is the
//! placement the allocator gave the input fields: one run from bit 0, in parameter order,
//! then `depth`, then the built-in `P` when it is loaded.
//!
//! The machine derives `I` per pixel, and `P` where a 32-bit `depth` is precise enough for
//! the output ([`super::eye`]). Otherwise the geometry pass computes `P` (from `screen` and
//! `depth` by the view's inverse projection, `ir::view::View`) and stores it quantized like
//! any varying; the exact evaluator quantizes it the same way. Such entries are marked
//! [`GBufferEntry::builtin`] and the text form says so.

use std::fmt::Write as _;

use super::alloc::Allocation;
use super::lower::Lowered;
use crate::analysis::{Format, Plan};
use crate::ir::{Expr, Handle, Input, Value};

/// One G-buffer field.
#[derive(Debug, Clone, PartialEq)]
pub struct GBufferEntry {
    /// `N.x`, `kd`, `depth`, ...
    pub name: String,
    pub value: Handle<Value>,
    pub component: usize,
    pub start: u16,
    pub width: u16,
    pub format: Format,
    /// A built-in (`P`) the geometry pass must compute and store, not a parameter.
    pub builtin: bool,
    /// The backing-store block the geometry pass stores the field in, `start` being its
    /// first bit there; `None` for a field in pixel memory (spilling, [`super::spill`]).
    pub block: Option<u16>,
}

/// Every G-buffer field, and their total width.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GBufferLayout {
    pub entries: Vec<GBufferEntry>,
    pub bits: u32,
}

/// The layout of `lowered`'s inputs as `alloc` placed them.
pub fn layout(plan: &Plan, lowered: &Lowered, alloc: &Allocation) -> GBufferLayout {
    let mut entries = Vec::new();
    for i in &lowered.inputs {
        let pinned = lowered.vprog.pinned(i.field);
        let start = match pinned {
            Some((_, at)) => at,
            None => alloc.contiguous_start(i.field).unwrap_or(0),
        };
        entries.push(GBufferEntry {
            name: i.name.clone(),
            value: i.value,
            component: i.component,
            start,
            width: i.format.width() as u16,
            format: i.format,
            builtin: matches!(
                plan.surface.values[i.value].expr,
                Expr::Input(Input::Position | Input::Incident)
            ),
            block: pinned.map(|p| p.0),
        });
    }
    let bits = entries.iter().map(|e| u32::from(e.width)).sum();
    GBufferLayout { entries, bits }
}

impl GBufferLayout {
    /// The first bit above every field kept in pixel memory (0 when none is): where the
    /// frame's windows and a geometry routine's scratch may start.
    pub fn on_chip_end(&self) -> crate::arch::isa::Addr {
        self.entries
            .iter()
            .filter(|e| e.block.is_none())
            .map(|e| e.start + e.width)
            .max()
            .unwrap_or(0)
    }

    /// The text form: one line per field.
    pub fn to_text(&self, surface: &str) -> String {
        let mut out = format!("; G-buffer of `{surface}`: {} bits\n", self.bits);
        for e in &self.entries {
            let place = match e.block {
                Some(b) => format!("store block {b} bit {}", e.start),
                None => format!("m{:<4}", e.start),
            };
            let _ = writeln!(
                out,
                "{:<10} {place} {:>2} bits  {}  (value = raw · 2^-{})",
                e.name, e.width, e.format, e.format.frac_bits
            );
        }
        if self.entries.iter().any(|e| e.builtin) {
            out.push_str(
                "; P is loaded, not derived on the machine (from the QEE's 32-bit slopes and depth it would \
                 miss the output's target): the geometry pass computes it from screen and depth by the \
                 view's inverse projection and stores it here\n",
            );
        }
        out
    }

    /// The JSON form.
    pub fn to_json(&self, surface: &str) -> serde_json::Value {
        serde_json::json!({
            "surface": surface,
            "gbuffer_bits": self.bits,
            "fields": self.entries.iter().map(|e| serde_json::json!({
                "name": e.name,
                "start": e.start,
                "store_block": e.block,
                "width": e.width,
                "signed": e.format.signed,
                "int_bits": e.format.int_bits,
                "frac_bits": e.format.frac_bits,
                "builtin": e.builtin,
            })).collect::<Vec<_>>(),
        })
    }
}
