//! `sample(tex, uv)` on the machine: what a lookup would cost, and the refusal until it is
//! lowered (LANGUAGE.md "Image textures").
//!
//! A SIMD array cannot index memory by a per-pixel address; the only lookup it has is a
//! broadcast: the controller sends every texel's address and color as constants, and each
//! pixel compares the address with the one it needs and keeps the color on a match. Per
//! texel that is one compare of the address (`a` bits, against a constant: `a` clocks plus
//! one to set the carry) and one enable-masked copy of the color (3 channels of `c` bits:
//! `3c` clocks, plus the enable write), so a lookup of one level costs about
//! `texels · (a + 3c + 2)` clocks, independent of the pixel count — [`broadcast_clocks`].
//! Bilinear filtering multiplies that by 4 (four neighbours per pixel, each its own compare;
//! a shared compare on the 2×2 block address halves it) and trilinear by 2 more (two levels),
//! plus the blend's products.
//!
//! Not done yet: the machine program does not receive the texture's texels (the binding holds
//! only its id), and neither the exact evaluator nor the analysis models a lookup whose
//! address comes from a computed `uv` (they treat `sample` as an input). [`refuse`] says so
//! at the `sample`, before analysis, with the cost of the lookup it would need.

use crate::diag::{Code, Diagnostic};
use crate::ir::{Builtin, Expr, Surface};

/// Clocks of one broadcast lookup over `texels` texels with `address_bits`-bit addresses and
/// `channel_bits` bits per color channel (3 channels): per texel, a compare with a constant,
/// the enable write, three masked copies and the enable reset.
pub fn broadcast_clocks(texels: u64, address_bits: u32, channel_bits: u32) -> u64 {
    texels * (u64::from(address_bits) + 1 + 1 + 3 * u64::from(channel_bits) + 1)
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

/// An error at the first `sample` of `surface`, if it has one: lookups are not lowered yet.
pub fn refuse(surface: &Surface) -> Option<Diagnostic> {
    let (h, _) = surface.values.iter().find(|(_, v)| {
        matches!(
            v.expr,
            Expr::Call {
                fun: Builtin::Sample,
                ..
            }
        )
    })?;
    // The paper's case: one 64×64 MIP-mapped texture, 8-bit channels, nearest texel per level.
    let texels = mip_texels(64, 64);
    let clocks = broadcast_clocks(texels, 13, 8);
    Some(
        Diagnostic::new(
            Code::NotOnMachine,
            surface.values.span(h),
            "`sample` cannot run on the machine yet: the microcode backend does not lower texture lookups",
        )
        .with_label("a broadcast lookup")
        .with_note(format!(
            "on a SIMD array a lookup broadcasts every texel: a 64×64 MIP chain is {texels} texels, \
             about {clocks} clocks per region for the nearest texel of each level (×4 bilinear, ×8 trilinear)"
        ))
        .with_note("the interpreter and the JIT run this shader; `ppsl build --emit microcode` does not"),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_64_by_64_chain_and_its_broadcast() {
        assert_eq!(mip_texels(64, 64), 4096 + 1024 + 256 + 64 + 16 + 4 + 1);
        assert_eq!(mip_texels(4, 1), 4 + 2 + 1);
        // 13-bit addresses (the chain's 5,461 texels), 8-bit channels: 40 clocks a texel.
        assert_eq!(broadcast_clocks(5461, 13, 8), 5461 * 40);
    }
}
