//! Building a scene in code: meshes from vertex and index arrays, spheres, planes, a camera
//! and materials from a shader given as source text or a path, with parameter values.

use std::path::PathBuf;
use std::sync::Arc;

use glam::{Mat4, Vec3};

use crate::scene::{
    Camera, Material, MaterialId, MaterialParam, Mesh, Object, ParamValue, Scene, Screen,
    ShaderSource, Shape,
};

/// A scene under construction. Objects name materials by the id [`SceneBuilder::material`]
/// returns.
///
/// ```
/// use ppsl_runtime::api::SceneBuilder;
/// use ppsl_runtime::scene::ParamValue;
///
/// let mut b = SceneBuilder::new(64, 48);
/// let red = b.material_source(
///     "red",
///     "surface flat(uniform c: vec3 in [0, 1] = vec3(1.0, 0.0, 0.0)) -> vec3 { return c; }",
///     &[("c", ParamValue::Vec3([0.9, 0.1, 0.1]))],
/// );
/// b.sphere([0.0, 0.0, 0.0], 1.0, red);
/// let scene = b.build();
/// assert_eq!(scene.objects.len(), 1);
/// assert_eq!(scene.screen.width, 64);
/// ```
#[derive(Debug, Clone)]
pub struct SceneBuilder {
    scene: Scene,
}

impl SceneBuilder {
    /// An empty scene on a `width × height` screen with the default camera (framing what
    /// is added) and a black background.
    pub fn new(width: u32, height: u32) -> SceneBuilder {
        SceneBuilder {
            scene: Scene {
                screen: Screen { width, height },
                camera: Camera::default(),
                background: [0.0; 3],
                objects: Vec::new(),
                materials: Vec::new(),
            },
        }
    }

    /// Sets the camera.
    pub fn camera(&mut self, camera: Camera) -> &mut Self {
        self.scene.camera = camera;
        self
    }

    /// Places the camera at `position` looking at `look_at` (other fields keep their values).
    pub fn look_from(&mut self, position: [f32; 3], look_at: [f32; 3]) -> &mut Self {
        self.scene.camera.position = Some(Vec3::from(position));
        self.scene.camera.look_at = Some(Vec3::from(look_at));
        self
    }

    /// Sets the background color (linear RGB in [0, 1]).
    pub fn background(&mut self, rgb: [f32; 3]) -> &mut Self {
        self.scene.background = rgb;
        self
    }

    /// A material shading with the (only, or `surface`-named) surface of shader source
    /// `text`, with parameter values.
    pub fn material_source(
        &mut self,
        name: &str,
        text: &str,
        params: &[(&str, ParamValue)],
    ) -> MaterialId {
        self.material(
            name,
            ShaderSource::Text {
                name: format!("{name}.ppsl"),
                text: text.to_string(),
            },
            None,
            params,
        )
    }

    /// A material shading with a shader file.
    pub fn material_path(
        &mut self,
        name: &str,
        path: impl Into<PathBuf>,
        params: &[(&str, ParamValue)],
    ) -> MaterialId {
        self.material(name, ShaderSource::Path(path.into()), None, params)
    }

    /// A material from any shader source, naming its surface when the shader has several.
    pub fn material(
        &mut self,
        name: &str,
        shader: ShaderSource,
        surface: Option<&str>,
        params: &[(&str, ParamValue)],
    ) -> MaterialId {
        self.scene.materials.push(Material {
            name: name.to_string(),
            shader,
            surface: surface.map(str::to_string),
            params: params
                .iter()
                .map(|(n, v)| MaterialParam {
                    name: n.to_string(),
                    value: v.clone(),
                    span: None,
                })
                .collect(),
            span: None,
        });
        MaterialId(self.scene.materials.len() as u32 - 1)
    }

    /// A triangle mesh from vertex positions and triangles (indices into them); smooth
    /// normals are made from the area-weighted face normals. Triangles with an index out of
    /// range or no area are skipped (and counted in the mesh).
    pub fn mesh(
        &mut self,
        positions: &[[f32; 3]],
        triangles: &[[u32; 3]],
        material: MaterialId,
    ) -> &mut Self {
        let mesh = smooth_mesh(positions, triangles);
        self.object(Shape::Mesh(Arc::new(mesh)), Mat4::IDENTITY, material)
    }

    /// A sphere.
    pub fn sphere(&mut self, center: [f32; 3], radius: f32, material: MaterialId) -> &mut Self {
        self.object(
            Shape::Sphere {
                center: Vec3::from(center),
                radius,
            },
            Mat4::IDENTITY,
            material,
        )
    }

    /// A square of side `size` centred at `point`, facing `normal`.
    pub fn plane(
        &mut self,
        point: [f32; 3],
        normal: [f32; 3],
        size: f32,
        material: MaterialId,
    ) -> &mut Self {
        self.object(
            Shape::Plane {
                point: Vec3::from(point),
                normal: Vec3::from(normal).normalize_or(Vec3::Y),
                size,
            },
            Mat4::IDENTITY,
            material,
        )
    }

    /// Any shape, placed by `model` (shape → world).
    pub fn object(&mut self, shape: Shape, model: Mat4, material: MaterialId) -> &mut Self {
        self.scene.objects.push(Object {
            shape,
            model,
            material,
            span: None,
        });
        self
    }

    /// The scene.
    pub fn build(&self) -> Scene {
        self.scene.clone()
    }
}

/// A mesh with smooth area-weighted vertex normals; triangles with an index out of range or
/// zero area are skipped and counted.
pub fn smooth_mesh(positions: &[[f32; 3]], triangles: &[[u32; 3]]) -> Mesh {
    let positions: Vec<Vec3> = positions.iter().map(|p| Vec3::from(*p)).collect();
    let mut normals = vec![Vec3::ZERO; positions.len()];
    let mut kept = Vec::with_capacity(triangles.len());
    let mut skipped = 0;
    for tri in triangles {
        let Some([a, b, c]) = tri
            .iter()
            .map(|&i| positions.get(i as usize))
            .collect::<Option<Vec<_>>>()
            .and_then(|v| <[&Vec3; 3]>::try_from(v).ok())
        else {
            skipped += 1;
            continue;
        };
        let face = (*b - *a).cross(*c - *a);
        if face.length_squared() == 0.0 || !face.is_finite() {
            skipped += 1;
            continue;
        }
        for &i in tri {
            normals[i as usize] += face;
        }
        kept.push(*tri);
    }
    let normals = normals
        .into_iter()
        .map(|n| n.normalize_or(Vec3::Y))
        .collect();
    Mesh {
        positions,
        normals,
        uvs: None,
        triangles: kept,
        degenerate_skipped: skipped,
    }
}
