//! The exact fixed-point semantics of `sample(tex, uv, footprint)` on the machine (the
//! contract `back/pxpl/texture.rs` implements bit for bit) and its error bound against the
//! f64 meaning in [`crate::interp::texture`].
//!
//! The program is made per binding, so the texture is known: its texels are constants
//! ([`SampleTable`]: in code units `v·D`, quantized half-up to `e_l` fraction bits per
//! level). For a power-of-two chain, per level `l` (`W = 2^s` texels wide; the same for `v`
//! with `H`):
//!
//! - **coordinates**: `u' = u mod 1` (the low `fu` bits of `u`); at `G = max(fu, s + 1)` bits,
//!   `X = u'·2^(G−fu) − 2^(G−1−s) mod 2^G` is `u'·W − ½` in texel units: its top `s` bits are
//!   the left corner `i` (wrapped), the bits below the fraction `fx`, floored to `K` bits (`wx`).
//! - **parity slots**: the two corners `i`, `i + 1 mod W` have different parities; slot 0
//!   holds the even one, slot 1 the odd one, and `w1 = i odd ? 2^K − wx : wx` is the weight of
//!   slot 1. Bilinear: `A = half-up(s0·2^K + w1·(s1 − s0))` to `bf` bits per slot row, then the
//!   same between the rows with the `v` weight: `V_l` at `bf` bits. A 1-texel axis has one slot
//!   and no blend (its texel floored to `bf` bits).
//! - **level of detail**: `m = max(fw.x·W₀, fw.y·H₀)` exactly; `g_l = (m ≥ 2^l)`; `L = max{l ≥ 1
//!   : g_l}` (else 0; at most `n − 1`); the mantissa fraction `f` = the `kt` bits of `m` below
//!   `2^L` when `g_L` and `L < n − 1` (else 0); `t = min(P(f), 1)` with `P(f) = f·(a₁ + f·(a₂
//!   + … + f·a_n))` by Horner, every step half-up to `hc` bits, `t` to `kt` bits (`P` is
//!   a least-squares fit of `log2(1 + f)` of degree 4 to 8 by the precision, [`POLYS`]).
//! - **trilinear**: `Z = V_L·2^kt + t·(V_{L+1} − V_L)` exactly (`V_n = 0`: `t = 0` there),
//!   times `cd` (`1/D` at `m` bits), rounded half-up to the destination's `fd` bits. Without
//!   a footprint: `half-up(V₀·cd)` to `fd`.
//!
//! The result is continuous in `uv` and in `λ` (the floors of `i` and `L` switch between
//! formulas that agree at the switch), so no pixel is marginal: the analysis bounds the error
//! through Lipschitz constants of the actual texture ([`sample_error`]).

use std::sync::Arc;

use super::fixed::{floor_to, half_up_to};
use super::format::exp2;
use crate::interp::MipTexture;

/// Fits `log2(1 + f) ≈ f·(a₁ + f·(a₂ + … + f·a_n))` on `[0, 1]` (least squares on Chebyshev
/// nodes) of degrees 4 to 8, each with a bound of its error for the exact coefficients
/// (measured on a fine grid, rounded up; the quantized coefficients' own error is added
/// separately). A lookup uses the lowest degree whose error is within ⅛ of its budget.
pub const POLYS: [(&[f64], f64); 5] = [
    (
        &[
            1.438_638_025_884_492_2,
            -0.677_743_266_518_353_6,
            0.321_879_706_810_895_7,
            -0.082_860_698_198_658_8,
        ],
        1.25e-4,
    ),
    (
        &[
            1.441_879_895_735_846_7,
            -0.708_865_217_092_918_3,
            0.415_245_558_537_627_6,
            -0.193_516_522_469_911_33,
            0.045_268_291_748_100_45,
        ],
        1.75e-5,
    ),
    (
        &[
            1.442_534_779_080_127_3,
            -0.718_033_583_913_276_7,
            0.457_158_092_573_091_37,
            -0.277_341_590_538_343_45,
            0.121_472_899_080_368_35,
            -0.025_792_328_634_629_227,
        ],
        2.55e-6,
    ),
    (
        &[
            1.442_664_043_996_331_4,
            -0.720_515_470_200_701_1,
            0.473_113_075_350_239_8,
            -0.324_615_612_432_849_1,
            0.192_383_930_544_529_2,
            -0.078_157_397_191_588_69,
            0.015_127_686_271_770_916,
        ],
        3.8e-7,
    ),
    (
        &[
            1.442_689_120_040_352_2,
            -0.721_147_385_058_449_4,
            0.478_529_479_006_423_2,
            -0.346_682_412_087_200_7,
            0.240_529_622_405_791_32,
            -0.135_932_175_214_225_68,
            0.051_076_409_815_273_525,
            -0.009_062_697_577_261_185,
        ],
        5.8e-8,
    ),
];

/// Everything the exact semantics of one `sample` needs (part of the plan's internals).
///
/// Texels are fixed-point numbers in *code units* `v·D`: `D = 255` when every texel of the
/// finest level is a multiple of 1/255 (an 8-bit image: that level is then exact in 8
/// bits), else `D = 1`. Level `l`'s texels have `e[l]` fraction bits (the fewest whose
/// rounding stays within ¼ of the budget); blends are in code units too, and the result is
/// scaled by `1/D` once, at the end (`cd = round(2^m / D)`).
#[derive(Clone, PartialEq)]
pub struct SampleTable {
    pub texture: Arc<MipTexture>,
    pub d: i128,
    /// Per level: fraction bits of its texels (code units) and its largest raw texel.
    pub e: Vec<u8>,
    pub max_raw: Vec<i128>,
    /// The largest rounding error of a texel, in value units (`|raw/(D·2^e) − v|`).
    pub quant_error: f64,
    /// Fraction bits of the bilinear weights, the blend results (code units), `t`, Horner.
    pub k: u8,
    pub bf: u8,
    pub kt: u8,
    pub hc: u8,
    /// `a₁..a_n` raw at `hc` fraction bits, and the fit's error bound ([`POLYS`]).
    pub coeffs: Vec<i128>,
    pub poly_error: f64,
    /// `1/D` as `cd / 2^m`.
    pub cd: i128,
    pub m: u8,
}

impl std::fmt::Debug for SampleTable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let l0 = &self.texture.levels()[0];
        write!(
            f,
            "SampleTable({}×{}, D {}, e {:?}, k {}, bf {}, kt {}, hc {})",
            l0.width, l0.height, self.d, self.e, self.k, self.bf, self.kt, self.hc
        )
    }
}

/// A texture bound to a parameter: its lookup's constants (made once per binding) and its
/// [`TextureFacts`].
#[derive(Debug, Clone, PartialEq)]
pub struct BoundTexture {
    pub table: Arc<SampleTable>,
    pub facts: TextureFacts,
}

/// The bound textures by surface parameter (`None`: not a texture, or none bound).
pub type BoundTextures = Vec<Option<BoundTexture>>;

/// The texture a `sample`'s first operand is bound to, if any.
pub fn bound_texture<'c>(
    ctx: &'c super::precision::Ctx,
    args: &[crate::ir::Handle<crate::ir::Value>],
) -> Option<&'c BoundTexture> {
    match ctx.surface.values[*args.first()?].expr {
        crate::ir::Expr::Param(p) => ctx.textures.get(p)?.as_ref(),
        _ => None,
    }
}

/// [`BoundTextures`] from textures by parameter, for an output whose computational budget
/// is `budget`: `p` is the smallest count with `2^-p ≤ budget`. The lookup's own formats
/// follow from `p`, not from the result's fraction bits: the texel bits are what the
/// broadcast pays for every texel, so they are held at what the budget needs (¼ of it for
/// the texel rounding) however many bits the rest of the shader needs.
pub fn bind_textures(textures: &[Option<Arc<MipTexture>>], budget: f64) -> BoundTextures {
    let p = (0..=40u8)
        .find(|&p| exp2(-(p as i32)) <= budget)
        .unwrap_or(40);
    textures
        .iter()
        .map(|t| {
            t.as_ref().map(|t| BoundTexture {
                table: Arc::new(SampleTable::new(t.clone(), p)),
                facts: texture_facts(t),
            })
        })
        .collect()
}

/// `log2` of a power of two.
pub fn log2_exact(n: usize) -> Option<u32> {
    n.is_power_of_two().then(|| n.trailing_zeros())
}

fn quantize(v: f64, d: i128, e: u8) -> i128 {
    (v * d as f64 * exp2(e as i32) + 0.5).floor() as i128
}

impl SampleTable {
    /// The formats for precision `p` (an output budget of about `2^-p`): texels within
    /// `2^-(p+2)` (¼ of the budget), weights at `p + 3` bits, blends at `2^-(p+4)` in value
    /// units, `t` at `p + 4` bits, Horner at `p + 6`.
    pub fn new(texture: Arc<MipTexture>, p: u8) -> SampleTable {
        let kt = p + 4;
        let hc = kt + 2;
        let (poly, poly_error) = POLYS
            .iter()
            .copied()
            .find(|&(_, e)| e <= exp2(-(p as i32) - 3))
            .unwrap_or(POLYS[POLYS.len() - 1]);
        let coeffs = poly
            .iter()
            .map(|&a| (a * exp2(hc as i32) + 0.5).floor() as i128)
            .collect();
        let levels = texture.levels();
        let is_code = |v: f64| ((v * 255.0).round() - v * 255.0).abs() < 1e-9;
        let d: i128 = if levels[0].texels.iter().flatten().all(|&v| is_code(v)) {
            255
        } else {
            1
        };
        let target = exp2(-(p as i32) - 2);
        let err_at = |lv: &crate::interp::MipLevel, e: u8| -> f64 {
            let scale = d as f64 * exp2(e as i32);
            lv.texels
                .iter()
                .flatten()
                .map(|&v| (quantize(v, d, e) as f64 / scale - v).abs())
                .fold(0.0, f64::max)
        };
        let (mut e, mut max_raw, mut quant_error) = (Vec::new(), Vec::new(), 0.0f64);
        for lv in levels {
            let el = (0..=p + 2)
                .find(|&x| err_at(lv, x) <= target)
                .unwrap_or(p + 2);
            quant_error = quant_error.max(err_at(lv, el));
            max_raw.push(
                lv.texels
                    .iter()
                    .flatten()
                    .map(|&v| quantize(v, d, el))
                    .max()
                    .unwrap_or(0),
            );
            e.push(el);
        }
        // Blends at 2^-(p+4) in value units: code units need log2(D) bits fewer.
        let dlog = (128 - d.leading_zeros() - 1) as u8;
        let bf = (p + 4).saturating_sub(dlog);
        let m = p + 16;
        let cd = (exp2(m as i32) / d as f64 + 0.5).floor() as i128;
        SampleTable {
            texture,
            d,
            e,
            max_raw,
            quant_error,
            k: p + 3,
            bf,
            kt,
            hc,
            coeffs,
            poly_error,
            cd: if d == 1 { 1 } else { cd },
            m: if d == 1 { 0 } else { m },
        }
    }

    pub fn levels(&self) -> usize {
        self.texture.levels().len()
    }

    /// `(log2 W_l, log2 H_l)`.
    pub fn size_log(&self, l: usize) -> (u32, u32) {
        let lv = &self.texture.levels()[l];
        (
            log2_exact(lv.width).unwrap_or(0),
            log2_exact(lv.height).unwrap_or(0),
        )
    }

    /// Texel `(x, y)` of level `l`, channel `c`: raw in code units at `e[l]` bits (half-up).
    pub fn texel(&self, l: usize, x: usize, y: usize, c: usize) -> i128 {
        let lv = &self.texture.levels()[l];
        quantize(lv.texels[y * lv.width + x][c], self.d, self.e[l])
    }

    /// The largest blend result, raw in code units at `bf` bits (the sums' range).
    pub fn max_blend(&self) -> i128 {
        (0..self.levels())
            .map(|l| {
                super::fixed::floor_to(self.max_raw[l], self.e[l], self.bf).max(
                    super::fixed::half_up_to(self.max_raw[l], self.e[l], self.bf),
                )
            })
            .max()
            .unwrap_or(0)
    }

    /// The `t` of a mantissa fraction `f` (raw at `kt`): Horner, clamped at 1.
    pub fn t_of(&self, f: i128) -> i128 {
        let (kt, hc) = (self.kt, self.hc);
        let c = &self.coeffs;
        let mut h = c[c.len() - 1];
        for &a in c[..c.len() - 1].iter().rev() {
            h = half_up_to((a << kt) + f * h, kt + hc, hc);
        }
        half_up_to(f * h, kt + hc, kt).min(1i128 << kt)
    }
}

/// One axis of one level: the half-coordinates of the even and odd corner, the weight of the
/// odd slot. `None` for a 1-texel axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisCoords {
    pub even: i128,
    pub odd: i128,
    pub w1: i128,
}

/// [`AxisCoords`] of raw coordinate `u` (`fu` fraction bits) on an axis of `2^s` texels.
pub fn axis_coords(u: i128, fu: u8, s: u32, k: u8) -> Option<AxisCoords> {
    if s == 0 {
        return None;
    }
    let fu = fu as u32;
    let g = fu.max(s + 1);
    let u1 = u.rem_euclid(1i128 << fu) << (g - fu);
    let x = (u1 - (1i128 << (g - 1 - s))).rem_euclid(1i128 << g);
    let i = x >> (g - s);
    let fr = x & ((1i128 << (g - s)) - 1);
    let k = k as u32;
    let wx = if g - s >= k {
        fr >> (g - s - k)
    } else {
        fr << (k - (g - s))
    };
    let p = i & 1;
    let half = 1i128 << (s - 1);
    Some(AxisCoords {
        odd: i >> 1,
        even: ((i >> 1) + p) % half,
        w1: if p == 1 { (1i128 << k) - wx } else { wx },
    })
}

/// The fine level `L` and `t` (raw at `kt`) for footprint raws `fw` at `ff` bits.
pub fn level_of_detail(t: &SampleTable, fw: [i128; 2], ff: u8) -> (usize, i128) {
    let n = t.levels();
    let (w0, h0) = t.size_log(0);
    let m = (fw[0].max(0) << w0).max(fw[1].max(0) << h0);
    let ff = ff as i64;
    let g = |l: usize| -> bool {
        let p = ff + l as i64;
        if p >= 120 { false } else { m >> p != 0 }
    };
    let big = (1..n).rev().find(|&l| g(l)).unwrap_or(0);
    let kt = t.kt as i64;
    let f = if big < n - 1 && g(big) {
        let p = ff + big as i64 - kt;
        let bits = if p >= 0 { m >> p } else { m << -p };
        bits & ((1i128 << kt) - 1)
    } else {
        0
    };
    (big, t.t_of(f))
}

/// The slot texels of level `l` for the pixel's coordinates: `[py][px]` per channel.
fn level_value(
    t: &SampleTable,
    l: usize,
    cx: Option<AxisCoords>,
    cy: Option<AxisCoords>,
) -> [i128; 3] {
    let corner = |c: Option<AxisCoords>, parity: usize| -> usize {
        match c {
            None => 0,
            Some(a) => {
                let half = if parity == 0 { a.even } else { a.odd };
                (2 * half + parity as i128) as usize
            }
        }
    };
    let (k, tf, bf) = (t.k, t.e[l], t.bf);
    std::array::from_fn(|ch| {
        let row = |py: usize| -> i128 {
            let y = corner(cy, py);
            let s0 = t.texel(l, corner(cx, 0), y, ch);
            match cx {
                None => floor_to(s0, tf, bf),
                Some(a) => {
                    let s1 = t.texel(l, corner(cx, 1), y, ch);
                    half_up_to((s0 << k) + a.w1 * (s1 - s0), tf + k, bf)
                }
            }
        };
        let a0 = row(0);
        match cy {
            None => a0,
            Some(a) => {
                let a1 = row(1);
                half_up_to((a0 << k) + a.w1 * (a1 - a0), bf + k, bf)
            }
        }
    })
}

/// The exact result of a lookup: raw channels at `fd` bits, for raw `uv` at `fu` bits and an
/// optional footprint at `ff` bits.
pub fn eval(
    t: &SampleTable,
    uv: [i128; 2],
    fu: u8,
    fw: Option<([i128; 2], u8)>,
    fd: u8,
) -> [i128; 3] {
    let coords = |l: usize| {
        let (sx, sy) = t.size_log(l);
        (
            axis_coords(uv[0], fu, sx, t.k),
            axis_coords(uv[1], fu, sy, t.k),
        )
    };
    let Some((fw, ff)) = fw else {
        let (cx, cy) = coords(0);
        return level_value(t, 0, cx, cy).map(|v| half_up_to(v * t.cd, t.bf + t.m, fd));
    };
    let (big, tt) = level_of_detail(t, fw, ff);
    let n = t.levels();
    let (mut fine, mut coarse) = ([0i128; 3], [0i128; 3]);
    for l in 0..n {
        let (cx, cy) = coords(l);
        let v = level_value(t, l, cx, cy);
        if l == big {
            fine = v;
        }
        if l == big + 1 {
            coarse = v;
        }
    }
    std::array::from_fn(|ch| {
        let z = (fine[ch] << t.kt) + tt * (coarse[ch] - fine[ch]);
        half_up_to(z * t.cd, t.bf + t.kt + t.m, fd)
    })
}

/// Lipschitz facts of a texture, from its f64 texels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TextureFacts {
    /// Largest difference of neighbouring texels (wrapping) within a level, any axis/channel.
    pub step: f64,
    /// Largest `Δx_l·W_l + Δy_l·H_l` over levels: the bilinear result moves at most this much
    /// per unit of `u` and `v` error each.
    pub lipschitz: f64,
    /// Largest `max − min` over two adjacent levels, per channel: `|V_l − V_{l+1}|` at most.
    pub level_step: f64,
}

pub fn texture_facts(t: &MipTexture) -> TextureFacts {
    let lv = t.levels();
    let mut step: f64 = 0.0;
    let mut lip: f64 = 0.0;
    let mut range = Vec::new();
    for l in lv {
        let (mut dx, mut dy): (f64, f64) = (0.0, 0.0);
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for y in 0..l.height {
            for x in 0..l.width {
                let a = l.texels[y * l.width + x];
                let r = l.texels[y * l.width + (x + 1) % l.width];
                let d = l.texels[((y + 1) % l.height) * l.width + x];
                for c in 0..3 {
                    dx = dx.max((a[c] - r[c]).abs());
                    dy = dy.max((a[c] - d[c]).abs());
                    lo[c] = lo[c].min(a[c]);
                    hi[c] = hi[c].max(a[c]);
                }
            }
        }
        step = step.max(dx).max(dy);
        lip = lip.max(dx * l.width as f64 + dy * l.height as f64);
        range.push((lo, hi));
    }
    let mut level_step: f64 = 0.0;
    for w in range.windows(2) {
        for c in 0..3 {
            level_step = level_step.max(w[0].1[c].max(w[1].1[c]) - w[0].0[c].min(w[1].0[c]));
        }
    }
    TextureFacts {
        step,
        // A constant texture (any 1×1 one) has no slope and no step between levels, which
        // would leave the errors of `uv` and of the footprint unconstrained (and `∞ · 0` a
        // NaN) and their precision search without a floor (E0801 "needs 65 bits"): small
        // positive figures keep them at a few bits. Larger figures than the true ones are
        // sound.
        lipschitz: lip.max(MIN_SLOPE),
        level_step: level_step.max(MIN_SLOPE),
    }
}

/// The least [`TextureFacts::lipschitz`] (per unit of `u` and `v`) and
/// [`TextureFacts::level_step`] a texture is given.
const MIN_SLOPE: f64 = 1.0 / 256.0;

/// `(prop, local)` of a lookup at `fd` bits: `e_uv` the bound of `uv`, `footprint` that of
/// `fw` (`None`: no footprint, the finest level).
///
/// The meaning `f(uv, λ)` is continuous: bilinear interpolation with wrapping is continuous
/// in `uv` across texel and texture edges, and the trilinear blend `(1 − t)·V_L + t·V_{L+1}`
/// is continuous across integer `λ` (there `t → 1` meets `t = 0` of the next level) and at
/// the clamps. So the floors in `i` and `L` need no marginal pixels: `|f(uv', λ') − f(uv,
/// λ)| ≤ e_uv·Lip + |λ' − λ|·ΔV` with `Lip = max_l(Δx_l·W_l + Δy_l·H_l)` and `ΔV` the
/// largest range of two adjacent levels ([`TextureFacts`], from the bound texture). The
/// machine's own steps are `local`: texel rounding, floored weights, blend roundings, `t`'s
/// polynomial, mantissa floor and roundings (times `ΔV`), the scale `1/D` and the final
/// rounding.
pub fn sample_error(
    t: &SampleTable,
    facts: &TextureFacts,
    e_uv: f64,
    footprint: Option<f64>,
    fd: u8,
) -> (f64, f64) {
    let ulp = |f: u8| exp2(-(f as i32));
    // Per level: texel rounding, the two floored weights, two blend roundings (code units:
    // divided by D); the constant 1/D's own error on a result of at most D·(1 + ε).
    let d = t.d as f64;
    let q = t.quant_error;
    let level = q + 2.0 * ulp(t.k) * (facts.step + 2.0 * q) + 2.0 * ulp(t.bf) / d;
    let scale = if t.d == 1 {
        0.0
    } else {
        (d + 1.0) * (t.cd as f64 * exp2(-(t.m as i32)) - 1.0 / d).abs()
    };
    let mut prop = e_uv * facts.lipschitz;
    let mut local = level + 0.5 * ulp(fd) + scale;
    if let Some(e_fw) = footprint {
        // m moves by at most max(W₀, H₀)·e_fw; λ = log2 m (clamped) by |Δm|/((1 − |Δm|)·ln 2).
        let (w0, h0) = t.size_log(0);
        let dm = exp2(w0.max(h0) as i32) * e_fw;
        let dl = if dm < 0.5 {
            dm / ((1.0 - dm) * std::f64::consts::LN_2)
        } else {
            f64::INFINITY
        };
        prop += dl * facts.level_step;
        // t: the mantissa floored to kt bits, the polynomial, its quantized coefficients
        // (≤ ½ ulp each, times f^j ≤ 1), n − 1 Horner roundings (each times f ≤ 1) and t's.
        let n = t.coeffs.len() as f64;
        let e_t = ulp(t.kt) / std::f64::consts::LN_2
            + t.poly_error
            + n * 0.5 * ulp(t.hc)
            + (n - 1.0) * 0.5 * ulp(t.hc)
            + 0.5 * ulp(t.kt);
        local += e_t * facts.level_step;
    }
    (prop, local)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_polynomials_are_within_their_stated_errors() {
        for (poly, bound) in POLYS {
            let worst = (0..=200_000)
                .map(|i| {
                    let f = i as f64 / 200_000.0;
                    let p = f * poly.iter().rev().fold(0.0, |h, &a| a + f * h);
                    (p - (1.0 + f).log2()).abs()
                })
                .fold(0.0, f64::max);
            // Within the bound, and the bound not loose by more than 10 %.
            assert!(worst < bound && worst > bound / 1.1, "{worst} vs {bound}");
        }
    }

    /// The exact semantics against the f64 meaning on quantized inputs, within the stated
    /// bound (uv and footprint errors = their quantization), at the 64×64 test pattern (an
    /// 8-bit image: code units) and at a texture of arbitrary values (`D = 1`).
    #[test]
    fn the_exact_lookup_is_within_its_bound_of_the_meaning() {
        let odd = MipTexture::new(
            16,
            8,
            (0..128)
                .map(|i| {
                    let x = (i as f64 * 0.618_034).fract();
                    [x, 1.0 - x, (x * 7.3).fract()]
                })
                .collect(),
        )
        .unwrap();
        for tex in [MipTexture::test_pattern(64, 64), odd] {
            let tex = Arc::new(tex);
            let t = SampleTable::new(tex.clone(), 9);
            let facts = texture_facts(&tex);
            let (fu, ff, fd) = (20u8, 20u8, 12u8);
            let q = |x: f64, f: u8| (x * exp2(f as i32) + 0.5).floor() as i128;
            let e_in = 0.5 * exp2(-20);
            let (prop, local) = sample_error(&t, &facts, e_in, Some(e_in), fd);
            let bound = prop + local;
            let mut rng = crate::interp::Rng::new(7);
            let mut worst: f64 = 0.0;
            for i in 0..3000 {
                let uv = [rng.unit(), rng.unit()];
                // Footprints across every level, and exact powers of two (level edges).
                let fw = if i % 10 == 0 {
                    [exp2(-((i / 10) % 8)), 0.0]
                } else {
                    [0.3 * rng.unit().powi(3), 0.3 * rng.unit().powi(3)]
                };
                let (uq, fq) = ([q(uv[0], fu), q(uv[1], fu)], [q(fw[0], ff), q(fw[1], ff)]);
                let got = eval(&t, uq, fu, Some((fq, ff)), fd);
                let want = tex.sample(uv, fw);
                for c in 0..3 {
                    let e = (got[c] as f64 * exp2(-(fd as i32)) - want[c]).abs();
                    worst = worst.max(e);
                    assert!(e <= bound, "{uv:?} {fw:?}: {e} > {bound} ({:?})", t);
                }
            }
            // Not vacuous: the bound is within a few times what the inputs show.
            assert!(worst > bound / 8.0, "{worst} vs {bound}");
        }
    }

    #[test]
    fn parity_slots_hold_the_two_corners() {
        // 8 texels, 4 fraction bits of u: u = 0 is between texel 7 (left) and 0.
        let c = axis_coords(0, 4, 3, 4).unwrap();
        // i = 7 (odd): odd half 3, even corner 0 (wrapped); weight of the odd slot (left) ½.
        assert_eq!((c.even, c.odd, c.w1), (0, 3, 8));
        // u = 5/16: x = 2.5 − 0.5 = 2: i = 2, fx = 0: the even slot has all the weight.
        let c = axis_coords(5, 4, 3, 4).unwrap();
        assert_eq!((c.even, c.odd, c.w1), (1, 1, 0));
    }
}
