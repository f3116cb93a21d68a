//! The geometry pass on the modeled machine: per region, one instruction stream that
//! rasterizes every primitive binned there into pixel memory — coverage into the enable bit
//! through the QEE, the depth test and write, then under the final enable every G-buffer
//! field of the primitive's material and its material id — so that the shading passes find
//! their inputs where their compiled programs expect them.
//!
//! This file is the contract between the geometry pass and the machine frame
//! (`crate::frame::machine`): [`FrameLayout`] (the frame's own bits at the top of memory) and
//! [`geometry_program`].

use ppsl_compiler::arch::Machine;
use ppsl_compiler::arch::isa::Program;
use ppsl_compiler::back::pxpl::MachineProgram;

use crate::frame::material::FrameMaterial;
use crate::geometry::Geometry;
use crate::scene::Scene;

/// The frame's own bits: what survives every shading pass of a region. They sit at the top of
/// memory, `[memory_bits − reserved, memory_bits)`; materials are compiled for the machine
/// less these bits (`ppsl build --reserve R`), so no shading pass touches them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameLayout {
    /// The machine's memory bits per pixel (208 on Pixel-Planes 5).
    pub memory_bits: u32,
    /// R: how many bits at the top of memory the frame keeps.
    pub reserved: u32,
    /// The z-buffer: the visible depth code, one frame-wide format.
    pub depth_start: u16,
    pub depth_bits: u16,
    /// The material id: 0 for the background, material index + 1 elsewhere.
    pub material_start: u16,
    pub material_bits: u16,
}

/// One material as the geometry pass writes it: its compiled program (whose G-buffer layout
/// says where each field goes, in which format) and the material (its per-object constants).
#[derive(Debug, Clone, Copy)]
pub struct RasterMaterial<'a> {
    pub program: &'a MachineProgram,
    pub material: &'a FrameMaterial,
}

/// The geometry pass of one region.
#[derive(Debug, Clone)]
pub struct GeometryProgram {
    pub program: Program,
    /// Its clocks on the machine (raster time).
    pub clocks: u64,
    /// Primitives it rasterizes (those binned in the region that the graphics processor did
    /// not cull).
    pub primitives: usize,
}

/// Why a region's geometry pass cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeometryError {
    /// The geometry pass on the machine is not built yet.
    #[error("the geometry pass on the machine is not built yet")]
    NotBuilt,
}

impl FrameLayout {
    /// The layout of a frame with `materials` materials on `machine`.
    pub fn new(machine: &Machine, materials: usize) -> FrameLayout {
        let material_bits = (usize::BITS - materials.leading_zeros()).max(1) as u16;
        let depth_bits = crate::raster::setup::DEPTH_BITS as u16;
        let reserved = u32::from(depth_bits) + u32::from(material_bits);
        let depth_start = (machine.memory_bits - reserved) as u16;
        FrameLayout {
            memory_bits: machine.memory_bits,
            reserved,
            depth_start,
            depth_bits,
            material_start: depth_start + depth_bits,
            material_bits,
        }
    }
}

/// The instruction stream that rasterizes region `k` of `geometry`. Run on a simulator whose
/// memory is all zeros and whose origin is the region's first pixel, it leaves in every pixel:
/// the depth field holding the visible depth code (all ones for the background), the
/// material field the visible material's id (0 for the background), and bits `[0, G)` the
/// G-buffer of the visible material as its program's layout places it (fields the layout puts
/// in a backing-store block, in that block). Other bits below the reserve are unspecified.
pub fn geometry_program(
    geometry: &Geometry,
    k: usize,
    scene: &Scene,
    materials: &[RasterMaterial<'_>],
    layout: &FrameLayout,
    machine: &Machine,
) -> Result<GeometryProgram, GeometryError> {
    let _ = (geometry, k, scene, materials, layout, machine);
    Err(GeometryError::NotBuilt)
}
