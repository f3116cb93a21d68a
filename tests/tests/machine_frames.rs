//! Frames on the modeled machine (docs/frames.md): every shipped scene's machine frame
//! against its JIT frame (coverage and material identical, every pixel within 1 LSB but the
//! counted marginal and out-of-domain ones, PSNR ≥ 35 dB) and its pixels judged against the
//! oracles; the passes' programs are `ppsl build --reserve R`'s; a region's passes give the
//! same frame in every order; the timing model reproduces the paper's arithmetic.
//!
//! The geometry source: the tests run with the reference source (the CPU G-buffer written
//! into pixel memory), and where they name the microcode source they assert on it when
//! `machine::raster::geometry_program` makes a program, and otherwise on its coded error
//! (E1206): they flip to the microcode when the geometry pass lands.

use std::path::{Path, PathBuf};

use ppsl_compiler::analysis::Accuracy;
use ppsl_compiler::arch::Machine;
use ppsl_compiler::back::pxpl::compile_machine_textured;
use ppsl_compiler::diag::Code;
use ppsl_compiler::ir::{ConstValue, View};
use ppsl_runtime::api::{Backend, Renderer, SceneBuilder, ShaderFile, machine_program_reserved};
use ppsl_runtime::frame::machine::{GeometrySource, MachineOptions};
use ppsl_runtime::machine::raster::FrameLayout;
use ppsl_runtime::scene::ParamValue;
use ppsl_runtime::validate::scene::{SceneReport, compare_frames};

fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn scene_renderer(path: &Path) -> Renderer {
    Renderer::load(path, &[]).unwrap().0
}

/// The machine frame of `renderer` from `source`, judged, against its JIT frame.
fn validate(renderer: Renderer, source: GeometrySource) -> ppsl_runtime::Result<SceneReport> {
    let jit = renderer.render(Backend::Jit)?;
    let renderer = renderer.machine_options(MachineOptions {
        geometry: source,
        judge: true,
        ..MachineOptions::default()
    });
    let machine = renderer.render_machine()?;
    Ok(compare_frames(&jit.frame, &machine))
}

fn shipped_scenes() -> Vec<PathBuf> {
    let mut scenes: Vec<PathBuf> = std::fs::read_dir(workspace().join("shaders/scenes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    scenes.sort();
    assert!(scenes.len() >= 4);
    scenes
}

/// What every shipped scene's machine frame must show against its JIT frame: every pixel
/// beyond 1 LSB explained (marginal, out of domain, or within the oracle's own shift between
/// the CPU's inputs and the machine's G-buffer), every oracle passed.
fn check_scene(name: &str, report: &SceneReport, exact_gbuffer: bool) {
    eprintln!("{name}: {}", report.summary());
    assert_eq!(report.coverage_differs, Vec::new(), "{name}");
    assert_eq!(report.material_differs, Vec::new(), "{name}");
    assert!(report.psnr_db >= 35.0, "{name}: {} dB", report.psnr_db);
    assert_eq!(report.inexact, 0, "{name}: simulator vs exact evaluator");
    if exact_gbuffer {
        assert_eq!(
            report.gbuffer_differs, 0,
            "{name}: the reference G-buffer decodes exactly"
        );
    }
    assert_eq!(
        report.beyond_1_lsb_unexplained, 0,
        "{name}: {:?}",
        report.unexplained
    );
    // materials.toml's `gardner` on a sphere missed its bound here: the analysis took a
    // perspective derivative within ±0.01, where the clamped numerators let ±0.16 through.
    assert_eq!(
        report.violations, 0,
        "{name}: beyond the interpreter's bound"
    );
    assert!(report.passed(), "{name}");
}

#[test]
fn every_shipped_scene_matches_its_jit_frame_on_the_reference_geometry() {
    for path in shipped_scenes() {
        let report = validate(scene_renderer(&path), GeometrySource::Reference).unwrap();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        check_scene(&name, &report, true);
    }
}

/// A 1280 × 1024 frame filled by one plane shaded by `phong` at its defaults, seen by the
/// default camera (so its view is `ir::View::default()`, the one `ppsl build` compiles for).
fn full_screen_phong() -> Renderer {
    let mut b = SceneBuilder::new(1280, 1024);
    b.look_from([0.0, 0.0, 5.0], [0.0, 0.0, 0.0]);
    let m = b.material_path("phong", workspace().join("shaders/phong.ppsl"), &[]);
    b.plane([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], 100.0, m);
    Renderer::new(b.build()).unwrap()
}

#[test]
fn a_full_screen_frame_costs_five_regions_of_the_build_reserve_program_per_renderer() {
    let renderer = full_screen_phong().geometry(GeometrySource::Reference);
    let machine = Machine::default();
    let made = renderer.render_machine().unwrap();
    let stats = made.frame.stats.machine.clone().unwrap();
    assert_eq!(made.frame.stats.covered_pixels, 1280 * 1024);
    let layout = FrameLayout::new(&machine, 1);
    assert_eq!(stats.reserved_bits, layout.reserved);
    assert_eq!(
        stats.reserved_bits, 26,
        "a 25-bit z-buffer (24-bit codes, the background above them) and a 1-bit material id"
    );

    // The pass is exactly `ppsl build --reserve R`'s program (the build command compiles
    // for `View::default()` through `machine_program_reserved`).
    let file = ShaderFile::from_path(&workspace().join("shaders/phong.ppsl"), None)
        .unwrap()
        .0;
    let binding = file.bind(&[]).unwrap();
    let textures = file.textures(&binding, &[]).unwrap();
    let built = machine_program_reserved(
        file.surface(),
        file.sources(),
        &binding,
        &textures,
        &machine,
        &View::default(),
        stats.reserved_bits,
        Accuracy::default(),
    )
    .unwrap();
    let mat = &renderer.materials()[0];
    let reduced =
        ppsl_compiler::back::pxpl::reserved_machine(&machine, stats.reserved_bits).unwrap();
    let framed = compile_machine_textured(
        &mat.surface,
        &mat.binding,
        &mat.textures,
        &reduced,
        &View::default(),
        Accuracy::default(),
    )
    .unwrap();
    assert_eq!(framed.program, built.program);
    assert_eq!(framed.listing(None), built.listing(None));
    assert_eq!(stats.passes.len(), 1);
    let pass = &stats.passes[0];
    assert_eq!(pass.clocks, built.stats.clocks);
    assert_eq!(pass.regions, 80);
    // Validated against the machine less R: it never touches the frame's bits.
    built.program.validate(&reduced).unwrap();

    // 80 equal regions on 16 renderers: 5 each, at 40 MHz.
    let t = &stats.time;
    assert_eq!(t.busiest_regions, 5);
    assert_eq!(
        t.raster_us, None,
        "the reference geometry has no raster time"
    );
    assert_eq!(t.shade_us, 5.0 * built.stats.clocks as f64 / 40.0);
    // Transfers: the G-buffer saved (⌈G/32⌉ blocks at 64 clocks), no reload (one pass),
    // the outputs read out at 2 clocks a bit; the enable: 1 id × (1 + 1) + 3 clocks.
    let g = u32::from(built.gbuffer.on_chip_end());
    assert_eq!(stats.gbuffer_bits, g);
    let out_bits: usize = built.outputs.iter().map(|o| o.bits.len()).sum();
    let transfer = u64::from(g.div_ceil(32)) * 64 + out_bits as u64 * 2;
    assert_eq!(t.transfer_us, 5.0 * transfer as f64 / 40.0);
    assert_eq!(pass.select_clocks, 5);
    assert_eq!(t.select_us, 5.0 * 5.0 / 40.0);
    assert_eq!(
        t.frame_us,
        5.0 * (built.stats.clocks + transfer + 5) as f64 / 40.0
    );
    // One plane is two triangles: the graphics processors are idle; the ring's 6.1 ms for
    // 1280 × 1024 × 3 bytes at 640 MB/s caps frames/s where the renderers are faster.
    assert_eq!(t.gp_us, 2.0 * 8.0 / 16.0);
    assert_eq!(t.ring_us, 1280.0 * 1024.0 * 3.0 / 640.0);
    let worst = t.frame_us.max(t.ring_us);
    assert_eq!(t.fps, 1e6 / worst);
    eprintln!(
        "phong full screen: pass {} clocks, frame {:.1} µs (shade {:.1}, transfer {:.1}), {:.1} fps ({})",
        built.stats.clocks, t.frame_us, t.shade_us, t.transfer_us, t.fps, t.limit
    );
}

#[test]
fn a_region_gives_the_same_frame_in_every_order_of_its_passes() {
    let shaders = workspace().join("shaders");
    let mut b = SceneBuilder::new(128, 128);
    b.look_from([0.0, 1.5, 4.0], [0.0, 0.3, 0.0]);
    let phong = b.material_path(
        "phong",
        shaders.join("phong.ppsl"),
        &[("L", ParamValue::Direction([0.3, 0.6, 0.75]))],
    );
    let checker = b.material_path("checker", shaders.join("checker.ppsl"), &[]);
    let textured = b.material_path(
        "textured",
        shaders.join("textured.ppsl"),
        &[("tex", ParamValue::Image(shaders.join("scenes/tiles.png")))],
    );
    b.sphere([-0.7, 0.5, 0.0], 0.6, phong);
    b.sphere([0.7, 0.5, 0.0], 0.6, textured);
    b.plane([0.0, 0.0, 0.0], [0.0, 1.0, 0.0], 6.0, checker);
    // One renderer throughout: its passes are compiled once and cached.
    let mut held = Some(Renderer::new(b.build()).unwrap());
    let mut render = |order: Vec<usize>| {
        let r = held.take().unwrap().machine_options(MachineOptions {
            geometry: GeometrySource::Reference,
            pass_order: order,
            judge: false,
        });
        let frame = r.render_machine().unwrap().frame;
        held = Some(r);
        frame
    };
    let first = render(vec![0, 1, 2]);
    let stats = first.stats.machine.as_ref().unwrap();
    assert_eq!(first.stats.regions, 1);
    assert_eq!(
        stats.passes.iter().filter(|p| p.regions == 1).count(),
        3,
        "the region holds all three passes"
    );
    for order in [
        vec![0, 2, 1],
        vec![1, 0, 2],
        vec![1, 2, 0],
        vec![2, 0, 1],
        vec![2, 1, 0],
    ] {
        let other = render(order.clone());
        assert_eq!(other.rgb, first.rgb, "order {order:?}");
        assert_eq!(other.material, first.material);
    }
    // And the frame is the JIT's within 1 LSB but marginal pixels.
    let renderer = held.take().unwrap().machine_options(MachineOptions {
        geometry: GeometrySource::Reference,
        judge: true,
        ..MachineOptions::default()
    });
    let jit = renderer.render(Backend::Jit).unwrap();
    let judged = renderer.render_machine().unwrap();
    let report = compare_frames(&jit.frame, &judged);
    assert!(report.passed(), "{}", report.to_text());
}

/// Shipped scenes the geometry pass in microcode cannot make yet, with the code the first
/// refused region (in region order) gives (inside its E1206): `materials.toml`'s region 8
/// holds `cloud` (gardner), a sphere whose perspective `uv` derivative numerators are not
/// built on spheres (E1213: `uv/ddx.x`; its `q` and numerators are). `textured.toml`, whose
/// floor keeps banded derivative numerators in blocks written through the transient window,
/// renders from the microcode.
const MICROCODE_REFUSED: [(&str, &str); 1] = [("materials.toml", "E1213")];

/// Every shipped scene from the geometry pass in microcode: its frame passes as on the
/// reference geometry (coverage and material exactly, every pixel within 1 LSB but the
/// explained ones, every oracle on the decoded G-buffer) — or the scene is one of
/// [`MICROCODE_REFUSED`] and is refused with exactly its code. A scene that starts to render
/// fails this test until it leaves the list.
#[test]
fn the_microcode_geometry_gives_the_jit_frame_or_its_coded_error() {
    for path in shipped_scenes() {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let refused = MICROCODE_REFUSED.iter().find(|(n, _)| *n == name);
        match (
            validate(scene_renderer(&path), GeometrySource::Microcode),
            refused,
        ) {
            (Ok(report), None) => check_scene(&name, &report, false),
            (Err(e), Some((_, code))) => {
                let (d, _) = e.diagnostics().unwrap();
                let d = d.iter().next().unwrap();
                assert_eq!(d.code, Code::GeometryPassFailed, "{name}: {}", d.message);
                assert!(d.message.contains(code), "{name}: {}", d.message);
            }
            (Ok(_), Some(_)) => {
                panic!("{name} renders from the microcode now: take it off the list")
            }
            (Err(e), None) => panic!("{name}: {e}"),
        }
    }
}

/// A microcode frame's modeled figures for a snapshot: raster clocks per region, the frame
/// time and its split, and the PSNR against the JIT frame.
fn frame_figures(
    machine: &ppsl_runtime::frame::machine::MachineFrame,
    report: &ppsl_runtime::validate::scene::SceneReport,
) -> String {
    let stats = machine.frame.stats.machine.clone().unwrap();
    let raster: Vec<u64> = stats
        .regions
        .iter()
        .map(|r| r.raster.unwrap_or(0))
        .collect();
    let t = &stats.time;
    format!(
        "raster clocks per region: {raster:?}\nraster_us {:.3}, shade_us {:.3}, frame_us {:.3}, \
         fps {:.0} ({})\nPSNR {:.1} dB",
        t.raster_us.unwrap_or(0.0),
        t.shade_us,
        t.frame_us,
        t.fps,
        t.limit,
        report.psnr_db
    )
}

/// A ground plane to the horizon (`tests/scenes/frames/receding_ground.toml`): its
/// perspective `uv` over several bands of the denominator, clamped derivative numerators far
/// away, written by the geometry pass in microcode (`machine::raster::bands`); the frame
/// passes as a shipped scene's does (coverage and material exactly, every pixel within 1 LSB
/// but the explained ones, every oracle on the decoded G-buffer).
#[test]
fn a_receding_ground_plane_from_the_microcode_matches_its_jit_frame() {
    let path = workspace().join("tests/scenes/frames/receding_ground.toml");
    let (machine, report) = ppsl_tests::microcode_against_jit(scene_renderer(&path));
    check_scene("receding_ground.toml", &report, false);
    // The modeled figures: raster clocks per region (the banded fields included), the
    // frame time and the PSNR against the JIT frame.
    insta::assert_snapshot!(frame_figures(&machine, &report));
}

/// The loaded `P` (`tests/scenes/frames/loaded_position.toml`: `spot` under a camera too
/// deep for `P` from a 32-bit `depth`, W0900; one of its components kept in a block), made
/// per pixel by the geometry pass in microcode once per region (`machine::raster::position`):
/// the frame passes as a shipped scene's does, every decoded field within 1 raw LSB of the
/// CPU reference's (the stated bound of `P`'s components is below 1 LSB of the exact value).
#[test]
fn the_loaded_position_from_the_microcode_matches_its_jit_frame() {
    let path = workspace().join("tests/scenes/frames/loaded_position.toml");
    let (machine, report) = ppsl_tests::microcode_against_jit(scene_renderer(&path));
    check_scene("loaded_position.toml", &report, false);
    assert!(report.max_field_diff <= 1, "{}", report.summary());
    insta::assert_snapshot!(format!(
        "{}, {} shaded pixels' G-buffer differs by at most {} raw LSB",
        frame_figures(&machine, &report),
        report.gbuffer_differs,
        report.max_field_diff
    ));
}

/// The loaded `P` on a sphere (`tests/scenes/frames/loaded_position_sphere.toml`): the frame
/// from the microcode passes as a shipped scene's does, with 0 coverage or material
/// differences; `P` comes from the code the sphere's depth routine wrote.
#[test]
fn the_loaded_position_on_a_sphere_from_the_microcode_matches_its_jit_frame() {
    let path = workspace().join("tests/scenes/frames/loaded_position_sphere.toml");
    let (_, report) = ppsl_tests::microcode_against_jit(scene_renderer(&path));
    check_scene("loaded_position_sphere.toml", &report, false);
    assert!(report.psnr_db >= 60.0, "{}", report.summary());
}

/// The pixel-memory contract of a shipped frame (`ppsl render SCENE.toml --emit memmap`'s
/// text): the reserve at the top, the shared G-buffer and the blocks it is saved to, each
/// pass's clocks, peak and touched bits (never the reserve: each is compiled for the machine
/// less it) and its fields.
#[test]
fn a_frames_memory_map() {
    let path = workspace().join("shaders/scenes/library.toml");
    let map = scene_renderer(&path).frame_memmap("library.toml").unwrap();
    let reserve = usize::from(map.layout.depth_start);
    for p in &map.passes {
        assert_eq!(p.touched.len(), map.memory_bits as usize);
        assert!(!p.touched[reserve..].contains(&true), "{}", p.surface);
        assert!(
            p.fields.iter().all(|e| e.block.is_some()
                || usize::from(e.start + e.width) <= map.gbuffer_bits as usize)
        );
    }
    assert_eq!(
        map.layout.depth_start as u32 + map.layout.reserved,
        map.memory_bits
    );
    insta::assert_snapshot!(map.to_text());
}

/// One library shader's row at `values` (over its defaults): clocks, peak bits and spill
/// blocks on 208 − R bits for each reserve R, or the refusal's code; and its clocks at R = 0
/// (`ppsl build --emit stats`'s) where it compiles there.
fn clocks_row(
    path: &Path,
    values: &[(&str, ConstValue)],
    reserves: &[u32],
) -> (String, Option<u64>) {
    let machine = Machine::default();
    let file = ShaderFile::from_path(path, None).unwrap().0;
    let binding = file.bind(values).unwrap();
    let textures = file.textures(&binding, &[]).unwrap();
    let mut row = String::new();
    let mut clocks = None;
    for &reserve in reserves {
        let mp = machine_program_reserved(
            file.surface(),
            file.sources(),
            &binding,
            &textures,
            &machine,
            &View::default(),
            reserve,
            Accuracy::default(),
        );
        row.push_str(&match mp {
            Ok(mp) => {
                if reserve == 0 {
                    clocks = Some(mp.stats.clocks);
                }
                format!(
                    " | {:>11} {:>4} {:>5}",
                    mp.stats.clocks, mp.stats.peak_bits, mp.stats.spill_blocks
                )
            }
            Err(e) => {
                let (d, _) = e.diagnostics().unwrap();
                format!(" | refused {}", d.iter().next().unwrap().code.as_str())
            }
        });
    }
    (row, clocks)
}

#[test]
fn library_clocks_at_the_reserve() {
    // Each library shader at its defaults: clocks and peak bits on 208 bits, and on 208 − R
    // for the frame's reserves: R = 26 (one material) and 28 (up to seven).
    assert_eq!(FrameLayout::new(&Machine::default(), 1).reserved, 26);
    assert_eq!(FrameLayout::new(&Machine::default(), 7).reserved, 28);
    let mut files: Vec<PathBuf> = std::fs::read_dir(workspace().join("shaders"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ppsl"))
        .collect();
    files.sort();
    let mut table = String::from(
        "shader         | R=0: clocks peak spill | R=26: clocks peak spill | R=28: clocks peak spill\n",
    );
    for path in files {
        let name = ShaderFile::from_path(&path, None)
            .unwrap()
            .0
            .surface()
            .name
            .clone();
        let (row, _) = clocks_row(&path, &[], &[0, 26, 28]);
        table.push_str(&format!("{name:<14}{row}\n"));
    }
    insta::assert_snapshot!(table);
}

/// The variants the shaders choose by a uniform, side by side as `ppsl build --emit stats
/// [--set …]` gives them (R = 0) and in a one-material frame (R = 26): Gardner's sky and
/// terrain with the quadratic cosine of `lib/gardner.ppsl` and with the built-in `cos`, and
/// the three lights with the constant and the true eye vector.
#[test]
fn the_cosine_and_eye_vector_variants_side_by_side() {
    let mut table = String::from(
        "variant                          | R=0: clocks peak spill | R=26: clocks peak spill\n",
    );
    let mut clocks = Vec::new();
    for (file, name, value) in [
        ("landscape.ppsl", "builtin_cos", false),
        ("landscape.ppsl", "builtin_cos", true),
        ("lights.ppsl", "true_eye", false),
        ("lights.ppsl", "true_eye", true),
    ] {
        let path = workspace().join("shaders").join(file);
        let (row, at_zero) = clocks_row(&path, &[(name, ConstValue::Bool(value))], &[0, 26]);
        table.push_str(&format!("{:<33}{row}\n", format!("{file} {name}={value}")));
        clocks.push(at_zero.expect("each variant compiles on the whole memory"));
    }
    // The quadratic cosine is what makes the texture cheap; the true eye vector costs clocks.
    assert!(clocks[0] * 2 < clocks[1], "{clocks:?}");
    assert!(clocks[2] < clocks[3], "{clocks:?}");
    insta::assert_snapshot!(table);
}
