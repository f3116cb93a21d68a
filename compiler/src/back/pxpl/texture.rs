//! `sample(tex, uv)` on the machine (docs/language.md "Image textures"): a broadcast lookup that
//! computes exactly the integers of [`crate::analysis::sample`].
//!
//! A SIMD array cannot index memory by a per-pixel address; the only lookup it has is a
//! broadcast: the program is made per binding, so every texel of the bound MIP chain is a
//! constant the controller sends, and each pixel keeps the ones it needs. The bilinear
//! corners of a pixel in a level of `W × H` texels are `x ∈ {i, i + 1 mod W}` and `y ∈ {j,
//! j + 1 mod H}`; the two `x` corners have different parities, so texel `(a, b)` always goes
//! to slot `(a & 1, b & 1)` — the controller knows the slot, and the pixel only decides
//! whether it needs the texel: it keeps the half-coordinates of its even and odd corner per
//! axis (`E = even/2`, `O = odd/2`), and its texel of slot class `(a & 1, b & 1)` is the one
//! whose half-coordinates equal them.
//!
//! Rather than writing each texel only where it is needed, the broadcast writes it wherever
//! the pixel's own texel of that class comes *at or after* it in the broadcast order (blocks
//! of [`COLUMN_BLOCK`] columns, rows, columns): every pixel then holds the previous texel of
//! the class when the next one comes, so only the bits in which consecutive texels differ
//! are sent — on smooth or flat images most of them stay — and the last texel a pixel gets
//! is its own. The mask is a thermometer of the half-coordinates ([`broadcast`]): per
//! block and class two flags, per column one (`log2 W − 1` clocks each), per row two (`log2
//! H − 1` each) and two clocks per class, per texel one enable write plus its changed bits.
//! [`GROUP`] channels share the flags. Texels are in code units (an 8-bit image's finest
//! level exact in 8 bits) at a level's own fraction bits.
//!
//! After a level's broadcast every pixel blends its four slots bilinearly (the weight of
//! the odd slot is `fx` or `1 − fx` by the parity of `i`, both from bit slices of `u`) and
//! keeps the result if the level is its fine level `L` or the next one (two selects); after
//! the last level one product per channel blends the two, `V_L + t·(V_{L+1} − V_L)`. The level of detail comes once, before the levels:
//! `m = max(fw.x·W₀, fw.y·H₀)` (a compare and select), the flags `m ≥ 2^l` as a running OR
//! of `m`'s bits from the top, the fine level's flags, the mantissa bits below the leading
//! one (one masked copy per level) and `t = log2(1 + f)` by a polynomial of degree 4 (8-bit
//! outputs) to 8 (its products by Horner). The broadcast's clocks depend on the texture; the rest is a few thousand per
//! level, independent of it.

use std::sync::Arc;

use super::serial::{Bit, Serial, Src, Term};
use super::vprog::Role;
use crate::analysis::sample::SampleTable;
use crate::arch::isa::Addr;
use crate::diag::{Code, Diagnostic};
use crate::interp::MipTexture;
use crate::ir::{Builtin, Expr, Surface};
use crate::span::Span;

/// The error at a `sample` whose texture has no texels in the pass's table.
pub fn no_texels(span: Span) -> Diagnostic {
    Diagnostic::new(
        Code::NotOnMachine,
        span,
        "this `sample` has no texture data: the machine program holds the bound texture's texels as constants",
    )
    .with_label("no texture bound here")
    .with_note("bind a texture (`--texture NAME=FILE.png`; the CLI binds its default test texture otherwise)")
}

/// The first `sample` of `surface` whose texture parameter has no texture in `bound` (by
/// parameter), or one whose size is not a power of two, as an error: checked before
/// analysis, which needs the texels.
pub fn unbound(surface: &Surface, bound: &[Option<Arc<MipTexture>>]) -> Option<Diagnostic> {
    surface.values.iter().find_map(|(h, v)| match &v.expr {
        Expr::Call {
            fun: Builtin::Sample,
            args,
        } => {
            let texture = match surface.values[args[0]].expr {
                Expr::Param(p) => bound.get(p).cloned().flatten(),
                _ => None,
            };
            let span = surface.values.span(h);
            match texture {
                None => Some(no_texels(span)),
                Some(t) => {
                    let l0 = &t.levels()[0];
                    (!l0.width.is_power_of_two() || !l0.height.is_power_of_two()).then(|| {
                        Diagnostic::new(
                            Code::NotOnMachine,
                            span,
                            format!(
                                "this `sample` reads a {}×{} texture: the machine's lookups need power-of-two sizes",
                                l0.width, l0.height
                            ),
                        )
                        .with_label("a texture of another size")
                        .with_note("the machine addresses texels by bit slices of `uv`; resize the image to powers of two")
                    })
                }
            }
        }
        _ => None,
    })
}

/// Columns whose flags are computed together ([`broadcast`]): each row's flags are computed
/// once per block, each column's once per level. 32 measured best of 16, 32 and 64 at the
/// default 64×64 texture (64,128, 62,434 and 67,524 clocks: fewer row flags against more
/// live column flags, which spill).
pub const COLUMN_BLOCK: usize = 32;

/// Channels broadcast together: the flags and the one enable write per texel serve every
/// channel of the group, at the price of the group's slots being live at once.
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

/// A 1-bit flag `dst = [x ≥ k] ⊙ other` in every PE (unmasked), `x` a `w`-bit unsigned
/// half-coordinate and `k` a constant: the borrow chain of `x − k` over the low `w − 1` bits,
/// its last step folded with `other` (`fold(ge, other)`). Constant when `k` decides it.
fn flag_ge(
    s: &mut Serial,
    dst: Addr,
    x: Src,
    w: u32,
    k: i128,
    other: Bit,
    fold: fn(bool, bool) -> bool,
) -> Bit {
    let decided = if k <= 0 {
        Some(true)
    } else if w == 0 || k >= 1i128 << w {
        Some(false)
    } else {
        None
    };
    match decided {
        Some(ge) => match other {
            Bit::K(o) => Bit::K(fold(ge, o)),
            _ => {
                s.op_unmasked(other, Bit::K(false), Some(dst), move |o, _, c| {
                    (fold(ge, o), c)
                });
                Bit::Mem(dst)
            }
        },
        None => {
            s.set_carry(true);
            for j in 0..w - 1 {
                let nk = (k >> j) & 1 == 0;
                s.op_unmasked(x.bit(i64::from(j)), Bit::K(nk), None, |a, b, c| {
                    (false, (a & b) | (c & (a ^ b)))
                });
            }
            let nk = (k >> (w - 1)) & 1 == 0;
            s.op_unmasked(x.bit(i64::from(w - 1)), other, Some(dst), move |a, o, c| {
                let ge = (a & nk) | (c & (a ^ nk));
                (fold(ge, o), c)
            });
            Bit::Mem(dst)
        }
    }
}

/// One level's broadcast into `slots[py][px][i]` (channel `group[i]`).
///
/// Each slot class `(px, py)` receives its texels in the order (block of
/// [`COLUMN_BLOCK`] columns, row, column), and a texel is written to every pixel whose own
/// texel of that class comes at or after it in that order: the last write a pixel gets is its
/// texel, and a pixel written the previous texel of the class holds it — so only the bits in
/// which consecutive texels of a class differ are written. With `X`, `Y` the pixel's
/// half-coordinates for the class and `j`, `k`, `x` the texel's block, half-row and
/// half-column: `mask = X ≥ (j+1)·B ∨ (X in block j ∧ Y > k) ∨ (Y ≥ k ∧ x ≤ X < (j+1)·B)`.
/// Per block and class its two block flags; per column its flag; per row two flags and,
/// per class, the first two terms into the carry (2 clocks); per texel one enable write
/// `E = C ∨ (row ∧ column)` and its changed bits.
#[allow(clippy::too_many_arguments)]
fn broadcast(
    s: &mut Serial,
    t: &SampleTable,
    l: usize,
    group: &[usize],
    slots: &[Vec<Vec<Addr>>],
    cx: Option<Axis>,
    cy: Option<Axis>,
    vis: Addr,
) {
    let lv = &t.texture.levels()[l];
    let (sx, sy) = t.size_log(l);
    let (nx, ny) = (slots[0].len(), slots.len());
    let half = |c: Option<Axis>, p: usize| match c {
        Some(a) if p == 0 => a.even,
        Some(a) => a.odd,
        None => Src::Const(0),
    };
    let (wx, wy) = (sx.saturating_sub(1), sy.saturating_sub(1));
    let block = COLUMN_BLOCK.min(lv.width);
    let bh = (block as i128 / 2).max(1);
    let flag = |s: &mut Serial, what: String| s.field(what, 1, false, Role::Value);
    let mut bgt: Vec<Bit> = vec![Bit::Mem(vis); nx];
    let bgt_fields: Vec<[Addr; 2]> = (0..nx)
        .map(|_| {
            [
                flag(s, format!("sample level {l} past block")),
                flag(s, format!("sample level {l} past block")),
            ]
        })
        .collect();
    let beq_fields: Vec<Addr> = (0..nx)
        .map(|_| flag(s, format!("sample level {l} in block")))
        .collect();
    let col_fields: Vec<Addr> = (0..block)
        .map(|_| flag(s, format!("sample level {l} column")))
        .collect();
    let (yge_f, ygt_f, tmp_f) = (
        flag(s, format!("sample level {l} row ≤ Y")),
        flag(s, format!("sample level {l} row < Y")),
        flag(s, format!("sample level {l} in block, row < Y")),
    );
    let mut prev: Vec<Vec<Option<i128>>> = vec![vec![None; group.len()]; nx * ny];
    for (j, a0) in (0..lv.width).step_by(block).enumerate() {
        let mut beq = Vec::with_capacity(nx);
        for px in 0..nx {
            let x = half(cx, px);
            // X ≥ (j+1)·B (entry mask folded in), then in block j = past j−1 ∧ ¬past j.
            let f = bgt_fields[px][j % 2];
            let now = flag_ge(s, f, x, wx, (j as i128 + 1) * bh, Bit::Mem(vis), |g, v| {
                g & v
            });
            let old = bgt[px];
            let e = match (old, now) {
                (Bit::K(a), Bit::K(b)) => Bit::K(a & !b),
                _ => {
                    s.op_unmasked(old, now, Some(beq_fields[px]), |a, b, c| (a & !b, c));
                    Bit::Mem(beq_fields[px])
                }
            };
            beq.push(e);
            bgt[px] = now;
        }
        let cols: Vec<Bit> = (a0..a0 + block)
            .map(|a| {
                let px = a & 1 & (nx - 1);
                let x = half(cx, px);
                flag_ge(
                    s,
                    col_fields[a - a0],
                    x,
                    wx,
                    (a >> 1) as i128,
                    bgt[px],
                    |g, p| g & !p,
                )
            })
            .collect();
        for b in 0..lv.height {
            let py = b & 1 & (ny - 1);
            let y = half(cy, py);
            let k = (b >> 1) as i128;
            let yge = flag_ge(s, yge_f, y, wy, k, Bit::Mem(vis), |g, v| g & v);
            let ygt = flag_ge(s, ygt_f, y, wy, k + 1, Bit::K(true), |g, _| g);
            for px in 0..nx {
                // C = past block ∨ (in block ∧ Y > k).
                let inner = match (beq[px], ygt) {
                    (Bit::K(a), Bit::K(b)) => Bit::K(a & b),
                    (Bit::K(false), _) | (_, Bit::K(false)) => Bit::K(false),
                    (Bit::K(true), o) | (o, Bit::K(true)) => o,
                    (a, b) => {
                        s.op_unmasked(a, b, Some(tmp_f), |a, b, c| (a & b, c));
                        Bit::Mem(tmp_f)
                    }
                };
                match (bgt[px], inner) {
                    (Bit::K(a), Bit::K(b)) => s.set_carry(a | b),
                    (Bit::K(false), o) | (o, Bit::K(false)) => {
                        s.op_unmasked(o, Bit::K(false), None, |a, _, _| (false, a))
                    }
                    (a, b) => s.op_unmasked(a, b, None, |a, b, _| (false, a | b)),
                }
                for a in (a0..a0 + block).filter(|a| a & 1 & (nx - 1) == px) {
                    s.enable_from(yge, cols[a - a0], |r, c_, c| c | (r & c_));
                    let class = py * nx + px;
                    for (i, &ch) in group.iter().enumerate() {
                        let v = t.texel(l, a, b, ch);
                        let changed = prev[class][i].map_or(!0, |p| p ^ v);
                        prev[class][i] = Some(v);
                        let dst = slots[py][px][i];
                        for bit in 0..bits_of(t.max_raw[l]) {
                            if (changed >> bit) & 1 == 1 {
                                let kb = (v >> bit) & 1 == 1;
                                s.op(Bit::K(kb), Bit::K(false), Some(dst + bit), |a, _, c| (a, c));
                            }
                        }
                    }
                }
            }
        }
    }
}

/// `x` (at `from` fraction bits, code units) times 1/D (`cd / 2^m`), half-up to the result.
fn scaled(s: &mut Serial, q: &Lookup, x: Src, from: i32) -> Src {
    let t = q.table;
    s.accumulate_to(
        "sample",
        &[Term::prod(x, Src::Const(t.cd), 0)],
        from + i32::from(t.m) - i32::from(q.fd),
        q.width,
        q.signed,
    )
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
        let hw = t.hc as u16 + 3;
        let drop = i32::from(kt);
        let c = &t.coeffs;
        let mut h = Src::Const(c[c.len() - 1]);
        for &a in c[..c.len() - 1].iter().rev() {
            h = s.accumulate_to(
                "sample λ Horner",
                &[Term::lin(Src::Const(a), i64::from(kt)), Term::prod(f, h, 0)],
                drop,
                hw,
                true,
            );
        }
        let raw = s.accumulate_to(
            "sample t",
            &[Term::prod(f, h, 0)],
            i32::from(t.hc),
            kt as u16 + 2,
            true,
        );
        let tt = s.field("sample t", kt as u16 + 1, false, Role::Value);
        s.less_into_carry(Src::Const(one_t), raw);
        s.select_by_carry(tt, kt as u16 + 1, Src::Const(one_t), raw);
        let tt = Src::field(tt, kt as u16 + 1, false);
        (fine, tt)
    });
    let levels = if lod.is_some() { n } else { 1 };
    let mut picked: [(Option<Src>, Option<Src>); 3] = [(None, None); 3];
    let mut out = [Src::Const(0); 3];
    for l in 0..levels {
        let (sx, sy) = t.size_log(l);
        let cx = axis(s, q.uv[0], q.fu, sx, k, "u");
        let cy = axis(s, q.uv[1], q.fu, sy, k, "v");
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
            broadcast(s, t, l, group, &slots, cx, cy, vis);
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
                match &lod {
                    None => out[ch] = scaled(s, q, v, i32::from(t.bf)),
                    Some((fine, _)) => {
                        // V_L and V_{L+1}: this level's value where it is the fine level
                        // or the one after it.
                        let pick = |s: &mut Serial, flag: Src, old: Option<Src>, what: &str| {
                            let f = s.field(format!("sample {what} level"), aw, false, Role::Value);
                            s.load_carry(flag.bit(0));
                            s.select_by_carry(f, aw, v, old.unwrap_or(Src::Const(0)));
                            Some(Src::field(f, aw, false))
                        };
                        picked[ch].0 = pick(s, fine[l], picked[ch].0, "fine");
                        if l > 0 {
                            picked[ch].1 = pick(s, fine[l - 1], picked[ch].1, "coarse");
                        }
                    }
                }
            }
        }
    }
    if let Some((_, tt)) = &lod {
        // V_L·2^kt + t·(V_{L+1} − V_L), exact, then times 1/D to `fd`.
        for &ch in &q.comps {
            let vf = picked[ch].0.unwrap_or(Src::Const(0));
            let vc = picked[ch].1.unwrap_or(Src::Const(0));
            let d = s.field("sample level difference", aw + 1, true, Role::Value);
            s.add(d, aw + 1, vc, vf, true, 0);
            let terms = [
                Term::lin(vf, i64::from(kt)),
                Term::prod(*tt, Src::field(d, aw + 1, true), 0),
            ];
            let from = i32::from(t.bf) + i32::from(kt);
            out[ch] = if t.d == 1 {
                s.accumulate_to("sample", &terms, from - i32::from(q.fd), q.width, q.signed)
            } else {
                let exact = s.accumulate_to("sample sum", &terms, 0, aw + kt as u16 + 2, false);
                scaled(s, q, exact, from)
            };
        }
    }
    q.comps.iter().map(|&c| out[c]).collect()
}
