//! The machine's geometry pass (`machine::raster`) against the CPU reference rasterizer
//! (`raster::rasterize_region`): coverage, depth codes and material ids identical pixel for
//! pixel on random triangles, a primitive spanning ±100,000 pixels and the shipped scenes'
//! meshes; every decoded G-buffer field within its stated bound of the CPU's quantized value;
//! the listing and clocks of one triangle.

use std::path::Path;

use ppsl_compiler::analysis::Accuracy;
use ppsl_compiler::arch::Machine;
use ppsl_compiler::arch::asm::format_program;
use ppsl_compiler::back::pxpl::perspective::SLOPE_SCALE;
use ppsl_compiler::back::pxpl::{MachineProgram, compile_machine};
use ppsl_compiler::interp::Rng;
use ppsl_runtime::api::{Renderer, SceneBuilder};
use ppsl_runtime::frame::material::FrameMaterial;
use ppsl_runtime::geometry::{Geometry, Primitive};
use ppsl_runtime::machine::Simulator;
use ppsl_runtime::machine::raster::bands;
use ppsl_runtime::machine::raster::fields::{self, FieldSource, PerspectiveTerm};
use ppsl_runtime::machine::raster::sphere::SPHERE_DENOMINATOR;
use ppsl_runtime::machine::raster::{FrameLayout, RasterMaterial, geometry_program};
use ppsl_runtime::raster::setup::depth_of_code;
use ppsl_runtime::raster::varyings::{
    Attribute, DERIVATIVE_NUMERATOR_LIMIT, interpolate, perspective_terms,
};
use ppsl_runtime::raster::{NONE, rasterize_region};
use ppsl_runtime::scene::Scene;

const FLAT: &str = "surface flat(varying N: vec3 in [-1, 1], varying kd: float in [0, 1] = 0.8) \
                    -> float { return kd * (0.5 + 0.5 * N.z); }";

const DEPTH: &str = "surface fogged(varying N: vec3 in [-1, 1]) -> float { \
                     return (1.0 - depth) * (0.5 + 0.5 * N.z); }";

/// A scene file's geometry at 128 × 128 regions and its materials compiled for the default
/// machine less the frame's reserve, handed to `f` as the geometry pass takes them.
fn with_scene_passes<R>(
    path: &Path,
    f: impl FnOnce(&Scene, &Geometry, &[RasterMaterial], &FrameLayout, &Machine) -> R,
) -> R {
    let machine = Machine::default();
    let (renderer, _) = Renderer::load(path, &[]).expect("loads");
    let scene = renderer.scene().clone();
    let materials = renderer.materials();
    let geometry = Geometry::build(&scene, 128, 128).unwrap();
    let (layout, programs) = programs(materials, &geometry, &machine);
    let raster: Vec<RasterMaterial> = programs
        .iter()
        .zip(materials)
        .map(|(program, material)| RasterMaterial { program, material })
        .collect();
    f(&scene, &geometry, &raster, &layout, &machine)
}

/// The materials compiled for the machine less the frame's reserve.
fn programs(
    materials: &[FrameMaterial],
    geometry: &Geometry,
    machine: &Machine,
) -> (FrameLayout, Vec<MachineProgram>) {
    let layout = FrameLayout::new(machine, materials.len());
    let reduced = Machine {
        memory_bits: machine.memory_bits - layout.reserved,
        ..machine.clone()
    };
    let programs = materials
        .iter()
        .map(|m| {
            compile_machine(
                &m.surface,
                &m.binding,
                &reduced,
                &geometry.camera.view,
                Accuracy::default(),
            )
            .expect("compiles for the machine")
        })
        .collect();
    (layout, programs)
}

/// What one region's comparison found.
#[derive(Debug, Default)]
struct Compared {
    covered: usize,
    primitives: usize,
    clocks: u64,
    /// The largest |machine − CPU| raw over every plane field, in LSBs.
    worst_field: i64,
    /// Pixels whose `depth` field was checked.
    depth_fields: usize,
    /// Pixel components of `unit` fields checked.
    unit_fields: usize,
    /// Pixel components of perspective terms checked.
    perspective_fields: usize,
    /// Triangles written band by band, the most bands one took, the clamp tests and the
    /// clocks of their banded parts (`GeometryProgram::bands`).
    banded: ppsl_runtime::machine::raster::bands::BandTotals,
    /// Pixel components of perspective terms at a band limit that took the neighbouring
    /// band's terms.
    neighbour_band: usize,
    /// Pixel components of derivative numerators the CPU clamps.
    clamped: usize,
    /// Pixel components of a sphere's normal checked, the largest error (LSBs) and the
    /// largest bound stated.
    sphere_normals: usize,
    worst_sphere_normal: i64,
    sphere_bound: f64,
    /// Spheres whose G-buffer went to the backing store around their root.
    stored: usize,
    /// Pixel components of a sphere's `uv` checked, the largest error of `u` (modulo 1) and
    /// `v` (LSBs), and the largest bounds `(a_u, b_u, a_v)` stated.
    sphere_uvs: usize,
    worst_sphere_uv: [i64; 2],
    uv_bound: (f64, f64, f64),
    /// Pixels of a sphere whose perspective denominator was checked.
    sphere_denominators: usize,
}

/// Runs the geometry pass of every region with primitives and compares with the CPU.
fn compare_scene(scene: &Scene, materials: &[FrameMaterial], machine: &Machine) -> Compared {
    let geometry =
        Geometry::build(scene, machine.array_width, machine.array_height).expect("geometry builds");
    let (layout, programs) = programs(materials, &geometry, machine);
    let raster: Vec<RasterMaterial> = programs
        .iter()
        .zip(materials)
        .map(|(program, material)| RasterMaterial { program, material })
        .collect();
    let mut out = Compared::default();
    for k in 0..geometry.regions.count() {
        if geometry.bins[k].is_empty() {
            continue;
        }
        let gp = geometry_program(&geometry, k, scene, &raster, &layout, machine)
            .expect("geometry pass");
        assert_eq!(gp.clocks, machine.program_clocks(&gp.program));
        out.primitives += gp.primitives;
        out.clocks += gp.clocks;
        out.stored += gp.spheres.iter().filter(|s| s.stored).count();
        let b = &gp.bands;
        out.banded.triangles += b.triangles;
        out.banded.clocks += b.clocks;
        out.banded.bands = out.banded.bands.max(b.bands);
        out.banded.deepest = out.banded.deepest.max(b.deepest);
        out.banded.clamp_tests += b.clamp_tests;
        out.banded.bound_lsb = out.banded.bound_lsb.max(b.bound_lsb);
        let band_bound = b.bound_lsb;
        let sphere_bound = gp
            .spheres
            .iter()
            .map(|s| s.normal_bound_lsb)
            .fold(0.0, f64::max);
        out.sphere_bound = out.sphere_bound.max(sphere_bound);
        let uv_bound = gp
            .spheres
            .iter()
            .filter_map(|s| s.uv_bound_lsb)
            .fold((0.0f64, 0.0f64, 0.0f64), |a, b| {
                (a.0.max(b.0), a.1.max(b.1), a.2.max(b.2))
            });
        out.uv_bound = (
            out.uv_bound.0.max(uv_bound.0),
            out.uv_bound.1.max(uv_bound.1),
            out.uv_bound.2.max(uv_bound.2),
        );
        let rect = geometry.regions.rect(k);
        let (sim, depth, material) =
            ppsl_tests::run_geometry_region(&geometry, k, machine, &layout, &gp.program);
        let cpu = rasterize_region(&geometry, k);
        let aw = machine.array_width as usize;
        // Decoded fields, per material, per entry.
        let decoded: Vec<Vec<Vec<i64>>> = programs
            .iter()
            .map(|p| {
                p.gbuffer
                    .entries
                    .iter()
                    .map(|e| {
                        sim.read_field(u32::from(e.start), u32::from(e.width), e.format.signed)
                            .unwrap()
                    })
                    .collect()
            })
            .collect();
        for y in 0..rect.height() {
            for x in 0..rect.width() {
                let i = y * rect.width() + x;
                let m = y * aw + x;
                let (px, py) = (rect.x0 + x as i64, rect.y0 + y as i64);
                let prim = cpu.primitive[i];
                if prim == NONE {
                    assert_eq!(
                        (material[m], depth[m]),
                        (0, (1 << layout.depth_bits) - 1),
                        "pixel ({px}, {py}) is background on the CPU"
                    );
                    continue;
                }
                out.covered += 1;
                let p = &geometry.primitives[prim as usize];
                let mat = scene.objects[p.object() as usize].material.0 as usize;
                assert_eq!(
                    (material[m], depth[m]),
                    (mat as i64 + 1, i64::from(cpu.depth[i])),
                    "pixel ({px}, {py}): material id and depth code"
                );
                let has_uv = geometry.has_uv[p.object() as usize];
                let plan = fields::plan(&programs[mat], &materials[mat], has_uv).unwrap();
                for (n, f) in plan.iter().enumerate() {
                    let got = decoded[mat][n][m];
                    match f.source {
                        FieldSource::Constant(raw) => assert_eq!(got, raw, "{}", f.name),
                        // The loaded `P`: within 1 LSB of the CPU's (its bound is below 1 LSB
                        // of the exact value), on chip (a block's is not read here).
                        FieldSource::Position { component } if f.block.is_none() => {
                            let exact = geometry.camera.view.eye_position(
                                [px as f64 + 0.5, py as f64 + 0.5],
                                depth_of_code(cpu.depth[i]),
                            );
                            let want = f.format.quantize(exact[component]);
                            assert!((got - want).abs() <= 1, "pixel ({px}, {py}) {}", f.name);
                            out.worst_field = out.worst_field.max((got - want).abs());
                        }
                        FieldSource::Position { .. } => {}
                        FieldSource::Depth if matches!(p, Primitive::Sphere(_)) => {
                            // A sphere's `depth` is made from its code exactly.
                            let want = f.format.quantize(depth_of_code(cpu.depth[i]));
                            assert_eq!(got, want, "pixel ({px}, {py}) sphere depth");
                            out.depth_fields += 1;
                        }
                        FieldSource::Depth => {
                            let want = f.format.quantize(depth_of_code(cpu.depth[i]));
                            assert!(
                                got == want || got == want + 1,
                                "pixel ({px}, {py}) depth: machine {got}, CPU {want}"
                            );
                            out.depth_fields += 1;
                        }
                        FieldSource::Perspective {
                            term: PerspectiveTerm::Denominator,
                            ..
                        } if matches!(p, Primitive::Sphere(_)) => {
                            assert_eq!(got, f.format.quantize(SPHERE_DENOMINATOR), "{}", f.name);
                            out.sphere_denominators += 1;
                        }
                        FieldSource::Plane {
                            attribute: Attribute::Uv,
                            component,
                            ..
                        }
                        | FieldSource::Perspective {
                            term: PerspectiveTerm::Numerator,
                            attribute: Some(Attribute::Uv),
                            component,
                            ..
                        } if matches!(p, Primitive::Sphere(_)) => {
                            // A sphere's `uv` (a perspective numerator `u·q` with `q = 1`):
                            // within its plan's bound of the CPU's, `u` modulo 1 (the seam).
                            let uv = interpolate(&geometry, p, px, py, Attribute::Uv, false).value;
                            let want = f
                                .format
                                .quantize(uv[component].clamp(0.0, 1.0) * SPHERE_DENOMINATOR);
                            let one = 1i64 << f.format.frac_bits;
                            let mut err = (got - want).abs();
                            let (a_u, b_u, a_v) = uv_bound;
                            let bound = if component == 0 {
                                err = err.min((one - err).abs());
                                let rho = (std::f64::consts::PI * uv[1]).sin();
                                a_u + b_u / rho
                            } else {
                                a_v
                            };
                            assert!(
                                err as f64 <= bound,
                                "pixel ({px}, {py}) sphere {}: machine {got}, CPU {want}, \
                                 bound {bound}",
                                f.name
                            );
                            let e = &mut out.worst_sphere_uv[component];
                            *e = (*e).max(err);
                            out.sphere_uvs += 1;
                        }
                        FieldSource::Unit {
                            attribute,
                            component,
                            ..
                        }
                        | FieldSource::Plane {
                            attribute,
                            component,
                            ..
                        } if matches!(p, Primitive::Sphere(_)) => {
                            // A sphere's normal: within the bound its plan states of the
                            // exact normal (the CPU's, quantized).
                            let v = interpolate(&geometry, p, px, py, attribute, false).value
                                [component];
                            let want = f.format.quantize(v.clamp(-1.0, 1.0));
                            let err = (got - want).abs();
                            assert!(
                                err as f64 <= sphere_bound,
                                "pixel ({px}, {py}) sphere normal {}: machine {got}, CPU {want}, \
                                 bound {sphere_bound}",
                                f.name
                            );
                            out.worst_sphere_normal = out.worst_sphere_normal.max(err);
                            out.sphere_normals += 1;
                        }
                        FieldSource::Unit {
                            attribute,
                            component,
                            components,
                        } => {
                            let mut v = interpolate(&geometry, p, px, py, attribute, false).value;
                            let len = v[..components].iter().map(|c| c * c).sum::<f64>().sqrt();
                            if len > 0.0 {
                                v[..components].iter_mut().for_each(|c| *c /= len);
                            }
                            let want = f.format.quantize(v[component]);
                            let err = (got - want).abs();
                            assert!(
                                err <= i64::from(fields::UNIT_BOUND_LSB),
                                "pixel ({px}, {py}) unit field {}: machine {got}, CPU {want}",
                                f.name
                            );
                            out.worst_field = out.worst_field.max(err);
                            out.unit_fields += 1;
                        }
                        FieldSource::Perspective {
                            term,
                            attribute,
                            value,
                            component,
                            ..
                        } => {
                            let Primitive::Triangle(t) = p else {
                                panic!("a sphere's field")
                            };
                            let vals: [[f64; 3]; 3] = match attribute {
                                Some(Attribute::Normal) => t.normal.map(|n| n.to_array()),
                                Some(Attribute::Uv) => t.uv.map(|uv| [uv.x, uv.y, 0.0]),
                                None => [value; 3],
                            };
                            let terms = perspective_terms(t, &vals, px, py);
                            let c = component.min(2);
                            let lim = DERIVATIVE_NUMERATOR_LIMIT;
                            // The term in the CPU's band scaled by 4^j.
                            let term_at = |j: i32| {
                                let s = 4f64.powi(j);
                                match term {
                                    PerspectiveTerm::Denominator => terms.q * s,
                                    PerspectiveTerm::Numerator => terms.num[c] * s,
                                    PerspectiveTerm::SlopeX => {
                                        (terms.ddx_num[c] * s * s).clamp(-lim, lim) / SLOPE_SCALE
                                    }
                                    PerspectiveTerm::SlopeY => {
                                        (terms.ddy_num[c] * s * s).clamp(-lim, lim) / SLOPE_SCALE
                                    }
                                }
                            };
                            let raw_num = match term {
                                PerspectiveTerm::SlopeX => terms.ddx_num[c],
                                PerspectiveTerm::SlopeY => terms.ddy_num[c],
                                _ => 0.0,
                            };
                            if raw_num.abs() >= lim {
                                out.clamped += 1;
                            }
                            let bound = i64::from(
                                fields::worst_bound_lsb(
                                    u32::from(f.width),
                                    machine.array_width,
                                    machine.array_height,
                                    machine.qee_word_bits,
                                )
                                .max(band_bound),
                            );
                            let want = f.format.quantize(term_at(0));
                            let mut err = (got - want).abs();
                            if err > bound {
                                // At a band limit (`q` within the stated margin of 1/4 or 1)
                                // the machine may take the neighbouring band.
                                let margin = bands::BAND_MARGIN;
                                let j = if terms.q < 0.25 * (1.0 + margin) {
                                    1
                                } else if terms.q > 1.0 - margin {
                                    -1
                                } else {
                                    0
                                };
                                let other = f.format.quantize(term_at(j));
                                assert!(
                                    j != 0 && (got - other).abs() <= bound,
                                    "pixel ({px}, {py}) field {}: machine {got}, CPU {want} \
                                     (q {}), bound {bound}",
                                    f.name,
                                    terms.q
                                );
                                err = (got - other).abs();
                                out.neighbour_band += 1;
                            }
                            out.worst_field = out.worst_field.max(err);
                            out.perspective_fields += 1;
                        }
                        FieldSource::Plane {
                            attribute,
                            component,
                            lo,
                            hi,
                        } => {
                            let v = interpolate(&geometry, p, px, py, attribute, false).value
                                [component];
                            let want = f.format.quantize(v.clamp(lo, hi));
                            let err = field_error(machine, &f.name, f.width, got, want, (px, py));
                            out.worst_field = out.worst_field.max(err);
                        }
                    }
                }
            }
        }
    }
    out
}

/// A tetrahedron whose first face is seen from the default camera: smooth vertex normals.
const TETRAHEDRON: [[f32; 3]; 4] = [
    [-0.5, -0.4, 0.0],
    [0.6, -0.3, 0.2],
    [0.0, 0.5, -0.1],
    [0.0, 0.0, -2.0],
];
const TETRAHEDRON_FACES: [[u32; 3]; 4] = [[0, 1, 2], [0, 3, 1], [1, 3, 2], [2, 3, 0]];

/// A scene of `n` random triangles in front of the camera (overlapping, in depth), one or
/// two materials.
/// The default machine on a `side × side` array (small arrays: primitives across many
/// regions).
fn square_array(side: u32) -> Machine {
    Machine {
        array_width: side,
        array_height: side,
        ..Machine::default()
    }
}

/// A draw in [-1, 1] on a grid of 1e-4 (scene coordinates the tests can print).
fn signed_unit(rng: &mut Rng) -> f32 {
    (rng.next_u64() % 20001) as f32 / 10000.0 - 1.0
}

fn random_scene(seed: u64, n: usize, w: u32, h: u32, spread: f32) -> Scene {
    let mut rng = Rng::new(seed);
    let mut f = || signed_unit(&mut rng);
    let mut b = SceneBuilder::new(w, h);
    b.look_from([0.0, 0.0, 3.0], [0.0, 0.0, 0.0]);
    let m0 = b.material_source("a", FLAT, &[]);
    let m1 = b.material_source("b", DEPTH, &[]);
    for t in 0..n {
        let c = [f() * spread, f() * spread, f()];
        let s = 0.02 + 0.3 * (f() + 1.0);
        let pos: Vec<[f32; 3]> = (0..3)
            .map(|_| [c[0] + s * f(), c[1] + s * f(), c[2] + s * f()])
            .collect();
        b.mesh(&pos, &[[0, 1, 2]], if t % 3 == 0 { m1 } else { m0 });
    }
    b.build()
}

fn materials_of(scene: &Scene) -> Vec<FrameMaterial> {
    Renderer::new(scene.clone())
        .expect("materials bind")
        .materials()
        .to_vec()
}

#[test]
fn random_triangles_match_the_cpu_exactly() {
    let machine = square_array(64);
    for seed in 1..=4 {
        let scene = random_scene(seed, 60, 200, 150, 1.2);
        let materials = materials_of(&scene);
        let c = compare_scene(&scene, &materials, &machine);
        assert!(c.covered > 5000, "seed {seed}: {c:?}");
        assert!(c.worst_field <= 1 && c.depth_fields > 1000, "{c:?}");
    }
}

#[test]
fn a_primitive_spanning_a_hundred_thousand_pixels_never_wraps() {
    let machine = square_array(64);
    let mut b = SceneBuilder::new(160, 120);
    b.look_from([0.0, 0.0, 1.0], [0.0, 0.0, 0.0]);
    let m = b.material_source("a", FLAT, &[]);
    // Seen from 1 unit away at 45°: ±600 units is ±~70,000 pixels before the guard band.
    b.mesh(
        &[
            [-600.0, -500.0, -0.5],
            [700.0, -400.0, -0.2],
            [-100.0, 650.0, -0.8],
        ],
        &[[0, 1, 2]],
        m,
    );
    b.mesh(
        &[[-0.2, -0.2, 0.1], [0.3, -0.1, 0.0], [0.0, 0.25, 0.2]],
        &[[0, 1, 2]],
        m,
    );
    let scene = b.build();
    let materials = materials_of(&scene);
    let geometry = Geometry::build(&scene, 64, 64).unwrap();
    let span = geometry
        .primitives
        .iter()
        .filter_map(|p| match p {
            Primitive::Triangle(t) => Some(t.setup.rect.width().max(t.setup.rect.height())),
            Primitive::Sphere(_) => None,
        })
        .max()
        .unwrap_or(0);
    assert!(span > 100_000, "the big triangle spans {span} pixels");
    let c = compare_scene(&scene, &materials, &machine);
    assert_eq!(c.covered, 160 * 120);
}

#[test]
fn shipped_meshes_match_the_cpu_exactly() {
    let machine = Machine::default();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shaders/scenes");
    let (renderer, _) = Renderer::load(&root.join("teapot.toml"), &[]).expect("loads");
    let mut scene = renderer.scene().clone();
    // A smaller screen keeps the test quick; the setup is the same.
    scene.screen.width = 320;
    scene.screen.height = 256;
    let c = compare_scene(&scene, renderer.materials(), &machine);
    assert!(c.covered > 10_000, "{c:?}");
}

/// Random spheres — tiny and screen-filling, near the near plane and far away, partly off
/// screen, uniformly scaled by a model matrix — in front of a Phong-shaded plane: every
/// region's geometry pass is made and matches the CPU (coverage, depth order, material ids,
/// normals within their bound) or is refused with a code; no panic.
#[test]
fn random_spheres_match_the_cpu_or_are_refused_with_a_code() {
    let machine = square_array(32);
    let phong = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../shaders/phong.ppsl"),
    )
    .unwrap();
    let (mut made, mut refused) = (0, 0);
    for seed in 0..12u64 {
        let mut rng = Rng::new(100 + seed);
        let mut f = move || signed_unit(&mut rng);
        let mut b = SceneBuilder::new(96, 80);
        b.look_from([0.0, 0.3, 4.0], [0.0, 0.0, 0.0]);
        let flat = b.material_source("a", FLAT, &[]);
        let ph = b.material_source("phong", &phong, &[]);
        b.plane([0.0, -0.4, 0.0], [0.1, 1.0, 0.2], 6.0, ph);
        for i in 0..5 {
            let c = [2.5 * f(), 1.5 * f(), 3.0 * f()];
            let r = match i % 3 {
                0 => 0.01 + 0.05 * (f() + 1.0),
                1 => 0.2 + 0.3 * (f() + 1.0),
                _ => 0.8 + 0.5 * (f() + 1.0),
            };
            let m = if f() > 0.0 { flat } else { ph };
            let s = 0.5 + 0.75 * (f() + 1.0);
            b.object(
                ppsl_runtime::scene::Shape::Sphere {
                    center: glam::Vec3::from(c) / s,
                    radius: r / s,
                },
                glam::Mat4::from_scale(glam::Vec3::splat(s)),
                m,
            );
        }
        let scene = b.build();
        let materials = materials_of(&scene);
        let geometry = Geometry::build(&scene, 32, 32).unwrap();
        let (layout, programs) = programs(&materials, &geometry, &machine);
        let raster: Vec<RasterMaterial> = programs
            .iter()
            .zip(&materials)
            .map(|(program, material)| RasterMaterial { program, material })
            .collect();
        let errors: Vec<_> = (0..geometry.regions.count())
            .filter_map(|k| {
                geometry_program(&geometry, k, &scene, &raster, &layout, &machine).err()
            })
            .collect();
        if let Some(e) = errors.first() {
            assert!(
                ["E1211", "E1212", "E1213"].contains(&e.code().as_str()),
                "seed {seed}: {e}"
            );
            println!("seed {seed}: {e}");
            refused += 1;
            continue;
        }
        compare_scene(&scene, &materials, &machine);
        made += 1;
    }
    println!("random spheres: {made} scenes made, {refused} refused");
    assert!(made >= 8, "{made} of 12");
}

/// A sphere just inside the far plane and one just beyond the near plane: codes at both
/// ends of the range, identical to the CPU's.
#[test]
fn spheres_at_the_near_and_far_planes_match_the_cpu() {
    let machine = square_array(32);
    let mut b = SceneBuilder::new(64, 64);
    b.look_from([0.0, 0.0, 3.0], [0.0, 0.0, 0.0]);
    b.camera(ppsl_runtime::scene::Camera {
        near: 0.1,
        far: 3.5,
        ..b.build().camera
    });
    let m = b.material_source("a", FLAT, &[]);
    b.sphere([0.0, 0.0, 0.0], 0.49, m);
    b.sphere([0.1, 0.0, 2.7], 0.15, m);
    let scene = b.build();
    let c = compare_scene(&scene, &materials_of(&scene), &machine);
    assert!(c.sphere_normals > 3 * 300, "{c:?}");
}

/// The pixel-memory contract around a sphere's per-pixel routines: the only memory writes
/// that ignore the enable are the z-buffer and id clears and bits above every G-buffer, so
/// a pixel the sphere does not win keeps every G-buffer bit of what it shows (the stored
/// path's block moves restore them: they come in store–load pairs of the same blocks).
#[test]
fn a_sphere_writes_no_g_buffer_bit_unmasked() {
    use ppsl_compiler::arch::isa::{Dst, Instr};
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shaders/scenes");
    let (renderer, _) = Renderer::load(&root.join("torus_sphere_plane.toml"), &[]).expect("loads");
    let machine = Machine::default();
    let scene = renderer.scene().clone();
    let geometry = Geometry::build(&scene, machine.array_width, machine.array_height).unwrap();
    let (layout, programs) = programs(renderer.materials(), &geometry, &machine);
    let gbuffer_end = programs
        .iter()
        .flat_map(|p| p.gbuffer.entries.iter())
        .map(|e| e.start + e.width)
        .max()
        .unwrap();
    let raster: Vec<RasterMaterial> = programs
        .iter()
        .zip(renderer.materials())
        .map(|(program, material)| RasterMaterial { program, material })
        .collect();
    let mut checked = 0;
    for k in 0..geometry.regions.count() {
        let gp = geometry_program(&geometry, k, &scene, &raster, &layout, &machine).unwrap();
        if gp.spheres.is_empty() {
            continue;
        }
        let (mut stores, mut loads) = (Vec::new(), Vec::new());
        for instr in &gp.program.instrs {
            match instr {
                Instr::Alu(a) if a.unmasked => {
                    if let Dst::Mem(d) = a.d {
                        assert!(d >= gbuffer_end, "region {k}: unmasked write to m{d}");
                        checked += 1;
                    }
                }
                Instr::StoreBlock { base, block } => stores.push((*base, *block)),
                Instr::LoadBlock { base, block } => loads.push((*base, *block)),
                _ => {}
            }
        }
        assert_eq!(stores, loads, "region {k}");
    }
    assert!(checked > 0);
}

/// The shipped scene with a sphere, from the microcode: coverage, depth order and material
/// ids identical to the CPU's, the sphere's normals within their bound; prints the clocks of
/// the sphere's per-pixel part per region it covers (Phong's 97-bit G-buffer: stored around
/// the root).
#[test]
fn shipped_sphere_matches_the_cpu() {
    let machine = Machine::default();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shaders/scenes");
    let (renderer, _) = Renderer::load(&root.join("torus_sphere_plane.toml"), &[]).expect("loads");
    let scene = renderer.scene().clone();
    let c = compare_scene(&scene, renderer.materials(), &machine);
    assert!(c.sphere_normals > 3 * 20_000, "{c:?}");
    // The bound's largest term is the radicand's rounding where it nears 0 (√ε at the
    // silhouette, over a box of ~190 pixels), times 8 for the s1.21 field computed at 18
    // fraction bits; what is measured stays far below it.
    assert!(c.sphere_bound <= 64.0, "{c:?}");
    assert!(c.worst_sphere_normal <= 8, "{c:?}");
    let geometry = Geometry::build(&scene, machine.array_width, machine.array_height).unwrap();
    let (layout, programs) = programs(renderer.materials(), &geometry, &machine);
    let raster: Vec<RasterMaterial> = programs
        .iter()
        .zip(renderer.materials())
        .map(|(program, material)| RasterMaterial { program, material })
        .collect();
    let mut per_region = Vec::new();
    for k in 0..geometry.regions.count() {
        let gp = geometry_program(&geometry, k, &scene, &raster, &layout, &machine).unwrap();
        per_region.extend(gp.spheres.iter().map(|s| (k, s.clocks, s.stored)));
    }
    assert!(!per_region.is_empty());
    println!(
        "torus_sphere_plane: sphere normals worst {} LSB of {} (bound {:.2}); per region \
         (region, clocks, stored): {per_region:?}",
        c.worst_sphere_normal, c.sphere_normals, c.sphere_bound
    );
}

#[test]
fn one_triangle_listing_and_clocks() {
    let machine = square_array(16);
    let mut b = SceneBuilder::new(16, 16);
    b.look_from([0.0, 0.0, 3.0], [0.0, 0.0, 0.0]);
    let m = b.material_source("flat", FLAT, &[]);
    // A tetrahedron, so the first triangle's vertex normals differ (smooth normals); only
    // that triangle is rasterized.
    b.mesh(&TETRAHEDRON, &TETRAHEDRON_FACES, m);
    let scene = b.build();
    let materials = materials_of(&scene);
    let mut geometry = Geometry::build(&scene, 16, 16).unwrap();
    for bin in &mut geometry.bins {
        bin.retain(|&p| p == 0);
    }
    let (layout, programs) = programs(&materials, &geometry, &machine);
    let raster = [RasterMaterial {
        program: &programs[0],
        material: &materials[0],
    }];
    let gp = geometry_program(&geometry, 0, &scene, &raster, &layout, &machine).unwrap();
    assert_eq!(gp.primitives, 1);
    insta::assert_snapshot!(format!(
        "; {} clocks\n{}",
        gp.clocks,
        format_program(&gp.program)
    ));
}

/// Figures, not a check of speed: the bunny's geometry pass at 1280×1024 with Phong —
/// instructions and clocks per triangle-region, and the time to make and simulate every
/// region's program. `cargo test --release -p ppsl-tests --test machine_geometry -- --ignored
/// --nocapture`.
#[test]
#[ignore]
fn bunny_geometry_pass_figures() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shaders/scenes");
    with_scene_passes(
        &root.join("bunny.toml"),
        |scene, geometry, raster, layout, machine| {
            let t0 = std::time::Instant::now();
            let gps: Vec<_> = (0..geometry.regions.count())
                .map(|k| geometry_program(geometry, k, scene, raster, layout, machine).unwrap())
                .collect();
            let make = t0.elapsed().as_secs_f64();
            let prims: usize = gps.iter().map(|g| g.primitives).sum();
            let instrs: usize = gps.iter().map(|g| g.program.instrs.len()).sum();
            let clocks: u64 = gps.iter().map(|g| g.clocks).sum();
            let t1 = std::time::Instant::now();
            for (k, gp) in gps.iter().enumerate() {
                let rect = geometry.regions.rect(k);
                let mut sim = Simulator::new(machine);
                sim.set_origin(rect.x0, rect.y0);
                sim.run(&gp.program).unwrap();
            }
            let run = t1.elapsed().as_secs_f64();
            // Two threads, the regions dealt alternately (making and simulating each region's pass).
            let t2 = std::time::Instant::now();
            std::thread::scope(|s| {
                for t in 0..2 {
                    s.spawn(move || {
                        for k in (t..geometry.regions.count()).step_by(2) {
                            let gp = geometry_program(geometry, k, scene, raster, layout, machine)
                                .unwrap();
                            let rect = geometry.regions.rect(k);
                            let mut sim = Simulator::new(machine);
                            sim.set_origin(rect.x0, rect.y0);
                            sim.run(&gp.program).unwrap();
                        }
                    });
                }
            });
            println!(
                "bunny geometry pass, made and simulated on 2 threads: {:.2} s",
                t2.elapsed().as_secs_f64()
            );
            println!(
                "bunny: {} triangles, {prims} triangle-regions, {:.1} instructions and {:.1} clocks \
         ({:.2} µs) per triangle-region; making the programs {make:.2} s, simulating them {run:.2} s \
         on one thread ({:.0} M instructions/s)",
                geometry.triangles,
                instrs as f64 / prims as f64,
                clocks as f64 / prims as f64,
                machine.clocks_to_us(clocks) / prims as f64,
                instrs as f64 / run / 1e6
            );
        },
    );
}

/// The loaded `P` per region (`tests/scenes/frames/loaded_position.toml`): per region, the
/// clocks of the step that makes it once from the final z-buffer (select, saves and
/// reloads of the G-buffer bits its routine touches, the routine, the load–modify–store of
/// the block holding `P.z`), and its components' bounds.
#[test]
fn loaded_position_clocks_per_region() {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/scenes/frames/loaded_position.toml");
    let text = with_scene_passes(&path, |scene, geometry, raster, layout, machine| {
        let mut text = String::new();
        for k in 0..geometry.regions.count() {
            let gp = geometry_program(geometry, k, scene, raster, layout, machine).unwrap();
            for p in &gp.position {
                text.push_str(&format!(
                    "region {k}: {} of {} raster clocks, {} blocks saved, {} through a block, \
                 bound {:.3?} LSB\n",
                    p.clocks, gp.clocks, p.saved_blocks, p.block_components, p.bound_lsb
                ));
            }
        }
        text
    });
    insta::assert_snapshot!(text);
}

/// `ppsl bench frame`'s modeled figures on the loaded-`P` fixture at 1280 × 1024: the
/// geometry passes it makes to count instructions are the frame's own (the same clocks as
/// the frame's regions counted), and its per-triangle figures are their quotients. (Wall
/// times are printed, never asserted.)
#[test]
fn the_frame_bench_counts_the_frames_own_geometry_pass() {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/scenes/frames/loaded_position.toml");
    let b = ppsl_runtime::bench::frame::run(&path, &Machine::default(), &[1]).unwrap();
    assert_eq!((b.width, b.height), (1280, 1024));
    assert_eq!(b.regions, 80);
    assert_eq!(b.raster_clocks, b.frame_raster_clocks);
    assert!(b.rasterized >= b.triangles / 2 && b.geometry_instructions > b.rasterized);
    let per = b.geometry_instructions as f64 / b.triangles as f64;
    assert!((b.instructions_per_triangle - per).abs() < 1e-9);
    assert_eq!(b.wall_ms.len(), 1);
    assert!(b.yardstick_ips > 0.0 && b.best_ips > 0.0);
}

/// What the geometry pass does not build is refused with a code naming it, never written
/// wrong: a sphere's `uv` and an ellipsoid's normal (E1213), a sphere across the near plane (E1211), a
/// `perspective` varying, an interpolated `unit` one (E1210).
#[test]
fn what_is_not_built_is_refused_with_its_code() {
    use ppsl_runtime::machine::raster::GeometryError;
    let machine = square_array(32);
    let first_error = |scene: &Scene| -> GeometryError {
        let materials = materials_of(scene);
        let geometry = Geometry::build(scene, 32, 32).unwrap();
        let (layout, programs) = programs(&materials, &geometry, &machine);
        let raster: Vec<RasterMaterial> = programs
            .iter()
            .zip(&materials)
            .map(|(program, material)| RasterMaterial { program, material })
            .collect();
        (0..geometry.regions.count())
            .find_map(|k| geometry_program(&geometry, k, scene, &raster, &layout, &machine).err())
            .expect("some region is refused")
    };
    // The derivative numerators of a sphere's `perspective` `uv` (not built) and an
    // ellipsoid's normal: E1213.
    let mut b = SceneBuilder::new(64, 64);
    b.look_from([0.0, 0.0, 3.0], [0.0, 0.0, 0.0]);
    let m = b.material_source("a", PERSPECTIVE_UV_FWIDTH, &[]);
    b.sphere([0.0, 0.0, 0.0], 0.5, m);
    let e = first_error(&b.build());
    assert_eq!(e.code().as_str(), "E1213", "{e}");
    assert!(e.to_string().contains("derivative numerator"), "{e}");
    let mut b = SceneBuilder::new(64, 64);
    b.look_from([0.0, 0.0, 3.0], [0.0, 0.0, 0.0]);
    let m = b.material_source("a", FLAT, &[]);
    b.object(
        ppsl_runtime::scene::Shape::Sphere {
            center: glam::Vec3::ZERO,
            radius: 0.5,
        },
        glam::Mat4::from_scale(glam::Vec3::new(1.5, 1.0, 1.0)),
        m,
    );
    let e = first_error(&b.build());
    assert_eq!(e.code().as_str(), "E1213", "{e}");
    assert!(e.to_string().contains("ellipsoid"), "{e}");
    // A sphere across the near plane has no quadratic: E1211.
    let mut b = SceneBuilder::new(64, 64);
    b.look_from([0.0, 0.0, 3.0], [0.0, 0.0, 0.0]);
    let m = b.material_source("a", FLAT, &[]);
    b.sphere([0.0, 0.0, 2.5], 0.6, m);
    let e = first_error(&b.build());
    assert_eq!(e.code().as_str(), "E1211", "{e}");
    assert!(e.to_string().contains("near or far"), "{e}");

    // A perspective varying on a plane deeper than `bands::MAX_BANDS` bands (its nearest
    // vertex at a depth of 3, its farthest 2·10^7: 12 bands); a `unit` one on a smooth mesh
    // (a tetrahedron: its vertex normals differ, so the normalized value is not one constant).
    for (text, field, smooth) in [
        (
            "surface t(varying uv: vec2 in [0, 1] perspective) -> float { return uv.x; }",
            "uv",
            false,
        ),
        (
            "surface u(varying N: vec3 unit) -> float { return N.z; }",
            "N.",
            true,
        ),
    ] {
        let mut b = SceneBuilder::new(64, 64);
        b.look_from([0.0, 0.0, 3.0], [0.0, 0.0, 0.0]);
        let m = b.material_source("m", text, &[]);
        if smooth {
            b.mesh(&TETRAHEDRON, &TETRAHEDRON_FACES, m);
        } else {
            b.camera(ppsl_runtime::scene::Camera {
                far: 1e8,
                ..b.build().camera
            });
            b.plane([0.0, -0.5, -1e7], [0.0, 1.0, 0.0], 2e7, m);
        }
        let e = first_error(&b.build());
        assert_eq!(e.code().as_str(), "E1210", "{e}");
        assert!(smooth || e.to_string().contains("bands"), "{e}");
        let GeometryError::Field { field: f, .. } = &e else {
            panic!("{e}")
        };
        assert!(f.starts_with(field) || f == "persp.q", "{e}");
    }
}

/// A `unit` varying on flat primitives (planes at several tilts, a flat-shaded face) is a
/// per-primitive constant: written, and within 1 LSB of the CPU's per-pixel normalize; a
/// plane's `uv` (0 and 1 at its corners) within its bound.
#[test]
fn unit_varyings_on_flat_triangles_match_the_cpu() {
    let machine = square_array(32);
    // `uv` reaches exactly 0 and 1 on a plane: its unsigned field takes the raised plane.
    const UNIT: &str = "surface u(varying N: vec3 unit, varying uv: vec2 in [0, 1] = vec2(0.5, 0.5), \
                        varying kd: float in [0, 1] = 0.5) \
                        -> float { return kd * (0.5 + 0.5 * N.z) * uv.x * uv.y; }";
    let mut b = SceneBuilder::new(96, 80);
    b.look_from([0.0, 1.0, 3.0], [0.0, 0.0, 0.0]);
    let m = b.material_source("u", UNIT, &[]);
    let f = b.material_source("a", FLAT, &[]);
    b.plane([0.0, -0.5, 0.0], [0.0, 1.0, 0.0], 6.0, f);
    b.plane([0.0, -0.45, 0.0], [0.0, 1.0, 0.0], 3.0, m);
    b.plane([0.3, 0.2, -0.5], [0.3, 0.4, 1.0], 0.8, m);
    b.plane([-0.6, 0.1, 0.2], [-0.7, 0.2, 0.5], 0.6, m);
    b.mesh(
        &[[0.2, -0.3, 0.4], [0.9, -0.2, 0.3], [0.5, 0.4, 0.5]],
        &[[0, 1, 2]],
        m,
    );
    let scene = b.build();
    let materials = materials_of(&scene);
    let c = compare_scene(&scene, &materials, &machine);
    assert!(c.covered > 3000, "{c:?}");
    assert!(c.unit_fields > 9000, "{c:?}");
    assert!(c.worst_field <= 1, "{c:?}");
}

/// Spheres: the machine's coverage (box sides and the QEE's quadratic) is exactly the CPU
/// reference's, pixel for pixel, over every region — small, large, overlapping, partly off
/// screen, on 32 × 32 arrays (so spheres span many regions); and the integer expression
/// differs from the exact ray test only on a thin band of the silhouette.
#[test]
fn sphere_coverage_matches_the_cpu_exactly() {
    use ppsl_runtime::machine::raster::sphere::coverage_program;
    let machine = square_array(32);
    let mut b = SceneBuilder::new(200, 150);
    b.look_from([0.0, 0.5, 4.0], [0.0, 0.0, 0.0]);
    let m = b.material_source("a", FLAT, &[]);
    let mut rng = Rng::new(11);
    let mut f = || signed_unit(&mut rng);
    for _ in 0..12 {
        let c = [2.5 * f(), 2.0 * f(), 1.5 * f()];
        let r = 0.03 + 0.5 * (f() + 1.0);
        b.sphere(c, r, m);
    }
    let scene = b.build();
    let geometry = Geometry::build(&scene, 32, 32).unwrap();
    let view = geometry.camera.view;
    let (mut covered, mut band) = (0usize, 0usize);
    for k in 0..geometry.regions.count() {
        let p = coverage_program(&geometry, k, &machine, 0).expect("every sphere has a quadratic");
        p.validate(&machine).expect("valid");
        let rect = geometry.regions.rect(k);
        let mut sim = Simulator::new(&machine);
        sim.set_origin(rect.x0, rect.y0);
        sim.run(&p).expect("runs");
        let bit = sim.read_field(0, 1, false).unwrap();
        let cpu = rasterize_region(&geometry, k);
        for y in 0..rect.height() {
            for x in 0..rect.width() {
                let (px, py) = (rect.x0 + x as i64, rect.y0 + y as i64);
                let on_cpu = cpu.primitive[y * rect.width() + x] != NONE;
                let on_machine = bit[y * machine.array_width as usize + x] == 1;
                assert_eq!(on_machine, on_cpu, "pixel ({px}, {py})");
                covered += usize::from(on_cpu);
                let exact =
                    geometry.bins[k]
                        .iter()
                        .any(|&id| match &geometry.primitives[id as usize] {
                            Primitive::Sphere(s) => {
                                s.hit(&view, [px as f64 + 0.5, py as f64 + 0.5]).is_some()
                            }
                            Primitive::Triangle(_) => false,
                        });
                band += usize::from(exact != on_cpu);
            }
        }
    }
    assert!(covered > 3000, "{covered}");
    // The rounded discriminant's sign differs from the exact one on few pixels.
    assert!(band * 200 < covered, "{band} of {covered}");
    println!("sphere coverage: {covered} pixels, {band} differ from the exact ray test");
}

/// Spheres' depth and normal from the microcode: coverage, depth codes and material ids
/// identical to the CPU reference's pixel for pixel — spheres overlapping each other and a
/// tilted plane that cuts through one — and every decoded normal component within the bound
/// its plan states of the exact normal; on 32 × 32 arrays (spheres across many regions).
#[test]
fn spheres_depth_and_normal_match_the_cpu() {
    let machine = square_array(32);
    let mut b = SceneBuilder::new(160, 120);
    b.look_from([0.0, 0.8, 4.0], [0.0, 0.0, 0.0]);
    let m = b.material_source("a", FLAT, &[]);
    let mut rng = Rng::new(5);
    let mut f = || signed_unit(&mut rng);
    for _ in 0..6 {
        let c = [1.8 * f(), 1.2 * f(), 1.0 * f()];
        let r = 0.1 + 0.4 * (f() + 1.0);
        b.sphere(c, r, m);
    }
    // A tilted plane through the middle: it and the spheres cut each other.
    b.plane([0.0, 0.0, 0.0], [0.3, 1.0, 0.4], 5.0, m);
    // Phong (N s1.21, a 97-bit G-buffer: the root goes around a stored G-buffer) on two
    // more spheres, one half behind the plane.
    let phong = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../shaders/phong.ppsl"),
    )
    .unwrap();
    let ph = b.material_source("phong", &phong, &[]);
    b.sphere([0.6, 0.1, 0.8], 0.45, ph);
    b.sphere([-0.7, -0.1, 0.2], 0.5, ph);
    // A shader reading `depth` on a sphere: its field made from the code, exactly.
    let fog = b.material_source("fogged", DEPTH, &[]);
    b.sphere([0.2, 0.6, -0.6], 0.5, fog);
    let scene = b.build();
    let c = compare_scene(&scene, &materials_of(&scene), &machine);
    assert!(c.sphere_normals > 3 * 3000, "{c:?}");
    assert!(c.depth_fields > 300, "{c:?}");
    assert!(c.stored > 0, "{c:?}");
    // Phong's s1.21 normal is computed at 18 fraction bits: the bound is 8× the plan's.
    assert!(c.sphere_bound <= 32.0, "{c:?}");
    println!(
        "spheres: {} pixels, {} normal components, worst {} LSB (bound {:.2}), {} stored",
        c.covered, c.sphere_normals, c.worst_sphere_normal, c.sphere_bound, c.stored
    );
}

/// The geometry pass of one sphere on one region: its listing (coverage, root, depth code,
/// z-buffer, `τ`, the normal's `z`, the constant `kd`, the material id) and its clocks.
#[test]
fn one_sphere_geometry_listing_and_clocks() {
    let machine = square_array(16);
    let mut b = SceneBuilder::new(16, 16);
    b.look_from([0.0, 0.0, 3.0], [0.0, 0.0, 0.0]);
    let m = b.material_source("flat", FLAT, &[]);
    b.sphere([0.1, 0.0, 0.0], 0.5, m);
    let scene = b.build();
    let materials = materials_of(&scene);
    let geometry = Geometry::build(&scene, 16, 16).unwrap();
    let (layout, programs) = programs(&materials, &geometry, &machine);
    let raster: Vec<RasterMaterial> = programs
        .iter()
        .zip(&materials)
        .map(|(program, material)| RasterMaterial { program, material })
        .collect();
    let gp = geometry_program(&geometry, 0, &scene, &raster, &layout, &machine).unwrap();
    assert_eq!(gp.spheres.len(), 1);
    insta::assert_snapshot!(format!(
        "; {} clocks ({:.2} µs), {} instructions, normal bound {:.3} LSB\n{}",
        gp.clocks,
        machine.clocks_to_us(gp.clocks),
        gp.program.instrs.len(),
        gp.spheres[0].normal_bound_lsb,
        format_program(&gp.program)
    ));
}

#[test]
fn one_sphere_coverage_listing() {
    use ppsl_runtime::machine::raster::sphere::coverage_program;
    let machine = square_array(16);
    let mut b = SceneBuilder::new(16, 16);
    b.look_from([0.0, 0.0, 3.0], [0.0, 0.0, 0.0]);
    let m = b.material_source("flat", FLAT, &[]);
    b.sphere([0.1, 0.0, 0.0], 0.5, m);
    let scene = b.build();
    let geometry = Geometry::build(&scene, 16, 16).unwrap();
    let p = coverage_program(&geometry, 0, &machine, 0).unwrap();
    insta::assert_snapshot!(format!(
        "; {} clocks\n{}",
        machine.program_clocks(&p),
        format_program(&p)
    ));
}

/// `perspective` varyings on triangles within one band of the denominator: `q`, the
/// numerators `u·q` and the derivative numerators are planes; every decoded term within its
/// bound of the CPU's (`raster::varyings::perspective_terms`), on tilted planes.
#[test]
fn perspective_terms_on_one_band_match_the_cpu() {
    let machine = square_array(32);
    const PERSP: &str = "surface t(varying uv: vec2 in [0, 1] perspective) -> float { \
                         return clamp(uv.x * uv.y + 8.0 * fwidth(uv.x), 0.0, 1.0); }";
    // Planes over 128 pixels across, so that `uv` changes by less than 0.01 per pixel.
    let mut b = SceneBuilder::new(256, 200);
    b.look_from([0.0, 0.6, 3.0], [0.0, 0.0, 0.0]);
    let m = b.material_source("t", PERSP, &[]);
    b.plane([0.0, -0.3, 0.0], [0.0, 1.0, 0.3], 1.8, m);
    b.plane([0.5, 0.3, 0.6], [-0.4, 0.2, 1.0], 1.4, m);
    let scene = b.build();
    let materials = materials_of(&scene);
    let c = compare_scene(&scene, &materials, &machine);
    assert!(c.covered > 2000, "{c:?}");
    assert!(c.perspective_fields > 4 * c.covered, "{c:?}");
    assert!(c.worst_field <= 1, "{c:?}");
}

/// `perspective` varyings on ground planes receding towards the horizon (the far edge about
/// 90 times deeper than the near one: four bands of the denominator; and one over nine),
/// whose derivative
/// numerators reach their ±0.01 clamp far away: written band by band (`machine::raster::
/// bands`), every decoded term within its bound of the CPU's in the CPU's band, or, at a band
/// limit, of the neighbouring band's; clamped numerators the CPU's clamp.
#[test]
fn perspective_terms_over_several_bands_match_the_cpu() {
    let machine = square_array(32);
    const PERSP: &str = "surface t(varying uv: vec2 in [0, 1] perspective) -> float { \
                         return clamp(uv.x * uv.y + 8.0 * fwidth(uv.x), 0.0, 1.0); }";
    let mut b = SceneBuilder::new(160, 120);
    b.look_from([0.0, 0.5, 3.0], [0.0, 0.3, -10.0]);
    let m = b.material_source("t", PERSP, &[]);
    b.plane([0.0, 0.0, -45.0], [0.0, 1.0, 0.0], 94.0, m);
    b.plane([3.0, 0.2, -12.0], [0.3, 1.0, 0.1], 16.0, m);
    let scene = b.build();
    let materials = materials_of(&scene);
    let c = compare_scene(&scene, &materials, &machine);
    eprintln!("{c:?}");
    assert!(c.covered > 5000, "{c:?}");
    assert!(c.perspective_fields > 4 * c.covered, "{c:?}");
    assert!(c.banded.triangles > 4, "{c:?}");
    assert!(c.banded.deepest >= 3 && c.banded.bands >= 2, "{c:?}");
    assert!(c.banded.clamp_tests > 0 && c.clamped > 100, "{c:?}");
    assert!(
        c.worst_field <= i64::from(c.banded.bound_lsb.max(1)),
        "{c:?}"
    );
    // Deep bands only: a camera 1000 units above a plane whose nearest vertex is at a depth
    // of 3 sees it far away: bands 4 to 7 only, some derivative numerators clamped.
    let mut b = SceneBuilder::new(96, 64);
    b.look_from([0.0, 1000.0, 3.0], [0.0, 1000.0, 0.0]);
    b.camera(ppsl_runtime::scene::Camera {
        far: 1e8,
        ..b.build().camera
    });
    let m = b.material_source("t", PERSP, &[]);
    b.plane([0.0, 0.0, -1e6], [0.0, 1.0, 0.0], 2e6, m);
    let scene = b.build();
    let c = compare_scene(&scene, &materials_of(&scene), &machine);
    eprintln!("{c:?}");
    assert!(c.covered > 1000, "{c:?}");
    assert_eq!(c.banded.deepest, 7, "{c:?}");
    assert!(c.clamped > 100, "{c:?}");
    assert!(
        c.worst_field <= i64::from(c.banded.bound_lsb.max(1)),
        "{c:?}"
    );
}

/// How far a decoded field is from the CPU's quantized value, asserted within the bound the
/// geometry pass states for a field of its width on `machine`'s array.
fn field_error(
    machine: &Machine,
    name: &str,
    width: u16,
    got: i64,
    want: i64,
    at: (i64, i64),
) -> i64 {
    let bound = fields::worst_bound_lsb(
        u32::from(width),
        machine.array_width,
        machine.array_height,
        machine.qee_word_bits,
    );
    let err = (got - want).abs();
    assert!(
        err <= i64::from(bound),
        "pixel {at:?} field {name}: machine {got}, CPU {want}"
    );
    err
}

const UV: &str = "surface lonlat(varying uv: vec2 in [0, 1], varying N: vec3 in [-1, 1]) \
                  -> float { return uv.x * uv.y * (0.5 + 0.5 * N.z); }";

const UV_ONLY: &str = "surface lonlat(varying uv: vec2 in [0, 1]) -> float { return uv.x * uv.y; }";

const PERSPECTIVE_UV: &str = "surface lonlat(varying uv: vec2 in [0, 1] perspective, \
                              varying N: vec3 in [-1, 1]) \
                              -> float { return uv.x * uv.y * (0.5 + 0.5 * N.z); }";

const PERSPECTIVE_UV_ONLY: &str = "surface lonlat(varying uv: vec2 in [0, 1] perspective) \
                                   -> float { return uv.x * uv.y; }";

/// A perspective `uv` whose derivatives the shader reads: its derivative numerators are
/// G-buffer fields.
const PERSPECTIVE_UV_FWIDTH: &str = "surface s(varying uv: vec2 in [0, 1] perspective) \
                                     -> float { return clamp(uv.x + 4.0 * fwidth(uv).x, 0.0, 1.0); }";

/// Spheres with a plain-`uv` shader (with and without `N`), rotated so the seam and both
/// poles face the camera, near and far: coverage, depth and material ids identical to the
/// CPU's, `u` (modulo 1) and `v` within their plans' bounds of the CPU's longitude and
/// latitude; prints the worst errors and the clocks of a sphere's per-pixel part per region.
#[test]
fn sphere_uv_matches_the_cpu_within_its_bound() {
    let machine = square_array(64);
    let mut total = 0;
    for (shader, tilt) in [
        (UV, 0.0f32),
        (UV_ONLY, 0.6),
        (UV, 1.4),
        (UV_ONLY, -1.2),
        (PERSPECTIVE_UV, 0.6),
        (PERSPECTIVE_UV_ONLY, -1.2),
    ] {
        let mut b = SceneBuilder::new(160, 128);
        b.look_from([0.0, 0.0, 4.0], [0.0, 0.0, 0.0]);
        let m = b.material_source("m", shader, &[]);
        // The seam (+z behind, u = 0/1 at −z) turned toward the camera, the poles tilted in.
        let turn = glam::Mat4::from_rotation_y(std::f32::consts::PI + 0.3)
            * glam::Mat4::from_rotation_x(tilt);
        b.object(
            ppsl_runtime::scene::Shape::Sphere {
                center: glam::Vec3::ZERO,
                radius: 1.0,
            },
            glam::Mat4::from_translation(glam::Vec3::new(-0.4, 0.1, 0.0)) * turn,
            m,
        );
        b.object(
            ppsl_runtime::scene::Shape::Sphere {
                center: glam::Vec3::ZERO,
                radius: 0.35,
            },
            glam::Mat4::from_translation(glam::Vec3::new(1.3, -0.5, -3.0)) * turn,
            m,
        );
        let scene = b.build();
        let c = compare_scene(&scene, &materials_of(&scene), &machine);
        println!(
            "tilt {tilt}: {} uv components, worst u {} v {} LSB; bounds a_u {:.2} b_u {:.3} \
             a_v {:.2}",
            c.sphere_uvs,
            c.worst_sphere_uv[0],
            c.worst_sphere_uv[1],
            c.uv_bound.0,
            c.uv_bound.1,
            c.uv_bound.2
        );
        assert!(c.sphere_uvs > 2 * 3000, "{c:?}");
        if shader.contains("perspective") {
            // One denominator per covered sphere pixel, `q = 1` exactly.
            assert!(c.sphere_denominators > 3000, "{c:?}");
            assert_eq!(c.sphere_denominators * 2, c.sphere_uvs, "{c:?}");
        } else {
            assert_eq!(c.sphere_denominators, 0, "{c:?}");
        }
        total += c.sphere_uvs;
    }
    assert!(total > 45_000);
}

/// The clocks of a sphere's per-pixel part per region it covers, with `N` only, `uv` only
/// and both (default machine, a sphere over four regions): exact, snapshotted, with the
/// `uv` bound each states.
#[test]
fn sphere_uv_clocks_per_region() {
    let machine = Machine::default();
    let mut table = String::new();
    for (name, shader) in [
        ("N", FLAT),
        ("uv", UV_ONLY),
        ("uv+N", UV),
        ("persp", PERSPECTIVE_UV_ONLY),
    ] {
        let mut b = SceneBuilder::new(256, 256);
        b.look_from([0.0, 0.0, 3.0], [0.0, 0.0, 0.0]);
        let m = b.material_source("m", shader, &[]);
        b.sphere([0.0, 0.0, 0.0], 0.6, m);
        let scene = b.build();
        let materials = materials_of(&scene);
        let geometry = Geometry::build(&scene, machine.array_width, machine.array_height).unwrap();
        let (layout, programs) = programs(&materials, &geometry, &machine);
        let raster: Vec<RasterMaterial> = programs
            .iter()
            .zip(&materials)
            .map(|(program, material)| RasterMaterial { program, material })
            .collect();
        for k in 0..geometry.regions.count() {
            let gp = geometry_program(&geometry, k, &scene, &raster, &layout, &machine).unwrap();
            for s in &gp.spheres {
                let uv = s.uv_bound_lsb.map_or(String::new(), |(a, b, c)| {
                    format!(", uv bound {a:.2} + {b:.3}/ρ₀, {c:.2}")
                });
                table += &format!(
                    "{name:<5} region {k}: sphere {} clocks ({:.2} µs){}, pass {} clocks{uv}\n",
                    s.clocks,
                    machine.clocks_to_us(s.clocks),
                    if s.stored { ", G-buffer stored" } else { "" },
                    gp.clocks,
                );
            }
        }
    }
    print!("{table}");
    insta::assert_snapshot!(table);
}

/// The library's `checker` (a plain `uv` at `u1.11`, a `unit` `N`, `depth`) on spheres,
/// seam and pole toward the camera: every field from the microcode within its bound of the
/// CPU's.
#[test]
fn checker_spheres_match_the_cpu() {
    let machine = square_array(64);
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shaders");
    let mut b = SceneBuilder::new(192, 128);
    b.look_from([0.0, 0.0, 4.0], [0.0, 0.0, 0.0]);
    let m = b.material_path("checker", root.join("checker.ppsl"), &[]);
    for (x, tilt) in [(-1.1f32, 0.5f32), (1.1, -1.1)] {
        b.object(
            ppsl_runtime::scene::Shape::Sphere {
                center: glam::Vec3::ZERO,
                radius: 0.9,
            },
            glam::Mat4::from_translation(glam::Vec3::new(x, 0.0, 0.0))
                * glam::Mat4::from_rotation_y(std::f32::consts::PI)
                * glam::Mat4::from_rotation_x(tilt),
            m,
        );
    }
    let scene = b.build();
    let c = compare_scene(&scene, &materials_of(&scene), &machine);
    println!(
        "checker spheres: {} uv components, worst u {} v {} LSB (bounds a_u {:.2} b_u {:.3} \
         a_v {:.2}); {} normal components, worst {} LSB",
        c.sphere_uvs,
        c.worst_sphere_uv[0],
        c.worst_sphere_uv[1],
        c.uv_bound.0,
        c.uv_bound.1,
        c.uv_bound.2,
        c.sphere_normals,
        c.worst_sphere_normal
    );
    assert!(c.sphere_uvs > 2 * 10_000, "{c:?}");
    assert!(c.depth_fields > 10_000, "{c:?}");
}

/// Random spheres with `uv` (the plain-`uv` shader and the library's `checker`) — tiny and
/// screen-filling, near and far, partly off screen, rotated and uniformly scaled: every
/// region's geometry pass matches the CPU (`uv` within its bound) or is refused with a code.
#[test]
fn random_uv_spheres_match_the_cpu_or_are_refused_with_a_code() {
    let machine = square_array(32);
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shaders");
    let (mut made, mut refused, mut uvs) = (0, 0, 0);
    let mut worst = [0i64; 2];
    for seed in 0..12u64 {
        let mut rng = Rng::new(700 + seed);
        let mut f = move || signed_unit(&mut rng);
        let mut b = SceneBuilder::new(96, 80);
        b.look_from([0.0, 0.3, 4.0], [0.0, 0.0, 0.0]);
        let uv = b.material_source("uv", UV, &[]);
        let checker = b.material_path("checker", root.join("checker.ppsl"), &[]);
        for i in 0..4 {
            let c = [2.5 * f(), 1.5 * f(), 3.0 * f()];
            let r = match i % 3 {
                0 => 0.02 + 0.05 * (f() + 1.0),
                1 => 0.2 + 0.3 * (f() + 1.0),
                _ => 0.8 + 0.5 * (f() + 1.0),
            };
            let m = if f() > 0.0 { uv } else { checker };
            let s = 0.5 + 0.75 * (f() + 1.0);
            let turn =
                glam::Mat4::from_rotation_y(3.2 * f()) * glam::Mat4::from_rotation_x(1.6 * f());
            b.object(
                ppsl_runtime::scene::Shape::Sphere {
                    center: glam::Vec3::ZERO,
                    radius: r / s,
                },
                glam::Mat4::from_translation(glam::Vec3::from(c))
                    * glam::Mat4::from_scale(glam::Vec3::splat(s))
                    * turn,
                m,
            );
        }
        let scene = b.build();
        let materials = materials_of(&scene);
        let geometry = Geometry::build(&scene, 32, 32).unwrap();
        let (layout, programs) = programs(&materials, &geometry, &machine);
        let raster: Vec<RasterMaterial> = programs
            .iter()
            .zip(&materials)
            .map(|(program, material)| RasterMaterial { program, material })
            .collect();
        let error = (0..geometry.regions.count())
            .find_map(|k| geometry_program(&geometry, k, &scene, &raster, &layout, &machine).err());
        if let Some(e) = error {
            assert!(
                ["E1211", "E1212", "E1213"].contains(&e.code().as_str()),
                "seed {seed}: {e}"
            );
            println!("seed {seed}: {e}");
            refused += 1;
            continue;
        }
        let c = compare_scene(&scene, &materials, &machine);
        uvs += c.sphere_uvs;
        worst = [0, 1].map(|i| worst[i].max(c.worst_sphere_uv[i]));
        made += 1;
    }
    println!(
        "random uv spheres: {made} scenes made, {refused} refused; {uvs} uv components, worst \
         u {} v {} LSB",
        worst[0], worst[1]
    );
    assert!(made >= 8, "{made} of 12");
    assert!(uvs > 10_000, "{uvs}");
}
