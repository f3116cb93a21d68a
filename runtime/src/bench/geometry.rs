//! The geometry rows of `ppsl bench paper`: the machine's geometry pass
//! ([`crate::machine::raster`]) for one Phong triangle, from the clocks of its real
//! instruction stream — the whole triangle (coverage, depth test and write, the G-buffer at
//! Phong's formats, the material id; the paper: under 8 µs) and the three normal components
//! alone (the paper's 2.25 µs, the figure `qee_setup_clocks` was calibrated from:
//! 3 × (6 + 24) clocks for 24-bit attributes).

use serde::Serialize;

use ppsl_compiler::analysis::Accuracy;
use ppsl_compiler::arch::Machine;
use ppsl_compiler::arch::isa::Program;
use ppsl_compiler::back::pxpl::compile_machine;
use ppsl_compiler::diag::Code;

use super::sim::PHONG_SOURCE;
use crate::api::{Renderer, SceneBuilder};
use crate::geometry::{Geometry, Primitive};
use crate::machine::raster::fields::{self, FieldSource};
use crate::machine::raster::{FrameLayout, RasterMaterial, geometry_program};

/// One geometry row.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GeometryRow {
    pub stage: String,
    pub paper_us: f64,
    pub ppsl_us: f64,
    pub clocks: u64,
    pub instructions: usize,
    /// The fields written and their formats, e.g. `N.x s1.21`.
    pub formats: Vec<String>,
}

/// The rows, for a Phong triangle about 40 pixels across inside one region.
pub fn rows(machine: &Machine) -> Result<Vec<GeometryRow>, crate::Error> {
    let fail = |m: String| crate::Error::nowhere("bench paper", Code::BackendNotYet, m);
    let (w, h) = (machine.array_width, machine.array_height);
    let mut b = SceneBuilder::new(w, h);
    b.look_from([0.0, 0.0, 3.0], [0.0, 0.0, 0.0]);
    let m = b.material_source("phong", PHONG_SOURCE, &[]);
    let s = 0.12 * 128.0 / w.min(h).max(1) as f32;
    // Three vertices with their own normals (a curved surface's triangle).
    b.mesh(
        &[
            [-2.0 * s, -1.5 * s, 0.0],
            [2.0 * s, -s, -0.5],
            [0.0, 2.0 * s, 0.3],
            [0.0, 0.0, -4.0],
        ],
        &[[0, 1, 2], [0, 3, 1], [1, 3, 2], [2, 3, 0]],
        m,
    );
    let scene = b.build();
    let renderer = Renderer::new(scene.clone())?;
    let material = &renderer.materials()[0];
    let geometry = Geometry::build(&scene, w, h).map_err(|e| fail(e.to_string()))?;
    let layout = FrameLayout::new(machine, 1);
    let reduced = Machine {
        memory_bits: machine.memory_bits.saturating_sub(layout.reserved),
        ..machine.clone()
    };
    let program = compile_machine(
        &material.surface,
        &material.binding,
        &reduced,
        &geometry.camera.view,
        Accuracy::default(),
    )
    .map_err(|d| fail(format!("phong does not compile: {:?}", d.iter().next())))?;
    // Only the first triangle: the others are the mesh's back, to give smooth normals.
    let mut one = geometry.clone();
    one.bins = one
        .bins
        .iter()
        .map(|b| b.iter().copied().filter(|&p| p == 0).collect())
        .collect();
    let k = one
        .bins
        .iter()
        .position(|b| !b.is_empty())
        .ok_or_else(|| fail("the triangle is off screen".into()))?;
    let raster = [RasterMaterial {
        program: &program,
        material,
    }];
    let gp = geometry_program(&one, k, &scene, &raster, &layout, machine)
        .map_err(|e| fail(e.to_string()))?;
    // The program's own preamble (clearing the z-buffer) and closing re-enable are per
    // region, not per triangle.
    let pre = u32::from(layout.depth_bits) + u32::from(layout.material_bits);
    let triangle_clocks = gp.clocks - u64::from(pre) - 1;
    let triangle_instrs = gp.program.instrs.len() - pre as usize - 1;
    let formats: Vec<String> = program
        .gbuffer
        .entries
        .iter()
        .map(|e| format!("{} {}", e.name, e.format))
        .collect();
    // The normals alone: the three N fields' plane equations on their own.
    let Primitive::Triangle(t) = &one.primitives[0] else {
        return Err(fail("not a triangle".into()));
    };
    let plan =
        fields::plan(&program, material, false).map_err(|(f, r)| fail(format!("{f}: {r}")))?;
    let normals: Vec<_> = plan
        .into_iter()
        .filter(|f| matches!(f.source, FieldSource::Plane { .. }))
        .collect();
    let region = one.regions.rect(k);
    let array = crate::geometry::bin::PixelRect {
        x1: region.x0 + i64::from(w),
        y1: region.y0 + i64::from(h),
        ..region
    };
    let mut p = Program::new();
    fields::emit_triangle(
        &mut p,
        t,
        &t.setup.rect.intersect(&array),
        &normals,
        machine.qee_word_bits,
    )
    .map_err(|_| fail("the normals do not fit".into()))?;
    let n_clocks = machine.program_clocks(&p);
    Ok(vec![
        GeometryRow {
            stage: format!(
                "complete triangle ({} px): edges, depth test + write, G-buffer, id",
                covered(t, &array)
            ),
            paper_us: 8.0,
            ppsl_us: machine.clocks_to_us(triangle_clocks),
            clocks: triangle_clocks,
            instructions: triangle_instrs,
            formats,
        },
        GeometryRow {
            stage: "interpolate the three normal components of one polygon".into(),
            paper_us: 2.25,
            ppsl_us: machine.clocks_to_us(n_clocks),
            clocks: n_clocks,
            instructions: p.instrs.len(),
            formats: normals
                .iter()
                .map(|f| format!("{} {}", f.name, f.format))
                .collect(),
        },
    ])
}

fn covered(t: &crate::geometry::TrianglePrim, array: &crate::geometry::bin::PixelRect) -> usize {
    let r = t.setup.rect.intersect(array);
    (r.y0..r.y1)
        .flat_map(|y| (r.x0..r.x1).map(move |x| (x, y)))
        .filter(|&(x, y)| t.setup.covers(x, y))
        .count()
}
