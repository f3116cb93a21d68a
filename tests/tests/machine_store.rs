//! G-buffer fields kept in the backing store, written by the machine's geometry pass
//! (`machine::raster::window`): `spot` on the teapot under the shipped `materials.toml`
//! camera spills `ks` to a store block; every field of every pixel the microcode writes —
//! in pixel memory or in a block — is within its stated bound of the CPU reference's
//! (so no window clobbers another primitive's in-memory field), coverage, depth codes and
//! material ids identical, with a sphere in front of the teapot too (its routine works around
//! the windows); the windows' clocks exact (snapshot), against a load–modify–store per
//! primitive.

use std::path::PathBuf;

use ppsl_compiler::analysis::Accuracy;
use ppsl_compiler::arch::Machine;
use ppsl_compiler::back::pxpl::{MachineProgram, compile_machine_textured, reserved_machine};
use ppsl_runtime::api::Renderer;
use ppsl_runtime::frame::material::FrameMaterial;
use ppsl_runtime::geometry::{Geometry, Primitive};
use ppsl_runtime::machine::raster::fields::{self, FieldSource};
use ppsl_runtime::machine::raster::{FrameLayout, RasterMaterial, geometry_program};
use ppsl_runtime::raster::setup::depth_of_code;
use ppsl_runtime::raster::varyings::interpolate;
use ppsl_runtime::raster::{NONE, rasterize_region};
use ppsl_runtime::scene::Scene;

fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// `materials.toml`'s camera, teapot (`spot`) and floor (`checker`), with `extra` objects:
/// written to a file of its own (`name`) and loaded.
fn spot_scene(name: &str, extra: &str) -> Renderer {
    let shaders = workspace().join("shaders");
    let s = shaders.display();
    let text = format!(
        r#"
background = [0.1, 0.1, 0.12]
[screen]
width = 768
height = 512
[camera]
position = [0.0, 2.5, 7.0]
look_at = [0.0, 0.6, 0.0]
fov_y_deg = 40.0
near = 1.0
far = 25.0
[[object]]
mesh = "{s}/models/teapot.obj"
fit = 0.6
translate = [0.0, 0.45, 1.8]
material = "spot"
[[object]]
plane = {{ point = [0.0, 0.0, 0.0], normal = [0.0, 1.0, 0.0], size = 12.0 }}
material = "floor"
{extra}
[material.spot]
shader = "{s}/spot.ppsl"
light_pos = {{ point = [0.0, 3.0, 2.0] }}
D = {{ direction = [0.0, -1.0, -0.1] }}
kd = 0.9
[material.floor]
shader = "{s}/checker.ppsl"
L = {{ direction = [0.4, 0.7, 0.6] }}
[material.toon]
shader = "{s}/toon.ppsl"
base = [0.2, 0.6, 0.9]
L = {{ direction = [0.4, 0.7, 0.6] }}
bands = 4
# Two materials no object uses: five make a 3-bit material id (R = 28, as the shipped
# materials.toml's six), which is what spills `spot`'s `ks`.
[material.brushed]
shader = "{s}/brushed.ppsl"
L = {{ direction = [0.4, 0.7, 0.6] }}
[material.toon2]
shader = "{s}/toon.ppsl"
"#
    );
    load_scene_text(name, &text)
}

/// Scene text written to a file of its own (`name`.toml, in this run's temporary folder)
/// and loaded.
fn load_scene_text(name: &str, text: &str) -> Renderer {
    let dir = std::env::temp_dir().join(format!("ppsl-machine-store-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    Renderer::load(&path, &[]).unwrap().0
}

/// A toon sphere in front of the teapot's spout, overlapping it on screen.
const SPHERE: &str = r#"
[[object]]
sphere = { center = [0.35, 0.55, 2.4], radius = 0.18 }
material = "toon"
"#;

/// The frame's programs, as `frame::machine` compiles them (the machine less R).
fn programs(
    materials: &[FrameMaterial],
    geometry: &Geometry,
    machine: &Machine,
) -> (FrameLayout, Vec<MachineProgram>) {
    let layout = FrameLayout::new(machine, materials.len());
    let reduced = reserved_machine(machine, layout.reserved).unwrap();
    let programs = materials
        .iter()
        .map(|m| {
            compile_machine_textured(
                &m.surface,
                &m.binding,
                &m.textures,
                &reduced,
                &geometry.camera.view,
                Accuracy::default(),
            )
            .expect("compiles for the machine")
        })
        .collect();
    (layout, programs)
}

/// What the comparison of every region found.
#[derive(Debug, Default)]
struct Found {
    covered: usize,
    /// Pixel fields checked in store blocks, and in pixel memory.
    block_fields: usize,
    memory_fields: usize,
    /// Regions with windows, and the primitives that wrote through them.
    window_regions: usize,
    window_primitives: usize,
    spheres: usize,
    /// Spheres rasterized in a region with windows.
    window_spheres: usize,
    /// One line per region with windows: its clocks and the windows'.
    table: String,
}

/// Runs the geometry pass of every region and compares every pixel with the CPU reference.
fn compare(renderer: &Renderer, machine: &Machine) -> Found {
    let scene: &Scene = renderer.scene();
    let materials = renderer.materials();
    let geometry = Geometry::build(scene, machine.array_width, machine.array_height).unwrap();
    let (layout, programs) = programs(materials, &geometry, machine);
    let spot = materials.iter().position(|m| m.name == "spot").unwrap();
    assert!(
        programs[spot]
            .gbuffer
            .entries
            .iter()
            .any(|e| e.block.is_some()),
        "spot keeps a field in the backing store here"
    );
    let raster: Vec<RasterMaterial> = programs
        .iter()
        .zip(materials)
        .map(|(program, material)| RasterMaterial { program, material })
        .collect();
    let bb = machine.block_bits;
    let mut found = Found::default();
    for k in 0..geometry.regions.count() {
        if geometry.bins[k].is_empty() {
            continue;
        }
        let gp = geometry_program(&geometry, k, scene, &raster, &layout, machine)
            .expect("geometry pass");
        assert_eq!(gp.clocks, machine.program_clocks(&gp.program));
        found.spheres += gp.spheres.len();
        if !gp.windows.is_empty() {
            found.window_spheres += gp.spheres.len();
        }
        let sphere_bound = gp
            .spheres
            .iter()
            .map(|s| s.normal_bound_lsb)
            .fold(0.0, f64::max);
        if !gp.windows.is_empty() {
            found.window_regions += 1;
            found.window_primitives += gp.window_primitives;
            // Each window's used bits: above every on-chip field, below the reserve.
            let on_chip_end = programs
                .iter()
                .map(|p| p.gbuffer.on_chip_end())
                .max()
                .unwrap();
            assert!(gp.windows.windows[0].1 <= on_chip_end);
            assert!(gp.windows.end <= layout.depth_start);
            let store = gp.windows.windows.len() as u64 * u64::from(machine.block_transfer_clocks);
            let per_primitive = 2 * gp.window_primitives as u64 * store;
            found.table.push_str(&format!(
                "region {k:>2}: {:>4} primitives, {:>4} with block fields, windows {:?}: pass {} \
                 clocks, windows stored {store}; load-modify-store per primitive {per_primitive}; \
                 spheres {:?}\n",
                gp.primitives,
                gp.window_primitives,
                gp.windows.windows,
                gp.clocks,
                gp.spheres
                    .iter()
                    .map(|s| (s.stored, s.clocks))
                    .collect::<Vec<_>>()
            ));
            // The windows saved to the store's top block around a sphere (its routine had no
            // room with the windows counted as G-buffer).
            let top = (machine.store_blocks() - 1) as u16;
            let scratch = gp.program.instrs.iter().any(|i| {
                matches!(
                    i,
                    ppsl_compiler::arch::isa::Instr::StoreBlock { block, .. } if *block == top
                )
            });
            if scratch {
                found.table.push_str(&format!(
                    "region {k:>2}: the windows saved to block {top} around a sphere\n"
                ));
            }
        }
        let rect = geometry.regions.rect(k);
        let (sim, depth, material) =
            ppsl_tests::run_geometry_region(&geometry, k, machine, &layout, &gp.program);
        let decoded: Vec<Vec<Vec<i64>>> = programs
            .iter()
            .map(|p| {
                p.gbuffer
                    .entries
                    .iter()
                    .map(|e| {
                        let (start, width) = (u32::from(e.start), u32::from(e.width));
                        match e.block {
                            None => sim.read_field(start, width, e.format.signed),
                            Some(b) => sim.read_store_field(
                                u32::from(b) * bb + start,
                                width,
                                e.format.signed,
                            ),
                        }
                        .unwrap()
                    })
                    .collect()
            })
            .collect();
        let cpu = rasterize_region(&geometry, k);
        let aw = machine.array_width as usize;
        for y in 0..rect.height() {
            for x in 0..rect.width() {
                let i = y * rect.width() + x;
                let m = y * aw + x;
                let (px, py) = (rect.x0 + x as i64, rect.y0 + y as i64);
                let prim = cpu.primitive[i];
                if prim == NONE {
                    assert_eq!((material[m], depth[m]), (0, (1 << layout.depth_bits) - 1));
                    continue;
                }
                found.covered += 1;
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
                    if f.block.is_some() {
                        found.block_fields += 1;
                    } else {
                        found.memory_fields += 1;
                    }
                    let sphere = matches!(p, Primitive::Sphere(_));
                    let at = format!("pixel ({px}, {py}) field {} of {}", f.name, mat);
                    match f.source {
                        FieldSource::Constant(raw) => assert_eq!(got, raw, "{at}"),
                        // The loaded `P`: within 1 LSB of the CPU's (its bound is below 1 LSB
                        // of the exact value).
                        FieldSource::Position { component } => {
                            let exact = geometry.camera.view.eye_position(
                                [px as f64 + 0.5, py as f64 + 0.5],
                                depth_of_code(cpu.depth[i]),
                            );
                            let want = f.format.quantize(exact[component]);
                            assert!((got - want).abs() <= 1, "{at}: machine {got}, CPU {want}");
                        }
                        FieldSource::Depth => {
                            // The plane of `Z` (the code and its 8 fraction bits) against
                            // the CPU's code: raised, so never below; a 30-fraction-bit field
                            // sees the code's fraction (64 LSB) in its stated bound.
                            let want = f.format.quantize(depth_of_code(cpu.depth[i]));
                            let reach =
                                i64::from(machine.array_width / 2 + machine.array_height / 2);
                            let (_, bound) = fields::depth_guard_and_bound(
                                u32::from(f.width),
                                f.format.frac_bits,
                                reach,
                                machine.qee_word_bits,
                            );
                            let ok = if sphere {
                                got == want
                            } else {
                                got >= want && got - want <= i64::from(bound)
                            };
                            assert!(ok, "{at}: machine {got}, CPU {want}, bound {bound}");
                        }
                        FieldSource::Plane {
                            attribute,
                            component,
                            ..
                        }
                        | FieldSource::Unit {
                            attribute,
                            component,
                            ..
                        } if sphere => {
                            let v = interpolate(&geometry, p, px, py, attribute, false).value
                                [component];
                            let want = f.format.quantize(v.clamp(-1.0, 1.0));
                            let err = (got - want).abs() as f64;
                            assert!(err <= sphere_bound, "{at}: machine {got}, CPU {want}");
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
                            let bound = fields::worst_bound_lsb(
                                u32::from(f.width),
                                machine.array_width,
                                machine.array_height,
                                machine.qee_word_bits,
                            );
                            assert!(
                                (got - want).abs() <= i64::from(bound),
                                "{at}: machine {got}, CPU {want}, bound {bound}"
                            );
                        }
                        FieldSource::Unit {
                            attribute,
                            component,
                            components,
                        } => {
                            let mut v = interpolate(&geometry, p, px, py, attribute, false).value;
                            let len = v[..components].iter().map(|c| c * c).sum::<f64>().sqrt();
                            v[..components].iter_mut().for_each(|c| *c /= len);
                            let want = f.format.quantize(v[component]);
                            let bound = i64::from(fields::UNIT_BOUND_LSB);
                            assert!((got - want).abs() <= bound, "{at}: {got} vs {want}");
                        }
                        FieldSource::Perspective { .. } => {
                            panic!("{at}: not in these shaders")
                        }
                    }
                }
            }
        }
    }
    found
}

/// A machine on which `spot`'s G-buffer does not fit beside the frame's reserve, so that a
/// field goes to the backing store (at the default 208 bits it now fits).
fn store_machine() -> Machine {
    Machine {
        memory_bits: 190,
        ..Machine::default()
    }
}

#[test]
fn spot_on_the_teapot_writes_its_backing_store_field_within_its_bound() {
    let machine = store_machine();
    let found = compare(&spot_scene("spot", ""), &machine);
    eprintln!("{found:?}");
    assert!(found.covered > 200_000, "{}", found.covered);
    assert!(found.block_fields > 5_000, "{}", found.block_fields);
    assert!(found.memory_fields > found.block_fields);
    assert!(found.window_regions >= 2);
    insta::assert_snapshot!(found.table);
}

#[test]
fn no_in_memory_field_is_clobbered_around_a_sphere_in_front_of_the_teapot() {
    let machine = store_machine();
    let found = compare(&spot_scene("spot-sphere", SPHERE), &machine);
    eprintln!("{found:?}");
    assert!(
        found.window_spheres >= 1,
        "the sphere shares a region with windows"
    );
    assert!(found.block_fields > 5_000);
    insta::assert_snapshot!(found.table);
}

/// The frame from the microcode geometry, with `spot`'s `ks` in the backing store: it passes
/// `compare_frames` against the JIT's as the shipped scenes do (coverage and material exact,
/// every pixel within 1 LSB but the marginal and out-of-domain ones, the oracles on the
/// decoded G-buffer — which reads `ks` from its store block — all met), and its raster time
/// is the geometry passes' clocks, the windows' stores included.
#[test]
fn the_spot_frame_from_the_microcode_passes_like_the_others() {
    let (machine, report) = ppsl_tests::microcode_against_jit(spot_scene("spot-frame", SPHERE));
    eprintln!("{}", report.summary());
    assert!(report.passed(), "{}", report.to_text());
    assert!(report.psnr_db >= 35.0, "{}", report.psnr_db);
    let stats = machine.frame.stats.machine.as_ref().unwrap();
    assert_eq!(stats.reserved_bits, 28);
    let raster: u64 = stats.regions.iter().filter_map(|r| r.raster).sum();
    assert!(raster > 0);
    // The spot pass reads `ks` from the block the geometry pass stored.
    let spot = stats.passes.iter().find(|p| p.surface == "spot").unwrap();
    assert!(spot.pixels > 5_000, "{}", spot.pixels);
}

/// `textured` keeps its four derivative numerators in four store blocks, whose used bits do
/// not fit side by side above its G-buffer: the geometry pass writes them through one
/// transient window per primitive (loaded from the block, written, stored back), a toon
/// sphere in front working in the same bits between the moves. The frame from the
/// microcode passes like the shipped scenes, and the block moves are counted.
#[test]
fn textured_blocks_through_a_transient_window_give_the_jit_frame() {
    let shaders = workspace().join("shaders");
    let s = shaders.display();
    let text = format!(
        r#"
background = [0.1, 0.1, 0.12]
[screen]
width = 256
height = 256
[camera]
position = [0.0, 0.0, 5.0]
look_at = [0.0, 0.0, 0.0]
near = 1.0
far = 25.0
[[object]]
plane = {{ point = [0.0, 0.0, 0.0], normal = [0.0, 0.2, 1.0], size = 3.0 }}
material = "tiles"
[[object]]
sphere = {{ center = [0.3, -0.2, 1.0], radius = 0.5 }}
material = "toon"
[material.tiles]
shader = "{s}/textured.ppsl"
tex = {{ image = "{s}/scenes/tiles.png" }}
[material.toon]
shader = "{s}/toon.ppsl"
"#
    );
    let renderer = load_scene_text("transient", &text);

    let machine = Machine::default();
    let scene: &Scene = renderer.scene();
    let materials = renderer.materials();
    let geometry = Geometry::build(scene, machine.array_width, machine.array_height).unwrap();
    let (layout, programs) = programs(materials, &geometry, &machine);
    let raster: Vec<RasterMaterial> = programs
        .iter()
        .zip(materials)
        .map(|(program, material)| RasterMaterial { program, material })
        .collect();
    let tiles = materials.iter().position(|m| m.name == "tiles").unwrap();
    let blocks = programs[tiles]
        .gbuffer
        .entries
        .iter()
        .filter(|e| e.block.is_some())
        .count();
    assert!(blocks >= 2, "textured keeps {blocks} fields in blocks");
    let bb = u64::from(machine.block_transfer_clocks);
    let mut transient = 0;
    for k in 0..geometry.regions.count() {
        if geometry.bins[k].is_empty() {
            continue;
        }
        let gp = geometry_program(&geometry, k, scene, &raster, &layout, &machine).unwrap();
        if !gp.windows.transient {
            continue;
        }
        transient += 1;
        // One window at the G-buffer's end, for every block, below the reserve.
        let base = gp.windows.windows[0].1;
        assert!(gp.windows.windows.iter().all(|&(_, b)| b == base));
        assert!(u32::from(base) + machine.block_bits <= u32::from(layout.depth_start));
        // Every primitive with block fields moves each block twice; nothing at the end.
        let moves = gp
            .program
            .instrs
            .iter()
            .filter(|i| {
                matches!(
                    i,
                    ppsl_compiler::arch::isa::Instr::LoadBlock { base: b, .. }
                        | ppsl_compiler::arch::isa::Instr::StoreBlock { base: b, .. } if *b == base
                )
            })
            .count();
        assert_eq!(moves, 2 * blocks * gp.window_primitives, "region {k}");
        assert!(gp.clocks >= 2 * blocks as u64 * gp.window_primitives as u64 * bb);
    }
    assert!(
        transient >= 1,
        "some region writes its blocks through a transient window"
    );

    let (machine_frame, report) = ppsl_tests::microcode_against_jit(renderer);
    eprintln!("{}", report.summary());
    assert!(report.passed(), "{}", report.to_text());
    assert!(report.psnr_db >= 35.0, "{}", report.psnr_db);
    let stats = machine_frame.frame.stats.machine.as_ref().unwrap();
    let pass = stats
        .passes
        .iter()
        .find(|p| p.surface == "textured")
        .unwrap();
    assert!(pass.pixels > 5_000, "{}", pass.pixels);
}

/// The loaded `P` (`tests/scenes/frames/loaded_position.toml`, `P.z` kept in a block), made
/// per region from the final z-buffer: every pixel's components, on chip and in the block,
/// within 1 LSB of the CPU's, and every other field as stated (no bit of the G-buffer its
/// routine borrows is left changed).
#[test]
fn the_loaded_position_is_written_on_chip_and_in_its_block() {
    let path = workspace().join("tests/scenes/frames/loaded_position.toml");
    let renderer = Renderer::load(&path, &[]).unwrap().0;
    let found = compare(&renderer, &Machine::default());
    assert!(found.covered > 10_000, "{found:?}");
    assert!(found.block_fields > 10_000, "{found:?}");
}

/// The loaded `P` on a sphere (`tests/scenes/frames/loaded_position_sphere.toml`): made from
/// the z-buffer code the sphere's per-pixel depth routine wrote, every pixel's components
/// within 1 LSB of the CPU's, the sphere's normal within its stated bound, the rest as stated.
#[test]
fn the_loaded_position_on_a_sphere_is_written_from_its_depth() {
    let path = workspace().join("tests/scenes/frames/loaded_position_sphere.toml");
    let renderer = Renderer::load(&path, &[]).unwrap().0;
    let found = compare(&renderer, &Machine::default());
    assert!(found.spheres > 0, "{found:?}");
    assert!(found.covered > 10_000, "{found:?}");
    assert!(found.block_fields > 10_000, "{found:?}");
}
