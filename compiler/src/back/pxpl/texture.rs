//! `sample(tex, uv)` on the machine (LANGUAGE.md "Image textures"): a broadcast lookup that
//! computes exactly the integers of [`crate::analysis::sample`].
//!
//! A SIMD array cannot index memory by a per-pixel address; the only lookup it has is a
//! broadcast: the program is made per binding, so every texel of the bound MIP chain is a
//! constant the controller sends, and each pixel keeps the ones it needs. The bilinear
//! corners of a pixel in a level of `W × H` texels are `x ∈ {i, i + 1 mod W}` and `y ∈ {j,
//! j + 1 mod H}`; the two `x` corners have different parities, so texel `(a, b)` always goes
//! to slot `(a & 1, b & 1)` — the controller knows the slot, and the pixel only decides
//! whether it needs the texel: it keeps the half-coordinates of its even and odd corner
//! (`E = even/2`, `O = odd/2`, per axis), and texel `a` is needed iff `a` even ? `E == a/2`
//! : `O == (a − 1)/2`. Per level, for a block of [`COLUMN_BLOCK`] columns: each column's
//! flag (the `x` half-coordinate compared with `a >> 1`, unmasked, the entry mask folded into
//! its last clock: `log2 W − 1` clocks), then per row `b` its flag (the `y` half-coordinate
//! against `b >> 1`, `log2 H − 1` clocks) and per texel of the block one enable write (the
//! AND of the two flags) and the texel's channels written into their slots under it (`tw`
//! clocks per channel, `tw` the bits of the largest quantized texel) —
//! [`broadcast_clocks`]. [`GROUP`] channels share the flags.
//!
//! After a level's broadcast every pixel blends its four slots bilinearly (the weight of
//! the odd slot is `fx` or `1 − fx` by the parity of `i`, both from bit slices of `u`) and
//! adds the result, weighted by `1 − t` at its fine level `L`, `t` at `L + 1` and 0
//! elsewhere, into one sum per channel. The level of detail comes once, before the levels:
//! `m = max(fw.x·W₀, fw.y·H₀)` (a compare and select), the flags `m ≥ 2^l` as a running OR
//! of `m`'s bits from the top, the fine level's flags, the mantissa bits below the leading
//! one (one masked copy per level) and `t = log2(1 + f)` by a degree-4 polynomial (three
//! products). Everything but the broadcast is a few thousand clocks; the broadcast is
//! `Σ_l W_l·H_l·(compare + 3·tw)`, independent of the pixel count.

use super::serial::{Bit, Serial, Src, Term};
use super::vprog::Role;
use crate::analysis::sample::SampleTable;
use crate::target::isa::Addr;

/// Columns whose flags are computed together ([`lower`]): each row's flag is computed once
/// per block, each column's once per level.
pub const COLUMN_BLOCK: usize = 8;

/// Clocks of the texel loops of one broadcast over a chain whose levels are `(log2 W_l,
/// log2 H_l)`, with `tw`-bit channels: per column its flag (`log2 W − 1` when `W > 2`), per
/// block of [`COLUMN_BLOCK`] columns and row the row's flag (`log2 H − 1` when `H > 2`), per
/// texel one enable write and three channels.
pub fn broadcast_clocks(levels: &[(u32, u32)], tw: u32) -> u64 {
    let groups = 3u64.div_ceil(GROUP as u64);
    levels
        .iter()
        .map(|&(sx, sy)| {
            let (w, h) = (1u64 << sx, 1u64 << sy);
            let col = if sx >= 2 { u64::from(sx - 1) } else { 0 };
            let row = if sy >= 2 { u64::from(sy - 1) } else { 0 };
            let blocks = w.div_ceil(COLUMN_BLOCK as u64);
            groups * (w * col + blocks * h * row + w * h) + w * h * 3 * u64::from(tw)
        })
        .sum()
}

/// The texels of a whole MIP chain whose finest level is `width × height`.
pub fn mip_texels(width: u64, height: u64) -> u64 {
    let (mut w, mut h, mut n) = (width.max(1), height.max(1), 0);
    loop {
        n += w * h;
        if w == 1 && h == 1 {
            return n;
        }
        w = (w / 2).max(1);
        h = (h / 2).max(1);
    }
}

/// Channels broadcast together: one compare per texel serves every channel of the group,
/// at the price of the group's slots being live at once.
pub const GROUP: usize = 3;

/// What [`lower`] needs of one `sample`.
pub struct Lookup<'a> {
    pub table: &'a SampleTable,
    pub uv: [Src; 2],
    pub fu: u8,
    /// The footprint's components and fraction bits (`None`: the finest level).
    pub footprint: Option<([Src; 2], u8)>,
    /// The destination: fraction bits, width, signedness.
    pub fd: u8,
    pub width: u16,
    pub signed: bool,
    /// The channels to compute.
    pub comps: Vec<usize>,
}

/// One axis of one level on the machine: the even and odd corner's half-coordinates and the
/// odd slot's weight ([`crate::analysis::sample::axis_coords`]).
#[derive(Clone, Copy)]
struct Axis {
    even: Src,
    odd: Src,
    w1: Src,
}

/// Bits of an unsigned field holding `0..=max`.
fn bits_of(max: i128) -> u16 {
    (128 - max.max(1).leading_zeros()) as u16
}

/// `u mod 1`: the low `fu` bits of `u` (a view).
fn wrapped(u: Src, fu: u8) -> Src {
    match u {
        Src::Const(c) => Src::Const(c.rem_euclid(1i128 << fu)),
        Src::Field {
            start,
            width,
            shift,
            ..
        } => {
            let keep = i64::from(fu) - i64::from(shift);
            if keep <= 0 {
                Src::Const(0)
            } else {
                Src::Field {
                    start,
                    width: width.min(keep as u16),
                    signed: false,
                    shift,
                }
            }
        }
    }
}

fn axis(s: &mut Serial, u: Src, fu: u8, sz: u32, k: u8, name: &str) -> Option<Axis> {
    if sz == 0 {
        return None;
    }
    let (fu32, k32) = (u32::from(fu), u32::from(k));
    let g = fu32.max(sz + 1);
    let x = s.field(
        format!("sample {name} texel coordinate"),
        g as u16,
        false,
        Role::Value,
    );
    let u1 = wrapped(u, fu).shifted((g - fu32) as i32);
    s.add(x, g as u16, u1, Src::Const(1i128 << (g - 1 - sz)), true, 0);
    let ib = x + (g - sz) as u16;
    let p = Bit::Mem(ib);
    let (even, odd) = if sz >= 2 {
        let hw = (sz - 1) as u16;
        let o = s.field(format!("sample {name} odd corner"), hw, false, Role::Value);
        s.copy(o, hw, Src::field(ib + 1, hw, false));
        let e = s.field(format!("sample {name} even corner"), hw, false, Role::Value);
        s.add(
            e,
            hw,
            Src::field(o, hw, false),
            Src::field(ib, 1, false),
            false,
            0,
        );
        (Src::field(e, hw, false), Src::field(o, hw, false))
    } else {
        (Src::Const(0), Src::Const(0))
    };
    let fb = g - sz;
    let wx = if fb >= k32 {
        Src::field(x + (fb - k32) as u16, k as u16, false)
    } else {
        Src::field(x, fb as u16, false).shifted((k32 - fb) as i32)
    };
    let w = s.field(
        format!("sample {name} weight"),
        k as u16 + 1,
        false,
        Role::Value,
    );
    s.cond_negate(w, k as u16 + 1, wx, p);
    let top = w + k as u16;
    s.op(Bit::Mem(top), p, Some(top), |a, b, c| (a ^ b, c));
    Some(Axis {
        even,
        odd,
        w1: Src::field(w, k as u16 + 1, false),
    })
}

/// Leaves `C = (bits 0..w−1 of x == those of k)` in every PE (unmasked), and returns the
/// top bit for the caller to fold into its last instruction.
fn match_low(s: &mut Serial, x: Src, k: i128, w: u32) -> (Bit, bool) {
    s.set_carry(true);
    for j in 0..w - 1 {
        let kb = (k >> j) & 1 == 1;
        s.op_unmasked(x.bit(i64::from(j)), Bit::K(kb), None, move |a, _, c| {
            (false, c & (a == kb))
        });
    }
    (x.bit(i64::from(w - 1)), (k >> (w - 1)) & 1 == 1)
}

/// Lowers one lookup ([`crate::analysis::sample`]): one operand per channel in `comps`.
pub fn lower(s: &mut Serial, q: &Lookup) -> Vec<Src> {
    let t = q.table;
    let n = t.levels();
    let (kt, k) = (t.kt, t.k);
    let one_t = 1i128 << kt;
    let aw = bits_of(t.max_blend());
    let vis = s.entry_mask();
    // The level of detail: flags, the fine level, t and the weights' parts.
    let lod = q.footprint.map(|(fw, ff)| {
        let (w0, h0) = t.size_log(0);
        let (a, b) = (fw[0].shifted(w0 as i32), fw[1].shifted(h0 as i32));
        let mw = a.signed_bits().max(b.signed_bits()).max(1) as u16;
        let m = s.field("sample footprint in texels", mw, false, Role::Value);
        s.less_into_carry(a, b);
        s.select_by_carry(m, mw, b, a);
        let m = Src::field(m, mw, false);
        // g_l = (m ≥ 2^l): an OR of m's bits from the top down.
        let top = i64::from(mw) - 1;
        let ff = i64::from(ff);
        let gf: Vec<Option<Addr>> = (0..n)
            .map(|l| {
                (ff + l as i64 <= top)
                    .then(|| s.field(format!("sample m ≥ 2^{l}"), 1, false, Role::Value))
            })
            .collect();
        s.set_carry(false);
        for pos in (ff.max(0)..=top).rev() {
            let l = pos - ff;
            let dst = (0..n as i64).contains(&l).then(|| gf[l as usize]).flatten();
            s.op(m.bit(pos), Bit::K(false), dst, |a, _, c| (a | c, a | c));
        }
        let g = |l: usize| -> Src {
            match gf.get(l).copied().flatten() {
                Some(a) => Src::field(a, 1, false),
                None => Src::Const(0),
            }
        };
        // F_l: l is the fine level; H_l: and the mantissa is read there.
        let mut fine = Vec::new();
        for l in 0..n {
            let x = if l == 0 { Src::Const(1) } else { g(l) };
            let f = s.field(format!("sample fine level {l}"), 1, false, Role::Value);
            s.bitwise(f, 1, x, g(l + 1), |a, b| a & !b);
            fine.push(Src::field(f, 1, false));
        }
        let fm = s.field("sample mantissa", kt as u16, false, Role::Value);
        s.copy(fm, kt as u16, Src::Const(0));
        for l in 0..n.saturating_sub(1) {
            let h = if l == 0 {
                let h = s.field("sample m ≥ 1, fine level 0", 1, false, Role::Value);
                s.bitwise(h, 1, g(0), fine[0], |a, b| a & b);
                Src::field(h, 1, false)
            } else {
                fine[l]
            };
            s.enable_from(Bit::Mem(vis), h.bit(0), |a, b, _| a & b);
            s.copy(
                fm,
                kt as u16,
                m.shifted(i32::from(kt) - (ff as i32 + l as i32)),
            );
            s.restore_entry();
        }
        let f = Src::field(fm, kt as u16, false);
        let [a1, a2, a3, a4] = t.coeffs;
        let hw = t.hc as u16 + 3;
        let drop = i32::from(kt);
        let h2 = s.accumulate_to(
            "sample λ Horner",
            &[
                Term::lin(Src::Const(a3), i64::from(kt)),
                Term::prod(f, Src::Const(a4), 0),
            ],
            drop,
            hw,
            true,
        );
        let h1 = s.accumulate_to(
            "sample λ Horner",
            &[
                Term::lin(Src::Const(a2), i64::from(kt)),
                Term::prod(f, h2, 0),
            ],
            drop,
            hw,
            true,
        );
        let h0 = s.accumulate_to(
            "sample λ Horner",
            &[
                Term::lin(Src::Const(a1), i64::from(kt)),
                Term::prod(f, h1, 0),
            ],
            drop,
            hw,
            true,
        );
        let raw = s.accumulate_to(
            "sample t",
            &[Term::prod(f, h0, 0)],
            i32::from(t.hc),
            kt as u16 + 2,
            true,
        );
        let tt = s.field("sample t", kt as u16 + 1, false, Role::Value);
        s.less_into_carry(Src::Const(one_t), raw);
        s.select_by_carry(tt, kt as u16 + 1, Src::Const(one_t), raw);
        let tt = Src::field(tt, kt as u16 + 1, false);
        let u1 = s.field("sample 1 − t", kt as u16 + 1, false, Role::Value);
        s.add(u1, kt as u16 + 1, Src::Const(one_t), tt, true, 0);
        (fine, tt, Src::field(u1, kt as u16 + 1, false))
    });
    let levels = if lod.is_some() { n } else { 1 };
    let mut sums: Vec<Option<Src>> = vec![None; 3];
    let mut out = vec![Src::Const(0); 3];
    for l in 0..levels {
        let (sx, sy) = t.size_log(l);
        let cx = axis(s, q.uv[0], q.fu, sx, k, "u");
        let cy = axis(s, q.uv[1], q.fu, sy, k, "v");
        let weight = lod.as_ref().map(|(fine, tt, u1)| {
            let w = kt as u16 + 1;
            let coarse = if l == 0 {
                Src::Const(0)
            } else {
                let c = s.field(
                    format!("sample level {l} coarse weight"),
                    w,
                    false,
                    Role::Value,
                );
                s.load_carry(fine[l - 1].bit(0));
                s.select_by_carry(c, w, *tt, Src::Const(0));
                Src::field(c, w, false)
            };
            let c = s.field(format!("sample level {l} weight"), w, false, Role::Value);
            s.load_carry(fine[l].bit(0));
            s.select_by_carry(c, w, *u1, coarse);
            Src::field(c, w, false)
        });
        let lv = &t.texture.levels()[l];
        let (tw, tf) = (bits_of(t.max_raw[l]), t.e[l]);
        let (nx, ny) = (if sx > 0 { 2 } else { 1 }, if sy > 0 { 2 } else { 1 });
        for group in q.comps.chunks(GROUP) {
            // slots[py][px][i] for channel group[i].
            let slots: Vec<Vec<Vec<Addr>>> = (0..ny)
                .map(|py| {
                    (0..nx)
                        .map(|px| {
                            group
                                .iter()
                                .map(|ch| {
                                    s.field(
                                        format!(
                                            "sample level {l} slot {px}{py}.{}",
                                            ["r", "g", "b"][*ch]
                                        ),
                                        tw,
                                        false,
                                        Role::Value,
                                    )
                                })
                                .collect()
                        })
                        .collect()
                })
                .collect();
            let row =
                (sy >= 2).then(|| s.field(format!("sample level {l} row"), 1, false, Role::Value));
            // Column flags `entry ∧ (X == a >> 1)` for a block of columns at a time: a
            // texel's enable is then one AND of its column's flag and its row's.
            let block = COLUMN_BLOCK.min(lv.width);
            let flags: Vec<Addr> = if sx >= 2 {
                (0..block)
                    .map(|_| s.field(format!("sample level {l} column"), 1, false, Role::Value))
                    .collect()
            } else {
                Vec::new()
            };
            for a0 in (0..lv.width).step_by(block) {
                let cols: Vec<Bit> = (a0..a0 + block)
                    .map(|a| match cx {
                        Some(ax) if sx >= 2 => {
                            let x = if a & 1 == 0 { ax.even } else { ax.odd };
                            let f = flags[a - a0];
                            let (xt, kb) = match_low(s, x, (a >> 1) as i128, sx - 1);
                            s.op_unmasked(Bit::Mem(vis), xt, Some(f), move |v, x, c| {
                                (v & c & (x == kb), c)
                            });
                            Bit::Mem(f)
                        }
                        _ => Bit::Mem(vis),
                    })
                    .collect();
                for b in 0..lv.height {
                    let py = b & 1 & (ny - 1);
                    let r = match (row, cy) {
                        (Some(rf), Some(ay)) => {
                            let y = if py == 0 { ay.even } else { ay.odd };
                            let (yt, kb) = match_low(s, y, (b >> 1) as i128, sy - 1);
                            s.op_unmasked(yt, Bit::K(false), Some(rf), move |y, _, c| {
                                (c & (y == kb), c)
                            });
                            Some(Bit::Mem(rf))
                        }
                        _ => None,
                    };
                    for a in a0..a0 + block {
                        let px = a & 1 & (nx - 1);
                        let col = cols[a - a0];
                        match r {
                            Some(r) => s.enable_from(col, r, |c, r, _| c & r),
                            None => s.enable_from(col, Bit::K(false), |c, _, _| c),
                        }
                        for (i, &ch) in group.iter().enumerate() {
                            let v = t.texel(l, a, b, ch);
                            let dst = slots[py][px][i];
                            for j in 0..tw {
                                let kb = (v >> j) & 1 == 1;
                                s.op(Bit::K(kb), Bit::K(false), Some(dst + j), |a, _, c| (a, c));
                            }
                        }
                    }
                }
            }
            s.restore_entry();
            for (i, &ch) in group.iter().enumerate() {
                let slot = |py: usize, px: usize| Src::field(slots[py][px][i], tw, false);
                let lerp =
                    |s: &mut Serial, a: Src, b: Src, w: Src, wa: u16, from: u8, what: &str| {
                        let d = s.field(
                            format!("sample {what} difference"),
                            wa + 1,
                            true,
                            Role::Value,
                        );
                        s.add(d, wa + 1, b, a, true, 0);
                        s.accumulate_to(
                            &format!("sample {what} blend"),
                            &[
                                Term::lin(a, i64::from(k)),
                                Term::prod(w, Src::field(d, wa + 1, true), 0),
                            ],
                            i32::from(from) + i32::from(k) - i32::from(t.bf),
                            aw,
                            false,
                        )
                    };
                let rows: Vec<Src> = (0..ny)
                    .map(|py| match cx {
                        Some(ax) => lerp(s, slot(py, 0), slot(py, 1), ax.w1, tw, tf, "u"),
                        None => slot(py, 0).shifted(i32::from(t.bf) - i32::from(tf)),
                    })
                    .collect();
                let v = match cy {
                    Some(ay) => lerp(s, rows[0], rows[1], ay.w1, aw, t.bf, "v"),
                    None => rows[0],
                };
                // The result: the exact sum times 1/D (`cd / 2^m`), half-up to `fd`.
                let scaled = |s: &mut Serial, x: Src, from: i32| {
                    s.accumulate_to(
                        "sample",
                        &[Term::prod(x, Src::Const(t.cd), 0)],
                        from + i32::from(t.m) - i32::from(q.fd),
                        q.width,
                        q.signed,
                    )
                };
                out[ch] = match weight {
                    None => scaled(s, v, i32::from(t.bf)),
                    Some(c) => {
                        let mut terms = vec![Term::prod(c, v, 0)];
                        if let Some(prev) = sums[ch] {
                            terms.push(Term::lin(prev, i64::from(kt)));
                        }
                        let from = i32::from(t.bf) + i32::from(kt);
                        if l + 1 < levels {
                            let sum =
                                s.accumulate_to("sample sum", &terms, i32::from(kt), aw + 1, false);
                            sums[ch] = Some(sum);
                            sum
                        } else if t.d == 1 {
                            s.accumulate_to(
                                "sample",
                                &terms,
                                from - i32::from(q.fd),
                                q.width,
                                q.signed,
                            )
                        } else {
                            let w = aw + kt as u16 + 2;
                            let exact = s.accumulate_to("sample sum", &terms, 0, w, false);
                            scaled(s, exact, from)
                        }
                    }
                };
            }
        }
    }
    q.comps.iter().map(|&c| out[c]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_64_by_64_chain_and_its_broadcast() {
        assert_eq!(mip_texels(64, 64), 4096 + 1024 + 256 + 64 + 16 + 4 + 1);
        assert_eq!(mip_texels(4, 1), 4 + 2 + 1);
        // One 4×4 level, 8-bit channels: 4 columns and 4 rows × 1 clock of flag, 16 texels ×
        // (1 + 24).
        assert_eq!(broadcast_clocks(&[(2, 2)], 8), 4 + 4 + 16 * 25);
    }
}
