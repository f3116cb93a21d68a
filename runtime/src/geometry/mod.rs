//! The geometry pass: a scene's objects taken model → world → eye → screen
//! ([`camera`]), clipped in homogeneous coordinates against the near and far planes and a
//! guard band ([`clip`]), set up as integer triangles ([`crate::raster::setup`]) or exact
//! spheres, and binned into the machine's regions ([`bin`]).
//!
//! Near plane: triangles are **clipped** (in eye space, before the divide) — not rasterized
//! in 2D homogeneous coordinates. Clipping keeps one integer setup for every triangle that
//! reaches the rasterizer, at the cost of a few extra triangles where geometry crosses the
//! near plane; a shared edge is cut at one point from both sides, so no crack opens there.

pub mod bin;
pub mod camera;
pub mod clip;

use std::f64::consts::PI;

use glam::{DMat4, DVec2, DVec3};
use ppsl_compiler::ir::View;
use rayon::prelude::*;

use crate::raster::setup::{ScreenVertex, TriangleSetup};
use crate::raster::sphere::{SphereQuadratic, sphere_quadratic};
use crate::scene::{Mesh, Scene, Shape};
use bin::{PixelRect, Regions};
use camera::{CameraError, EyeCamera, Projection, tangent_basis, transform_normal};
use clip::{ClipPlanes, ClipVertex};

/// A triangle ready to rasterize: its integer setup and, per (oriented) vertex, what the
/// varyings interpolate.
#[derive(Debug, Clone, PartialEq)]
pub struct TrianglePrim {
    pub setup: TriangleSetup,
    /// The index of the object in [`Scene::objects`].
    pub object: u32,
    /// Eye distance of each vertex (the perspective denominator's source).
    pub w: [f64; 3],
    /// Eye-space unit normal of each vertex.
    pub normal: [DVec3; 3],
    /// Texture coordinates of each vertex (zero when the object has none).
    pub uv: [DVec2; 3],
}

/// A sphere (an ellipsoid under a non-uniform scale), covered exactly per pixel by its
/// ray intersection.
#[derive(Debug, Clone, PartialEq)]
pub struct SpherePrim {
    pub object: u32,
    /// Eye space → the sphere's shape space.
    pub eye_to_shape: DMat4,
    /// Shape-space normals → eye space (the inverse transpose of the model-view matrix).
    pub normal_to_eye: DMat4,
    pub center: DVec3,
    pub radius: f64,
    /// Pixels that may be covered (not clipped to the screen).
    pub rect: PixelRect,
    /// The integer coverage expression both backends test (`crate::raster::sphere`); `None`
    /// for a sphere across the near or far plane, covered by its exact ray test instead.
    pub coverage: Option<Box<SphereQuadratic>>,
}

/// What one ray through a pixel centre finds on a sphere.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SphereHit {
    /// Eye distance of the hit point.
    pub distance: f64,
    /// Eye-space unit normal.
    pub normal: DVec3,
    /// Longitude and latitude in [0, 1]: `u = ½ + atan2(x, z)/2π` around the shape's y axis,
    /// `v = acos(y)/π` from the +y pole (0) to the −y pole (1).
    pub uv: DVec2,
}

impl SpherePrim {
    /// What pixel `(px, py)` sees of the sphere, if it is covered: by the integer quadratic
    /// when the sphere has one (the discriminant clamped at 0, where the rounded expression
    /// covers a pixel the exact ray grazes), else by the exact ray test.
    pub fn covered_hit(&self, view: &View, px: i64, py: i64) -> Option<SphereHit> {
        let screen = [px as f64 + 0.5, py as f64 + 0.5];
        match &self.coverage {
            Some(q) if q.covers(&self.rect, px, py) => self.hit_at(view, screen, true),
            Some(_) => None,
            None => self.hit(view, screen),
        }
    }

    /// The nearest hit at or beyond the near plane and within the far plane along the ray
    /// through screen point `screen`, if any.
    pub fn hit(&self, view: &View, screen: [f64; 2]) -> Option<SphereHit> {
        self.hit_at(view, screen, false)
    }

    /// [`SpherePrim::hit`]; with `clamp`, a negative discriminant counts as 0 and the
    /// distance is kept within the near and far planes (a covered sphere lies between them).
    fn hit_at(&self, view: &View, screen: [f64; 2], clamp: bool) -> Option<SphereHit> {
        let [sx, sy] = view.eye_slope(screen);
        let dir = DVec3::new(sx, sy, -1.0);
        let o = self.eye_to_shape.transform_point3(DVec3::ZERO) - self.center;
        let d = self.eye_to_shape.transform_vector3(dir);
        let a = d.dot(d);
        let b = o.dot(d);
        let c = o.dot(o) - self.radius * self.radius;
        let mut disc = b * b - a * c;
        if clamp {
            disc = disc.max(0.0);
        }
        if disc < 0.0 || a == 0.0 {
            return None;
        }
        let root = disc.sqrt();
        // The parameter t along `dir` is the eye distance, since dir.z = −1.
        let t = if clamp {
            ((-b - root) / a).clamp(view.near, view.far)
        } else {
            [(-b - root) / a, (-b + root) / a]
                .into_iter()
                .find(|&t| t >= view.near && t <= view.far)?
        };
        let local = ((o + d * t) / self.radius).normalize_or(DVec3::Y);
        let normal = transform_normal(&self.normal_to_eye, local);
        let u = 0.5 + local.x.atan2(local.z) / (2.0 * PI);
        let v = local.y.clamp(-1.0, 1.0).acos() / PI;
        Some(SphereHit {
            distance: t,
            normal,
            uv: DVec2::new(u, v),
        })
    }
}

/// One primitive of the frame.
#[derive(Debug, Clone, PartialEq)]
pub enum Primitive {
    Triangle(TrianglePrim),
    Sphere(SpherePrim),
}

impl Primitive {
    pub fn object(&self) -> u32 {
        match self {
            Primitive::Triangle(t) => t.object,
            Primitive::Sphere(s) => s.object,
        }
    }

    pub fn rect(&self) -> PixelRect {
        match self {
            Primitive::Triangle(t) => t.setup.rect,
            Primitive::Sphere(s) => s.rect,
        }
    }
}

/// The geometry of one frame: the placed camera, the primitives in drawing order and their
/// binning into regions.
#[derive(Debug, Clone)]
pub struct Geometry {
    pub camera: EyeCamera,
    pub regions: Regions,
    pub primitives: Vec<Primitive>,
    /// Per region, the primitives that touch it, in drawing order.
    pub bins: Vec<Vec<u32>>,
    /// Triangles the scene holds (meshes as loaded, two per plane), before any culling.
    pub triangles: usize,
    /// Per object: whether its shape supplies `uv` (meshes with texture coordinates, planes,
    /// spheres).
    pub has_uv: Vec<bool>,
}

impl Geometry {
    /// Places the camera, transforms, clips, sets up and bins every object of `scene` for
    /// regions of `region_width × region_height` pixels (the machine's array).
    pub fn build(
        scene: &Scene,
        region_width: u32,
        region_height: u32,
    ) -> Result<Geometry, CameraError> {
        let camera = EyeCamera::of_scene(scene)?;
        let view = camera.view;
        let regions = Regions::new(view.width, view.height, region_width, region_height);
        let ctx = Context {
            projection: Projection::new(&view),
            planes: ClipPlanes::new(view.width, view.height, view.near, view.far),
            view,
            screen: regions.screen(),
        };
        let mut primitives = Vec::new();
        let mut triangles = 0;
        let mut has_uv = Vec::with_capacity(scene.objects.len());
        for (index, object) in scene.objects.iter().enumerate() {
            let object_id = index as u32;
            let model_view = camera.world_to_eye * object.model.as_dmat4();
            let normal_matrix = model_view.inverse().transpose();
            match &object.shape {
                Shape::Mesh(mesh) => {
                    triangles += mesh.triangles.len();
                    has_uv.push(mesh.uvs.is_some());
                    append(
                        &mut primitives,
                        ctx.mesh(mesh, &model_view, &normal_matrix, object_id),
                    );
                }
                Shape::Plane {
                    point,
                    normal,
                    size,
                } => {
                    triangles += 2;
                    has_uv.push(true);
                    let mesh = plane_mesh(point.as_dvec3(), normal.as_dvec3(), f64::from(*size));
                    append(
                        &mut primitives,
                        ctx.mesh(&mesh, &model_view, &normal_matrix, object_id),
                    );
                }
                Shape::Sphere { center, radius } => {
                    has_uv.push(true);
                    if let Some(s) = ctx.sphere(
                        center.as_dvec3(),
                        f64::from(*radius),
                        &model_view,
                        &normal_matrix,
                        object_id,
                    ) {
                        primitives.push(Primitive::Sphere(s));
                    }
                }
            }
        }
        let bins = regions.bin(primitives.iter().map(Primitive::rect));
        Ok(Geometry {
            camera,
            regions,
            primitives,
            bins,
            triangles,
            has_uv,
        })
    }
}

/// Appends `more` to `all`, taking the vector itself when `all` is empty (a scene of one big
/// mesh then copies its primitives once less: cold pages, not arithmetic, dominate setup).
fn append(all: &mut Vec<Primitive>, more: Vec<Primitive>) {
    if all.is_empty() {
        *all = more;
    } else {
        all.extend(more);
    }
}

/// A plane's square as a two-triangle mesh: corners `point ± t·s/2 ± b·s/2` with the
/// basis of [`tangent_basis`]; `u` runs along `t`, `v` along `b`, over [0, 1].
pub fn plane_mesh(point: DVec3, normal: DVec3, size: f64) -> Mesh {
    let n = normal.normalize_or(DVec3::Y);
    let (t, b) = tangent_basis(n);
    let h = size * 0.5;
    let corners = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)];
    let positions = corners
        .iter()
        .map(|&(u, v)| (point + t * ((2.0 * u - 1.0) * h) + b * ((2.0 * v - 1.0) * h)).as_vec3())
        .collect();
    Mesh {
        positions,
        normals: vec![n.as_vec3(); 4],
        uvs: Some(
            corners
                .iter()
                .map(|&(u, v)| glam::Vec2::new(u as f32, v as f32))
                .collect(),
        ),
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        degenerate_skipped: 0,
    }
}

/// What every object's transformation shares.
struct Context {
    view: View,
    projection: Projection,
    planes: ClipPlanes,
    screen: PixelRect,
}

impl Context {
    /// A mesh's triangles, in order, each possibly cut into several by clipping; those with
    /// no area on the subpixel grid or off the screen are dropped.
    fn mesh(
        &self,
        mesh: &Mesh,
        model_view: &DMat4,
        normal_matrix: &DMat4,
        object: u32,
    ) -> Vec<Primitive> {
        let vertices: Vec<ClipVertex> = (0..mesh.positions.len())
            .into_par_iter()
            .map(|i| {
                let eye = model_view.transform_point3(mesh.positions[i].as_dvec3());
                let n = mesh.normals.get(i).copied().unwrap_or(glam::Vec3::Z);
                ClipVertex {
                    h: self.projection.homogeneous(eye),
                    normal: transform_normal(normal_matrix, n.as_dvec3()),
                    uv: mesh
                        .uvs
                        .as_ref()
                        .and_then(|uvs| uvs.get(i))
                        .map_or(DVec2::ZERO, |uv| uv.as_dvec2()),
                }
            })
            .collect();
        // Chunks keep the triangles' order (the tie-break follows it) with one output
        // vector per chunk rather than per triangle.
        mesh.triangles
            .par_chunks(512)
            .flat_map_iter(|chunk| {
                let mut out = Vec::with_capacity(chunk.len());
                for tri in chunk {
                    let corners = tri.map(|k| vertices.get(k as usize).copied());
                    if let [Some(a), Some(b), Some(c)] = corners {
                        self.triangle([a, b, c], object, &mut out);
                    }
                }
                out
            })
            .collect()
    }

    fn triangle(&self, tri: [ClipVertex; 3], object: u32, out: &mut Vec<Primitive>) {
        if tri.iter().any(|v| !v.h.is_finite()) {
            return;
        }
        if self.planes.all_inside(&tri) {
            self.emit(tri, object, out);
            return;
        }
        let poly = self.planes.clip(tri);
        for i in 1..poly.len().saturating_sub(1) {
            self.emit([poly[0], poly[i], poly[i + 1]], object, out);
        }
    }

    fn emit(&self, tri: [ClipVertex; 3], object: u32, out: &mut Vec<Primitive>) {
        let screen = tri.map(|v| ScreenVertex {
            x: v.h.x / v.h.z,
            y: v.h.y / v.h.z,
            depth: self.view.depth_of_distance(v.h.z),
        });
        let Some(setup) = TriangleSetup::new(screen) else {
            return;
        };
        if setup.rect.intersect(&self.screen).is_empty() {
            return;
        }
        let o = setup.order;
        out.push(Primitive::Triangle(TrianglePrim {
            setup,
            object,
            w: o.map(|k| tri[k].h.z),
            normal: o.map(|k| tri[k].normal),
            uv: o.map(|k| tri[k].uv),
        }));
    }

    /// A sphere's primitive, with the screen rectangle of its bounding box's projection (the
    /// whole screen when the box reaches behind the near plane); `None` when it is off
    /// screen.
    fn sphere(
        &self,
        center: DVec3,
        radius: f64,
        model_view: &DMat4,
        normal_matrix: &DMat4,
        object: u32,
    ) -> Option<SpherePrim> {
        if !(radius > 0.0 && radius.is_finite() && center.is_finite()) {
            return None;
        }
        let mut lo = DVec2::splat(f64::INFINITY);
        let mut hi = DVec2::splat(f64::NEG_INFINITY);
        let mut behind = false;
        for corner in 0..8 {
            let s = |bit: u32| {
                if corner & (1 << bit) == 0 {
                    -radius
                } else {
                    radius
                }
            };
            let eye = model_view.transform_point3(center + DVec3::new(s(0), s(1), s(2)));
            let h = self.projection.homogeneous(eye);
            if h.z < self.view.near {
                behind = true;
                break;
            }
            let p = DVec2::new(h.x / h.z, h.y / h.z);
            lo = lo.min(p);
            hi = hi.max(p);
        }
        let rect = if behind {
            self.screen
        } else {
            PixelRect {
                x0: (lo.x - 1.0).floor().max(-1.0) as i64,
                y0: (lo.y - 1.0).floor().max(-1.0) as i64,
                x1: (hi.x + 1.0).ceil().min(self.screen.x1 as f64 + 1.0) as i64,
                y1: (hi.y + 1.0).ceil().min(self.screen.y1 as f64 + 1.0) as i64,
            }
        };
        if rect.intersect(&self.screen).is_empty() {
            return None;
        }
        let eye_to_shape = model_view.inverse();
        let coverage = if behind {
            None
        } else {
            sphere_quadratic(&self.view, &eye_to_shape, model_view, center, radius, &rect)
                .map(Box::new)
        };
        Some(SpherePrim {
            object,
            eye_to_shape,
            normal_to_eye: *normal_matrix,
            center,
            radius,
            rect,
            coverage,
        })
    }
}
