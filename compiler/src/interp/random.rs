//! Per-pixel inputs drawn from a surface's declarations, as validation (docs/design.md
//! "Validation") defines them: varyings uniform within their declared ranges (`unit` ones
//! uniform on the sphere, `length in [a, b]` ones a uniform direction times a length uniform
//! in `[a, b]`), `screen` uniform over the screen, `depth` uniform in [0, 1], derivatives of
//! `perspective` varyings uniform within what a frame's clamped derivative numerators let
//! through at the pixel's denominator ([`derivative_reach`]); plus the corners of the
//! declared ranges. One
//! generator serves the validator, the backends' tests and the benchmarks, so they all test
//! on the same distribution. Deterministic for a seed (a SplitMix64 stream: no dependency).

use super::InputLayout;
use crate::ir::{ParamKind, ParamRange, Surface, View};

/// A varying without a declared range is drawn from this interval (the compiler's machine
/// backend rejects such a varying; the interpreter and the JIT still run it).
pub const UNDECLARED_RANGE: (f64, f64) = (-1.0, 1.0);

/// The clamp of a `perspective` varying's derivative numerators `∂u·q²` (docs/language.md):
/// at `q = 1` a texture coordinate changes by at most this much per pixel.
pub const DERIVATIVE_BOUND: f64 = 0.01;

/// The largest ratio of eye-space depths within one primitive (deeper ones are split), so a
/// perspective varying's shared denominator lies in `[1/DEPTH_RATIO, 1]`.
pub const DEPTH_RATIO: f64 = 4.0;

/// The denominator a pixel at `depth` gets in validation: the whole range
/// `[1/DEPTH_RATIO, 1]`, so that the range corners reach both ends.
pub fn denominator_of(depth: f64) -> f64 {
    let lo = 1.0 / DEPTH_RATIO;
    lo + (1.0 - lo) * depth.clamp(0.0, 1.0)
}

/// The largest `|∂u|` a derivative numerator within `±DERIVATIVE_BOUND` gives at denominator
/// `q` (`DERIVATIVE_BOUND / q²`): 0.16 at the smallest `q`.
pub fn derivative_reach(q: f64) -> f64 {
    DERIVATIVE_BOUND / (q * q)
}

/// The most corner pixels [`InputSampler::corners`] makes.
pub const MAX_CORNERS: usize = 4096;

/// One pixel's inputs, owned (see [`super::PixelInputs`] for the borrowed form).
#[derive(Debug, Clone, PartialEq)]
pub struct PixelSample {
    pub varyings: Vec<f64>,
    pub screen: [f64; 2],
    pub depth: f64,
    pub derivatives: Vec<f64>,
}

impl PixelSample {
    pub fn inputs(&self, view: View) -> super::PixelInputs<'_> {
        super::PixelInputs {
            varyings: &self.varyings,
            screen: self.screen,
            depth: self.depth,
            view,
            derivatives: &self.derivatives,
        }
    }

    /// Moves the pixel to `depth`, its derivatives scaled with the reach there, so that they
    /// stay within what clamped derivative numerators let through ([`derivative_reach`]).
    pub fn set_depth(&mut self, depth: f64) {
        let scale =
            derivative_reach(denominator_of(depth)) / derivative_reach(denominator_of(self.depth));
        for d in &mut self.derivatives {
            *d *= scale;
        }
        self.depth = depth;
    }

    /// This pixel with every input rounded to the nearest f32, as the JIT's planes hold it:
    /// comparing a backend that reads f32 with the f64 oracle starts from the same values.
    pub fn rounded_to_f32(&self) -> PixelSample {
        let r = |x: f64| x as f32 as f64;
        PixelSample {
            varyings: self.varyings.iter().copied().map(r).collect(),
            screen: self.screen.map(r),
            depth: r(self.depth),
            derivatives: self.derivatives.iter().copied().map(r).collect(),
        }
    }
}

/// SplitMix64: small, fast and good enough to spread test inputs.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed ^ 0x9E37_79B9_7F4A_7C15)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [lo, hi].
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// Uniform in `0..n` (`n > 0`; the modulo bias is negligible for test-sized `n`).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n.max(1) as u64) as usize
    }

    /// True with probability `p`.
    pub fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }

    /// A direction uniform on the sphere (n = 3) or circle (n = 2).
    pub fn direction(&mut self, n: usize) -> Vec<f64> {
        loop {
            let v: Vec<f64> = (0..n).map(|_| self.range(-1.0, 1.0)).collect();
            let len2: f64 = v.iter().map(|x| x * x).sum();
            if len2 > 1e-6 && len2 <= 1.0 {
                let len = len2.sqrt();
                return v.into_iter().map(|x| x / len).collect();
            }
        }
    }
}

/// Draws pixel inputs for one surface.
#[derive(Debug, Clone)]
pub struct InputSampler<'s> {
    surface: &'s Surface,
    layout: InputLayout,
    view: View,
}

impl<'s> InputSampler<'s> {
    pub fn new(surface: &'s Surface, view: View) -> Self {
        InputSampler {
            surface,
            layout: InputLayout::of(surface),
            view,
        }
    }

    pub fn layout(&self) -> &InputLayout {
        &self.layout
    }

    /// One random pixel.
    pub fn random(&self, rng: &mut Rng) -> PixelSample {
        let mut varyings = Vec::with_capacity(self.layout.varying_len);
        for p in &self.surface.params {
            if p.kind != ParamKind::Varying {
                continue;
            }
            let n = p.ty.components();
            match p.range {
                Some(ParamRange::Interval { lo, hi }) => {
                    varyings.extend((0..n).map(|_| rng.range(lo, hi)))
                }
                Some(ParamRange::Unit) if n > 1 => varyings.extend(rng.direction(n)),
                Some(ParamRange::Length { lo, hi }) if n > 1 => {
                    let len = rng.range(lo, hi);
                    varyings.extend(rng.direction(n).into_iter().map(|x| x * len));
                }
                _ => {
                    let (lo, hi) = UNDECLARED_RANGE;
                    varyings.extend((0..n).map(|_| rng.range(lo, hi)))
                }
            }
        }
        // Drawn as fractions of the reach, which the depth (drawn after them) sets: every
        // derivative a frame's clamped numerators let through at the pixel's denominator.
        let fractions: Vec<f64> = (0..self.layout.derivative_len)
            .map(|_| rng.range(-1.0, 1.0))
            .collect();
        let screen = [
            rng.range(0.0, self.view.width as f64),
            rng.range(0.0, self.view.height as f64),
        ];
        let depth = rng.unit();
        let reach = derivative_reach(denominator_of(depth));
        PixelSample {
            varyings,
            screen,
            depth,
            derivatives: fractions.into_iter().map(|f| f * reach).collect(),
        }
    }

    /// `count` random pixels from `seed`.
    pub fn random_many(&self, seed: u64, count: usize) -> Vec<PixelSample> {
        let mut rng = Rng::new(seed);
        (0..count).map(|_| self.random(&mut rng)).collect()
    }

    /// The corners of the declared ranges: every combination of each varying component's
    /// ends (for `unit` vectors the ± axis directions; for `length in [a, b]` the axes at
    /// both lengths), `depth` at 0 and 1, `screen` at the screen's corner pixel centers.
    /// Derivatives are zero. At most [`MAX_CORNERS`] pixels: past that, the combinations
    /// are taken in order and the rest dropped.
    pub fn corners(&self) -> Vec<PixelSample> {
        // Per varying parameter, the list of its extreme values.
        let choices: Vec<Vec<Vec<f64>>> = self
            .surface
            .params
            .iter()
            .filter(|p| p.kind == ParamKind::Varying)
            .map(|p| extremes(p.range, p.ty.components()))
            .collect();
        let (w, h) = (self.view.width as f64, self.view.height as f64);
        let screens = [
            [0.5, 0.5],
            [w - 0.5, 0.5],
            [0.5, h - 0.5],
            [w - 0.5, h - 0.5],
        ];
        let mut out = Vec::new();
        let mut index = vec![0usize; choices.len()];
        'outer: loop {
            for (k, depth) in [0.0, 1.0].into_iter().enumerate() {
                if out.len() >= MAX_CORNERS {
                    break 'outer;
                }
                let varyings = index.iter().zip(&choices).flat_map(|(&i, c)| c[i].clone());
                out.push(PixelSample {
                    varyings: varyings.collect(),
                    screen: screens[(out.len() / 2 + k) % screens.len()],
                    depth,
                    derivatives: vec![0.0; self.layout.derivative_len],
                });
            }
            // The next combination, odometer style.
            let mut digit = 0;
            loop {
                if digit == index.len() {
                    break 'outer;
                }
                index[digit] += 1;
                if index[digit] < choices[digit].len() {
                    break;
                }
                index[digit] = 0;
                digit += 1;
            }
        }
        out
    }

    /// Corners one varying at a time: each varying at each of its extreme values (as in
    /// [`InputSampler::corners`]) with every other input random; then the screen's corner
    /// pixel centers at `depth` 0 and 1. Linear in the number of varyings, where
    /// [`InputSampler::corners`] is their product.
    pub fn corners_one_at_a_time(&self, rng: &mut Rng) -> Vec<PixelSample> {
        let mut out = Vec::new();
        for (p, offset) in self.surface.params.iter().zip(&self.layout.varying_offsets) {
            let Some(at) = *offset else { continue };
            let n = p.ty.components();
            for corner in extremes(p.range, n) {
                let mut px = self.random(rng);
                px.varyings[at..at + n].copy_from_slice(&corner);
                out.push(px);
            }
        }
        let (w, h) = (self.view.width as f64, self.view.height as f64);
        for screen in [[0.5, 0.5], [w - 0.5, h - 0.5], [0.5, h - 0.5]] {
            for depth in [0.0, 1.0] {
                let mut px = self.random(rng);
                px.screen = screen;
                px.set_depth(depth);
                out.push(px);
            }
        }
        out
    }
}

/// The extreme values of a varying of `n` components with this declared range: every
/// combination of each component's ends; for `unit` vectors the ± axis directions; for
/// `length in [a, b]` the axes at both lengths.
fn extremes(range: Option<ParamRange>, n: usize) -> Vec<Vec<f64>> {
    let axes = |scale: f64| -> Vec<Vec<f64>> {
        (0..n)
            .flat_map(|i| {
                [scale, -scale].map(|s| {
                    let mut v = vec![0.0; n];
                    v[i] = s;
                    v
                })
            })
            .collect()
    };
    match range {
        Some(ParamRange::Unit) if n > 1 => axes(1.0),
        Some(ParamRange::Length { lo, hi }) if n > 1 => {
            let mut v = axes(lo);
            v.extend(axes(hi));
            v
        }
        range => {
            let (lo, hi) = match range {
                Some(ParamRange::Interval { lo, hi }) => (lo, hi),
                _ => UNDECLARED_RANGE,
            };
            (0..1usize << n)
                .map(|bits| {
                    (0..n)
                        .map(|i| if bits >> i & 1 == 1 { hi } else { lo })
                        .collect()
                })
                .collect()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::builder::Builder;
    use crate::ir::{Expr, Param, Type};
    use crate::span::Span;

    fn surface(params: Vec<Param>) -> Surface {
        let mut b = Builder::new(params);
        let out = b.emit(Expr::Param(0), Span::default());
        b.finish("s".into(), Span::default(), Type::Vec3, out)
    }

    fn varying(ty: Type, range: Option<ParamRange>) -> Param {
        Param {
            name: "v".into(),
            span: Span::default(),
            kind: ParamKind::Varying,
            ty,
            range,
            perspective: false,
            default: None,
        }
    }

    #[test]
    fn draws_respect_declared_ranges() {
        let s = surface(vec![
            varying(Type::Vec3, Some(ParamRange::Unit)),
            varying(Type::Vec3, Some(ParamRange::Length { lo: 0.5, hi: 1.5 })),
            varying(Type::Float, Some(ParamRange::Interval { lo: 2.0, hi: 3.0 })),
        ]);
        let sampler = InputSampler::new(&s, View::default());
        for px in sampler.random_many(7, 2000) {
            let len = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
            assert!((len(&px.varyings[0..3]) - 1.0).abs() < 1e-12);
            let l = len(&px.varyings[3..6]);
            assert!((0.5..=1.5).contains(&l), "{l}");
            assert!((2.0..=3.0).contains(&px.varyings[6]));
            assert!((0.0..=1280.0).contains(&px.screen[0]));
            assert!((0.0..=1.0).contains(&px.depth));
        }
    }

    #[test]
    fn corners_enumerate_every_combination_of_ends() {
        let s = surface(vec![
            varying(Type::Vec2, Some(ParamRange::Interval { lo: -1.0, hi: 1.0 })),
            varying(Type::Vec3, Some(ParamRange::Unit)),
        ]);
        let corners = InputSampler::new(&s, View::default()).corners();
        // 4 ends of the vec2 × 6 axis directions × 2 depths.
        assert_eq!(corners.len(), 4 * 6 * 2);
        assert!(
            corners
                .iter()
                .any(|c| c.varyings == [1.0, -1.0, 0.0, 0.0, -1.0])
        );
        assert!(corners.iter().all(|c| c.depth == 0.0 || c.depth == 1.0));
    }

    #[test]
    fn one_at_a_time_corners_put_each_varying_at_each_end() {
        let s = surface(vec![
            varying(Type::Vec2, Some(ParamRange::Interval { lo: -1.0, hi: 2.0 })),
            varying(Type::Vec3, Some(ParamRange::Length { lo: 0.5, hi: 1.5 })),
        ]);
        let sampler = InputSampler::new(&s, View::default());
        let corners = sampler.corners_one_at_a_time(&mut Rng::new(1));
        // 4 ends of the vec2 + 12 axis points of the vec3, then 3 screen corners × 2 depths.
        assert_eq!(corners.len(), 4 + 12 + 6);
        assert!(corners[..4].iter().any(|c| c.varyings[..2] == [2.0, -1.0]));
        // While the vec2 sits at its ends, the vec3 is a random draw of its declared length.
        let len = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!(
            corners[..4]
                .iter()
                .all(|c| (0.5..=1.5).contains(&len(&c.varyings[2..])))
        );
        assert!(
            corners[4..16]
                .iter()
                .any(|c| c.varyings[2..] == [0.0, -1.5, 0.0])
        );
        assert_eq!(corners[16].screen, [0.5, 0.5]);
        assert_eq!(
            (corners[20].screen, corners[21].depth),
            ([0.5, 1023.5], 1.0)
        );
    }

    #[test]
    fn rounding_to_f32_rounds_every_input() {
        let s = surface(vec![varying(Type::Vec3, None)]);
        let px = InputSampler::new(&s, View::default()).random(&mut Rng::new(9));
        let r = px.rounded_to_f32();
        assert_ne!(r, px);
        assert_eq!(r.rounded_to_f32(), r);
        assert_eq!(r.depth, px.depth as f32 as f64);
    }

    #[test]
    fn a_seed_gives_the_same_pixels() {
        let s = surface(vec![varying(Type::Vec3, None)]);
        let sampler = InputSampler::new(&s, View::default());
        assert_eq!(sampler.random_many(3, 10), sampler.random_many(3, 10));
        assert_ne!(sampler.random_many(3, 10), sampler.random_many(4, 10));
    }
}

#[cfg(test)]
mod derivative_tests {
    use super::*;
    use crate::ir::builder::Builder;
    use crate::ir::{Expr, Param, Type};
    use crate::span::Span;

    #[test]
    fn derivatives_reach_what_clamped_numerators_let_through() {
        let p = Param {
            name: "uv".into(),
            span: Span::default(),
            kind: ParamKind::Varying,
            ty: Type::Vec2,
            range: Some(ParamRange::Interval { lo: 0.0, hi: 1.0 }),
            perspective: true,
            default: None,
        };
        let mut b = Builder::new(vec![p]);
        let out = b.emit(Expr::Param(0), Span::default());
        let s = b.finish("s".into(), Span::default(), Type::Vec2, out);
        let sampler = InputSampler::new(&s, View::default());
        let mut widest = 0.0f64;
        let mut rng = Rng::new(3);
        let corners = sampler.corners_one_at_a_time(&mut rng);
        for px in sampler.random_many(7, 4000).into_iter().chain(corners) {
            let q = denominator_of(px.depth);
            for d in &px.derivatives {
                // Within the clamp of the numerator `∂u·q²`, at this pixel's `q`.
                assert!((d * q * q).abs() <= DERIVATIVE_BOUND * (1.0 + 1e-12));
                widest = widest.max(d.abs());
            }
        }
        // Up to 16× the bound at q near 1/4 (the analysis must cover it: a `fwidth` there
        // missed its bound by 28 LSB when it assumed ±0.01).
        assert!(widest > 10.0 * DERIVATIVE_BOUND, "{widest}");
        assert!(widest <= DERIVATIVE_BOUND * DEPTH_RATIO * DEPTH_RATIO);
    }
}
