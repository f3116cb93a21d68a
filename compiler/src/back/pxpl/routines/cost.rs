//! Clock counts of the routines in closed form (sums over rows or digits where the routine
//! has them), without emitting anything. Each is tested equal to the emitted program's
//! clocks. They hold for destinations that overlap no operand (an overlapping destination
//! may add a staging copy of `dst.width` clocks) and operands of width at least 1.

use super::mul::{Row, csd_digits, mul_rows, row_widths, square_rows};
use super::{Loc, width_for};
use crate::target::Machine;

fn w(l: Loc) -> u64 {
    u64::from(l.width)
}

/// The position above which a field shifted by `s` is all extension.
fn top(l: Loc, s: u32) -> u64 {
    u64::from(s) + w(l) - u64::from(l.signed)
}

/// [`super::Emitter::mov`], [`super::Emitter::set_const`], `neg`, `abs`, `logic`, `floor`,
/// `fract`: one clock per destination bit.
pub fn mov(dst: Loc) -> u64 {
    w(dst)
}

/// [`super::Emitter::mov_from_qee`]: the QEE setup, then one clock per destination bit.
pub fn mov_from_qee(machine: &Machine, dst: Loc) -> u64 {
    u64::from(machine.qee_setup_clocks) + w(dst)
}

/// [`super::Emitter::add_shr`]: one clock per destination bit, plus one per dropped low bit
/// at or above the higher operand shift (below it no carry can arise). Holds when `r` does
/// not exceed the top bit position of the operands.
pub fn add(dst: Loc, a: Loc, sa: u32, b: Loc, sb: u32, r: u32) -> u64 {
    debug_assert!(u64::from(r) <= top(a, sa).max(top(b, sb)));
    w(dst) + u64::from(r.saturating_sub(sa.max(sb)))
}

/// [`super::Emitter::sub_shr`]: as `add`, but borrows can arise from the subtrahend's
/// lowest bit on.
pub fn sub(dst: Loc, a: Loc, sa: u32, b: Loc, sb: u32, r: u32) -> u64 {
    debug_assert!(u64::from(r) <= top(a, sa).max(top(b, sb)));
    w(dst) + u64::from(r.saturating_sub(sb))
}

/// [`super::Emitter::compare`] of two unshifted fields into a 1-bit flag, any comparison:
/// one clock per bit of the wider (the sign of the difference is folded into the last step).
pub fn compare(a: Loc, b: Loc) -> u64 {
    w(a).max(w(b))
}

/// [`super::Emitter::select`] between two fields: load the flag into the carry, then one
/// clock per bit.
pub fn select(dst: Loc) -> u64 {
    w(dst) + 1
}

/// [`super::Emitter::min`] / `max` of two unshifted fields.
pub fn min_max(dst: Loc, a: Loc, b: Loc) -> u64 {
    compare(a, b) + w(dst)
}

/// `push_enable` 3, `invert_enable_within` 1, `pop_enable` 1, `enable_all` 1.
pub const PUSH_ENABLE: u64 = 3;

fn rows_cost(rows: &[Row], shift: usize, width: usize, direct_ok: bool) -> u64 {
    let h = shift + width;
    let (live, widths, signed) = row_widths(rows, h);
    if live.is_empty() {
        return width as u64;
    }
    let mut total = widths[0];
    let mut switches = 0;
    for i in 1..live.len() {
        total += 1 + widths[i] - live[i].pos;
        if widths[i] > widths[i - 1] && widths[i] > shift {
            switches += 1;
        }
    }
    if live.len() > 1 {
        total += 3; // save the enable mask, restore it
    }
    let ws = *widths.last().unwrap_or(&0);
    let fin_direct = h - ws.max(shift).min(h) + usize::from(signed && h > ws && ws > shift);
    let extra = if direct_ok && switches + fin_direct <= width {
        switches + fin_direct
    } else {
        width
    };
    (total + extra) as u64
}

/// [`super::Emitter::mul`]: row 0 writes the first partial product (`n` bits, one more if
/// a later row needs it); every later row `i` costs 1 (narrow the mask) + its positions
/// `i..width_i` (the accumulator's width after it, `≈ n + i + 1`, capped at
/// `shift + dst.width`); plus 3 to save and restore the mask, plus the final copy
/// (`dst.width`, or only the bits not accumulated in place plus one per row whose new top
/// bit lands in the destination). For a full n×n product: `(n − 1)(n + 2) + n + 3 + …`.
pub fn mul(dst: Loc, a: Loc, b: Loc, shift: u32) -> u64 {
    if dst.width == 0 {
        return 0;
    }
    let (a, b) = if b.width <= a.width { (a, b) } else { (b, a) };
    rows_cost(
        &mul_rows(a, b),
        shift as usize,
        usize::from(dst.width),
        true,
    )
}

/// [`super::Emitter::square`]: like `mul` with row `i` starting at position `2i` (so the rows
/// shrink), plus `n` for `|a|` when `a` is signed.
pub fn square(dst: Loc, a: Loc, shift: u32) -> u64 {
    if dst.width == 0 {
        return 0;
    }
    let u = Loc::unsigned(0, a.width);
    let abs = if a.signed { w(a) } else { 0 };
    abs + rows_cost(
        &square_rows(u),
        shift as usize,
        usize::from(dst.width),
        true,
    )
}

/// [`super::Emitter::mul_const`]: with `k`'s canonical signed digits below
/// `h = shift + dst.width` at positions `j_0 < j_1 < …`, one pass per digit after the first
/// (both first digits in one pass when they are `−, +`; an extra pass when `k`'s lowest
/// digit is `−1` otherwise), pass `i` costing `width_i − j_i` (the width of the exact range
/// of `a · (k mod 2^(j_i + 1))` as signed digits, capped at `h`); then one clock per
/// destination bit not already in place.
pub fn mul_const(dst: Loc, a: Loc, k: i128, shift: u32) -> u64 {
    let (shift, width) = (shift as usize, usize::from(dst.width));
    if width == 0 {
        return 0;
    }
    let h = shift + width;
    let digits: Vec<(usize, i8)> = csd_digits(k)
        .into_iter()
        .map(|(p, d)| (p as usize, d))
        .filter(|&(p, _)| p < h)
        .collect();
    if digits.is_empty() || a.width == 0 {
        return width as u64;
    }
    let (alo, ahi) = a.range();
    let need = |i: usize| {
        digits.get(i).map_or(0, |&(j, _)| {
            j + usize::from(a.width) + usize::from(!a.signed)
        })
    };
    let pass_width = |c: i128, j: usize, next: usize| {
        let (p, q) = (alo * c, ahi * c);
        let signed = p.min(q) < 0;
        let wid = width_for(p.min(q), p.max(q)).max(j + 1);
        (wid.max(if signed { next } else { 0 }).min(h), signed)
    };
    // (start, width) of each pass
    let mut passes = Vec::new();
    let (j0, d0) = digits[0];
    let mut c = i128::from(d0) << j0;
    let rest = match (d0, digits.get(1)) {
        (1, _) => &digits[1..],
        (_, Some(&(j1, 1))) => {
            c += 1i128 << j1;
            passes.push((j0, pass_width(c, j0, need(2))));
            &digits[2..]
        }
        _ => {
            passes.push((j0, pass_width(c, j0, need(1))));
            &digits[1..]
        }
    };
    let first = digits.len() - rest.len();
    for (i, &(j, d)) in rest.iter().enumerate() {
        c += i128::from(d) << j;
        passes.push((j, pass_width(c, j, need(first + i + 1))));
    }
    let mut total: usize = passes.iter().map(|&(j, (ws, _))| ws - j).sum();
    match passes.last() {
        None => total += width,
        Some(&(_, (ws, signed))) => {
            let mut stored = vec![false; h];
            for &(j, (pw, _)) in &passes {
                stored[j..pw].iter_mut().for_each(|s| *s = true);
            }
            total += (shift..h.min(ws)).filter(|&p| !stored[p]).count();
            total += h - ws.max(shift).min(h) + usize::from(signed && h > ws && ws > shift);
        }
    }
    total as u64
}

/// [`super::Emitter::div`]: with `N = a.width + shift` remainder bits, an m-bit divisor and
/// `Q` quotient digits: 2 (save the mask) + 1 (the sign, if any operand is signed) + `N`
/// (`|a|·2^shift`) + `m` (`|b|`, if signed) + per digit `k`: the compare (`m + 1`, or `m` when
/// the window is cut by the remainder's top), and for `k > 0` 1 (digit to the mask) + the
/// subtraction (`min(m, N − k)`); then 1 (restore) + `dst.width` (sign and copy).
pub fn div(dst: Loc, a: Loc, b: Loc, shift: u32) -> u64 {
    let width = w(dst);
    if width == 0 {
        return 0;
    }
    let nn = w(a) + u64::from(shift);
    let dm = w(b);
    let q = if dst.signed { width - 1 } else { width }.min(nn);
    if q == 0 {
        return width;
    }
    let mut total = 2 + u64::from(a.signed || b.signed) + nn + if b.signed { dm } else { 0 };
    for k in 0..q {
        total += if nn - k > dm { dm + 1 } else { dm };
        if k > 0 {
            total += 1 + dm.min(nn - k);
        }
    }
    total + 1 + width
}

/// [`super::Emitter::sqrt`]: with an `N`-bit radicand (`a`'s magnitude bits plus `shift`,
/// rounded up to even) and `R = N/2` root digits: 2 + `N` (copy) + per digit `k`: the
/// compare (`min(R − k + 2, N − 2k)`), and for `k > 0` 1 + the subtraction
/// (`min(R − k + 1, N − 2k)`); then 1 + `dst.width`. About `R² + 5R + N + w ≈ N²/4`.
pub fn sqrt(dst: Loc, a: Loc, shift: u32) -> u64 {
    let width = w(dst);
    if width == 0 {
        return 0;
    }
    let n0 = w(a) - u64::from(a.signed && a.width > 0) + u64::from(shift);
    if n0 == 0 {
        return width;
    }
    let nn = n0 + (n0 & 1);
    let rr = nn / 2;
    let mut total = 2 + nn;
    for k in 0..rr {
        total += (rr - k + 2).min(nn - 2 * k);
        if k > 0 {
            total += 1 + (rr - k + 1).min(nn - 2 * k);
        }
    }
    total + 1 + width
}
