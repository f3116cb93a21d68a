//! Frames: a scene's geometry rasterized region by region ([`crate::raster`]), its visible
//! pixels grouped by (shader, uniform binding) — materials that share a shader and uniform
//! values are one group, whatever their per-object varyings (the paper's shading coherence)
//! — and each group shaded through the JIT over its pixels, regions in parallel (rayon).
//! Output codes are what the machine would store ([`quantize`]); uncovered pixels show the
//! background.

pub mod gbuffer;
pub mod image;
pub mod machine;
pub mod material;

use std::collections::HashMap;
use std::sync::Arc;
use std::time::Instant;

use glam::DVec3;
use ppsl_compiler::back::jit::{JitCache, JitError, JitFunction, JitLayout};
use ppsl_compiler::interp::InputLayout;
use ppsl_compiler::interp::quantize;
use ppsl_compiler::ir::ParamRange;
use rayon::prelude::*;

use crate::geometry::camera::CameraError;
use crate::geometry::{Geometry, Primitive};
use crate::raster::{NONE, RegionRaster, rasterize_region};
use crate::scene::Scene;
use gbuffer::{
    PixelData, min_length_on_triangle, pixel_data, pixel_data_into, push_pixel, supplied,
};
use material::FrameMaterial;

/// How a frame is cut and stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameOptions {
    /// One region: the machine's array (128 × 128 on Pixel-Planes 5).
    pub region_width: u32,
    pub region_height: u32,
    /// Bits of each stored output code (the PNG holds them scaled to 8 bits).
    pub output_bits: u32,
}

impl Default for FrameOptions {
    fn default() -> Self {
        FrameOptions {
            region_width: 128,
            region_height: 128,
            output_bits: 8,
        }
    }
}

impl FrameOptions {
    /// Regions of `machine`'s array, 8-bit outputs.
    pub fn for_machine(machine: &ppsl_compiler::arch::Machine) -> FrameOptions {
        FrameOptions {
            region_width: machine.array_width,
            region_height: machine.array_height,
            ..FrameOptions::default()
        }
    }
}

/// Why a frame cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FrameError {
    #[error(transparent)]
    Camera(#[from] CameraError),
    #[error("object {object} names material {material}, which the scene does not have")]
    MissingMaterial { object: usize, material: u32 },
    #[error(
        "the JIT cannot compile or run the surface `{surface}` of material `{material}`: {error}"
    )]
    Jit {
        material: String,
        surface: String,
        error: JitError,
    },
}

/// One shading pass: a group of materials sharing a shader and its uniform values.
#[derive(Debug, Clone, PartialEq)]
pub struct PassStats {
    pub surface: String,
    /// The materials shaded by this pass, in scene order.
    pub materials: Vec<String>,
    /// Regions in which the pass ran (had visible pixels).
    pub regions: usize,
    /// Pixels it shaded.
    pub pixels: usize,
}

/// `length in [a, b]` promises the geometry broke: triangles whose interpolated values leave
/// the range somewhere.
#[derive(Debug, Clone, PartialEq)]
pub struct LengthViolation {
    pub material: String,
    pub parameter: String,
    pub triangles: usize,
}

/// What making a frame did and how long it took.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FrameStats {
    pub width: u32,
    pub height: u32,
    pub regions: usize,
    /// Triangles of the scene as loaded (two per plane), before culling.
    pub triangles: usize,
    /// Primitives rasterized (after clipping and culling; spheres count one).
    pub primitives: usize,
    /// Pixels some primitive covers.
    pub covered_pixels: usize,
    pub passes: Vec<PassStats>,
    pub length_violations: Vec<LengthViolation>,
    /// Wall time of the geometry pass (transform, setup, binning, rasterization, G-buffer).
    pub geometry_ms: f64,
    /// Parts of `geometry_ms`: transform, clipping, setup and binning; rasterizing the
    /// regions; filling the G-buffer planes of the visible pixels.
    pub setup_ms: f64,
    pub raster_ms: f64,
    pub gbuffer_ms: f64,
    /// Wall time of shading (JIT compile included) and composing the image.
    pub shading_ms: f64,
    /// Wall time compiling surfaces with the JIT (part of `shading_ms`).
    pub jit_compile_ms: f64,
    /// The modeled machine's figures, for a frame made on it ([`machine`]).
    pub machine: Option<machine::MachineStats>,
}

/// A finished frame.
#[derive(Debug, Clone)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    /// 8-bit RGB, row-major, 3 bytes a pixel (a float output as gray).
    pub rgb: Vec<u8>,
    /// Per pixel, the index of the visible material ([`crate::raster::NONE`] for the
    /// background).
    pub material: Vec<u32>,
    /// Per pixel, the depth code of the visible surface (`u32::MAX` for the background).
    pub depth: Vec<u32>,
    pub stats: FrameStats,
}

/// One shading group: a compiled surface, its uniform block and textures.
struct Group {
    function: Arc<JitFunction>,
    jit_layout: JitLayout,
    interp_layout: InputLayout,
    uniforms: Vec<u32>,
    material: usize,
}

/// One shaded region: its RGB bytes and, per pass run there, (group, pixels shaded).
type ShadedRegion = (Vec<u8>, Vec<(usize, usize)>);

/// One region after the geometry pass: its z-buffer and, per group seen there, the pixels
/// (indices into the region) and their input planes.
struct RegionGBuffer {
    raster: RegionRaster,
    groups: Vec<(usize, Vec<u32>, Vec<Vec<f32>>)>,
}

/// The geometry pass and the groups of a frame, before shading: what [`render`] shades, and
/// what tests read to compare the JIT with the interpreter on the same G-buffer.
pub struct Prepared<'a> {
    pub scene: &'a Scene,
    pub materials: &'a [FrameMaterial],
    pub geometry: Geometry,
    pub rasters: Vec<RegionRaster>,
    /// Per material, its shading group.
    pub group_of: Vec<usize>,
    /// Wall ms of the transform, clipping, setup and binning.
    pub setup_ms: f64,
    /// Wall ms of rasterizing every region.
    pub raster_ms: f64,
}

impl Prepared<'_> {
    /// The inputs of pixel `i` of region `k`, or `None` where it shows the background.
    pub fn pixel(&self, k: usize, i: usize) -> Option<(usize, PixelData)> {
        let r = &self.rasters[k];
        let prim = *r.primitive.get(i)?;
        if prim == NONE {
            return None;
        }
        let primitive = &self.geometry.primitives[prim as usize];
        let m = self.scene.objects[primitive.object() as usize].material.0 as usize;
        let material = &self.materials[m];
        let layout = InputLayout::of(&material.surface);
        let w = r.rect.width();
        let (px, py) = (r.rect.x0 + (i % w) as i64, r.rect.y0 + (i / w) as i64);
        Some((
            m,
            pixel_data(
                &self.geometry,
                primitive,
                material,
                &layout,
                px,
                py,
                r.depth[i],
            ),
        ))
    }
}

/// The geometry pass of `scene` and the rasterization of every region (in parallel).
pub fn prepare<'a>(
    scene: &'a Scene,
    materials: &'a [FrameMaterial],
    options: &FrameOptions,
) -> Result<Prepared<'a>, FrameError> {
    for (object, o) in scene.objects.iter().enumerate() {
        if o.material.0 as usize >= materials.len() {
            return Err(FrameError::MissingMaterial {
                object,
                material: o.material.0,
            });
        }
    }
    let start = Instant::now();
    let geometry = Geometry::build(scene, options.region_width, options.region_height)?;
    let setup_ms = ms(start);
    let start = Instant::now();
    let rasters: Vec<RegionRaster> = (0..geometry.regions.count())
        .into_par_iter()
        .map(|k| rasterize_region(&geometry, k))
        .collect();
    let raster_ms = ms(start);
    Ok(Prepared {
        setup_ms,
        raster_ms,
        scene,
        materials,
        geometry,
        rasters,
        group_of: group_materials(materials),
    })
}

/// Per material, the index of its group: materials with the same surface (IR text),
/// uniform block and texture table share one.
pub(crate) fn group_materials(materials: &[FrameMaterial]) -> Vec<usize> {
    let mut keys: HashMap<(String, Vec<u32>, usize), usize> = HashMap::new();
    materials
        .iter()
        .map(|mat| {
            let next = keys.len();
            *keys.entry(mat.shading_key()).or_insert(next)
        })
        .collect()
}

/// Renders `scene` with `materials` (indexed by [`crate::scene::MaterialId`]) on the
/// current rayon pool.
pub fn render(
    scene: &Scene,
    materials: &[FrameMaterial],
    options: &FrameOptions,
) -> Result<Frame, FrameError> {
    let start = Instant::now();
    let prepared = prepare(scene, materials, options)?;
    let groups = compile_groups(&prepared)?;
    let jit_compile_ms = groups.1;
    let groups = groups.0;
    let Prepared {
        geometry,
        rasters,
        group_of,
        setup_ms,
        raster_ms,
        ..
    } = prepared;
    let gbuffer_start = Instant::now();
    let view = geometry.camera.view;
    let object_material: Vec<usize> = scene
        .objects
        .iter()
        .map(|o| o.material.0 as usize)
        .collect();
    let gbuffers: Vec<RegionGBuffer> = rasters
        .into_par_iter()
        .map(|raster| {
            let mut by_group: Vec<(usize, Vec<u32>, Vec<Vec<f32>>)> = Vec::new();
            let mut scratch = PixelData::default();
            let w = raster.rect.width();
            for (i, &prim) in raster.primitive.iter().enumerate() {
                if prim == NONE {
                    continue;
                }
                let primitive = &geometry.primitives[prim as usize];
                let m = object_material[primitive.object() as usize];
                let g = group_of[m];
                let group = &groups[g];
                let slot = match by_group.iter().position(|(gg, _, _)| *gg == g) {
                    Some(s) => s,
                    None => {
                        by_group.push((
                            g,
                            Vec::new(),
                            vec![Vec::new(); group.jit_layout.inputs.len()],
                        ));
                        by_group.len() - 1
                    }
                };
                let (px, py) = (
                    raster.rect.x0 + (i % w) as i64,
                    raster.rect.y0 + (i / w) as i64,
                );
                pixel_data_into(
                    &mut scratch,
                    &geometry,
                    primitive,
                    &materials[m],
                    &group.interp_layout,
                    px,
                    py,
                    raster.depth[i],
                );
                let (_, pixels, planes) = &mut by_group[slot];
                pixels.push(i as u32);
                push_pixel(
                    group.function.surface(),
                    &group.jit_layout,
                    &group.interp_layout,
                    view,
                    &mut scratch,
                    planes,
                );
            }
            RegionGBuffer {
                raster,
                groups: by_group,
            }
        })
        .collect();
    let length_violations = length_violations(scene, materials, &geometry);
    let gbuffer_ms = ms(gbuffer_start);
    let geometry_ms = ms(start) - jit_compile_ms;

    let shade_start = Instant::now();
    let background = options_background(scene, options.output_bits);
    let shaded: Result<Vec<ShadedRegion>, FrameError> = gbuffers
        .par_iter()
        .map(|region| shade_region(region, &groups, materials, background, options))
        .collect();
    let shaded = shaded?;
    let (width, height) = (view.width, view.height);
    let mut rgb = vec![0u8; width as usize * height as usize * 3];
    let mut material = vec![NONE; width as usize * height as usize];
    let mut depth = vec![u32::MAX; width as usize * height as usize];
    let mut pass_pixels: HashMap<usize, (usize, usize)> = HashMap::new();
    for (region, (region_rgb, counts)) in gbuffers.iter().zip(&shaded) {
        let r = &region.raster.rect;
        let w = r.width();
        for row in 0..r.height() {
            let y = r.y0 as usize + row;
            let dst = (y * width as usize + r.x0 as usize) * 3;
            rgb[dst..dst + w * 3].copy_from_slice(&region_rgb[row * w * 3..(row + 1) * w * 3]);
            for col in 0..w {
                let i = row * w + col;
                let o = y * width as usize + r.x0 as usize + col;
                let prim = region.raster.primitive[i];
                depth[o] = region.raster.depth[i];
                if prim != NONE {
                    let obj = geometry.primitives[prim as usize].object() as usize;
                    material[o] = object_material[obj] as u32;
                }
            }
        }
        for &(g, n) in counts {
            let e = pass_pixels.entry(g).or_insert((0, 0));
            e.0 += 1;
            e.1 += n;
        }
    }
    let mut passes: Vec<(usize, PassStats)> = pass_pixels
        .into_iter()
        .map(|(g, (regions, pixels))| {
            let group = &groups[g];
            (
                g,
                PassStats {
                    surface: group.function.surface().name.clone(),
                    materials: materials
                        .iter()
                        .enumerate()
                        .filter(|(m, _)| group_of[*m] == g)
                        .map(|(_, mat)| mat.name.clone())
                        .collect(),
                    regions,
                    pixels,
                },
            )
        })
        .collect();
    passes.sort_by_key(|(g, _)| groups[*g].material);
    let covered_pixels = material.iter().filter(|&&m| m != NONE).count();
    let stats = FrameStats {
        width,
        height,
        regions: geometry.regions.count(),
        triangles: geometry.triangles,
        primitives: geometry.primitives.len(),
        covered_pixels,
        passes: passes.into_iter().map(|(_, p)| p).collect(),
        length_violations,
        geometry_ms,
        setup_ms,
        raster_ms,
        gbuffer_ms,
        shading_ms: ms(shade_start) + jit_compile_ms,
        jit_compile_ms,
        machine: None,
    };
    Ok(Frame {
        width,
        height,
        rgb,
        material,
        depth,
        stats,
    })
}

pub(crate) fn ms(since: Instant) -> f64 {
    since.elapsed().as_secs_f64() * 1e3
}

/// Compiles each group's surface once (through a cache keyed by IR text) and makes its
/// uniform block; returns the groups and the compile time in ms.
fn compile_groups(prepared: &Prepared) -> Result<(Vec<Group>, f64), FrameError> {
    let start = Instant::now();
    let mut cache = JitCache::new();
    let count = prepared.group_of.iter().copied().max().map_or(0, |g| g + 1);
    let mut groups: Vec<Option<Group>> = (0..count).map(|_| None).collect();
    for (m, &g) in prepared.group_of.iter().enumerate() {
        if groups[g].is_some() {
            continue;
        }
        let mat = &prepared.materials[m];
        let jit_error = |error| FrameError::Jit {
            material: mat.name.clone(),
            surface: mat.surface.name.clone(),
            error,
        };
        let function = cache.get_or_compile(&mat.surface).map_err(jit_error)?;
        let uniforms = function.uniforms(&mat.binding).map_err(jit_error)?;
        groups[g] = Some(Group {
            jit_layout: function.layout().clone(),
            interp_layout: InputLayout::of(function.surface()),
            function,
            uniforms,
            material: m,
        });
    }
    Ok((groups.into_iter().flatten().collect(), ms(start)))
}

/// The background's stored codes, as 8-bit PNG bytes.
pub(crate) fn options_background(scene: &Scene, bits: u32) -> [u8; 3] {
    scene
        .background
        .map(|c| to_byte(quantize(f64::from(c), bits), bits))
}

/// A `bits`-bit code scaled to a byte.
pub(crate) fn to_byte(code: u32, bits: u32) -> u8 {
    if bits == 8 {
        return code as u8;
    }
    let full = ((1u64 << bits.min(63)) - 1) as f64;
    ((f64::from(code) / full) * 255.0).round() as u8
}

/// Shades one region: each group's pixels through its JIT function; returns the region's
/// RGB bytes and (group, pixels) per pass run.
fn shade_region(
    region: &RegionGBuffer,
    groups: &[Group],
    materials: &[FrameMaterial],
    background: [u8; 3],
    options: &FrameOptions,
) -> Result<ShadedRegion, FrameError> {
    let n = region.raster.rect.area();
    let mut rgb = Vec::with_capacity(n * 3);
    for _ in 0..n {
        rgb.extend_from_slice(&background);
    }
    let mut counts = Vec::new();
    for (g, pixels, planes) in &region.groups {
        let group = &groups[*g];
        let f = &group.function;
        let inputs: Vec<&[f32]> = planes.iter().map(Vec::as_slice).collect();
        let mut outs = vec![vec![0f32; pixels.len()]; group.jit_layout.outputs];
        let mut out_refs: Vec<&mut [f32]> = outs.iter_mut().map(Vec::as_mut_slice).collect();
        let textures = &*materials[group.material].textures;
        f.run(&group.uniforms, &inputs, &mut out_refs, textures)
            .map_err(|error| FrameError::Jit {
                material: materials[group.material].name.clone(),
                surface: f.surface().name.clone(),
                error,
            })?;
        let bits = options.output_bits;
        for (k, &i) in pixels.iter().enumerate() {
            let dst = i as usize * 3;
            let byte = |c: usize| to_byte(quantize(f64::from(outs[c][k]), bits), bits);
            if outs.len() == 1 {
                let v = byte(0);
                rgb[dst..dst + 3].copy_from_slice(&[v, v, v]);
            } else {
                rgb[dst..dst + 3].copy_from_slice(&[byte(0), byte(1), byte(2)]);
            }
        }
        counts.push((*g, pixels.len()));
    }
    Ok((rgb, counts))
}

/// Per (material, parameter) with a `length in [a, b]` range that the geometry supplies: the
/// triangles on which the interpolated value leaves the range.
pub(crate) fn length_violations(
    scene: &Scene,
    materials: &[FrameMaterial],
    geometry: &Geometry,
) -> Vec<LengthViolation> {
    let mut counts: HashMap<(usize, usize), usize> = HashMap::new();
    let mut checked: Vec<(usize, usize)> = Vec::new();
    for prim in &geometry.primitives {
        let Primitive::Triangle(t) = prim else {
            continue;
        };
        let object = t.object as usize;
        let m = scene.objects[object].material.0 as usize;
        let surface = &materials[m].surface;
        for (p, param) in surface.params.iter().enumerate() {
            let Some(ParamRange::Length { lo, hi }) = param.range else {
                continue;
            };
            let has_uv = geometry.has_uv.get(object).copied().unwrap_or(false);
            let values: [DVec3; 3] = match supplied(surface, p, has_uv) {
                Some(crate::raster::varyings::Attribute::Normal) => t.normal,
                Some(crate::raster::varyings::Attribute::Uv) => {
                    t.uv.map(|uv| DVec3::new(uv.x, uv.y, 0.0))
                }
                None => continue,
            };
            if !checked.contains(&(m, p)) {
                checked.push((m, p));
            }
            let max = values.iter().map(|v| v.length()).fold(0.0, f64::max);
            let min = min_length_on_triangle(values[0], values[1], values[2]);
            if min < lo || max > hi {
                *counts.entry((m, p)).or_insert(0) += 1;
            }
        }
    }
    checked
        .into_iter()
        .map(|(m, p)| LengthViolation {
            material: materials[m].name.clone(),
            parameter: materials[m].surface.params[p].name.clone(),
            triangles: counts.get(&(m, p)).copied().unwrap_or(0),
        })
        .collect()
}
