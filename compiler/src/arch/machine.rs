//! The machine description: every parameter of the modeled Pixel-Planes 5 that the compiler
//! (instruction set, costs, memory size) and the runtime (execution, timing) both need, in one
//! struct. `Machine::default()` is Pixel-Planes 5 as published (Fuchs et al. 1989; Kesteloot
//! 1995) plus the model's documented assumptions. A machine can be read from a TOML file
//! (`--machine`, every field optional, unknown fields rejected) and adjusted by CLI flags
//! (`--bits`, `--array`, `--renderers`, `--clock-mhz`); [`Machine::validate`] turns a bad value
//! into a clear error instead of a panic later.

use std::path::Path;

use serde::{Deserialize, Serialize};

/// The largest memory size a [`Machine`] may have: memory addresses are `u16` in the
/// instruction set, and the simulator appends a few scratch planes after memory.
pub const MAX_MEMORY_BITS: u32 = 60_000;
/// The largest backing store a [`Machine`] may have (block numbers are `u16`).
pub const MAX_BACKING_STORE_BITS: u32 = 1 << 20;
/// The largest side of one renderer's array that the model accepts.
pub const MAX_ARRAY_SIDE: u32 = 8192;

/// The parameters of the modeled machine. Field names are the TOML keys.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Machine {
    /// Pixel processors per row of one renderer's SIMD array. Published: 128.
    pub array_width: u32,
    /// Rows of one renderer's SIMD array. Published: 128.
    pub array_height: u32,
    /// On-chip memory bits per pixel processor, `M[0..memory_bits)`. Published: 208.
    pub memory_bits: u32,
    /// Off-chip backing-store bits per pixel processor. Published: 4,096.
    pub backing_store_bits: u32,
    /// Bits moved by one backing-store transfer. Published: 32.
    pub block_bits: u32,
    /// Clock of the SIMD arrays in MHz; one micro-instruction per clock. Published: 40 MHz.
    pub clock_mhz: f64,
    /// Renderers (SIMD arrays) in the system. Published: 16.
    pub renderers: u32,
    /// Screen width in pixels, which the renderers cover in regions of one array each.
    /// Published: 1280.
    pub screen_width: u32,
    /// Screen height in pixels. Published: 1024.
    pub screen_height: u32,
    /// ASSUMPTION (not published): controller clocks to load one expression's six
    /// coefficients into the quadratic expression evaluator before its first bit arrives.
    /// Default 6, because the paper's "2.25 µs for the three normal components of a polygon"
    /// (90 clocks at 40 MHz) is 3 × (6 + 24) for 24-bit attributes.
    pub qee_setup_clocks: u32,
    /// ASSUMPTION (not published): the most bits one QEE expression can deliver (the width of
    /// the evaluator tree's arithmetic). Default 32: enough for screen-space quadratics at
    /// 1280×1024 with useful fraction bits, and a common word width of the era.
    pub qee_word_bits: u32,
    /// ASSUMPTION (not published): the width of each of the six coefficients the controller
    /// loads into the QEE, two's complement. Default 32: the evaluator's arithmetic is
    /// modulo its word, so a coefficient reduced modulo `2^qee_word_bits` delivers the same
    /// bits, and the geometry pass loads every plane that way. `Program::validate` checks it.
    pub qee_coeff_bits: u32,
    /// ASSUMPTION (not published): clocks one 32-bit backing-store block transfer takes.
    /// Default 64 (2 clocks per bit): Kesteloot describes the store only as "significantly
    /// slower" than local memory.
    pub block_transfer_clocks: u32,
    /// ASSUMPTION (not published): whether a backing-store transfer runs in the background
    /// while the ALU computes (the hardware's transfers were asynchronous). Default `false`,
    /// the conservative model: each transfer stalls the array for its clocks. When `true`,
    /// issuing a transfer costs one clock and the transfer channel stays busy for
    /// `block_transfer_clocks`; a later transfer (or the end of the program) waits for it.
    pub overlap_transfers: bool,
    // The frame model's parameters (docs/frames.md): the stages around the renderers.
    /// Graphics processors (the MIMD transform and setup engines). Published: 16 (a fully
    /// configured system, the deferred-shading paper).
    pub graphics_processors: u32,
    /// ASSUMPTION (not published per triangle): microseconds one graphics processor takes to
    /// transform, clip and set up one triangle (the renderer's instruction stream included).
    /// Default 8: sixteen processors then sustain 2 M triangles/s, Pixel-Planes 5's quoted
    /// system rate (Fuchs et al. 1989). A frame's graphics-processor time is
    /// `triangles × this / graphics_processors`; it caps frames/s only where it is longer than
    /// the renderers' time (the stages overlap from frame to frame).
    pub gp_us_per_triangle: f64,
    /// ASSUMPTION (not published): clocks a renderer spends per bit plane of output codes
    /// read out of pixel memory after a shading pass. Default 2, the backing-store port's
    /// rate (64 clocks per 32-bit block): on Pixel-Planes 5 results leave the array through
    /// that port. Counted in each renderer's transfer time.
    pub readout_clocks_per_bit: u32,
    /// ASSUMPTION: the ring network's bandwidth from the renderers to the frame buffer in MB/s.
    /// Default 640: eight 32-bit rings at 20 MHz as described for Pixel-Planes 5 (Fuchs et al.
    /// 1989). A frame's 3 bytes a pixel over it caps frames/s only where longer than the
    /// renderers' time.
    pub ring_mbytes_per_s: f64,
}

impl Default for Machine {
    fn default() -> Self {
        Machine::pixel_planes_5()
    }
}

/// A machine description that cannot be used: a file that does not parse, a value out of
/// range, or a bad command-line override.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MachineError {
    /// The machine file could not be read.
    #[error("cannot read machine file {path}: {message}")]
    Io { path: String, message: String },
    /// The machine file is not valid TOML for a machine (unknown key, wrong type, ...).
    #[error("bad machine file{}: {message}", path.as_deref().map(|p| format!(" {p}")).unwrap_or_default())]
    Toml {
        path: Option<String>,
        message: String,
    },
    /// A parameter has a value the model cannot use.
    #[error("bad machine parameter `{field}`: {message}")]
    Invalid {
        field: &'static str,
        message: String,
    },
    /// A command-line override could not be parsed.
    #[error("bad machine flag `{flag}`: {message}")]
    Flag { flag: &'static str, message: String },
}

/// Machine parameters given on the command line; each `Some` replaces the file's value.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MachineOverrides {
    /// `--bits N`: memory bits per pixel processor.
    pub bits: Option<u32>,
    /// `--array WxH`, as written (parsed by [`Machine::apply_overrides`]).
    pub array: Option<String>,
    /// `--renderers N`.
    pub renderers: Option<u32>,
    /// `--clock-mhz F`.
    pub clock_mhz: Option<f64>,
}

impl Machine {
    /// Pixel-Planes 5 as published, with the model's default assumptions.
    pub fn pixel_planes_5() -> Self {
        Machine {
            array_width: 128,
            array_height: 128,
            memory_bits: 208,
            backing_store_bits: 4096,
            block_bits: 32,
            clock_mhz: 40.0,
            renderers: 16,
            screen_width: 1280,
            screen_height: 1024,
            qee_setup_clocks: 6,
            qee_word_bits: 32,
            qee_coeff_bits: 32,
            block_transfer_clocks: 64,
            overlap_transfers: false,
            graphics_processors: 16,
            gp_us_per_triangle: 8.0,
            readout_clocks_per_bit: 2,
            ring_mbytes_per_s: 640.0,
        }
    }

    /// Parses a machine from TOML text (every key optional; unknown keys are errors) and
    /// validates it.
    pub fn from_toml_str(text: &str) -> Result<Self, MachineError> {
        let machine: Machine = toml::from_str(text).map_err(|e| MachineError::Toml {
            path: None,
            message: e.to_string().trim_end().to_string(),
        })?;
        machine.validate()?;
        Ok(machine)
    }

    /// Reads and validates a machine file.
    pub fn load(path: &Path) -> Result<Self, MachineError> {
        let text = std::fs::read_to_string(path).map_err(|e| MachineError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Machine::from_toml_str(&text).map_err(|e| match e {
            MachineError::Toml { message, .. } => MachineError::Toml {
                path: Some(path.display().to_string()),
                message,
            },
            other => other,
        })
    }

    /// The machine as TOML (every field), e.g. to start a machine file from.
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// Applies command-line overrides and validates the result.
    pub fn apply_overrides(mut self, o: &MachineOverrides) -> Result<Self, MachineError> {
        if let Some(bits) = o.bits {
            self.memory_bits = bits;
        }
        if let Some(array) = &o.array {
            let (w, h) = parse_array(array)?;
            self.array_width = w;
            self.array_height = h;
        }
        if let Some(r) = o.renderers {
            self.renderers = r;
        }
        if let Some(f) = o.clock_mhz {
            self.clock_mhz = f;
        }
        self.validate()?;
        Ok(self)
    }

    /// Checks every parameter; the error names the parameter and the allowed range.
    pub fn validate(&self) -> Result<(), MachineError> {
        fn bad(field: &'static str, message: String) -> Result<(), MachineError> {
            Err(MachineError::Invalid { field, message })
        }
        for (field, v) in [
            ("array_width", self.array_width),
            ("array_height", self.array_height),
        ] {
            if v == 0 || v > MAX_ARRAY_SIDE {
                return bad(field, format!("{v} is not in 1..={MAX_ARRAY_SIDE}"));
            }
        }
        if self.memory_bits == 0 || self.memory_bits > MAX_MEMORY_BITS {
            return bad(
                "memory_bits",
                format!("{} is not in 1..={MAX_MEMORY_BITS}", self.memory_bits),
            );
        }
        // A block larger than memory is allowed (a tiny machine): no transfer can then be
        // used, which program validation reports.
        if self.block_bits == 0 || self.block_bits > 1 << 16 {
            return bad(
                "block_bits",
                format!("{} is not in 1..=65536", self.block_bits),
            );
        }
        if self.backing_store_bits > MAX_BACKING_STORE_BITS {
            return bad(
                "backing_store_bits",
                format!(
                    "{} is above the limit {MAX_BACKING_STORE_BITS}",
                    self.backing_store_bits
                ),
            );
        }
        if !self.backing_store_bits.is_multiple_of(self.block_bits) {
            return bad(
                "backing_store_bits",
                format!(
                    "{} is not a multiple of block_bits ({})",
                    self.backing_store_bits, self.block_bits
                ),
            );
        }
        if !(self.clock_mhz.is_finite() && self.clock_mhz > 0.0) {
            return bad(
                "clock_mhz",
                format!("{} is not a positive number", self.clock_mhz),
            );
        }
        if self.renderers == 0 || self.renderers > 1 << 16 {
            return bad(
                "renderers",
                format!("{} is not in 1..=65536", self.renderers),
            );
        }
        for (field, v) in [
            ("screen_width", self.screen_width),
            ("screen_height", self.screen_height),
        ] {
            if v == 0 || v > 1 << 16 {
                return bad(field, format!("{v} is not in 1..=65536"));
            }
        }
        if self.qee_word_bits == 0 || self.qee_word_bits > 64 {
            return bad(
                "qee_word_bits",
                format!("{} is not in 1..=64", self.qee_word_bits),
            );
        }
        if self.qee_coeff_bits == 0 || self.qee_coeff_bits > 64 {
            return bad(
                "qee_coeff_bits",
                format!("{} is not in 1..=64", self.qee_coeff_bits),
            );
        }
        if self.qee_setup_clocks > 1 << 20 {
            return bad(
                "qee_setup_clocks",
                format!("{} is unreasonably large", self.qee_setup_clocks),
            );
        }
        if self.graphics_processors == 0 || self.graphics_processors > 1 << 16 {
            return bad(
                "graphics_processors",
                format!("{} is not in 1..=65536", self.graphics_processors),
            );
        }
        if !(self.gp_us_per_triangle.is_finite() && self.gp_us_per_triangle >= 0.0) {
            return bad(
                "gp_us_per_triangle",
                format!("{} is not a non-negative number", self.gp_us_per_triangle),
            );
        }
        if self.readout_clocks_per_bit > 1 << 20 {
            return bad(
                "readout_clocks_per_bit",
                format!("{} is unreasonably large", self.readout_clocks_per_bit),
            );
        }
        if !(self.ring_mbytes_per_s.is_finite() && self.ring_mbytes_per_s > 0.0) {
            return bad(
                "ring_mbytes_per_s",
                format!("{} is not a positive number", self.ring_mbytes_per_s),
            );
        }
        if self.block_transfer_clocks > 1 << 20 {
            return bad(
                "block_transfer_clocks",
                format!("{} is unreasonably large", self.block_transfer_clocks),
            );
        }
        Ok(())
    }

    /// Pixels (processors) in one renderer's array.
    pub fn pixels(&self) -> usize {
        self.array_width as usize * self.array_height as usize
    }

    /// Blocks in the backing store.
    pub fn store_blocks(&self) -> u32 {
        self.backing_store_bits / self.block_bits
    }

    /// Regions of one array each that tile the screen (partial regions at the edges count).
    pub fn regions(&self) -> u32 {
        self.screen_width.div_ceil(self.array_width)
            * self.screen_height.div_ceil(self.array_height)
    }

    /// Regions each renderer processes, the busiest one's share (80 / 16 = 5 by default).
    pub fn regions_per_renderer(&self) -> u32 {
        self.regions().div_ceil(self.renderers)
    }

    /// Converts clocks to microseconds at the model clock.
    pub fn clocks_to_us(&self, clocks: u64) -> f64 {
        clocks as f64 / self.clock_mhz
    }
}

/// Parses an array size `WxH` (e.g. `128x128`; `X` and `×` are accepted too).
pub fn parse_array(text: &str) -> Result<(u32, u32), MachineError> {
    let bad = |message: String| MachineError::Flag {
        flag: "--array",
        message,
    };
    let t = text.trim();
    let (w, h) = t
        .split_once(['x', 'X', '×'])
        .ok_or_else(|| bad(format!("`{t}` is not of the form WxH, e.g. 128x128")))?;
    let num = |s: &str| {
        s.trim()
            .parse::<u32>()
            .map_err(|_| bad(format!("`{}` in `{t}` is not a whole number", s.trim())))
    };
    Ok((num(w)?, num(h)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_pixel_planes_5_and_valid() {
        let m = Machine::default();
        m.validate().unwrap();
        assert_eq!(m.regions(), 80);
        assert_eq!(m.regions_per_renderer(), 5);
        assert_eq!(m.store_blocks(), 128);
        assert_eq!(m.clocks_to_us(18_480), 462.0);
    }

    #[test]
    fn toml_round_trip_and_partial_files() {
        let m = Machine::default();
        assert_eq!(Machine::from_toml_str(&m.to_toml_string()).unwrap(), m);
        let m2 = Machine::from_toml_str("memory_bits = 256\narray_width = 64\n").unwrap();
        assert_eq!(m2.memory_bits, 256);
        assert_eq!(m2.array_width, 64);
        assert_eq!(m2.array_height, 128);
    }

    #[test]
    fn bad_files_are_errors() {
        let e = Machine::from_toml_str("memroy_bits = 3").unwrap_err();
        assert!(e.to_string().contains("memroy_bits"), "{e}");
        assert!(Machine::from_toml_str("memory_bits = \"x\"").is_err());
        assert!(Machine::from_toml_str("memory_bits = -1").is_err());
        assert!(Machine::from_toml_str("= =").is_err());
        let e = Machine::from_toml_str("memory_bits = 0").unwrap_err();
        assert!(e.to_string().contains("memory_bits"), "{e}");
        assert!(Machine::from_toml_str("backing_store_bits = 100").is_err());
        assert!(Machine::from_toml_str("clock_mhz = 0.0").is_err());
        assert!(Machine::from_toml_str("clock_mhz = nan").is_err());
        assert!(Machine::from_toml_str("qee_word_bits = 65").is_err());
        assert!(Machine::from_toml_str("qee_coeff_bits = 0").is_err());
        assert_eq!(
            Machine::from_toml_str("qee_coeff_bits = 40")
                .unwrap()
                .qee_coeff_bits,
            40
        );
    }

    #[test]
    fn overrides() {
        let o = MachineOverrides {
            bits: Some(256),
            array: Some("100x36".into()),
            renderers: Some(4),
            clock_mhz: Some(50.0),
        };
        let m = Machine::default().apply_overrides(&o).unwrap();
        assert_eq!(
            (m.memory_bits, m.array_width, m.array_height, m.renderers),
            (256, 100, 36, 4)
        );
        for bad in ["100", "ax3", "3x", "0x5", "-1x3"] {
            let o = MachineOverrides {
                array: Some(bad.into()),
                ..Default::default()
            };
            assert!(Machine::default().apply_overrides(&o).is_err(), "{bad}");
        }
        let o = MachineOverrides {
            bits: Some(0),
            ..Default::default()
        };
        assert!(Machine::default().apply_overrides(&o).is_err());
    }
}
