//! `ppsl render SCENE.toml -o OUT.png [--backend machine|jit] [--geometry microcode|reference]
//! [--stats PATH] [--compare jit] [--threads N]`: a client of the embedding API
//! ([`ppsl_runtime::api::Renderer`]) — load the scene with its `--set` overrides, render,
//! write the PNG; on the machine (the default) print the modeled frame time and frames/s;
//! with `--compare jit` render the JIT frame too and print the PSNR between them; with
//! `--stats` write the frame's statistics (JSON for a `.json` path, text otherwise: the
//! fields of docs/cli.md, the modeled-time ones null for the JIT, wall ms per stage added).
//! The machine options (`--machine`, `--bits`, `--renderers`, …) apply. `--emit memmap`
//! writes the frame's memory contract instead (its picture to `-o`, its text to stdout). The commands' one
//! spinner ([`Spinner`]) names the stage once a render passes one second.

use ppsl_compiler::diag::Severity;
use serde_json::json;

use super::diagnostics::Reporter;
use super::error::{CliError, CliResult};
use super::output::{STDOUT, print};
use super::progress::Spinner;
use super::{Backend, GeometryArg, GlobalArgs, RenderArgs, RenderEmit};
use ppsl_runtime::Error;
use ppsl_runtime::api::{self, Renderer};
use ppsl_runtime::frame::machine::{GeometrySource, MachineStats};

/// The geometry source a flag names.
pub fn geometry_source(arg: GeometryArg) -> GeometrySource {
    match arg {
        GeometryArg::Microcode => GeometrySource::Microcode,
        GeometryArg::Reference => GeometrySource::Reference,
    }
}

/// Reports a library error (its diagnostics, or its message).
pub fn report_error(reporter: &Reporter, e: &Error) {
    match e.diagnostics() {
        Some((diagnostics, sources)) => {
            for d in diagnostics.iter() {
                reporter.emit(sources, d);
            }
        }
        None => reporter.message(Severity::Error, None, &e.to_string()),
    }
}

pub fn run(args: &RenderArgs, global: &GlobalArgs, reporter: &Reporter) -> CliResult {
    let backend = match args.backend {
        Backend::Jit => api::Backend::Jit,
        Backend::Machine => api::Backend::Machine,
    };
    if !args.scene.is_file() {
        return Err(CliError::io(&args.scene, "read", "no such file"));
    }
    let progress = Spinner::start(reporter, "loading the scene".to_string());
    let (renderer, warnings) = match Renderer::load(&args.scene, &global.set) {
        Ok(loaded) => loaded,
        Err(e) => {
            drop(progress);
            report_error(reporter, &e);
            return Err(CliError::Reported);
        }
    };
    for d in warnings.diagnostics.iter() {
        reporter.emit(&warnings.sources, d);
    }
    let machine = super::inputs::machine(global, reporter)?;
    let mut renderer = renderer
        .output_bits(super::inputs::output_bits(global)?)
        .machine(&machine)
        .geometry(geometry_source(args.geometry));
    if let Some(n) = args.threads {
        renderer = renderer.threads(n);
    }
    if args.emit == Some(RenderEmit::Memmap) {
        progress.stage("compiling the passes");
        let title = args.scene.display().to_string();
        let map = match renderer.frame_memmap(&title) {
            Ok(m) => m,
            Err(e) => {
                drop(progress);
                report_error(reporter, &e);
                return Err(CliError::Reported);
            }
        };
        drop(progress);
        ppsl_runtime::picture::save_png(&map.draw(), &args.output)
            .map_err(|e| CliError::io(&args.output, "write", e))?;
        print(&map.to_text())?;
        return Ok(());
    }
    progress.stage(match backend {
        api::Backend::Machine => "geometry, then shading on the simulator",
        api::Backend::Jit => "geometry and shading",
    });
    let rendered = match renderer.render(backend) {
        Ok(r) => r,
        Err(e) => {
            drop(progress);
            report_error(reporter, &e);
            return Err(CliError::Reported);
        }
    };
    let compared = match args.compare {
        Some(_) if backend == api::Backend::Machine => {
            progress.stage("the JIT frame to compare with");
            match renderer.render(api::Backend::Jit) {
                Ok(jit) => Some(jit),
                Err(e) => {
                    drop(progress);
                    report_error(reporter, &e);
                    return Err(CliError::Reported);
                }
            }
        }
        _ => None,
    };
    progress.stage("writing the PNG");
    let write_ms = rendered.save_png(&args.output);
    drop(progress);
    let write_ms =
        write_ms.map_err(|e| CliError::io(&args.output, "write", e.to_string().trim_end()))?;
    for v in &rendered.stats().length_violations {
        if v.triangles > 0 {
            reporter.message(
                Severity::Warning,
                None,
                &format!(
                    "material `{}`: `{}` leaves its declared length range on {}",
                    v.material,
                    v.parameter,
                    super::diagnostics::plural(v.triangles, "triangle")
                ),
            );
        }
    }
    if !global.quiet {
        let mut text = String::new();
        if let Some(m) = &rendered.stats().machine {
            text.push_str(&frame_line(m));
        }
        if let Some(jit) = &compared {
            let report = ppsl_runtime::validate::scene::compare_frames(
                &jit.frame,
                &ppsl_runtime::frame::machine::MachineFrame {
                    frame: rendered.frame.clone(),
                    checks: Vec::new(),
                },
            );
            text.push_str(&format!(
                "against the JIT frame: PSNR {:.1} dB; {} pixels equal, {} within 1 LSB, {} beyond; {} coverage and {} material differences\n",
                report.psnr_db,
                report.equal,
                report.within_1_lsb,
                report.beyond_1_lsb_unexplained,
                report.coverage_differs.len(),
                report.material_differs.len()
            ));
        }
        print(&text)?;
    }
    if let Some(path) = &args.stats {
        let threads = args.threads.unwrap_or_else(rayon::current_num_threads);
        let doc = stats_json(&renderer, &rendered, write_ms, threads, machine.renderers);
        let json = path.extension().is_some_and(|e| e == "json");
        let text = if json {
            match serde_json::to_string_pretty(&doc) {
                Ok(t) => t + "\n",
                Err(e) => {
                    return Err(CliError::Input {
                        code: None,
                        message: e.to_string(),
                    });
                }
            }
        } else {
            stats_text(&doc)
        };
        if path.as_os_str() == STDOUT {
            print(&text)?;
        } else {
            std::fs::write(path, text).map_err(|e| CliError::io(path, "write", e))?;
        }
    }
    Ok(())
}

/// The modeled frame time in one line.
fn frame_line(m: &MachineStats) -> String {
    let t = &m.time;
    let raster = t
        .raster_us
        .map_or("not modeled (reference geometry)".to_string(), |r| {
            format!("{r:.1} µs")
        });
    format!(
        "machine frame: {:.1} µs modeled, {:.1} frames/s (limited by the {}); busiest renderer: raster {raster}, shade {:.1} µs, transfers {:.1} µs, enables {:.1} µs over {} regions; R = {} reserved bits\n",
        t.frame_us,
        t.fps,
        t.limit,
        t.shade_us,
        t.transfer_us,
        t.select_us,
        t.busiest_regions,
        m.reserved_bits
    )
}

/// The stats document as `key: value` lines.
fn stats_text(doc: &serde_json::Value) -> String {
    let mut out = String::new();
    if let serde_json::Value::Object(map) = doc {
        for (k, v) in map {
            match v {
                serde_json::Value::Array(items) => {
                    out.push_str(&format!("{k}:\n"));
                    for item in items {
                        out.push_str(&format!("  {item}\n"));
                    }
                }
                other => out.push_str(&format!("{k}: {other}\n")),
            }
        }
    }
    out
}

/// The `render --stats` document of docs/cli.md.
fn stats_json(
    renderer: &Renderer,
    rendered: &api::Rendered,
    write_ms: f64,
    threads: usize,
    renderers: u32,
) -> serde_json::Value {
    let s = rendered.stats();
    let m = s.machine.as_ref();
    let passes: Vec<serde_json::Value> = match m {
        Some(m) => m
            .passes
            .iter()
            .filter(|p| p.regions > 0)
            .map(|p| {
                json!({
                    "surface": p.surface,
                    "material": p.materials.first(),
                    "materials": p.materials,
                    "clocks": p.clocks,
                    "regions": p.regions,
                    "pixels": p.pixels,
                    "select_clocks": p.select_clocks,
                    "gbuffer_bits": p.gbuffer_bits,
                })
            })
            .collect(),
        None => s
            .passes
            .iter()
            .map(|p| {
                json!({
                    "surface": p.surface,
                    "material": p.materials.first(),
                    "materials": p.materials,
                    "clocks": null,
                    "regions": p.regions,
                    "pixels": p.pixels,
                })
            })
            .collect(),
    };
    let t = m.map(|m| &m.time);
    let mut doc = json!({
        "width": s.width,
        "height": s.height,
        "backend": rendered.backend.name(),
        "regions": s.regions,
        "renderers": renderers,
        "triangles": s.triangles,
        "frame_us": t.map(|t| t.frame_us),
        "fps": t.map(|t| t.fps),
        "raster_us": t.and_then(|t| t.raster_us),
        "shade_us": t.map(|t| t.shade_us),
        "transfer_us": t.map(|t| t.transfer_us),
        "select_us": t.map(|t| t.select_us),
        "gp_us": t.map(|t| t.gp_us),
        "ring_us": t.map(|t| t.ring_us),
        "fps_limit": t.map(|t| t.limit),
        "reserved_bits": m.map(|m| m.reserved_bits),
        "gbuffer_bits": m.map(|m| m.gbuffer_bits),
        "geometry": m.map(|m| m.geometry.name()),
        "busiest_renderer_regions": t.map(|t| t.busiest_regions),
        "passes": passes,
        "primitives": s.primitives,
        "covered_pixels": s.covered_pixels,
        "threads": threads,
        "length_violations": s.length_violations.iter().map(|v| json!({
            "material": v.material, "parameter": v.parameter, "triangles": v.triangles,
        })).collect::<Vec<_>>(),
        "wall_ms": {
            "load": renderer.load_ms(),
            "geometry": s.geometry_ms,
            "geometry_setup": s.setup_ms,
            "geometry_raster": s.raster_ms,
            "geometry_gbuffer": s.gbuffer_ms,
            "shading": s.shading_ms,
            "jit_compile": s.jit_compile_ms,
            "write": write_ms,
        },
    });
    if let (Some(m), serde_json::Value::Object(map)) = (m, &mut doc)
        && let Some(serde_json::Value::Object(wall)) = map.get_mut("wall_ms")
    {
        wall.insert("machine_compile".into(), json!(m.compile_ms));
        wall.insert("simulate".into(), json!(m.simulate_ms));
    }
    doc
}
