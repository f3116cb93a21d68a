//! The geometry pass on the modeled machine: per region, one instruction stream that
//! rasterizes every primitive binned there into pixel memory — coverage into the enable bit
//! through the QEE, the depth test and write, then under the final enable every G-buffer
//! field of the primitive's material and its material id — so that the shading passes find
//! their inputs where their compiled programs expect them.
//!
//! This file is the contract between the geometry pass and the machine frame
//! (`crate::frame::machine`): [`FrameLayout`] (the frame's own bits at the top of memory) and
//! [`geometry_program`]. The parts: [`edges`] (coverage, the graphics processor's edge
//! classification), [`sphere`] (a sphere's coverage through the QEE's quadratic terms, then
//! its depth code, normal and `uv` per pixel: [`sphere_pixel`]'s and [`sphere_uv`]'s
//! routines, placed into real bits by [`place`]), [`depth`] (the z-buffer test and write),
//! [`fields`] (G-buffer plane equations and constants), [`bands`] (`perspective` fields over
//! several bands of the denominator and the clamp of their derivative numerators, per pixel,
//! after the material id), [`position`] (the loaded `P`, per pixel once per region from the
//! final z-buffer, after the windows are stored), [`window`] (fields kept in the
//! backing store: written into windows of pixel memory, each stored to its block once at the
//! end of the pass), [`emit`] (the instruction shapes). `docs/rasterization.md`
//! "The machine's geometry pass" states the numerics.
//!
//! Per primitive the stream is: `E = 1` unmasked; each edge whose sign varies over the array
//! streamed to its sign and `E &=` it (constant-sign edges resolved here, a triangle outside
//! every pixel culled); the depth test (`E &=` nearer) and write; the fields; the material
//! id; then a triangle's `perspective` fields that are not one plane, band by band
//! ([`bands`]: they narrow the enable). Fields that are one constant for every primitive of a material (e.g. Phong's `kd`,
//! `ks`) are written once per region instead, at the end, under `E = (material id == m)`:
//! a pixel holds one material, so that is the same G-buffer for fewer clocks. The QEE samples absolute pixel indices (the simulator's origin is the region's first
//! pixel); coefficients are reduced modulo `2^bits` of what they deliver, which changes no
//! delivered bit and keeps them within `qee_coeff_bits`.

pub mod bands;
pub mod depth;
pub mod edges;
pub mod emit;
pub mod fields;
pub mod place;
pub mod position;
pub mod sphere;
pub mod sphere_pixel;
pub mod sphere_uv;
#[cfg(test)]
mod tests;
pub mod window;

use std::convert::Infallible;

use ppsl_compiler::arch::Machine;
use ppsl_compiler::arch::isa::{Addr, Field, Program};
use ppsl_compiler::back::pxpl::MachineProgram;
use ppsl_compiler::diag::Code;

use crate::frame::material::FrameMaterial;
use crate::geometry::bin::PixelRect;
use crate::geometry::{Geometry, Primitive};
use crate::raster::setup::{DEPTH_BITS, DEPTH_PLANE_BITS};
use crate::scene::Scene;
use edges::EdgeTest;
use fields::{FieldPlan, PlaneError};
use window::Windows;

/// The frame's own bits: what survives every shading pass of a region. They sit at the top of
/// memory, `[memory_bits − reserved, memory_bits)`; materials are compiled for the machine
/// less these bits (`ppsl build --reserve R`), so no shading pass touches them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameLayout {
    /// The machine's memory bits per pixel (208 on Pixel-Planes 5).
    pub memory_bits: u32,
    /// R: how many bits at the top of memory the frame keeps.
    pub reserved: u32,
    /// The z-buffer: the visible depth code, one frame-wide format: `DEPTH_BITS + 1` bits, the
    /// background all ones (`2^25 − 1`, above every code, as the CPU's `u32::MAX`).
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
    /// Per sphere it rasterizes, what its per-pixel part did.
    pub spheres: Vec<sphere::SphereStats>,
    /// The backing-store blocks it writes through windows (`window`), and where.
    pub windows: Windows,
    /// Primitives it rasterizes whose material keeps fields in the backing store: what a
    /// load–modify–store per primitive would pay `2 × block_transfer_clocks` per block for
    /// (where the fields are per-material constants, written once per region here, it
    /// would not need to).
    pub window_primitives: usize,
    /// Triangles whose `perspective` fields it wrote band by band (`bands`), summed.
    pub bands: bands::BandTotals,
    /// Per material present that loads `P`, what making it per pixel cost (`position`).
    pub position: Vec<position::PositionStats>,
}

/// Why a region's geometry pass cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeometryError {
    /// The geometry pass on the machine is not built yet (no longer returned).
    #[error("the geometry pass on the machine is not built yet")]
    NotBuilt,
    /// A G-buffer field the geometry pass does not write (E1210).
    #[error(
        "material `{material}`: the machine's geometry pass cannot write G-buffer field `{field}`: {reason}"
    )]
    Field {
        material: String,
        field: String,
        reason: String,
    },
    /// A primitive the geometry pass does not rasterize (E1211).
    #[error(
        "object {object}: {what} on the machine is not built yet (render it with the JIT backend)"
    )]
    Primitive { object: u32, what: String },
    /// Numbers that do not fit the machine's QEE (E1212).
    #[error("{0}")]
    Numerics(String),
    /// A sphere whose per-pixel fields the geometry pass cannot make (E1213).
    #[error(
        "object {object}: the machine's geometry pass cannot make this sphere's fields per \
         pixel: {reason} (render it with the JIT backend)"
    )]
    SphereDepth { object: u32, reason: String },
}

impl GeometryError {
    /// The diagnostic code.
    pub fn code(&self) -> Code {
        match self {
            GeometryError::NotBuilt => Code::BackendNotYet,
            GeometryError::Field { .. } => Code::GeometryFieldUnsupported,
            GeometryError::Primitive { .. } => Code::GeometryPrimitiveUnsupported,
            GeometryError::Numerics(_) => Code::GeometryNumerics,
            GeometryError::SphereDepth { .. } => Code::GeometrySphereDepth,
        }
    }
}

impl FrameLayout {
    /// The layout of a frame with `materials` materials on `machine`.
    pub fn new(machine: &Machine, materials: usize) -> FrameLayout {
        let material_bits = (usize::BITS - materials.leading_zeros()).max(1) as u16;
        let depth_bits = DEPTH_BITS as u16 + 1;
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

/// One material's fields as the geometry pass writes them.
struct MaterialFields {
    /// Per whether the object supplies `uv`: the fields written per primitive, or why not.
    per_primitive: [Result<Vec<FieldPlan>, fields::Refusal>; 2],
    /// Constants equal for every object of the material: written once per region.
    per_region: Vec<FieldPlan>,
}

impl MaterialFields {
    fn new(m: &RasterMaterial<'_>, windows: &Windows) -> MaterialFields {
        let mut per_primitive = [false, true].map(|uv| fields::plan(m.program, m.material, uv));
        for plan in per_primitive.iter_mut().flatten() {
            windows.relocate(plan);
        }
        let oks: Vec<&Vec<FieldPlan>> = per_primitive
            .iter()
            .filter_map(|p| p.as_ref().ok())
            .collect();
        let common = |n: usize| match oks.first().map(|p| &p[n].source) {
            Some(s @ fields::FieldSource::Constant(_)) => oks.iter().all(|p| &p[n].source == s),
            _ => false,
        };
        let len = oks.first().map_or(0, |p| p.len());
        let keep: Vec<bool> = (0..len).map(|n| !common(n)).collect();
        let per_region = oks
            .first()
            .map(|p| {
                p.iter()
                    .zip(&keep)
                    .filter(|(_, k)| !**k)
                    .map(|(f, _)| f.clone())
                    .collect()
            })
            .unwrap_or_default();
        for plan in per_primitive.iter_mut().flatten() {
            let mut n = 0;
            plan.retain(|_| {
                n += 1;
                keep[n - 1]
            });
        }
        MaterialFields {
            per_primitive,
            per_region,
        }
    }
}

/// The instruction stream that rasterizes region `k` of `geometry`. Run on a simulator whose
/// memory is all zeros and whose origin is the region's first pixel, it leaves in every pixel:
/// the depth field holding the visible depth code (all ones for the background), the
/// material field the visible material's id (0 for the background), and bits `[0, G)` the
/// G-buffer of the visible material as its program's layout places it. Other bits below the
/// reserve are unspecified, and `E` is 1 everywhere at the end; each backing-store block a
/// material present keeps fields in holds them (`window`: `GeometryProgram::windows` says
/// where they were written). A field that is not built (a `unit` varying whose vertex
/// values differ), a loaded `P` whose routine finds no room (`position`), or a block for which neither its own window nor the
/// transient one finds room below the reserve, is refused with E1210 naming the field (a
/// `perspective` varying is built over up to `bands::MAX_BANDS` bands, its clamp given a
/// scratch bit); a sphere (coverage, depth and normal per pixel built, `sphere::emit_sphere`)
/// with E1213 for what on it is not (its perspective `uv`'s derivative numerators, an
/// ellipsoid's normal, …) or E1211 (across
/// the near or far plane) —
/// when a primitive of theirs is binned in the region.
pub fn geometry_program(
    geometry: &Geometry,
    k: usize,
    scene: &Scene,
    materials: &[RasterMaterial<'_>],
    layout: &FrameLayout,
    machine: &Machine,
) -> Result<GeometryProgram, GeometryError> {
    let word = machine.qee_word_bits;
    if word < DEPTH_PLANE_BITS {
        return Err(GeometryError::Numerics(format!(
            "the depth plane needs {DEPTH_PLANE_BITS} QEE bits (a {DEPTH_BITS}-bit code and its \
             fraction bits); this machine's QEE delivers {word}"
        )));
    }
    let region = geometry.regions.rect(k);
    let array = PixelRect {
        x0: region.x0,
        y0: region.y0,
        x1: region.x0 + i64::from(machine.array_width),
        y1: region.y0 + i64::from(machine.array_height),
    };
    // Per material, made at its first primitive: its fields per primitive and per region.
    let mut plans: Vec<Option<MaterialFields>> = (0..materials.len()).map(|_| None).collect();
    let mut p = Program::new();
    let bins = geometry.bins.get(k).map_or(&[][..], |b| &b[..]);
    p.instrs.reserve(bins.len() * 160);
    p.fields.push(Field {
        name: "depth".into(),
        start: layout.depth_start,
        width: layout.depth_bits,
        signed: false,
    });
    p.fields.push(Field {
        name: "material".into(),
        start: layout.material_start,
        width: layout.material_bits,
        signed: false,
    });
    p.comment(format!(
        "geometry pass of region {k}: clear the z-buffer and material id"
    ));
    let depth_w = u32::from(layout.depth_bits);
    emit::const_to_field(&mut p, layout.depth_start, depth_w, -1, true);
    emit::const_to_field(
        &mut p,
        layout.material_start,
        u32::from(layout.material_bits),
        0,
        true,
    );
    let mut primitives = 0;
    let mut window_primitives = 0;
    // The first bit above every material's on-chip G-buffer: a sphere's per-pixel routine
    // under its coverage works there (or stores the G-buffer first).
    let gbuffer_end = materials
        .iter()
        .map(|m| m.program.gbuffer.on_chip_end())
        .max()
        .unwrap_or(0);
    let windows = region_windows(geometry, bins, scene, materials, layout, machine)?;
    // A sphere that stores the G-buffer around its routine does so to blocks from here up:
    // above the fields' blocks when transient windows write those during the pass.
    let scratch_block = if windows.transient {
        windows
            .windows
            .iter()
            .map(|&(b, _)| b + 1)
            .max()
            .unwrap_or(0)
    } else {
        0
    };
    let mut sphere_stats = Vec::new();
    // A bit no pixel keeps anything in: where a banded triangle saves its enable.
    // (Above a transient window, which each primitive loads whole.)
    let windows_top = if windows.transient {
        Addr::try_from(windows.span_end).unwrap_or(Addr::MAX)
    } else {
        windows.end
    };
    let scratch = Some(gbuffer_end.max(windows_top)).filter(|&b| b < layout.depth_start);
    let mut band_totals = bands::BandTotals::default();
    for &id in bins {
        let prim = &geometry.primitives[id as usize];
        let object = prim.object();
        let (t, rr, tests) = match prim {
            Primitive::Triangle(t) => {
                let rr = t.setup.rect.intersect(&array);
                if rr.is_empty() {
                    continue;
                }
                let tests = t.setup.edges.map(|e| edges::classify(&e, &array));
                if tests.contains(&EdgeTest::Outside) {
                    continue;
                }
                (t, rr, tests)
            }
            Primitive::Sphere(s) => {
                let (Some(q), Some(coverage)) =
                    (s.coverage.as_deref(), sphere::classify(s, &array))
                else {
                    return Err(GeometryError::Primitive {
                        object,
                        what: "a sphere across the near or far plane".into(),
                    });
                };
                let sphere::SphereCoverage::Stream {
                    sides,
                    quadratic_bits,
                } = coverage
                else {
                    continue;
                };
                let (material, fields) =
                    object_fields(geometry, scene, materials, &mut plans, object, &windows)?;
                let plan = ObjectPlan {
                    fields: fields.to_vec(),
                    material,
                };
                primitives += 1;
                if keeps_blocks(&materials[plan.material]) {
                    window_primitives += 1;
                }
                p.comment(format!("sphere {id} (object {object})"));
                emit::enable_all(&mut p);
                sphere::emit_coverage(&mut p, q, &sides, quadratic_bits);
                let r = s.rect.intersect(&array);
                let emit = |p: &mut Program, end: u16| {
                    sphere::emit_sphere(
                        p,
                        s,
                        q,
                        &r,
                        &geometry.camera.view,
                        &plan.fields,
                        layout,
                        end,
                        scratch_block,
                        machine,
                    )
                };
                let stats = if windows.is_empty() {
                    emit(&mut p, gbuffer_end)
                } else {
                    sphere_around_windows(
                        &mut p,
                        &windows,
                        gbuffer_end,
                        &plan.fields,
                        layout.depth_start,
                        machine,
                        emit,
                    )
                }
                .map_err(|reason| GeometryError::SphereDepth { object, reason })?;
                sphere_stats.push(stats);
                if windows.transient {
                    let Ok(()) = by_block(&mut p, &plan.fields, &windows, |p, group| {
                        write_constants(p, group);
                        Ok::<(), Infallible>(())
                    });
                } else {
                    write_constants(&mut p, &plan.fields);
                }
                emit::const_to_field(
                    &mut p,
                    layout.material_start,
                    u32::from(layout.material_bits),
                    plan.material as i64 + 1,
                    false,
                );
                continue;
            }
        };
        let (m, plan) = object_fields(geometry, scene, materials, &mut plans, object, &windows)?;
        let material = &materials[m];
        primitives += 1;
        if keeps_blocks(material) {
            window_primitives += 1;
        }
        p.comment(format!("triangle {id} (object {object})"));
        emit::enable_all(&mut p);
        for test in &tests {
            if let EdgeTest::Stream { a, b, c, bits } = *test {
                if bits > word {
                    return Err(GeometryError::Numerics(format!(
                        "an edge of triangle {id} needs {bits} QEE bits over region {k}; the \
                         QEE delivers {word}"
                    )));
                }
                emit::load_linear(&mut p, a, b, c, bits);
                emit::sign_to_enable(&mut p, bits);
            }
        }
        depth::test_and_write(&mut p, &t.setup.depth, layout);
        let refusal = |(field, e): (String, PlaneError)| {
            let material = material.material.name.clone();
            plane_refusal(e, id, object, word, material, field)
        };
        // The fields left to the bands, by block: each group banded after the material id,
        // a block's inside its window (a transient one loaded again around them).
        let mut banded: Vec<(Option<u16>, Vec<FieldPlan>)> = Vec::new();
        if windows.transient {
            by_block(&mut p, plan, &windows, |p, group| {
                let left = fields::emit_triangle(p, t, &rr, group, word)
                    .map_err(|(n, e)| (group[n].name.clone(), e))?;
                if left {
                    banded.push((group[0].block, group.to_vec()));
                }
                Ok(())
            })
            .map_err(refusal)?;
        } else if fields::emit_triangle(&mut p, t, &rr, plan, word)
            .map_err(|(n, e)| (plan[n].name.clone(), e))
            .map_err(refusal)?
        {
            banded.push((None, plan.to_vec()));
        }
        emit::const_to_field(
            &mut p,
            layout.material_start,
            u32::from(layout.material_bits),
            m as i64 + 1,
            false,
        );
        if !banded.is_empty() {
            p.comment(format!(
                "triangle {id}: its perspective fields band by band"
            ));
            let mut q = Program::new();
            // The bands narrow the enable: every group after the first starts again from the
            // triangle's final enable, kept in the bit above the clamps' scratch.
            let keep = match scratch.map(|s| s + 1).filter(|&b| b < layout.depth_start) {
                _ if banded.len() == 1 => None,
                Some(bit) => Some(bit),
                None => {
                    return Err(refusal((
                        banded[1].1[0].name.clone(),
                        PlaneError::NoScratch,
                    )));
                }
            };
            if let Some(bit) = keep {
                emit::save_enable(&mut q, bit);
            }
            let mut stats = bands::BandStats::default();
            for (i, (block, group)) in banded.iter().enumerate() {
                if let Some(bit) = keep.filter(|_| i > 0) {
                    emit::restore_enable(&mut q, bit);
                }
                let band = |q: &mut Program| {
                    bands::emit_banded(q, t, &rr, group, word, scratch)
                        .map_err(|(n, e)| (group[n].name.clone(), e))
                };
                let s = match block {
                    None => band(&mut q),
                    Some(b) => windows.around(&mut q, *b, band),
                }
                .map_err(refusal)?;
                stats.merge(&s);
            }
            band_totals.add(&stats, machine.program_clocks(&q));
            place::append(&mut p, &q);
        }
    }
    for (m, fields) in plans.iter().enumerate() {
        let Some(fields) = fields.as_ref().filter(|f| !f.per_region.is_empty()) else {
            continue;
        };
        p.comment(format!(
            "the per-material constants of `{}`",
            materials[m].material.name
        ));
        emit::select_value(
            &mut p,
            layout.material_start,
            u32::from(layout.material_bits),
            m as i64 + 1,
        );
        let Ok(()) = by_block(&mut p, &fields.per_region, &windows, |p, group| {
            write_constants(p, group);
            Ok::<(), Infallible>(())
        });
    }
    if !windows.is_empty() {
        p.comment("the windows to their backing-store blocks");
        windows.store(&mut p);
    }
    // The loaded `P`, once per region from the final z-buffer: the windows are stored, so
    // nothing lives above the G-buffers any more; scratch blocks above every layout's.
    let first_free_block = materials
        .iter()
        .flat_map(|m| m.program.gbuffer.entries.iter())
        .filter_map(|e| e.block)
        .map(|b| b + 1)
        .max()
        .unwrap_or(0);
    let view = &geometry.camera.view;
    let region_rect = region.intersect(&array);
    let mut position_stats = Vec::new();
    for (m, material) in materials.iter().enumerate() {
        if plans[m].is_none() || !position::loads_position(material.program) {
            continue;
        }
        let stats = position::targets(material.program)
            .and_then(|targets| {
                position::emit_position(
                    &mut p,
                    &targets,
                    m as i64 + 1,
                    view,
                    &region_rect,
                    layout,
                    gbuffer_end,
                    first_free_block,
                    machine,
                )
            })
            .map_err(|reason| GeometryError::Field {
                material: material.material.name.clone(),
                field: "P".into(),
                reason,
            })?;
        position_stats.push(stats);
    }
    emit::enable_all(&mut p);
    p.validate(machine)
        .map_err(|e| GeometryError::Numerics(format!("the geometry pass is not valid: {e}")))?;
    let clocks = machine.program_clocks(&p);
    Ok(GeometryProgram {
        program: p,
        clocks,
        primitives,
        spheres: sphere_stats,
        windows,
        window_primitives,
        bands: band_totals,
        position: position_stats,
    })
}

/// The E1210 refusal of field `field` of `material` on triangle `id` of `object`.
fn plane_refusal(
    e: PlaneError,
    id: u32,
    object: u32,
    word: u32,
    material: String,
    field: String,
) -> GeometryError {
    match e {
        PlaneError::OutOfRange => GeometryError::Field {
            material,
            field,
            reason: format!(
                "triangle {id} of object {object} has vertex values outside the \
                 declared range, which the CPU clamps per pixel (not built)"
            ),
        },
        PlaneError::Wraps => GeometryError::Field {
            material,
            field,
            reason: format!(
                "on triangle {id} of object {object} the field's format has no room \
                 for the plane's rounding"
            ),
        },
        PlaneError::TooWide => GeometryError::Field {
            material,
            field,
            reason: format!("the field is wider than the QEE's {word} bits"),
        },
        PlaneError::Bands => GeometryError::Field {
            material,
            field,
            reason: format!(
                "triangle {id} of object {object} spans more than {} bands of the \
                 perspective denominator (a vertex 4^{} times farther than the nearest), or \
                 its band planes need more precision than f64 coefficients give (not built)",
                bands::MAX_BANDS,
                bands::MAX_BANDS
            ),
        },
        PlaneError::Clamped => GeometryError::Field {
            material,
            field,
            reason: format!(
                "on triangle {id} of object {object} a derivative numerator reaches its \
                 ±0.01 clamp"
            ),
        },
        PlaneError::NoScratch => GeometryError::Field {
            material,
            field,
            reason: format!(
                "on triangle {id} of object {object} a derivative numerator reaches its \
                 ±0.01 clamp, whose per-pixel test saves the enable in a bit above the \
                 G-buffers and below the frame's reserve, and none is free"
            ),
        },
        PlaneError::NotConstant => GeometryError::Field {
            material,
            field,
            reason: format!(
                "a `unit` varying is normalized per pixel, not built: the vertex values \
                 of triangle {id} of object {object} differ (only flat triangles, whose \
                 normalized value is one constant, are written)"
            ),
        },
    }
}

/// The per-primitive fields of `object`'s material (made at its first primitive), and the
/// material's index.
struct ObjectPlan {
    fields: Vec<FieldPlan>,
    material: usize,
}

/// The material of `object` (its index) and the fields its primitives write (the plan made
/// once per material, for primitives with and without `vt` coordinates), or the error that
/// refuses them.
fn object_fields<'p>(
    geometry: &Geometry,
    scene: &Scene,
    materials: &[RasterMaterial<'_>],
    plans: &'p mut [Option<MaterialFields>],
    object: u32,
    windows: &Windows,
) -> Result<(usize, &'p [FieldPlan]), GeometryError> {
    let m = scene
        .objects
        .get(object as usize)
        .map(|o| o.material.0 as usize)
        .filter(|&m| m < materials.len())
        .ok_or_else(|| {
            GeometryError::Numerics(format!("object {object} has no material of the frame"))
        })?;
    let has_uv = geometry
        .has_uv
        .get(object as usize)
        .copied()
        .unwrap_or(false);
    let material = &materials[m];
    let plan = &plans[m]
        .get_or_insert_with(|| MaterialFields::new(material, windows))
        .per_primitive[usize::from(has_uv)];
    let fields = plan
        .as_ref()
        .map_err(|(field, reason)| GeometryError::Field {
            material: material.material.name.clone(),
            field: field.clone(),
            reason: reason.clone(),
        })?;
    Ok((m, fields))
}

/// The windows of the region whose bins are `bins`: one per backing-store block that the
/// material of some primitive binned there keeps fields in (`window`), or E1210 naming a
/// field of the first block without room.
fn region_windows(
    geometry: &Geometry,
    bins: &[u32],
    scene: &Scene,
    materials: &[RasterMaterial<'_>],
    layout: &FrameLayout,
    machine: &Machine,
) -> Result<Windows, GeometryError> {
    let mut present = vec![false; materials.len()];
    for &id in bins {
        let object = geometry.primitives[id as usize].object();
        if let Some(m) = scene.objects.get(object as usize)
            && let Some(p) = present.get_mut(m.material.0 as usize)
        {
            *p = true;
        }
    }
    let entries = || {
        materials
            .iter()
            .zip(&present)
            .filter(|(_, p)| **p)
            .flat_map(|(m, _)| m.program.gbuffer.entries.iter())
    };
    let mut blocks: Vec<u16> = entries().filter_map(|e| e.block).collect();
    blocks.sort_unstable();
    blocks.dedup();
    // Per block, the bits some present material's fields use; the windows start above the
    // on-chip G-buffers of the materials present (bits only absent ones use are free here).
    let used: Vec<(u16, u16)> = blocks
        .iter()
        .map(|&b| {
            let hi = entries()
                .filter(|e| e.block == Some(b))
                .map(|e| e.start + e.width)
                .max()
                .unwrap_or(0);
            (b, hi)
        })
        .collect();
    let gbuffer_end = entries()
        .filter(|e| e.block.is_none())
        .map(|e| e.start + e.width)
        .max()
        .unwrap_or(0);
    let side_by_side = Windows::new(&used, gbuffer_end, layout.depth_start, machine);
    side_by_side.or_else(|b| {
        Windows::transient(&used, gbuffer_end, layout.depth_start, machine).ok_or(b)
    }).map_err(|b| {
        let (m, e) = materials
            .iter()
            .zip(&present)
            .filter(|(_, p)| **p)
            .find_map(|(m, _)| {
                let e = m
                    .program
                    .gbuffer
                    .entries
                    .iter()
                    .find(|e| e.block == Some(b))?;
                Some((m, e))
            })
            .expect("the block is some present material's");
        GeometryError::Field {
            material: m.material.name.clone(),
            field: e.name.clone(),
            reason: format!(
                "it is kept in backing-store block {b}, which the geometry pass writes through a \
                 {}-bit window of pixel memory above the G-buffers of the region's materials \
                 (bit {gbuffer_end}) and below the frame's reserve (bit {}), and there is no \
                 room for it",
                machine.block_bits, layout.depth_start
            ),
        }
    })
}

/// A sphere's depth and fields in a region with windows: its routine first given the
/// windows as part of the G-buffer (`emit(p, end)` with `end` above them); where that leaves
/// it no room, the windows saved to scratch blocks around it instead, unless a field it
/// makes per pixel lives in a window.
fn sphere_around_windows(
    p: &mut Program,
    windows: &Windows,
    gbuffer_end: u16,
    plans: &[FieldPlan],
    limit: u16,
    machine: &Machine,
    emit: impl Fn(&mut Program, u16) -> Result<sphere::SphereStats, String>,
) -> Result<sphere::SphereStats, String> {
    let per_pixel_in_block = plans.iter().any(|f| {
        f.block.is_some()
            && !matches!(
                f.source,
                fields::FieldSource::Constant(_) | fields::FieldSource::Position { .. }
            )
    });
    if windows.transient {
        // Nothing lives in a transient window between primitives: the routine has the bits
        // above the G-buffer; what it makes per pixel must be on chip.
        if per_pixel_in_block {
            return Err(
                "a field it makes per pixel is kept in a backing-store block whose \
                        window is loaded per primitive, which its routine's scratch would \
                        overwrite (not built)"
                    .into(),
            );
        }
        return emit(p, gbuffer_end);
    }
    let mut q = Program::new();
    let first = match emit(&mut q, windows.end.max(gbuffer_end)) {
        Ok(stats) => {
            place::append(p, &q);
            return Ok(stats);
        }
        Err(e) => e,
    };
    if per_pixel_in_block {
        return Err(first);
    }
    let low = u32::from(gbuffer_end).div_ceil(machine.block_bits.max(1));
    let saved = machine.program_clocks(&{
        let mut s = Program::new();
        windows
            .scratch(&mut s, machine, low, limit, true)
            .ok_or_else(|| format!("{first} (and the windows cannot be saved around it)"))?;
        s
    });
    windows.scratch(p, machine, low, limit, true);
    let mut stats = emit(p, gbuffer_end)?;
    windows.scratch(p, machine, low, limit, false);
    stats.clocks += 2 * saved;
    stats.stored = true;
    Ok(stats)
}

/// The per-object constants among `fields` into their bits.
fn write_constants(p: &mut Program, fields: &[FieldPlan]) {
    for f in fields {
        if let fields::FieldSource::Constant(raw) = f.source {
            emit::const_to_field(p, f.start, u32::from(f.width), raw, false);
        }
    }
}

/// `emit` over `fields` grouped by where they live: the on-chip ones first, then each
/// backing-store block's inside its window (`Windows::around`: a transient window is loaded
/// and stored back around them).
fn by_block<E>(
    p: &mut Program,
    fields: &[FieldPlan],
    windows: &Windows,
    mut emit: impl FnMut(&mut Program, &[FieldPlan]) -> Result<(), E>,
) -> Result<(), E> {
    let mut blocks: Vec<Option<u16>> = fields.iter().map(|f| f.block).collect();
    blocks.sort_unstable();
    blocks.dedup();
    for b in blocks {
        let group: Vec<FieldPlan> = fields.iter().filter(|f| f.block == b).cloned().collect();
        match b {
            None => emit(p, &group)?,
            Some(b) => windows.around(p, b, |p| emit(p, &group))?,
        }
    }
    Ok(())
}

/// Whether `m`'s layout keeps a field in the backing store.
fn keeps_blocks(m: &RasterMaterial<'_>) -> bool {
    m.program.gbuffer.entries.iter().any(|e| e.block.is_some())
}
