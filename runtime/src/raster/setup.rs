//! The integer setup of one triangle: the one function both backends use (the machine's QEE
//! evaluates these same expressions next issue), so coverage and depth are identical
//! wherever they run.
//!
//! Rules (see `docs/rasterization.md`):
//! - vertices snap to a grid of 1/16 pixel ([`SUBPIXEL_BITS`]), rounding half away from zero;
//! - each edge is an integer linear expression `a·px + b·py + c` over pixel indices,
//!   evaluated at the pixel centre (`px + ½`, `py + ½`), positive inside;
//! - the top-left rule by a bias: a pixel centre exactly on an edge belongs to the triangle
//!   only if the edge is a left edge (the inside lies to its right) or a top edge
//!   (horizontal, the inside below it); other edges carry a bias of −1 so that the test is
//!   `edge ≥ 0` for all three;
//! - depth is a 24-bit code ([`DEPTH_BITS`]): the vertices' depths rounded to codes, the
//!   plane through them as a fixed-point linear expression with [`DEPTH_FRACTION_BITS`]
//!   fraction bits (slopes rounded to nearest, the constant fitted at vertex 0 so the
//!   rounding error grows with the distance from the triangle, not from the screen's
//!   corner), then moved (constant, or failing that the vertex codes pulled inward) until
//!   its value over the closed triangle lies in `[0, 2^(24+8))`: the pixel's code is the
//!   floor, never out of the code range, so neither backend clamps (the machine's QEE
//!   delivers the plane's 32 bits exactly, `crate::machine::raster`);
//! - the depth test keeps the nearer code; on equal codes the primitive drawn first keeps the
//!   pixel (primitives are drawn in scene order: objects as listed, triangles as stored).

use super::super::geometry::bin::PixelRect;

/// Fraction bits of snapped vertex coordinates: the grid is 1/16 pixel.
pub const SUBPIXEL_BITS: u32 = 4;
/// Bits of a depth code: depth `z ∈ [0, 1]` is stored as `round(z · (2^24 − 1))`.
pub const DEPTH_BITS: u32 = 24;
/// Fraction bits of the depth plane's coefficients, below one code: with [`DEPTH_BITS`]
/// they fill the QEE's 32-bit word, so the machine streams the plane without wrapping.
pub const DEPTH_FRACTION_BITS: u32 = 8;
/// Bits of the depth plane's value over a triangle: `[0, 2^DEPTH_PLANE_BITS)`.
pub const DEPTH_PLANE_BITS: u32 = DEPTH_BITS + DEPTH_FRACTION_BITS;
/// The largest depth code.
pub const DEPTH_MAX: u32 = (1 << DEPTH_BITS) - 1;

const SUB: i64 = 1 << SUBPIXEL_BITS;
const HALF: i64 = SUB / 2;

/// A linear integer expression over pixel indices: `a·px + b·py + c`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Linear<T> {
    pub a: T,
    pub b: T,
    pub c: T,
}

impl Linear<i64> {
    pub fn at(&self, px: i64, py: i64) -> i64 {
        self.a * px + self.b * py + self.c
    }
}

impl Linear<i128> {
    pub fn at(&self, px: i64, py: i64) -> i128 {
        self.a * i128::from(px) + self.b * i128::from(py) + self.c
    }
}

/// A vertex as the setup takes it: screen position in pixels (x right, y down) and depth in
/// [0, 1].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScreenVertex {
    pub x: f64,
    pub y: f64,
    pub depth: f64,
}

/// A triangle's coverage and depth expressions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TriangleSetup {
    /// Edge `i` is opposite vertex `i`; biased, so a pixel is covered when all are ≥ 0.
    pub edges: [Linear<i64>; 3],
    /// What was subtracted from each edge (0 or 1): `edge + bias` is the exact edge value.
    pub bias: [i64; 3],
    /// Twice the triangle's area in subpixel units (> 0): the unbiased edges sum to it, and
    /// `(edge_i + bias_i) / area` is the barycentric weight of vertex `i`.
    pub area: i64,
    /// The depth plane, in code units scaled by 2^[`DEPTH_FRACTION_BITS`].
    pub depth: Linear<i128>,
    /// Pixels whose centres may be covered (not clipped to the screen).
    pub rect: PixelRect,
    /// `order[i]` is the input vertex that became vertex `i` (two swap for orientation).
    pub order: [usize; 3],
}

/// Snaps a screen coordinate to the subpixel grid.
pub fn snap(v: f64) -> i64 {
    (v * SUB as f64).round() as i64
}

/// The depth code of a depth value.
pub fn depth_code(depth: f64) -> u32 {
    (depth.clamp(0.0, 1.0) * f64::from(DEPTH_MAX)).round() as u32
}

/// The depth value of a code (what the G-buffer's `depth` holds).
pub fn depth_of_code(code: u32) -> f64 {
    f64::from(code) / f64::from(DEPTH_MAX)
}

/// The depth plane through the (oriented) vertices' codes, in code units scaled by
/// 2^[`DEPTH_FRACTION_BITS`], whose value over the closed triangle lies in
/// `[0, 2^DEPTH_PLANE_BITS)`. Slopes are rounded to nearest; the constant makes the plane
/// exact at vertex 0 (to half a unit), so the error at a point of the triangle is at most
/// `½·(|Δx| + |Δy| + 1)` units (Δ its offset from vertex 0 in pixels). Then the
/// constant is moved by the least that brings the three vertices' values into range; when the
/// rounding error alone spans more than the code range (a triangle reaching from code 0 to
/// the far code and wider than ~2^9 pixels), the vertex codes are pulled inward by that error
/// and the plane is made again. Its value being linear, the vertices' range is the
/// triangle's: every pixel centre it covers gets a code in `[0, 2^24 − 1]` by the floor alone.
fn depth_plane(
    edges: &[Linear<i64>; 3],
    bias: &[i64; 3],
    area: i64,
    mut codes: [i128; 3],
    vertices: [(i64, i64); 3],
) -> Linear<i128> {
    let scale = 1i128 << DEPTH_FRACTION_BITS;
    let round_div = |n: i128| {
        let d = i128::from(area);
        if n >= 0 {
            (n * scale + d / 2) / d
        } else {
            -((-n * scale + d / 2) / d)
        }
    };
    // 16 × the plane's value at vertex i: pixel-index coordinates are (X − 8)/16.
    let at16 = |p: &Linear<i128>, (x, y): (i64, i64)| {
        p.a * i128::from(x - HALF) + p.b * i128::from(y - HALF) + p.c * i128::from(SUB)
    };
    let top = i128::from(SUB) << DEPTH_PLANE_BITS; // 16 · 2^32, exclusive
    for _ in 0..64 {
        let slope = |f: &dyn Fn(&Linear<i64>) -> i64| -> i128 {
            round_div(
                (0..3)
                    .map(|i| {
                        let unbiased = Linear {
                            c: edges[i].c + bias[i],
                            ..edges[i]
                        };
                        codes[i] * i128::from(f(&unbiased))
                    })
                    .sum(),
            )
        };
        let mut p = Linear {
            a: slope(&|l| l.a),
            b: slope(&|l| l.b),
            c: 0,
        };
        // c = round((16·code0·scale − a·(X0 − 8) − b·(Y0 − 8)) / 16).
        let v0 = at16(&p, vertices[0]);
        p.c = (codes[0] * scale * i128::from(SUB) - v0 + i128::from(HALF))
            .div_euclid(i128::from(SUB));
        let values = vertices.map(|v| at16(&p, v));
        let lo = *values.iter().min().unwrap_or(&0);
        let hi = *values.iter().max().unwrap_or(&0);
        if hi - lo < top - i128::from(SUB) {
            if lo < 0 {
                p.c += (-lo + i128::from(SUB) - 1).div_euclid(i128::from(SUB));
            } else if hi >= top {
                p.c -= (hi - top + i128::from(SUB)).div_euclid(i128::from(SUB));
            }
            let values = vertices.map(|v| at16(&p, v));
            if values.iter().all(|&v| (0..top).contains(&v)) {
                return p;
            }
        }
        // The rounding error spans more than the range: pull the codes in and try again.
        let (min, max) = (
            *codes.iter().min().unwrap_or(&0),
            *codes.iter().max().unwrap_or(&0),
        );
        let pull = ((hi - lo - (max - min) * scale * i128::from(SUB)) / (i128::from(SUB) * scale))
            .max(1)
            + 1;
        let mid = (min + max) / 2;
        codes = codes.map(|c| {
            if c < mid {
                (c + pull).min(mid)
            } else {
                (c - pull).max(mid)
            }
        });
    }
    // Unreachable in practice (each round narrows the codes towards one value, where the
    // plane is flat); a flat plane at the middle code is in range by construction.
    Linear {
        a: 0,
        b: 0,
        c: codes[0].clamp(0, i128::from(DEPTH_MAX)) * scale,
    }
}

impl TriangleSetup {
    /// The setup of a triangle, or `None` when it has no area on the subpixel grid. Vertex
    /// coordinates must be finite and within the guard band (the clipper sees to it).
    pub fn new(vertices: [ScreenVertex; 3]) -> Option<TriangleSetup> {
        let mut order = [0, 1, 2];
        let snapped = vertices.map(|v| (snap(v.x), snap(v.y)));
        let edge = |o: [usize; 3], i: usize| {
            let (xj, yj) = snapped[o[(i + 1) % 3]];
            let (xk, yk) = snapped[o[(i + 2) % 3]];
            let a = -(yk - yj);
            let b = xk - xj;
            (a, b, -a * xj - b * yj)
        };
        let area_of = |o: [usize; 3]| {
            let (a, b, c) = edge(o, 0);
            let (x0, y0) = snapped[o[0]];
            a * x0 + b * y0 + c
        };
        let mut area = area_of(order);
        if area == 0 {
            return None;
        }
        if area < 0 {
            order = [0, 2, 1];
            area = -area;
        }
        let mut edges = [Linear { a: 0, b: 0, c: 0 }; 3];
        let mut bias = [0; 3];
        for i in 0..3 {
            let (a, b, c) = edge(order, i);
            let top_left = a > 0 || (a == 0 && b > 0);
            bias[i] = if top_left { 0 } else { 1 };
            edges[i] = Linear {
                a: a * SUB,
                b: b * SUB,
                c: c + HALF * a + HALF * b - bias[i],
            };
        }
        let codes = order.map(|k| i128::from(depth_code(vertices[k].depth)));
        let oriented = order.map(|k| snapped[k]);
        let depth = depth_plane(&edges, &bias, area, codes, oriented);
        let xs = snapped.map(|s| s.0);
        let ys = snapped.map(|s| s.1);
        let lo = |m: i64| (m - HALF).div_euclid(SUB) + i64::from((m - HALF).rem_euclid(SUB) != 0);
        let hi = |m: i64| (m - HALF).div_euclid(SUB) + 1;
        let rect = PixelRect {
            x0: lo(*xs.iter().min().unwrap_or(&0)),
            y0: lo(*ys.iter().min().unwrap_or(&0)),
            x1: hi(*xs.iter().max().unwrap_or(&0)),
            y1: hi(*ys.iter().max().unwrap_or(&0)),
        };
        Some(TriangleSetup {
            edges,
            bias,
            area,
            depth,
            rect,
            order,
        })
    }

    /// Whether the centre of pixel `(px, py)` is covered.
    pub fn covers(&self, px: i64, py: i64) -> bool {
        self.edges.iter().all(|e| e.at(px, py) >= 0)
    }

    /// The depth code at pixel `(px, py)` (the clamp acts only outside the triangle: at a
    /// covered centre the floor is already in range, [`depth_plane`]).
    pub fn depth_code_at(&self, px: i64, py: i64) -> u32 {
        let v = self.depth.at(px, py) >> DEPTH_FRACTION_BITS;
        v.clamp(0, i128::from(DEPTH_MAX)) as u32
    }

    /// The screen-space barycentric weights of the (oriented) vertices at pixel `(px, py)`.
    pub fn barycentrics(&self, px: i64, py: i64) -> [f64; 3] {
        let inv = 1.0 / self.area as f64;
        [0, 1, 2].map(|i| (self.edges[i].at(px, py) + self.bias[i]) as f64 * inv)
    }

    /// The change of each barycentric weight per pixel step in x and in y.
    pub fn barycentric_steps(&self) -> ([f64; 3], [f64; 3]) {
        let inv = 1.0 / self.area as f64;
        (
            [0, 1, 2].map(|i| self.edges[i].a as f64 * inv),
            [0, 1, 2].map(|i| self.edges[i].b as f64 * inv),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64) -> ScreenVertex {
        ScreenVertex { x, y, depth: 0.5 }
    }

    #[test]
    fn covers_pixel_centres_inside_either_winding() {
        for tri in [
            [v(0.0, 0.0), v(4.0, 0.0), v(0.0, 4.0)],
            [v(0.0, 0.0), v(0.0, 4.0), v(4.0, 0.0)],
        ] {
            let s = TriangleSetup::new(tri).unwrap();
            let covered: Vec<(i64, i64)> = (0..4)
                .flat_map(|y| (0..4).map(move |x| (x, y)))
                .filter(|&(x, y)| s.covers(x, y))
                .collect();
            // Centres (x+½)+(y+½) < 4 strictly, plus the diagonal ones (sum = 4) only if the
            // hypotenuse is a left/top edge: it is neither (inside lies up-left of it).
            let want: Vec<(i64, i64)> = (0..4)
                .flat_map(|y| (0..4).map(move |x| (x, y)))
                .filter(|&(x, y)| x + y + 1 < 4)
                .collect();
            assert_eq!(covered, want);
        }
    }

    #[test]
    fn two_triangles_of_a_square_cover_each_pixel_once() {
        let (a, b, c, d) = (v(0.0, 0.0), v(8.0, 0.0), v(8.0, 8.0), v(0.0, 8.0));
        let s1 = TriangleSetup::new([a, b, c]).unwrap();
        let s2 = TriangleSetup::new([a, c, d]).unwrap();
        for y in 0..8 {
            for x in 0..8 {
                assert_eq!(u8::from(s1.covers(x, y)) + u8::from(s2.covers(x, y)), 1);
            }
        }
    }

    #[test]
    fn depth_plane_interpolates_the_vertex_codes() {
        let s = TriangleSetup::new([
            ScreenVertex {
                x: 0.5,
                y: 0.5,
                depth: 0.0,
            },
            ScreenVertex {
                x: 100.5,
                y: 0.5,
                depth: 1.0,
            },
            ScreenVertex {
                x: 0.5,
                y: 100.5,
                depth: 0.5,
            },
        ])
        .unwrap();
        assert_eq!(s.depth_code_at(0, 0), 0);
        let want = (f64::from(DEPTH_MAX) * 0.5).round() as i64;
        assert!((i64::from(s.depth_code_at(50, 0)) - want).abs() <= 1);
        assert!((i64::from(s.depth_code_at(0, 50)) - want / 2).abs() <= 1);
        let [l0, l1, l2] = s.barycentrics(25, 25);
        assert!((l0 + l1 + l2 - 1.0).abs() < 1e-12);
    }

    /// The depth plane needs no clamp: over random triangles — vertices at the near and far
    /// codes among them, spans up to the guard band — its value at the three snapped vertices
    /// (hence over the closed triangle) is in `[0, 2^32)`, and a covered pixel's floor is a code.
    #[test]
    fn the_depth_plane_stays_in_the_code_range_over_the_triangle() {
        let mut rng = ppsl_compiler::interp::Rng::new(11);
        let mut unit = || (rng.next_u64() % 1_000_001) as f64 / 1e6;
        for n in 0..4000 {
            let span = [4.0, 300.0, 5000.0, 120_000.0][n % 4];
            let vertex = |unit: &mut dyn FnMut() -> f64| ScreenVertex {
                x: (unit() - 0.5) * span + 640.0,
                y: (unit() - 0.5) * span + 512.0,
                depth: match (unit() * 4.0) as u32 {
                    0 => 0.0,
                    1 => 1.0,
                    _ => unit(),
                },
            };
            let tri = [vertex(&mut unit), vertex(&mut unit), vertex(&mut unit)];
            let Some(s) = TriangleSetup::new(tri) else {
                continue;
            };
            let top = 1i128 << DEPTH_PLANE_BITS;
            for v in s.order.map(|k| tri[k]) {
                let (x, y) = (snap(v.x), snap(v.y));
                let z16 = s.depth.a * i128::from(x - HALF)
                    + s.depth.b * i128::from(y - HALF)
                    + s.depth.c * i128::from(SUB);
                assert!((0..top * i128::from(SUB)).contains(&z16), "{tri:?}: {z16}");
            }
            // Covered pixel centres near the first vertex: the floor alone is a code.
            let (cx, cy) = (
                (snap(tri[s.order[0]].x) - HALF).div_euclid(SUB),
                (snap(tri[s.order[0]].y) - HALF).div_euclid(SUB),
            );
            for py in cy - 3..=cy + 3 {
                for px in cx - 3..=cx + 3 {
                    if s.covers(px, py) {
                        let z = s.depth.at(px, py) >> DEPTH_FRACTION_BITS;
                        assert!(
                            (0..=i128::from(DEPTH_MAX)).contains(&z),
                            "{tri:?} ({px}, {py})"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn degenerate_triangles_have_no_setup() {
        assert!(TriangleSetup::new([v(0.0, 0.0), v(1.0, 1.0), v(2.0, 2.0)]).is_none());
        assert!(TriangleSetup::new([v(0.0, 0.0), v(0.01, 0.0), v(0.0, 0.01)]).is_none());
    }
}
