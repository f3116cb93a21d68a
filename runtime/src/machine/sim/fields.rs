//! The simulator's state as values: fields of pixel memory and of the backing store read
//! and written per pixel (gathered from and scattered to the bit planes), and the enable
//! and carry flags.

use super::{K, SimError, Simulator};
use crate::machine::qee::transpose64;

impl Simulator {
    fn locate(&self, pixel: usize) -> (usize, usize, u32) {
        let w = pixel / 64;
        (w / K, w % K, (pixel % 64) as u32)
    }

    fn check_field(&self, start: u32, width: u32, limit: u32, what: &str) -> Result<(), SimError> {
        if width == 0 || width > 64 || start + width > limit {
            return Err(SimError::Inspect(format!(
                "field m{start}, {width} bits is not a 1..=64-bit range inside the {what} (0..{limit})"
            )));
        }
        Ok(())
    }

    /// Reads bits `start..start + width` of every pixel as integers (two's complement when
    /// `signed`), in row-major pixel order.
    pub fn read_field(&self, start: u32, width: u32, signed: bool) -> Result<Vec<i64>, SimError> {
        self.check_field(start, width, self.machine.memory_bits, "memory")?;
        let bits: Vec<u32> = (start..start + width).collect();
        let mut values = self.read_bits(&bits)?;
        Ok(values.drain(..).map(|v| extend(v, width, signed)).collect())
    }

    /// Gathers up to 64 arbitrary memory bits of every pixel: bit `j` of pixel `p`'s value is
    /// memory bit `bits[j]` (row-major pixel order). One 64×64 bit transpose per 64 pixels,
    /// so reading a pass's outputs costs a fraction of a bit-by-bit walk.
    pub fn read_bits(&self, bits: &[u32]) -> Result<Vec<u64>, SimError> {
        if bits.len() > 64 {
            return Err(SimError::Inspect(format!(
                "{} bits asked for at once; at most 64",
                bits.len()
            )));
        }
        for &b in bits {
            self.check_field(b, 1, self.machine.memory_bits, "memory")?;
        }
        let cw = self.layout.chunk_words();
        let offsets: Vec<usize> = bits.iter().map(|&b| b as usize * K).collect();
        Ok(gather(
            self.machine.pixels(),
            |w, j| {
                let (c, k) = (w / K, w % K);
                self.planes[c * cw + offsets[j] + k]
            },
            bits.len(),
        ))
    }

    /// Writes the low `width` bits of each value to bits `start..` of every pixel.
    pub fn write_field(&mut self, start: u32, width: u32, values: &[i64]) -> Result<(), SimError> {
        self.write_fields(&[(start, width, values)])
    }

    /// Writes several fields at once, `(start, width, value per pixel)` each, in order (a
    /// later field wins where two overlap): the G-buffer load of a shading pass. Per 64
    /// pixels and per 64 memory bits that any field touches, the fields' bits are packed
    /// into one row per pixel and turned into bit-plane words by one 64×64 bit transpose.
    pub fn write_fields(&mut self, fields: &[(u32, u32, &[i64])]) -> Result<(), SimError> {
        for &(start, width, values) in fields {
            self.check_field(start, width, self.machine.memory_bits, "memory")?;
            self.check_len(values.len())?;
        }
        // Per group of 64 memory bits: the fields touching it, each with its shift into the
        // group's rows and the mask of the row bits it covers.
        struct Part<'v> {
            values: &'v [i64],
            width_mask: u64,
            shift: i32,
            cover: u64,
        }
        let groups = self.machine.memory_bits.div_ceil(64);
        let mut plan: Vec<(u32, u64, Vec<Part>)> = Vec::new();
        for g in 0..groups {
            let base = g * 64;
            let mut cover = 0u64;
            let mut parts = Vec::new();
            for &(start, width, values) in fields {
                let (lo, hi) = (start.max(base), (start + width).min(base + 64));
                if lo >= hi {
                    continue;
                }
                let part_cover = field_mask(hi - lo) << (lo - base);
                cover |= part_cover;
                parts.push(Part {
                    values,
                    width_mask: field_mask(width),
                    shift: start as i32 - base as i32,
                    cover: part_cover,
                });
            }
            if cover != 0 {
                plan.push((base, cover, parts));
            }
        }
        let cw = self.layout.chunk_words();
        let pixels = self.machine.pixels();
        let planes = &mut self.planes;
        {
            for w in 0..pixels.div_ceil(64) {
                let first = w * 64;
                let n = (pixels - first).min(64);
                let lanes = field_mask(n as u32);
                let (c, k) = (w / K, w % K);
                for (base, cover, parts) in &plan {
                    let mut rows = [0u64; 64];
                    for part in parts {
                        let vals = &part.values[first..first + n];
                        for (row, &v) in rows.iter_mut().zip(vals) {
                            let v = v as u64 & part.width_mask;
                            let v = if part.shift >= 0 {
                                v << part.shift
                            } else {
                                v >> -part.shift
                            };
                            *row = (*row & !part.cover) | (v & part.cover);
                        }
                    }
                    transpose64(&mut rows);
                    let mut left = *cover;
                    while left != 0 {
                        let bit = left.trailing_zeros();
                        left &= left - 1;
                        let plane = &mut planes[c * cw + (base + bit) as usize * K + k];
                        *plane = (*plane & !lanes) | (rows[bit as usize] & lanes);
                    }
                }
            }
        }
        Ok(())
    }

    /// Reads bits of every pixel's backing store (zero until a transfer writes them).
    pub fn read_store_field(
        &self,
        start: u32,
        width: u32,
        signed: bool,
    ) -> Result<Vec<i64>, SimError> {
        self.check_field(
            start,
            width,
            self.machine.backing_store_bits,
            "backing store",
        )?;
        let sw = self.machine.backing_store_bits as usize * K;
        let values = gather(
            self.machine.pixels(),
            |w, j| {
                let (c, k) = (w / K, w % K);
                self.store
                    .get(c * sw + (start as usize + j) * K + k)
                    .copied()
                    .unwrap_or(0)
            },
            width as usize,
        );
        Ok(values
            .into_iter()
            .map(|v| extend(v, width, signed))
            .collect())
    }

    fn check_len(&self, n: usize) -> Result<(), SimError> {
        if n != self.machine.pixels() {
            return Err(SimError::Inspect(format!(
                "{n} values given for {} pixels",
                self.machine.pixels()
            )));
        }
        Ok(())
    }

    fn read_flags(&self, words: &[u64]) -> Vec<bool> {
        (0..self.machine.pixels())
            .map(|p| {
                let (c, k, i) = self.locate(p);
                words[c * K + k] >> i & 1 == 1
            })
            .collect()
    }

    fn write_flags(&self, words: &mut [u64], flags: &[bool]) {
        for (p, &f) in flags.iter().enumerate() {
            let w = p / 64;
            let i = p % 64;
            words[w] = (words[w] & !(1 << i)) | ((f as u64) << i);
        }
    }

    /// The enable register of every pixel.
    pub fn read_enable(&self) -> Vec<bool> {
        self.read_flags(&self.enable)
    }

    /// Sets the enable register of every pixel.
    pub fn write_enable(&mut self, flags: &[bool]) -> Result<(), SimError> {
        self.check_len(flags.len())?;
        let mut words = std::mem::take(&mut self.enable);
        self.write_flags(&mut words, flags);
        self.enable = words;
        Ok(())
    }

    /// The carry bit of every pixel.
    pub fn read_carry(&self) -> Vec<bool> {
        self.read_flags(&self.carry)
    }

    /// Sets the carry bit of every pixel.
    pub fn write_carry(&mut self, flags: &[bool]) -> Result<(), SimError> {
        self.check_len(flags.len())?;
        let mut words = std::mem::take(&mut self.carry);
        self.write_flags(&mut words, flags);
        self.carry = words;
        Ok(())
    }
}

/// The low `width` bits set (`width` ≤ 64).
fn field_mask(width: u32) -> u64 {
    if width >= 64 { !0 } else { (1u64 << width) - 1 }
}

/// Sign-extends the low `width` bits of `v` when `signed`.
fn extend(v: u64, width: u32, signed: bool) -> i64 {
    if signed && width < 64 && v >> (width - 1) & 1 == 1 {
        (v | !0u64 << width) as i64
    } else {
        v as i64
    }
}

/// Per pixel, the integer whose bit `j` (`j < n`, `n` ≤ 64) is that pixel's lane of
/// `word(w, j)`, the bit-plane word `w` (pixels `64w..`) of the `j`-th bit asked for.
fn gather(pixels: usize, word: impl Fn(usize, usize) -> u64, n: usize) -> Vec<u64> {
    let mut out = Vec::with_capacity(pixels);
    for w in 0..pixels.div_ceil(64) {
        let mut rows = [0u64; 64];
        for (j, row) in rows.iter_mut().enumerate().take(n) {
            *row = word(w, j);
        }
        transpose64(&mut rows);
        out.extend_from_slice(&rows[..(pixels - w * 64).min(64)]);
    }
    out
}
