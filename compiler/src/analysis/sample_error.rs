//! The error bound of a texture lookup against its f64 meaning (the lookup's exact meaning is
//! [`super::sample`]'s), and the textures bound for the analysis: per texture parameter its
//! lookup's constants and the Lipschitz facts of its texels the bound is made of.

use std::sync::Arc;

use super::format::exp2;
use super::sample::SampleTable;
use crate::interp::MipTexture;

/// A texture bound to a parameter: its lookup's constants (made once per binding) and its
/// [`TextureFacts`].
#[derive(Debug, Clone, PartialEq)]
pub struct BoundTexture {
    pub table: Arc<SampleTable>,
    pub facts: TextureFacts,
}

/// The bound textures by surface parameter (`None`: not a texture, or none bound).
pub type BoundTextures = Vec<Option<BoundTexture>>;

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
    use crate::analysis::sample::eval;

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
}
