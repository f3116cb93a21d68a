//! The design-space sweep (`ppsl bench sweep`, runtime/src/bench/sweep.rs): a small sweep's
//! rows as recorded (2 shaders × 2 memories × store on and off × 2 arrays × 2 renderer
//! counts); its frame times are those of the rendered frame (the scene rendered on the
//! machine with every material's shader replaced, reference geometry); shards joined are
//! the whole sweep; joins of files that are not one sweep's slices are refused; the plot is
//! drawn.

use std::path::{Path, PathBuf};

use ppsl_compiler::arch::Machine;
use ppsl_compiler::span::SourceMap;
use ppsl_runtime::bench::sweep::{
    self, Axes, FrameCosts, MergeError, PLOT_SIZE, Plan, SceneCoverage, Shard, Sweep, SweepShader,
};
use ppsl_runtime::frame::FrameOptions;
use ppsl_runtime::frame::machine::{
    GeometrySource, MachineFrameError, MachineOptions, ProgramCache, render,
};
use ppsl_runtime::frame::material::FrameMaterial;
use ppsl_runtime::scene::{Scene, parse_scene};

fn shaders_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shaders")
}

/// The library shader `name` at its defaults.
fn shader(name: &str) -> SweepShader {
    let c = ppsl_compiler::compile_path(shaders_dir().join(format!("{name}.ppsl")));
    assert!(!c.has_errors(), "{name}");
    let surface = &c.module.as_ref().unwrap().surfaces[0];
    SweepShader::new(name.to_string(), surface).unwrap()
}

fn scene_file(path: &Path) -> Scene {
    let mut sources = SourceMap::new();
    ppsl_runtime::scene::file::load_scene(path, &mut sources)
        .unwrap()
        .0
}

/// The small sweep of the snapshot over the teapot.
fn small_plan() -> Plan {
    Plan {
        scene: "shaders/scenes/teapot.toml".into(),
        machine: Machine::default(),
        shaders: vec!["phong".into(), "toon".into()],
        axes: Axes {
            bits: vec![128, 208],
            backing_store: vec![true, false],
            arrays: vec!["64x64".into(), "128x128".into()],
            renderers: vec![8, 16],
            output_bits: vec![8],
        },
    }
}

fn run(plan: &Plan, shard: Option<Shard>, scene: &Scene) -> Sweep {
    let shaders: Vec<SweepShader> = plan.shaders.iter().map(|s| shader(s)).collect();
    sweep::run(plan, shard, &shaders, scene, &|_, _| {}).unwrap()
}

#[test]
fn a_small_sweep_as_recorded_and_its_shards_join_to_it() {
    let plan = small_plan();
    let scene = scene_file(&shaders_dir().join("scenes/teapot.toml"));
    let whole = run(&plan, None, &scene);
    assert_eq!(whole.rows.len(), 2 * 2 * 2 * 2 * 2);
    assert_eq!(whole.rows_total, whole.rows.len());
    for r in &whole.rows {
        // A program's figures, or the code that refused it; never both.
        assert_eq!(r.clocks.is_some(), r.refused.is_none(), "{r:?}");
        assert_eq!(r.frame_us.is_some(), r.frame_refused.is_none(), "{r:?}");
        // Without a store the frame cannot save its G-buffer (or its program does not fit
        // unspilled: the out-of-memory refusal), nor can a program spill.
        if !r.backing_store {
            let want = if r.refused.is_some() {
                "E0900"
            } else {
                "E1205"
            };
            assert_eq!(r.frame_refused.as_deref(), Some(want), "{r:?}");
            assert!(r.spill_blocks.is_none_or(|b| b == 0), "{r:?}");
        }
    }
    // Phong spills at 128 bits and not at 208 (the issue's headline for it).
    let fit = sweep::fits(&whole);
    let phong = fit.iter().find(|f| f.shader == "phong").unwrap();
    assert_eq!(phong.fits_bits, Some(208), "{phong:?}");
    assert!(phong.below[0].spill_blocks.unwrap() > 0, "{phong:?}");
    assert!(phong.below[0].clocks.unwrap() > phong.fits_clocks.unwrap());
    insta::assert_snapshot!("sweep-small", serde_json::to_string_pretty(&whole).unwrap());
    // Three shards, each run on its own, joined: the whole sweep, row for row.
    let parts: Vec<(String, Sweep)> = (1..=3)
        .map(|k| {
            let s = Shard { index: k, count: 3 };
            (format!("shard-{k}.json"), run(&plan, Some(s), &scene))
        })
        .collect();
    assert!(parts.iter().all(|(_, p)| !p.rows.is_empty()));
    assert_eq!(sweep::merge(&parts).unwrap(), whole);
    // Through JSON, in another order of files.
    let reread: Vec<(String, Sweep)> = parts
        .iter()
        .rev()
        .map(|(n, p)| {
            (
                n.clone(),
                sweep::parse(n, &serde_json::to_string(p).unwrap()).unwrap(),
            )
        })
        .collect();
    assert_eq!(sweep::merge(&reread).unwrap(), whole);

    merge_refusals(&parts);
    the_plot_is_drawn(&whole);
}

/// Joins that are not of one sweep's slices, each refused with what is wrong.
fn merge_refusals(parts: &[(String, Sweep)]) {
    let missing = sweep::merge(&parts[..2]).unwrap_err();
    assert!(
        matches!(&missing, MergeError::Missing { missing, total: 32, .. } if *missing == parts[2].1.rows.len()),
        "{missing}"
    );
    let mut twice = parts.to_vec();
    twice.push(parts[0].clone());
    assert!(matches!(
        sweep::merge(&twice).unwrap_err(),
        MergeError::Duplicate { .. }
    ));
    let mut other = parts.to_vec();
    other[1].1.plan.axes.bits = vec![128, 256];
    assert!(matches!(
        sweep::merge(&other).unwrap_err(),
        MergeError::OtherSweep { what: "axes", .. }
    ));
    let mut other = parts.to_vec();
    other[2].1.plan.machine.clock_mhz = 50.0;
    assert!(matches!(
        sweep::merge(&other).unwrap_err(),
        MergeError::OtherSweep {
            what: "base machines",
            ..
        }
    ));
    let mut foreign = parts.to_vec();
    foreign[0].1.rows[0].memory_bits = 999;
    let e = sweep::merge(&foreign).unwrap_err();
    assert!(
        matches!(&e, MergeError::Foreign { row, .. } if row.contains("999 bits")),
        "{e}"
    );
    assert_eq!(sweep::merge(&[]).unwrap_err(), MergeError::Empty);
    assert!(matches!(
        sweep::parse("x.json", "{\"rows\": []}").unwrap_err(),
        MergeError::NotASweep { .. }
    ));
}

/// The plot: its size, the axes' ink and each shader's line in its colour.
fn the_plot_is_drawn(whole: &Sweep) {
    let img = sweep::plot(whole);
    assert_eq!((img.width(), img.height()), PLOT_SIZE);
    let count = |c: [u8; 3]| img.pixels().filter(|p| p.0 == c).count();
    // The key's swatch (14 × 8) and the points (5 × 5 each): phong's frame at 128 bits is
    // refused (the frame's own bits leave it too little memory), toon's two are joined by
    // a line.
    assert!(count([230, 90, 80]) >= 14 * 8 + 25, "phong's point");
    assert!(
        count([90, 170, 240]) >= 14 * 8 + 2 * 25 + 100,
        "toon's line"
    );
    assert!(count([235, 235, 235]) > 500, "the axes' labels");
    let path = std::env::temp_dir().join(format!("ppsl-sweep-plot-{}.png", std::process::id()));
    ppsl_runtime::picture::save_png(&img, &path).unwrap();
    let back = image::open(&path).unwrap().to_rgb8();
    assert_eq!(back, img);
    let _ = std::fs::remove_file(&path);
}

/// A small scene of two materials over eight 64×64 regions, the outer columns empty.
const SCENE: &str = r#"
[screen]
width = 256
height = 128

[camera]
position = [0.0, 0.0, 4.0]
look_at = [0.0, 0.0, 0.0]
fov_y_deg = 30.0

[[object]]
sphere = { center = [-0.6, 0.2, 0.0], radius = 0.3 }
material = "a"

[[object]]
mesh = "../models/teapot.obj"
fit = 0.4
translate = [0.7, -0.2, 0.0]
material = "b"

[material.a]
shader = "../toon.ppsl"

[material.b]
shader = "../phong.ppsl"
"#;

#[test]
fn frame_times_are_the_rendered_frames() {
    let base = shaders_dir().join("scenes");
    let mut sources = SourceMap::new();
    let (scene, _) = parse_scene("small.toml", SCENE, &base, &mut sources).unwrap();
    let phong = shader("phong");
    for (array, store) in [("64x64", true), ("128x128", true), ("64x64", false)] {
        let plan = Plan {
            scene: "small.toml".into(),
            machine: Machine::default(),
            shaders: vec!["phong".into()],
            axes: Axes {
                bits: vec![208],
                backing_store: vec![store],
                arrays: vec![array.into()],
                renderers: vec![4],
                output_bits: vec![8],
            },
        };
        let key = plan.keys()[0];
        let machine = plan.machine_of(&key).unwrap();
        // Every material shaded by phong at its defaults: one table, so one pass.
        let materials: Vec<FrameMaterial> = scene
            .materials
            .iter()
            .map(|m| FrameMaterial {
                name: m.name.clone(),
                ..phong.material.clone()
            })
            .collect();
        let options = FrameOptions {
            region_width: machine.array_width,
            region_height: machine.array_height,
            output_bits: 8,
        };
        let rendered = render(
            &scene,
            &materials,
            &options,
            &machine,
            &MachineOptions {
                geometry: GeometrySource::Reference,
                ..MachineOptions::default()
            },
            &ProgramCache::new(),
        );
        let coverage = SceneCoverage::new(&scene, &plan, &[0]).unwrap();
        let costs = sweep::frame_costs(
            &phong.material,
            scene.materials.len(),
            &machine,
            &coverage.view,
            ppsl_compiler::analysis::Accuracy::default(),
        );
        let row = &sweep::run(
            &plan,
            None,
            std::slice::from_ref(&phong),
            &scene,
            &|_, _| {},
        )
        .unwrap()
        .rows[0];
        match rendered {
            Ok(frame) => {
                let stats = frame.frame.stats.machine.unwrap();
                assert_eq!(stats.passes.len(), 1, "{array}");
                let costs: FrameCosts = costs.unwrap();
                let flags = coverage.regions(0).unwrap();
                assert!(flags.contains(&true), "{array}");
                // At 64×64 the outer columns of regions are empty: they cost the store alone.
                assert_eq!(
                    array == "64x64",
                    flags.contains(&false),
                    "{array}: {flags:?}"
                );
                let model: Vec<_> = flags.iter().map(|&c| costs.region(c)).collect();
                assert_eq!(model, stats.regions, "{array}");
                assert_eq!(row.frame_us, Some(stats.time.frame_us), "{array}");
                assert!(stats.time.frame_us > 0.0);
            }
            Err(e) => {
                // Without a store the frame cannot save its G-buffer: refused alike.
                assert!(!store, "{e}");
                assert!(matches!(e, MachineFrameError::Collision(_)), "{e}");
                assert_eq!(costs.unwrap_err(), "E1205");
                assert_eq!(row.frame_refused.as_deref(), Some("E1205"));
            }
        }
    }
}

#[test]
fn shards_split_the_rows_into_contiguous_slices() {
    for total in [0, 1, 7, 32, 2700] {
        for count in [1, 2, 3, 7, 40] {
            let mut next = 0;
            for index in 1..=count {
                let r = Shard { index, count }.range(total);
                assert_eq!(r.start, next);
                next = r.end;
            }
            assert_eq!(next, total);
        }
    }
    assert_eq!(Shard::parse("2/5"), Ok(Shard { index: 2, count: 5 }));
    for bad in ["0/3", "4/3", "1/0", "3", "a/b", "1/2/3"] {
        assert!(Shard::parse(bad).is_err(), "{bad}");
    }
}
