//! `ppsl render SCENE.toml -o OUT.png [--backend machine|jit] [--stats PATH.json]
//! [--threads N]`: a client of the embedding API ([`ppsl_runtime::api::Renderer`]) — load
//! the scene with its `--set` overrides, render, write the PNG and, with `--stats`, the
//! frame's statistics as JSON (the fields of docs/cli.md; the modeled-time ones null for the
//! JIT, wall ms per stage added). The commands' one spinner ([`Spinner`]) names the stage
//! once a render passes one second.
//! `--backend machine` is the default and is not built yet: a coded error, no fallback.

use ppsl_compiler::diag::{Code, Severity};
use serde_json::json;

use super::diagnostics::Reporter;
use super::error::{CliError, CliResult};
use super::progress::Spinner;
use super::{Backend, GlobalArgs, RenderArgs};
use ppsl_runtime::Error;
use ppsl_runtime::api::{self, Renderer};

pub fn run(args: &RenderArgs, global: &GlobalArgs, reporter: &Reporter) -> CliResult {
    let report = |e: &Error| match e.diagnostics() {
        Some((diagnostics, sources)) => {
            for d in diagnostics.iter() {
                reporter.emit(sources, d);
            }
        }
        None => reporter.message(Severity::Error, None, &e.to_string()),
    };
    let backend = match args.backend {
        Backend::Jit => api::Backend::Jit,
        Backend::Machine => api::Backend::Machine,
    };
    if backend == api::Backend::Machine {
        // The diagnostic points at the command as a `command line` file shows it.
        let command = format!(
            "ppsl render {} -o {} --backend machine",
            args.scene.display(),
            args.output.display()
        );
        let mut sources = ppsl_compiler::span::SourceMap::new();
        let at = command.len() - "--backend machine".len();
        let file = sources.add_text("command line", command.clone());
        let mut diagnostics = ppsl_compiler::diag::Diagnostics::new();
        diagnostics.push(
            ppsl_compiler::diag::Diagnostic::new(
                Code::BackendNotYet,
                ppsl_compiler::span::Span::new(file, at, command.len()),
                "the machine backend (`--backend machine`, the default) is not built yet",
            )
            .with_label("the default backend")
            .with_note("render with the JIT backend: `--backend jit`"),
        );
        report(&Error::diagnosed(diagnostics, sources));
        return Err(CliError::Reported);
    }
    if !args.scene.is_file() {
        return Err(CliError::io(&args.scene, "read", "no such file"));
    }
    let progress = Spinner::start(reporter, "loading the scene".to_string());
    let (renderer, warnings) = match Renderer::load(&args.scene, &global.set) {
        Ok(loaded) => loaded,
        Err(e) => {
            drop(progress);
            report(&e);
            return Err(CliError::Reported);
        }
    };
    for d in warnings.diagnostics.iter() {
        reporter.emit(&warnings.sources, d);
    }
    let machine = super::inputs::machine(global, reporter)?;
    let mut renderer = renderer.output_bits(global.output_bits).machine(&machine);
    if let Some(n) = args.threads {
        renderer = renderer.threads(n);
    }
    progress.stage("geometry and shading");
    let rendered = match renderer.render(backend) {
        Ok(r) => r,
        Err(e) => {
            drop(progress);
            report(&e);
            return Err(CliError::Reported);
        }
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
    if let Some(path) = &args.stats {
        let threads = args.threads.unwrap_or_else(rayon::current_num_threads);
        let doc = stats_json(&renderer, &rendered, write_ms, threads, machine.renderers);
        let text = match serde_json::to_string_pretty(&doc) {
            Ok(t) => t,
            Err(e) => {
                return Err(CliError::Input {
                    code: None,
                    message: e.to_string(),
                });
            }
        };
        std::fs::write(path, text + "\n").map_err(|e| CliError::io(path, "write", e))?;
    }
    Ok(())
}

/// The `render --stats` document of docs/cli.md for a JIT frame.
fn stats_json(
    renderer: &Renderer,
    rendered: &api::Rendered,
    write_ms: f64,
    threads: usize,
    renderers: u32,
) -> serde_json::Value {
    let s = rendered.stats();
    let passes: Vec<serde_json::Value> = s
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
        .collect();
    json!({
        "width": s.width,
        "height": s.height,
        "backend": rendered.backend.name(),
        "regions": s.regions,
        "renderers": renderers,
        "triangles": s.triangles,
        "frame_us": null,
        "fps": null,
        "raster_us": null,
        "shade_us": null,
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
    })
}
