//! Textures as the interpreter samples them: the one meaning of `sample`. A [`MipTexture`]
//! is a box-filtered MIP chain; a lookup wraps `uv` into [0, 1)², filters bilinearly within
//! a level (texel centers at `(i + 0.5) / width`) and linearly between the two levels around
//! the level of detail `λ = log2(max(footprint.x · width, footprint.y · height))` (clamped to
//! the chain; a zero footprint, or none, is the finest level).

use crate::ir::binding::TextureId;

/// Where `sample` looks textures up.
pub trait TextureSource {
    /// The filtered color of texture `texture` at `uv` for a pixel footprint of `footprint`
    /// (`fwidth(uv)`; `[0, 0]` for the finest level). An unknown texture is black.
    fn sample(&self, texture: TextureId, uv: [f64; 2], footprint: [f64; 2]) -> [f64; 3];
}

/// No textures at all: every lookup is black.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoTextures;

impl TextureSource for NoTextures {
    fn sample(&self, _: TextureId, _: [f64; 2], _: [f64; 2]) -> [f64; 3] {
        [0.0; 3]
    }
}

/// A texture table indexed by [`TextureId`].
#[derive(Debug, Clone, Default)]
pub struct TextureTable {
    pub textures: Vec<MipTexture>,
}

impl TextureSource for TextureTable {
    fn sample(&self, texture: TextureId, uv: [f64; 2], footprint: [f64; 2]) -> [f64; 3] {
        self.textures
            .get(texture.0 as usize)
            .map_or([0.0; 3], |t| t.sample(uv, footprint))
    }
}

/// One level of a MIP chain: RGB texels, row-major, row 0 at `v = 0`.
#[derive(Debug, Clone, PartialEq)]
pub struct MipLevel {
    pub width: usize,
    pub height: usize,
    pub texels: Vec<[f64; 3]>,
}

impl MipLevel {
    fn texel(&self, x: usize, y: usize) -> [f64; 3] {
        self.texels[y * self.width + x]
    }

    /// The next coarser level: each texel the mean of (up to) 2×2 texels of this one.
    fn halved(&self) -> MipLevel {
        let (w, h) = ((self.width / 2).max(1), (self.height / 2).max(1));
        let mut texels = Vec::with_capacity(w * h);
        for y in 0..h {
            for x in 0..w {
                let xs = [(2 * x).min(self.width - 1), (2 * x + 1).min(self.width - 1)];
                let ys = [
                    (2 * y).min(self.height - 1),
                    (2 * y + 1).min(self.height - 1),
                ];
                let mut sum = [0.0; 3];
                for &sy in &ys {
                    for &sx in &xs {
                        let t = self.texel(sx, sy);
                        for c in 0..3 {
                            sum[c] += t[c];
                        }
                    }
                }
                texels.push(sum.map(|s| s * 0.25));
            }
        }
        MipLevel {
            width: w,
            height: h,
            texels,
        }
    }

    /// Bilinear lookup with wrapping addressing.
    pub fn bilinear(&self, uv: [f64; 2]) -> [f64; 3] {
        let axis = |t: f64, size: usize| {
            let t = if t.is_finite() { t - t.floor() } else { 0.0 };
            let x = t * size as f64 - 0.5;
            let x0 = x.floor();
            let frac = x - x0;
            let i0 = (x0 as i64).rem_euclid(size as i64) as usize;
            let i1 = (x0 as i64 + 1).rem_euclid(size as i64) as usize;
            (i0, i1, frac)
        };
        let (x0, x1, fx) = axis(uv[0], self.width);
        let (y0, y1, fy) = axis(uv[1], self.height);
        let (a, b) = (self.texel(x0, y0), self.texel(x1, y0));
        let (c, d) = (self.texel(x0, y1), self.texel(x1, y1));
        std::array::from_fn(|i| {
            let top = a[i] + fx * (b[i] - a[i]);
            let bottom = c[i] + fx * (d[i] - c[i]);
            top + fy * (bottom - top)
        })
    }
}

/// A texture with its MIP chain, down to 1×1.
#[derive(Debug, Clone, PartialEq)]
pub struct MipTexture {
    levels: Vec<MipLevel>,
}

impl MipTexture {
    /// Builds the chain from level 0 (`width · height` RGB texels, row-major).
    pub fn new(width: usize, height: usize, texels: Vec<[f64; 3]>) -> Result<Self, String> {
        if width == 0 || height == 0 {
            return Err(format!("a texture of size {width}×{height}"));
        }
        if texels.len() != width * height {
            return Err(format!(
                "a {width}×{height} texture needs {} texels, got {}",
                width * height,
                texels.len()
            ));
        }
        let mut levels = vec![MipLevel {
            width,
            height,
            texels,
        }];
        while let Some(last) = levels.last()
            && (last.width > 1 || last.height > 1)
        {
            let next = last.halved();
            levels.push(next);
        }
        Ok(MipTexture { levels })
    }

    /// The default test texture (the CLI binds it to a texture with no `--texture`): a
    /// `width × height` colored checker of 8 × 8 squares over gradients — red rises with `x`
    /// (`255·x/(width − 1)`), green with `y`, blue is 224 on the light squares and 32 on the
    /// dark ones; every channel an 8-bit code divided by 255, like a decoded PNG.
    pub fn test_pattern(width: usize, height: usize) -> MipTexture {
        let (w, h) = (width.max(1), height.max(1));
        let (cw, ch) = ((w / 8).max(1), (h / 8).max(1));
        let code = |c: usize| c as f64 / 255.0;
        let texels = (0..h)
            .flat_map(|y| {
                (0..w).map(move |x| {
                    let light = (x / cw + y / ch) % 2 == 0;
                    [
                        code(x * 255 / (w - 1).max(1)),
                        code(y * 255 / (h - 1).max(1)),
                        code(if light { 224 } else { 32 }),
                    ]
                })
            })
            .collect();
        MipTexture::new(w, h, texels).expect("a nonempty pattern")
    }

    pub fn levels(&self) -> &[MipLevel] {
        &self.levels
    }

    /// The level of detail for a footprint, clamped to `[0, levels − 1]`.
    pub fn level_of_detail(&self, footprint: [f64; 2]) -> f64 {
        let base = &self.levels[0];
        let texels =
            (footprint[0].abs() * base.width as f64).max(footprint[1].abs() * base.height as f64);
        let lambda = texels.log2();
        if lambda.is_nan() || lambda <= 0.0 {
            0.0
        } else {
            lambda.min((self.levels.len() - 1) as f64)
        }
    }

    /// The filtered color at `uv` for `footprint` (see the module doc).
    pub fn sample(&self, uv: [f64; 2], footprint: [f64; 2]) -> [f64; 3] {
        let lod = self.level_of_detail(footprint);
        let fine = lod.floor() as usize;
        let t = lod - fine as f64;
        let a = self.levels[fine].bilinear(uv);
        if t == 0.0 {
            return a;
        }
        let b = self.levels[fine + 1].bilinear(uv);
        std::array::from_fn(|i| a[i] + t * (b[i] - a[i]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Red, green / blue, white.
    fn two_by_two() -> MipTexture {
        MipTexture::new(
            2,
            2,
            vec![
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 0.0, 1.0],
                [1.0, 1.0, 1.0],
            ],
        )
        .unwrap()
    }

    #[test]
    fn texel_centers_give_texels() {
        let t = two_by_two();
        assert_eq!(t.sample([0.25, 0.25], [0.0, 0.0]), [1.0, 0.0, 0.0]);
        assert_eq!(t.sample([0.75, 0.25], [0.0, 0.0]), [0.0, 1.0, 0.0]);
        assert_eq!(t.sample([0.25, 0.75], [0.0, 0.0]), [0.0, 0.0, 1.0]);
        assert_eq!(t.sample([0.75, 0.75], [0.0, 0.0]), [1.0, 1.0, 1.0]);
        // Wrapping: one period away is the same texel.
        assert_eq!(t.sample([1.25, -0.75], [0.0, 0.0]), [1.0, 0.0, 0.0]);
    }

    #[test]
    fn between_texels_is_bilinear_and_wraps() {
        let t = two_by_two();
        // Halfway between red and green.
        assert_eq!(t.sample([0.5, 0.25], [0.0, 0.0]), [0.5, 0.5, 0.0]);
        // At u = 0 the neighbours are texel 1 (wrapped) and texel 0.
        assert_eq!(t.sample([0.0, 0.25], [0.0, 0.0]), [0.5, 0.5, 0.0]);
        // The corner between all four.
        assert_eq!(t.sample([0.5, 0.5], [0.0, 0.0]), [0.5, 0.5, 0.5]);
    }

    #[test]
    fn footprints_choose_levels() {
        let t = two_by_two();
        assert_eq!(t.levels().len(), 2);
        assert_eq!(t.levels()[1].texels, vec![[0.5, 0.5, 0.5]]);
        // Half a texture per pixel is one texel: level 0.
        assert_eq!(t.level_of_detail([0.5, 0.5]), 0.0);
        assert_eq!(t.sample([0.25, 0.25], [0.5, 0.1]), [1.0, 0.0, 0.0]);
        // A whole texture per pixel is level 1, and beyond clamps to it.
        assert_eq!(t.level_of_detail([1.0, 0.0]), 1.0);
        assert_eq!(t.sample([0.25, 0.25], [1.0, 1.0]), [0.5, 0.5, 0.5]);
        assert_eq!(t.sample([0.25, 0.25], [8.0, 8.0]), [0.5, 0.5, 0.5]);
        // Between: λ = log2(1.5), linear between the levels.
        let lod = 1.5f64.log2();
        let s = t.sample([0.25, 0.25], [0.75, 0.0]);
        assert!((s[0] - (1.0 + lod * (0.5 - 1.0))).abs() < 1e-15);
        assert!((s[1] - lod * 0.5).abs() < 1e-15);
    }

    #[test]
    fn rejects_bad_sizes() {
        assert!(MipTexture::new(0, 1, vec![]).is_err());
        assert!(MipTexture::new(2, 2, vec![[0.0; 3]; 3]).is_err());
        let odd = MipTexture::new(3, 1, vec![[1.0; 3]; 3]).unwrap();
        assert_eq!(odd.levels().len(), 2);
        assert_eq!(odd.sample([0.3, 0.9], [1.0, 1.0]), [1.0; 3]);
    }
}
