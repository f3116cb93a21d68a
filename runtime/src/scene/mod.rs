//! Scenes: the data model every later stage reads (`model.rs`) and, next to it, the loaders
//! that make one from a scene file and its meshes.

pub mod model;

pub use model::{
    Camera, Material, MaterialId, MaterialParam, Mesh, Object, ParamValue, Scene, Screen,
    ShaderSource, Shape,
};
