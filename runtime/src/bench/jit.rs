//! The JIT benchmark (`ppsl bench jit`): docs/language.md's Phong compiled from
//! `shaders/phong.ppsl`, run by the JIT, by hand-written Rust and by the f64 interpreter over
//! a 1280×1024 G-buffer (one thread each), plus the cold JIT compile time of every library
//! shader. The timing itself is [`ppsl_compiler::bench::bench_phong_surface`]; this module
//! finds the shader library, checks the source-built Phong against the hand-built fixture
//! and makes the report (the command line prints it).

use std::path::{Path, PathBuf};

use ppsl_compiler::bench::{
    COMPILE_RUNS, agreement_with_fixture, bench_phong_surface, cold_compile_ms, phong_surface,
};
use ppsl_compiler::ir::Surface;
use serde::Serialize;

/// The benchmark's G-buffer: a full 1280×1024 screen.
pub const PIXELS: usize = 1280 * 1024;

/// Timed runs of each of the JIT and the Rust reference.
pub const RUNS: usize = 15;

/// The report, with docs/cli.md's fields (and `library_compile_ms`).
#[derive(Debug, Clone, Serialize)]
pub struct BenchJitReport {
    pub shader: String,
    pub pixels: usize,
    pub jit_mpix_s: f64,
    pub native_rust_mpix_s: f64,
    pub interp_mpix_s: f64,
    pub ratio_jit_native: f64,
    pub compile_ms: f64,
    pub library_compile_ms: Vec<LibraryCompile>,
    /// Not in the JSON: what the text form adds.
    #[serde(skip)]
    pub details: Details,
}

/// One library surface's cold JIT compile.
#[derive(Debug, Clone, Serialize)]
pub struct LibraryCompile {
    /// The file, relative to the library folder (`phong.ppsl`).
    pub shader: String,
    pub surface: String,
    /// The median of [`COMPILE_RUNS`] cold compiles.
    pub ms: f64,
    /// The first of them (the text report shows it).
    #[serde(skip)]
    pub first_ms: f64,
}

/// What the text report says besides the JSON fields.
#[derive(Debug, Clone, Default)]
pub struct Details {
    /// Where Phong came from: the file, or `None` for the built-in fixture.
    pub source: Option<PathBuf>,
    pub runs: usize,
    pub jit_median_mpix_s: f64,
    pub native_rust_median_mpix_s: f64,
    pub max_abs_difference: f32,
    pub first_compile_ms: f64,
    /// The source-built Phong against the hand-built fixture (JIT, interpreter).
    pub fixture_difference: Option<(f32, f64)>,
    /// Library files that did not compile, with the reason.
    pub failures: Vec<String>,
}

/// The shader library: `shaders/` next to the current directory or one of its ancestors,
/// else next to the executable's workspace (the executable's ancestors, then the folder
/// this crate was built from).
pub fn find_library() -> Option<PathBuf> {
    let mut roots: Vec<PathBuf> = Vec::new();
    if let Ok(cwd) = std::env::current_dir() {
        roots.extend(cwd.ancestors().map(Path::to_path_buf));
    }
    if let Ok(exe) = std::env::current_exe() {
        roots.extend(exe.ancestors().skip(1).map(Path::to_path_buf));
    }
    if let Some(workspace) = Path::new(env!("CARGO_MANIFEST_DIR")).parent() {
        roots.push(workspace.to_path_buf());
    }
    roots
        .into_iter()
        .map(|r| r.join("shaders"))
        .find(|d| d.join("phong.ppsl").is_file())
}

/// The library's shader files (`*.ppsl` directly in `dir`, not `lib/`), sorted.
pub fn library_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|entries| {
            entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "ppsl") && p.is_file())
                .collect()
        })
        .unwrap_or_default();
    files.sort();
    files
}

/// The surfaces of one file, or why there are none.
fn compile_surfaces(path: &Path) -> Result<Vec<Surface>, String> {
    let c = ppsl_compiler::compile_path(path);
    match c.module {
        Some(m) if !c.has_errors() => Ok(m.surfaces),
        _ => Err(format!(
            "`{}` does not compile ({} errors; see `ppsl check`)",
            path.display(),
            c.diagnostics.error_count()
        )),
    }
}

/// Runs the benchmark on `pixels` pixels with `runs` timed runs each, with the library at
/// `library` (or the built-in Phong when there is none).
pub fn report(
    library: Option<&Path>,
    pixels: usize,
    runs: usize,
) -> Result<BenchJitReport, String> {
    let mut details = Details::default();
    let phong = match library {
        Some(dir) => {
            let path = dir.join("phong.ppsl");
            let surfaces = compile_surfaces(&path)?;
            let phong = surfaces
                .into_iter()
                .find(|s| s.name == "phong")
                .ok_or_else(|| format!("`{}` has no surface `phong`", path.display()))?;
            details.source = Some(path);
            let agreement = agreement_with_fixture(&phong, 4096).map_err(|e| e.to_string())?;
            details.fixture_difference = Some((
                agreement.jit_max_abs_difference,
                agreement.interp_max_abs_difference,
            ));
            if agreement.jit_max_abs_difference != 0.0 || agreement.interp_max_abs_difference != 0.0
            {
                return Err(format!(
                    "the Phong of `{}` and the hand-built one disagree (JIT by {:e}, interpreter by {:e})",
                    dir.join("phong.ppsl").display(),
                    agreement.jit_max_abs_difference,
                    agreement.interp_max_abs_difference
                ));
            }
            phong
        }
        None => phong_surface(),
    };
    // The library first, so that the first JIT compile of the process is a library shader's
    // and Phong's `compile_ms` below is no warmer than the others.
    let mut library_compile_ms = Vec::new();
    for file in library.map(library_files).unwrap_or_default() {
        let name = file
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        match compile_surfaces(&file) {
            Ok(surfaces) => {
                for s in surfaces {
                    match cold_compile_ms(&s, COMPILE_RUNS) {
                        Ok(t) => library_compile_ms.push(LibraryCompile {
                            shader: name.clone(),
                            surface: s.name.clone(),
                            ms: t.median_ms,
                            first_ms: t.first_ms,
                        }),
                        Err(e) => details.failures.push(format!("{name}: {}: {e}", s.name)),
                    }
                }
            }
            Err(e) => details.failures.push(e),
        }
    }
    let b = bench_phong_surface(&phong, pixels, runs).map_err(|e| e.to_string())?;
    details.runs = b.runs;
    details.jit_median_mpix_s = b.jit_median_mpix_s;
    details.native_rust_median_mpix_s = b.native_rust_median_mpix_s;
    details.max_abs_difference = b.max_abs_difference;
    details.first_compile_ms = b.first_compile_ms;
    Ok(BenchJitReport {
        shader: phong.name.clone(),
        pixels: b.pixels,
        jit_mpix_s: b.jit_mpix_s,
        native_rust_mpix_s: b.native_rust_mpix_s,
        interp_mpix_s: b.interp_mpix_s,
        ratio_jit_native: b.ratio_jit_native,
        compile_ms: b.compile_ms,
        library_compile_ms,
        details,
    })
}
