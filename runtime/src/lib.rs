//! The ppsl runtime: the modeled Pixel-Planes 5 machine, the rasterizer, frames, scenes,
//! validation and the embedding API (the `ppsl` command line, in the binary, is its client).
//! See `src/README.md` for the map.

pub mod api;
pub mod bench;
pub mod error;
pub mod frame;
pub mod fuzz;
pub mod geometry;
pub mod machine;
pub mod memmap;
pub mod picture;
pub mod raster;
pub mod scene;
pub mod textures;
pub mod validate;

pub use api::{Backend, Rendered, Renderer, SceneBuilder, Shader};
pub use error::{Error, Result};
