//! The G-buffer layout: which inputs the geometry pass must write into pixel memory before
//! the shading pass, where (bit offsets) and in which fixed-point format. Only the inputs the
//! shader reads appear; `screen` is not among them (the QEE delivers it). The layout is the
//! placement the allocator gave the input fields: one run from bit 0, in parameter order,
//! then `depth`. `P` and `I` are never G-buffer fields: the machine derives them from
//! `screen` and `depth` ([`super::eye`]), so a shader reading them loads `depth` instead.

use std::fmt::Write as _;

use super::alloc::Allocation;
use super::lower::Lowered;
use crate::analysis::Format;
use crate::ir::{Handle, Value};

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
}

/// Every G-buffer field, and their total width.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GBufferLayout {
    pub entries: Vec<GBufferEntry>,
    pub bits: u32,
}

/// The layout of `lowered`'s inputs as `alloc` placed them.
pub fn layout(lowered: &Lowered, alloc: &Allocation) -> GBufferLayout {
    let mut entries = Vec::new();
    for i in &lowered.inputs {
        let start = alloc.contiguous_start(i.field).unwrap_or(0);
        entries.push(GBufferEntry {
            name: i.name.clone(),
            value: i.value,
            component: i.component,
            start,
            width: i.format.width() as u16,
            format: i.format,
        });
    }
    let bits = entries.iter().map(|e| u32::from(e.width)).sum();
    GBufferLayout { entries, bits }
}

impl GBufferLayout {
    /// The text form: one line per field.
    pub fn to_text(&self, surface: &str) -> String {
        let mut out = format!("; G-buffer of `{surface}`: {} bits\n", self.bits);
        for e in &self.entries {
            let _ = writeln!(
                out,
                "{:<10} m{:<4} {:>2} bits  {}  (value = raw · 2^-{})",
                e.name, e.start, e.width, e.format, e.format.frac_bits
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
                "width": e.width,
                "signed": e.format.signed,
                "int_bits": e.format.int_bits,
                "frac_bits": e.format.frac_bits,
            })).collect::<Vec<_>>(),
        })
    }
}
