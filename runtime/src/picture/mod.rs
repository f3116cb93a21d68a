//! A small drawing layer for the pictures the commands write (`validate --diff`'s contact
//! sheet, `build --emit memmap`): an RGB canvas with filled and outlined rectangles, lines,
//! images pasted in and text in a bitmap font (`canvas.rs`, `font.rs`), and colour ramps with
//! a labelled, ticked legend (`legend.rs`). Everything is integer and deterministic, so a
//! picture's bytes are a product of its inputs that tests can snapshot.

pub mod canvas;
pub mod font;
pub mod legend;

pub use canvas::{Canvas, Rect};
pub use legend::Ramp;
