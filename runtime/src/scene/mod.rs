//! Scenes: the data model every later stage reads (`model.rs`) and, next to it, the loaders
//! that make one from a scene file and its meshes, and the binding of its materials to
//! compiled shaders (`material.rs`).

pub mod file;
pub mod material;
pub mod model;
pub mod obj;
pub mod transform;

pub use file::{load_scene, parse_scene};
pub use material::{
    BoundMaterial, Override, ShadingKey, UvVarying, bind_materials, parse_overrides,
};
pub use model::{
    Camera, Material, MaterialId, MaterialParam, Mesh, Object, ParamValue, Scene, Screen,
    ShaderSource, Shape,
};
