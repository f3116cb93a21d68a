//! Multiplication: `mul` (field × field), `square`, and `mul_const` (field × constant by
//! canonical signed digits).
//!
//! **Field × field** is shift-and-add over the multiplier's bits (the narrower operand). Row
//! 0 is `a AND b0`; every later row `i` narrows the enable register to `E0 & b_i` (one
//! unmasked instruction) and adds `a·2^i` into the accumulator in place, masked, over
//! positions `i..`; the last row of a signed multiplier subtracts. The accumulator grows by
//! its exact range: after row `i` it holds the partial product in about `n + i + 1` bits.
//! New high bits must be valid in every PE, including those the row skipped, so the row's
//! positions above the accumulator's old width (its tail) run in every PE: they read no
//! memory (the carry holds the extension bit, which in skipped PEs is still the old
//! extension — the row-start instruction keeps the carry for a signed accumulator and sets
//! it to the operation's neutral carry for an unsigned one). When the tail lands in the
//! destination, it runs under the saved outer mask instead (one extra instruction) so that
//! disabled PEs keep their bits.
//!
//! Only product bits below `shift + dst.width` are computed (higher ones cannot reach the
//! destination); all lower ones are, since their carries reach the result. Bits at or above
//! `shift` accumulate directly in the destination when it overlaps no operand and that is
//! cheaper; otherwise in scratch, copied at the end.

use super::arith::{ADD, SUB};
use super::bits::{Bit, Bits, ONE, ZERO};
use super::stream::{Carry, KEEP, MapSpec, Stream, Tail, conflicts, table};
use super::{Emitter, Loc, dst_map, width_for};
use crate::target::isa::{Addr, Alu, Dst, SrcB, tt};

/// One row of a masked shift-and-add: where bit `mask` is 1, add (or subtract) `addend`,
/// whose value lies in `lo..=hi` and whose lowest nonzero position is at least `pos`.
pub(crate) struct Row {
    pub mask: Addr,
    pub addend: Bits,
    pub lo: i128,
    pub hi: i128,
    pub sub: bool,
    pub pos: usize,
}

impl Row {
    /// The row's contribution range, including 0 (the row may be masked off).
    fn contribution(&self) -> (i128, i128) {
        let (lo, hi) = if self.sub {
            (-self.hi, -self.lo)
        } else {
            (self.lo, self.hi)
        };
        (lo.min(0), hi.max(0))
    }

    /// The accumulator width this row needs before it runs: every memory bit it reads lies
    /// below the accumulator's top, so its tail positions read only constants.
    fn required_width(&self) -> usize {
        self.addend.extent() + usize::from(matches!(self.addend.high(), Bit::Mem(_)))
    }
}

/// Where accumulator position `p` lives; positions from `dst_from` on are destination bits.
struct Store {
    addr: Vec<Addr>,
    dst_from: usize,
}

impl Store {
    fn bits(&self, width: usize, signed: bool) -> Bits {
        let low = self.addr[..width].iter().map(|&a| Bit::Mem(a)).collect();
        let high = if signed && width > 0 {
            Bit::Mem(self.addr[width - 1])
        } else {
            ZERO
        };
        Bits::new(low, high)
    }

    fn out(&self, width: usize) -> Vec<Option<Addr>> {
        self.addr[..width].iter().map(|&a| Some(a)).collect()
    }
}

/// The rows below `h` and the accumulator's stored width after each (its exact range's
/// width, widened so the next row's memory reads lie below the top, capped at `h`), and
/// whether the accumulator ends signed.
pub(crate) fn row_widths(rows: &[Row], h: usize) -> (Vec<&Row>, Vec<usize>, bool) {
    let live: Vec<&Row> = rows.iter().filter(|r| r.pos < h).collect();
    let mut widths = Vec::with_capacity(live.len());
    let (mut lo, mut hi) = (0i128, 0i128);
    let mut ws = 0;
    for (i, row) in live.iter().enumerate() {
        let (clo, chi) = row.contribution();
        lo += clo;
        hi += chi;
        let need = live.get(i + 1).map_or(0, |r| r.required_width());
        ws = width_for(lo, hi).max(need).max(ws).min(h);
        widths.push(ws);
    }
    (live, widths, lo < 0)
}

/// Plans the rows; returns the instructions, the accumulator and how many tail switches
/// (extra instructions of the direct mode) it used.
fn plan_rows(rows: &[Row], store: &Store, saved: Option<Addr>) -> (Vec<Alu>, Bits, usize) {
    let h = store.addr.len();
    let (live, widths, _) = row_widths(rows, h);
    let mut alus = Vec::new();
    let mut switches = 0;
    let r0 = live[0];
    let mut signed = r0.contribution().0 < 0;
    let mut ws = widths[0];
    let mask = Bits::splat(Bit::Mem(r0.mask));
    let (f, g, carry) = if r0.sub {
        // mask ? −addend : 0
        (
            table(|x, y, c| y & (!x ^ c)),
            table(|x, _, c| !x & c),
            Carry::Known(true),
        )
    } else {
        (tt::AND, KEEP, Carry::Unknown)
    };
    let out = store.out(ws);
    let plan = Stream {
        f,
        g,
        x: &r0.addend,
        y: &mask,
        carry,
        unmasked: false,
    }
    .map(&MapSpec {
        out: &out,
        start: 0,
        ext_to_carry: true,
        tail: None,
    });
    alus.extend(plan.alus);
    let mut acc = store.bits(ws, signed);
    let mut lo = r0.contribution().0;
    for (i, row) in live.iter().enumerate().skip(1) {
        let s = saved.expect("masked rows need the saved enable mask");
        let neutral = if row.sub { tt::ONE } else { tt::ZERO };
        let g = if signed { KEEP } else { neutral };
        alus.push(Alu::new(tt::AND, g, Dst::Enable, s, SrcB::Mem(row.mask)).unmasked());
        lo += row.contribution().0;
        let ws_new = widths[i];
        let in_dst = (ws..ws_new).any(|p| p >= store.dst_from);
        let tail = Tail {
            from: ws,
            switch: in_dst
                .then(|| Alu::new(tt::A, KEEP, Dst::Enable, s, SrcB::Const(false)).unmasked()),
            unmasked: !in_dst,
        };
        let (f, g) = if row.sub { SUB } else { ADD };
        let out = store.out(ws_new);
        let plan = Stream {
            f,
            g,
            x: &acc,
            y: &row.addend,
            carry: Carry::Known(row.sub),
            unmasked: false,
        }
        .map(&MapSpec {
            out: &out,
            start: row.pos,
            ext_to_carry: true,
            tail: Some(tail),
        });
        switches += usize::from(plan.switched && in_dst);
        alus.extend(plan.alus);
        ws = ws_new;
        signed = lo < 0;
        acc = store.bits(ws, signed);
    }
    (alus, acc, switches)
}

/// The plain copy `dst = src` as instructions (masked), without staging.
fn plan_copy(dst: Loc, src: &Bits) -> Vec<Alu> {
    let zero = Bits::zero();
    let out = dst_map(dst, 0);
    Stream {
        f: tt::A,
        g: KEEP,
        x: src,
        y: &zero,
        carry: Carry::Unknown,
        unmasked: false,
    }
    .map(&MapSpec::plain(&out))
    .alus
}

/// Canonical signed digits (non-adjacent form) of `k`: `(position, ±1)`, lowest first.
pub fn csd_digits(k: i128) -> Vec<(u32, i8)> {
    let mut out = Vec::new();
    let mut v = k;
    let mut pos = 0;
    while v != 0 {
        if v & 1 != 0 {
            let d: i8 = if v & 3 == 1 { 1 } else { -1 };
            v -= i128::from(d);
            out.push((pos, d));
        }
        v >>= 1;
        pos += 1;
    }
    out
}

/// The rows of `a × b` with `b` (the narrower) as multiplier.
pub(crate) fn mul_rows(a: Loc, b: Loc) -> Vec<Row> {
    let (alo, ahi) = a.range();
    (0..b.width)
        .map(|i| Row {
            mask: b.bit(i),
            addend: Bits::of_loc(a).shifted(i64::from(i)),
            lo: alo << i,
            hi: ahi << i,
            sub: b.signed && i + 1 == b.width,
            pos: usize::from(i),
        })
        .collect()
}

/// The rows of `u²` for an unsigned `u`: row `i` adds `2^2i + Σ_{j>i} u_j 2^(i+j+1)`.
pub(crate) fn square_rows(u: Loc) -> Vec<Row> {
    let n = usize::from(u.width);
    (0..n)
        .map(|i| {
            let mut low = vec![ZERO; 2 * i];
            low.push(ONE);
            low.push(ZERO);
            low.extend((i + 1..n).map(|j| Bit::Mem(u.start + j as Addr)));
            let hi = (1i128 << (2 * i)) + (i + 1..n).map(|j| 1i128 << (i + j + 1)).sum::<i128>();
            Row {
                mask: u.start + i as Addr,
                addend: Bits::new(low, ZERO),
                lo: 0,
                hi,
                sub: false,
                pos: 2 * i,
            }
        })
        .collect()
}

impl Emitter<'_> {
    /// `dst = floor(a·b / 2^shift)` exactly (any signedness of `a` and `b`), modulo
    /// 2^dst.width. Clocks: about `(m − 1)(n + 2) + n + 3` for the full product of an n-bit
    /// by an m-bit operand (m the narrower), less for truncated ones; exactly
    /// [`super::cost::mul`].
    pub fn mul(&mut self, dst: Loc, a: Loc, b: Loc, shift: u32) -> u64 {
        let m = self.begin(|| format!("mul {a} × {b} >> {shift} → {dst}"));
        assert!(
            a.width <= 64 && b.width <= 64 && shift <= 128,
            "mul operands too wide"
        );
        if dst.width > 0 {
            if a.width == 0 || b.width == 0 {
                self.copy_bits(dst, &Bits::zero());
            } else {
                let (a, b) = if b.width <= a.width { (a, b) } else { (b, a) };
                let rows = mul_rows(a, b);
                self.accumulate(dst, &rows, shift as usize, &[a, b]);
            }
        }
        self.end(m)
    }

    /// `dst = floor(a² / 2^shift)` exactly, modulo 2^dst.width. Each cross product is
    /// counted once (doubled by position), so the rows shrink: about `n²/2 + 3n` clocks, plus
    /// `n` for `|a|` when `a` is signed. Clocks: exactly [`super::cost::square`].
    pub fn square(&mut self, dst: Loc, a: Loc, shift: u32) -> u64 {
        let m = self.begin(|| format!("square {a} >> {shift} → {dst}"));
        assert!(a.width <= 64 && shift <= 128, "square operand too wide");
        if dst.width > 0 {
            if a.width == 0 {
                self.copy_bits(dst, &Bits::zero());
            } else {
                let mag = if a.signed {
                    let t = self.take(a.width, false);
                    self.abs_bits(t, &Bits::of_loc(a), a);
                    Some(t)
                } else {
                    None
                };
                let u = mag.unwrap_or(a);
                let rows = square_rows(u);
                self.accumulate(dst, &rows, shift as usize, &[a, u]);
                if let Some(t) = mag {
                    self.give(t);
                }
            }
        }
        self.end(m)
    }

    /// The masked shift-and-add of `rows` into `dst` (product bits `shift..`).
    fn accumulate(&mut self, dst: Loc, rows: &[Row], shift: usize, sources: &[Loc]) {
        let w = usize::from(dst.width);
        let h = shift + w;
        let live = rows.iter().filter(|r| r.pos < h).count();
        if live == 0 {
            self.copy_bits(dst, &Bits::zero());
            return;
        }
        let saved = (live > 1).then(|| self.save_enable());
        if !sources.iter().any(|s| s.overlaps(&dst)) {
            let low = (shift > 0).then(|| self.take(shift as u16, false));
            let store = Store {
                addr: (0..h)
                    .map(|p| match low {
                        Some(l) if p < shift => l.start + p as Addr,
                        _ => dst.start + (p - shift) as Addr,
                    })
                    .collect(),
                dst_from: shift,
            };
            let (alus, acc, switches) = plan_rows(rows, &store, saved);
            let fin = plan_copy(dst, &acc.shifted(-(shift as i64)));
            if switches + fin.len() <= w && !conflicts(&fin) {
                self.push_all(&alus);
                if let Some(s) = saved {
                    self.restore_enable(s);
                }
                self.push_all(&fin);
                if let Some(l) = low {
                    self.give(l);
                }
                if let Some(s) = saved {
                    self.give(Loc::unsigned(s, 1));
                }
                return;
            }
            if let Some(l) = low {
                self.give(l);
            }
        }
        let acc_loc = self.take(h as u16, false);
        let store = Store {
            addr: (0..h).map(|p| acc_loc.start + p as Addr).collect(),
            dst_from: usize::MAX,
        };
        let (alus, acc, _) = plan_rows(rows, &store, saved);
        self.push_all(&alus);
        if let Some(s) = saved {
            self.restore_enable(s);
        }
        self.copy_bits(dst, &acc.shifted(-(shift as i64)));
        self.give(acc_loc);
        if let Some(s) = saved {
            self.give(Loc::unsigned(s, 1));
        }
    }

    /// `dst = floor(a·k / 2^shift)` exactly for an integer constant `k`, modulo
    /// 2^dst.width. `k` is recoded in canonical signed digits ([`csd_digits`]): one add or
    /// subtract pass per nonzero digit below `shift + dst.width` after the first, each over
    /// the accumulator from the digit's position up (about `n` clocks), plus copies of the
    /// result bits not already in place. Clocks: exactly [`super::cost::mul_const`].
    pub fn mul_const(&mut self, dst: Loc, a: Loc, k: i128, shift: u32) -> u64 {
        let m = self.begin(|| format!("mul {a} × #{k} >> {shift} → {dst}"));
        assert!(a.width <= 64 && shift <= 128, "mul_const operand too wide");
        assert!(
            usize::from(a.width) + width_for(k.min(0), k.max(0)) <= 124,
            "a·k must fit 124 bits"
        );
        self.mul_const_raw(dst, a, k, shift as usize);
        self.end(m)
    }

    fn mul_const_raw(&mut self, dst: Loc, a: Loc, k: i128, shift: usize) {
        let w = usize::from(dst.width);
        if w == 0 {
            return;
        }
        let h = shift + w;
        let digits: Vec<(usize, i8)> = csd_digits(k)
            .into_iter()
            .map(|(p, d)| (p as usize, d))
            .filter(|&(p, _)| p < h)
            .collect();
        if digits.is_empty() || a.width == 0 {
            self.copy_bits(dst, &Bits::zero());
            return;
        }
        let direct = !a.overlaps(&dst);
        let (scratch, store): (Option<Loc>, Vec<Addr>) = if direct {
            let low = (shift > 0).then(|| self.take(shift as u16, false));
            let addr = (0..h)
                .map(|p| match low {
                    Some(l) if p < shift => l.start + p as Addr,
                    _ => dst.start + (p - shift) as Addr,
                })
                .collect();
            (low, addr)
        } else {
            let l = self.take(h as u16, false);
            (Some(l), (0..h).map(|p| l.start + p as Addr).collect())
        };
        let (alo, ahi) = a.range();
        let range = |c: i128| {
            let (p, q) = (alo * c, ahi * c);
            (p.min(q), p.max(q))
        };
        let abits = Bits::of_loc(a);
        // a signed accumulator must reach above the next pass's memory reads
        let need = |i: usize| {
            digits.get(i).map_or(0, |&(j, _)| {
                j + usize::from(a.width) + usize::from(!a.signed)
            })
        };
        // One pass: acc' = x ± a·2^j into positions j.. of the store.
        // The accumulator is kept at least as wide as the next pass's memory reads reach,
        // so that pass's positions above the accumulator read only the carry.
        let pass = |e: &mut Emitter, x: &Bits, j: usize, sub: bool, c: i128, next: usize| -> Bits {
            let (lo, hi) = range(c);
            let ws = width_for(lo, hi)
                .max(j + 1)
                .max(if lo < 0 { next } else { 0 })
                .min(h);
            let out: Vec<Option<Addr>> = store[..ws].iter().map(|&s| Some(s)).collect();
            let y = abits.shifted(j as i64);
            let (f, g) = if sub { SUB } else { ADD };
            let plan = Stream {
                f,
                g,
                x,
                y: &y,
                carry: Carry::Known(sub),
                unmasked: false,
            }
            .map(&MapSpec {
                out: &out,
                start: j,
                ext_to_carry: false,
                tail: None,
            });
            debug_assert!(!conflicts(&plan.alus));
            e.push_all(&plan.alus);
            let low = (0..ws)
                .map(|p| if p < j { x.at(p) } else { Bit::Mem(store[p]) })
                .collect();
            let high = if lo < 0 {
                Bit::Mem(store[ws - 1])
            } else {
                ZERO
            };
            Bits::new(low, high)
        };
        let (j0, d0) = digits[0];
        let mut c = i128::from(d0) << j0;
        let (mut acc, rest) = match (d0, digits.get(1)) {
            (1, _) => (abits.shifted(j0 as i64), &digits[1..]),
            (_, Some(&(j1, 1))) => {
                // a·2^j1 − a·2^j0 in one pass.
                c += 1i128 << j1;
                (
                    pass(self, &abits.shifted(j1 as i64), j0, true, c, need(2)),
                    &digits[2..],
                )
            }
            _ => {
                let acc = pass(self, &Bits::zero(), j0, true, c, need(1));
                (acc, &digits[1..])
            }
        };
        let first = digits.len() - rest.len();
        for (i, &(j, d)) in rest.iter().enumerate() {
            c += i128::from(d) << j;
            acc = pass(self, &acc, j, d < 0, c, need(first + i + 1));
        }
        self.copy_bits(dst, &acc.shifted(-(shift as i64)));
        if let Some(l) = scratch {
            self.give(l);
        }
    }
}
