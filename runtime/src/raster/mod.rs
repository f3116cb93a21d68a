//! The CPU reference rasterizer, in the machine's integer model: per region, every binned
//! primitive's coverage and depth evaluated at pixel centres exactly as the QEE will
//! ([`setup`]: integer edge and depth expressions, stepped incrementally), spheres by
//! the integer quadratic the QEE evaluates and their depth by the integer code the machine
//! computes ([`sphere`]; a sphere across the near or far plane by its exact ray
//! intersection); the z-buffer keeps per pixel the depth code and the
//! primitive seen. [`varyings`] then computes, for visible pixels only, what each varying
//! holds there.

pub mod setup;
pub mod sphere;
pub mod varyings;

use crate::geometry::bin::PixelRect;
use crate::geometry::{Geometry, Primitive};
use setup::depth_code;

/// No primitive: the pixel shows the background.
pub const NONE: u32 = u32::MAX;

/// One region's z-buffer after rasterization.
#[derive(Debug, Clone, PartialEq)]
pub struct RegionRaster {
    pub rect: PixelRect,
    /// Row-major over `rect`: the depth code of the visible surface (`u32::MAX` where none).
    pub depth: Vec<u32>,
    /// Row-major over `rect`: the index of the visible primitive in
    /// [`Geometry::primitives`], or [`NONE`].
    pub primitive: Vec<u32>,
}

impl RegionRaster {
    /// How many pixels some primitive covers.
    pub fn covered(&self) -> usize {
        self.primitive.iter().filter(|&&p| p != NONE).count()
    }
}

/// Rasterizes region `k` of `geometry`: every primitive binned there, in drawing order; the
/// nearer depth code wins and on equal codes the primitive drawn first keeps the pixel.
pub fn rasterize_region(geometry: &Geometry, k: usize) -> RegionRaster {
    let rect = geometry.regions.rect(k);
    let n = rect.area();
    let mut depth = vec![u32::MAX; n];
    let mut primitive = vec![NONE; n];
    let width = rect.width();
    let view = geometry.camera.view;
    for &id in &geometry.bins[k] {
        match &geometry.primitives[id as usize] {
            Primitive::Triangle(t) => {
                let s = &t.setup;
                let r = s.rect.intersect(&rect);
                if r.is_empty() {
                    continue;
                }
                for py in r.y0..r.y1 {
                    let mut e = s.edges.map(|e| e.at(r.x0, py));
                    let mut z = s.depth.at(r.x0, py);
                    let row = (py - rect.y0) as usize * width;
                    for px in r.x0..r.x1 {
                        if e[0] >= 0 && e[1] >= 0 && e[2] >= 0 {
                            let code = (z >> setup::DEPTH_FRACTION_BITS)
                                .clamp(0, i128::from(setup::DEPTH_MAX))
                                as u32;
                            let i = row + (px - rect.x0) as usize;
                            if code < depth[i] {
                                depth[i] = code;
                                primitive[i] = id;
                            }
                        }
                        for (ei, edge) in e.iter_mut().zip(&s.edges) {
                            *ei += edge.a;
                        }
                        z += s.depth.a;
                    }
                }
            }
            Primitive::Sphere(sphere) => {
                let r = sphere.rect.intersect(&rect);
                for py in r.y0..r.y1 {
                    for px in r.x0..r.x1 {
                        // The shared integer code where the sphere has one (the machine
                        // computes the same), else the exact hit's.
                        let code = match sphere.coverage.as_deref() {
                            Some(q) if q.depth.is_some() => {
                                if !q.covers(&sphere.rect, px, py) {
                                    continue;
                                }
                                q.depth.as_ref().map_or(0, |d| d.code_at(q, px, py))
                            }
                            _ => {
                                let Some(hit) = sphere.covered_hit(&view, px, py) else {
                                    continue;
                                };
                                depth_code(view.depth_of_distance(hit.distance))
                            }
                        };
                        let i = (py - rect.y0) as usize * width + (px - rect.x0) as usize;
                        if code < depth[i] {
                            depth[i] = code;
                            primitive[i] = id;
                        }
                    }
                }
            }
        }
    }
    RegionRaster {
        rect,
        depth,
        primitive,
    }
}
