//! The chunk kernels: a decoded program run over one chunk of words, with the chunk's carry
//! and enable words in locals, in the copy of the word kernels (baseline, AVX2, AVX-512)
//! the processor runs best.

use ppsl_compiler::arch::isa::QeeLoad;

use super::K;
use super::decode::{Kernel, Layout, Step, WriteDest};
use crate::machine::qee;

/// The copies of the simulator's kernels. The binary is built for the baseline x86-64
/// (SSE2: it must run anywhere, no `target-cpu`), so the same code is compiled again with
/// AVX2 and with AVX-512 enabled, and the widest copy the processor has is picked at run
/// time. Measured on the Phong pass (`ppsl bench sim`, single thread): AVX-512 about 2.7×
/// the baseline (its 32 registers hold a chunk's carry words across a run), AVX2 about
/// 1.4× (its 16 registers spill them).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Vector {
    /// SSE2 (every x86-64), or whatever the target has elsewhere.
    Baseline,
    /// x86-64 with AVX2.
    Avx2,
    /// x86-64 with AVX-512F.
    Avx512,
}

impl Vector {
    /// The widest copy this processor runs.
    pub fn best() -> Vector {
        [Vector::Avx512, Vector::Avx2]
            .into_iter()
            .find(|v| v.available())
            .unwrap_or(Vector::Baseline)
    }

    /// Whether this processor runs this copy.
    pub fn available(self) -> bool {
        #[cfg(target_arch = "x86_64")]
        return match self {
            Vector::Baseline => true,
            Vector::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            Vector::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
        };
        #[cfg(not(target_arch = "x86_64"))]
        return self == Vector::Baseline;
    }
}

/// What a chunk's run needs besides its own words.
pub(super) struct ChunkContext<'a> {
    pub(super) layout: Layout,
    pub(super) block_bits: usize,
    pub(super) width: usize,
    pub(super) pixels: usize,
    pub(super) origin: (i64, i64),
    pub(super) qee: &'a [QeeLoad],
    pub(super) row_tables: &'a [Option<Box<[u64; 64]>>],
}

const TO_MEM: u8 = 0;
const TO_ENABLE: u8 = 1;
const TO_NONE: u8 = 2;

/// Operands of a run of ALU instructions: word offsets of instruction 0 and strides.
#[derive(Clone, Copy)]
struct Operands {
    a: usize,
    b: usize,
    d: usize,
    n: usize,
    sa: isize,
    sb: isize,
    sd: isize,
}

impl Operands {
    /// Whether every plane the run touches (`d` too when `dst`) lies inside `len` words.
    fn inside(&self, len: usize, dst: bool) -> bool {
        let last = (self.n - 1) as isize;
        let fits = |o: usize, s: isize| {
            let end = o as isize + last * s;
            end >= 0 && o.max(end as usize) + K <= len
        };
        self.n > 0
            && fits(self.a, self.sa)
            && fits(self.b, self.sb)
            && (!dst || fits(self.d, self.sd))
    }
}

/// A run of ALU instructions over one chunk: per instruction, one fused loop over the
/// chunk's words. `MASKED`: gate writes by `e`; `CARRY`: write the carry; `DST`: where `r`
/// goes (`TO_MEM` at the run's `d` planes). `op(a, b, c) -> (r, g)` is the kernel, inlined
/// into the loop. The carry words live in a local across the run.
#[inline(always)]
fn alu<const MASKED: bool, const CARRY: bool, const DST: u8>(
    planes: &mut [u64],
    c: &mut [u64; K],
    e: &mut [u64; K],
    o: Operands,
    op: impl Fn(u64, u64, u64) -> (u64, u64),
) {
    // Decoding put every offset inside the chunk; checking once lets the loops below
    // index without surprises.
    if !o.inside(planes.len(), DST == TO_MEM) {
        return;
    }
    let mut cw = *c;
    let m = *e;
    for i in 0..o.n as isize {
        let at = |base: usize, s: isize| (base as isize + i * s) as usize;
        let (a, b, d) = (at(o.a, o.sa), at(o.b, o.sb), at(o.d, o.sd));
        let av: [u64; K] = planes[a..a + K].try_into().unwrap_or([0; K]);
        let bv: [u64; K] = planes[b..b + K].try_into().unwrap_or([0; K]);
        let mut r = [0u64; K];
        for k in 0..K {
            let (rk, g) = op(av[k], bv[k], cw[k]);
            r[k] = rk;
            if CARRY {
                cw[k] = if MASKED {
                    cw[k] ^ ((cw[k] ^ g) & m[k])
                } else {
                    g
                };
            }
        }
        match DST {
            TO_MEM => {
                let out = &mut planes[d..d + K];
                for k in 0..K {
                    out[k] = if MASKED {
                        out[k] ^ ((out[k] ^ r[k]) & m[k])
                    } else {
                        r[k]
                    };
                }
            }
            TO_ENABLE => {
                for k in 0..K {
                    e[k] = if MASKED { e[k] & r[k] } else { r[k] };
                }
            }
            _ => {}
        }
    }
    if CARRY {
        *c = cw;
    }
}

/// A 3-input truth table on words: the OR of the minterms whose table bit is set.
#[inline(always)]
fn table(t: u8, a: u64, b: u64, c: u64) -> u64 {
    // Branch-free: split on A, then B, then C, selecting between the table's bits as
    // all-ones or all-zeros words (a mux tree over the 8 entries).
    let bit = |i: u8| 0u64.wrapping_sub((t >> i & 1) as u64);
    let mux = |s: u64, one: u64, zero: u64| zero ^ ((zero ^ one) & s);
    let c0 = |i: u8| mux(c, bit(i + 1), bit(i));
    let b0 = |i: u8| mux(b, c0(i + 2), c0(i));
    mux(a, b0(4), b0(0))
}

impl ChunkContext<'_> {
    /// Runs `steps` over one chunk in the `vector` copy of the kernels ([`Vector`]).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn run_chunk(
        &self,
        vector: Vector,
        chunk: usize,
        steps: &[Step],
        planes: &mut [u64],
        store: &mut [u64],
        c: &mut [u64; K],
        e: &mut [u64; K],
    ) {
        #[cfg(target_arch = "x86_64")]
        match vector {
            // SAFETY: `vector` names only a copy the processor runs (`set_vector`,
            // `Vector::best`), the one requirement of calling a function compiled with it.
            Vector::Avx512 => {
                return unsafe { self.run_chunk_avx512(chunk, steps, planes, store, c, e) };
            }
            // SAFETY: as above.
            Vector::Avx2 => {
                return unsafe { self.run_chunk_avx2(chunk, steps, planes, store, c, e) };
            }
            Vector::Baseline => {}
        }
        let _ = vector;
        self.run_chunk_body(chunk, steps, planes, store, c, e);
    }

    // The wide copies: the body is `inline(always)`, so each is compiled with its feature.
    // (A closure handed to such a function is not inlined into it: measured, it ran at the
    // baseline's speed.)
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    fn run_chunk_avx512(
        &self,
        chunk: usize,
        steps: &[Step],
        planes: &mut [u64],
        store: &mut [u64],
        c: &mut [u64; K],
        e: &mut [u64; K],
    ) {
        self.run_chunk_body(chunk, steps, planes, store, c, e);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn run_chunk_avx2(
        &self,
        chunk: usize,
        steps: &[Step],
        planes: &mut [u64],
        store: &mut [u64],
        c: &mut [u64; K],
        e: &mut [u64; K],
    ) {
        self.run_chunk_body(chunk, steps, planes, store, c, e);
    }

    #[inline(always)]
    fn run_chunk_body(
        &self,
        chunk: usize,
        steps: &[Step],
        planes: &mut [u64],
        store: &mut [u64],
        c: &mut [u64; K],
        e: &mut [u64; K],
    ) {
        let mut e_full = e.iter().all(|&w| w == !0);
        let mut e_empty = e.iter().all(|&w| w == 0);
        let qee_lo = self.layout.plane(self.layout.qee_plane(0));
        let qee_hi = qee_lo + 64 * K as u32;
        let mut pending: Option<u32> = None;
        for step in steps {
            match *step {
                Step::Alu {
                    kernel,
                    masked,
                    a,
                    b,
                    d,
                    n,
                    sa,
                    sb,
                    sd,
                } => {
                    let (dst, od) = match d {
                        WriteDest::Mem(d) => (TO_MEM, d),
                        WriteDest::Enable => (TO_ENABLE, 0),
                        WriteDest::None => (TO_NONE, 0),
                    };
                    let o = Operands {
                        a: a as usize,
                        b: b as usize,
                        d: od as usize,
                        n: n as usize,
                        sa: sa as isize,
                        sb: sb as isize,
                        sd: sd as isize,
                    };
                    if masked && e_empty {
                        continue;
                    }
                    // A fused step reads `b + i·sb` for i < n: it may start in memory and
                    // stride into the QEE's planes, so test the span it covers (loading
                    // early is only slower, never different).
                    let last = b as i64 + (n as i64 - 1) * sb as i64;
                    let (lo, hi) = ((b as i64).min(last), (b as i64).max(last));
                    if let Some(q) = pending
                        && lo < qee_hi as i64
                        && hi >= qee_lo as i64
                    {
                        self.load_qee(chunk, q, planes);
                        pending = None;
                    }
                    if masked && !e_full {
                        exec::<true>(kernel, planes, c, e, o, dst);
                    } else {
                        exec::<false>(kernel, planes, c, e, o, dst);
                    }
                    if d == WriteDest::Enable {
                        e_full = e.iter().all(|&w| w == !0);
                        e_empty = e.iter().all(|&w| w == 0);
                    }
                }
                Step::Qee(q) => pending = Some(q),
                Step::Store { base, block } => {
                    for bit in 0..self.block_bits {
                        let from = self.layout.plane(base + bit as u32) as usize;
                        let to = (block as usize * self.block_bits + bit) * K;
                        store[to..to + K].copy_from_slice(&planes[from..from + K]);
                    }
                }
                Step::Load { base, block } => {
                    for bit in 0..self.block_bits {
                        let to = self.layout.plane(base + bit as u32) as usize;
                        let from = (block as usize * self.block_bits + bit) * K;
                        planes[to..to + K].copy_from_slice(&store[from..from + K]);
                    }
                }
            }
        }
    }

    fn load_qee(&self, chunk: usize, q: u32, planes: &mut [u64]) {
        let Some(load) = self.qee.get(q as usize) else {
            return; // validation rules this out
        };
        let table = self.row_tables.get(q as usize).and_then(|t| t.as_deref());
        let first_plane = self.layout.plane(self.layout.qee_plane(0)) as usize;
        let mut bits = [0u64; 64];
        for k in 0..K {
            let first = (chunk * K + k) * 64;
            let col = first % self.width;
            match table {
                // The word lies in one row: base value plus the row table.
                Some(table) if col + 64 <= self.width && first + 64 <= self.pixels => {
                    let x = self.origin.0 + col as i64;
                    let y = self.origin.1 + (first / self.width) as i64;
                    qee::row_word_planes(load, table, x, y, &mut bits);
                }
                _ => qee::word_planes(load, self.origin, self.width, self.pixels, first, &mut bits),
            }
            for (bit, &w) in bits.iter().enumerate().take(load.bits as usize) {
                planes[first_plane + bit * K + k] = w;
            }
        }
    }
}

#[inline(always)]
fn exec<const MASKED: bool>(
    kernel: Kernel,
    p: &mut [u64],
    c: &mut [u64; K],
    e: &mut [u64; K],
    o: Operands,
    dst: u8,
) {
    match dst {
        TO_MEM => exec_to::<MASKED, TO_MEM>(kernel, p, c, e, o),
        TO_ENABLE => exec_to::<MASKED, TO_ENABLE>(kernel, p, c, e, o),
        _ => exec_to::<MASKED, TO_NONE>(kernel, p, c, e, o),
    }
}

#[inline(always)]
fn exec_to<const MASKED: bool, const DST: u8>(
    kernel: Kernel,
    p: &mut [u64],
    c: &mut [u64; K],
    e: &mut [u64; K],
    o: Operands,
) {
    match kernel {
        Kernel::Add => alu::<MASKED, true, DST>(p, c, e, o, |a, b, c| {
            let h = a ^ b;
            (h ^ c, (a & b) | (c & h))
        }),
        Kernel::Sub => alu::<MASKED, true, DST>(p, c, e, o, |a, b, c| {
            let h = a ^ !b;
            (h ^ c, (a & !b) | (c & h))
        }),
        Kernel::And => alu::<MASKED, false, DST>(p, c, e, o, |a, b, _| (a & b, 0)),
        Kernel::Or => alu::<MASKED, false, DST>(p, c, e, o, |a, b, _| (a | b, 0)),
        Kernel::Xor => alu::<MASKED, false, DST>(p, c, e, o, |a, b, _| (a ^ b, 0)),
        Kernel::Andn => alu::<MASKED, false, DST>(p, c, e, o, |a, b, _| (a & !b, 0)),
        Kernel::MovA => alu::<MASKED, false, DST>(p, c, e, o, |a, _, _| (a, 0)),
        Kernel::MovB => alu::<MASKED, false, DST>(p, c, e, o, |_, b, _| (b, 0)),
        Kernel::NotA => alu::<MASKED, false, DST>(p, c, e, o, |a, _, _| (!a, 0)),
        Kernel::Sel => alu::<MASKED, false, DST>(p, c, e, o, |a, b, c| (b ^ ((a ^ b) & c), 0)),
        Kernel::SetCarry(v) => {
            let v = if v { !0 } else { 0 };
            alu::<MASKED, true, TO_NONE>(p, c, e, o, |_, _, _| (0, v))
        }
        Kernel::CarryA => alu::<MASKED, true, TO_NONE>(p, c, e, o, |a, _, _| (0, a)),
        Kernel::CarryB => alu::<MASKED, true, TO_NONE>(p, c, e, o, |_, b, _| (0, b)),
        Kernel::HalfAdd => alu::<MASKED, true, DST>(p, c, e, o, |a, _, c| (a ^ c, a & c)),
        Kernel::HalfSub => alu::<MASKED, true, DST>(p, c, e, o, |a, _, c| (!(a ^ c), a | c)),
        Kernel::NotACarryA => alu::<MASKED, true, DST>(p, c, e, o, |a, _, _| (!a, a)),
        Kernel::AndNotC => alu::<MASKED, false, DST>(p, c, e, o, |a, _, c| (a & !c, 0)),
        Kernel::MovC => alu::<MASKED, false, DST>(p, c, e, o, |_, _, c| (c, 0)),
        Kernel::Generic { f, g, carry: true } => {
            alu::<MASKED, true, DST>(p, c, e, o, |a, b, c| (table(f, a, b, c), table(g, a, b, c)))
        }
        Kernel::Generic {
            f, carry: false, ..
        } => alu::<MASKED, false, DST>(p, c, e, o, |a, b, c| (table(f, a, b, c), 0)),
    }
}
