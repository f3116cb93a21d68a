//! The scene as data: what the loader makes of a scene file, what the embedding API builds in
//! code, and what the geometry pass and the frame read. Plain values in world space; nothing
//! here knows about files, shaders' IR or backends.
//!
//! Conventions: right-handed world space, y up; angles in degrees; an object's `model`
//! matrix takes its shape's own coordinates to world space (scale → rotate → translate, with
//! a mesh's `fit` already folded in by whoever built the object).

use std::path::PathBuf;
use std::sync::Arc;

use glam::{Mat4, Vec2, Vec3};
use ppsl_compiler::span::Span;

/// A whole scene: screen, camera, background, objects and the materials they name.
#[derive(Debug, Clone)]
pub struct Scene {
    pub screen: Screen,
    pub camera: Camera,
    /// Linear RGB in [0, 1] for pixels no object covers.
    pub background: [f32; 3],
    pub objects: Vec<Object>,
    /// Indexed by [`MaterialId`].
    pub materials: Vec<Material>,
}

/// The screen in pixels (default 1280 × 1024, the Pixel-Planes 5 screen).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Screen {
    pub width: u32,
    pub height: u32,
}

impl Default for Screen {
    fn default() -> Self {
        Screen {
            width: 1280,
            height: 1024,
        }
    }
}

/// A perspective camera. `position` and `look_at` are `None` when the scene leaves them out;
/// the geometry stage then frames the scene's bounds (see `geometry/`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    pub position: Option<Vec3>,
    pub look_at: Option<Vec3>,
    /// Default +y.
    pub up: Vec3,
    /// Vertical field of view, degrees (default 40).
    pub fov_y_deg: f32,
    /// Distances of the near and far planes along the view direction (defaults 0.1, 100).
    pub near: f32,
    pub far: f32,
}

impl Default for Camera {
    fn default() -> Self {
        Camera {
            position: None,
            look_at: None,
            up: Vec3::Y,
            fov_y_deg: 40.0,
            near: 0.1,
            far: 100.0,
        }
    }
}

/// An index into [`Scene::materials`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct MaterialId(pub u32);

/// One object: a shape placed in the world, shaded by one material.
#[derive(Debug, Clone)]
pub struct Object {
    pub shape: Shape,
    /// Shape coordinates → world space.
    pub model: Mat4,
    pub material: MaterialId,
    /// Where the object is declared (a scene file's `[[object]]`), for diagnostics.
    pub span: Option<Span>,
}

/// What an object is.
#[derive(Debug, Clone)]
pub enum Shape {
    /// Triangles (shared: several objects may place one mesh).
    Mesh(Arc<Mesh>),
    /// A sphere, in shape coordinates.
    Sphere { center: Vec3, radius: f32 },
    /// A square of side `size` centered at `point`, facing `normal` (unit), in shape
    /// coordinates. Its `uv` runs over [0, 1]² across the square.
    Plane {
        point: Vec3,
        normal: Vec3,
        size: f32,
    },
}

/// A triangle mesh with one normal per vertex (the file's, or smooth area-weighted ones) and
/// texture coordinates where the file has them.
#[derive(Debug, Clone, Default)]
pub struct Mesh {
    pub positions: Vec<Vec3>,
    /// Unit, one per position.
    pub normals: Vec<Vec3>,
    /// One per position where the file has `vt`.
    pub uvs: Option<Vec<Vec2>>,
    /// Indices into the vertex arrays; degenerate triangles already removed.
    pub triangles: Vec<[u32; 3]>,
    /// Degenerate triangles (zero area) the loader skipped.
    pub degenerate_skipped: usize,
}

/// A material: a shader surface and values for its parameters.
#[derive(Debug, Clone)]
pub struct Material {
    pub name: String,
    pub shader: ShaderSource,
    /// Which surface of the shader; `None` when it has exactly one.
    pub surface: Option<String>,
    pub params: Vec<MaterialParam>,
    /// Where the material is declared, for diagnostics.
    pub span: Option<Span>,
}

/// Where a material's shader comes from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ShaderSource {
    /// A `.ppsl` file (imports resolve beside it).
    Path(PathBuf),
    /// Source text given in code, with the name diagnostics show for it.
    Text { name: String, text: String },
}

/// One `name = value` of a material.
#[derive(Debug, Clone, PartialEq)]
pub struct MaterialParam {
    pub name: String,
    pub value: ParamValue,
    /// The value's place in the scene file, for diagnostics.
    pub span: Option<Span>,
}

/// A parameter value as a scene gives it, before it meets the shader's declaration.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    Bool(bool),
    Number(f64),
    Vec2([f64; 2]),
    Vec3([f64; 3]),
    /// A world-space direction, turned into eye space for the shader.
    Direction([f64; 3]),
    /// A world-space point, turned into eye space for the shader.
    Point([f64; 3]),
    /// A PNG texture (the path as resolved against the scene file's folder).
    Image(PathBuf),
}
