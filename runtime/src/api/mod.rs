//! The embedding API, the runtime's front door: build a scene in code ([`SceneBuilder`]) or
//! take one a loader made, compile and bind its materials once ([`Renderer::new`]), render
//! with a chosen [`Backend`], and get the image and the statistics. [`ShaderFile`] is one
//! shader file: compiled, its surface chosen, bound, given textures, made into a machine
//! program or a JIT [`Shader`] — the lowest level, one compiled surface run over input
//! planes the caller fills. Every function returns [`crate::Error`] (its
//! [`diagnostics`](crate::Error::diagnostics) are what the command line prints).
//!
//! ```
//! use ppsl_runtime::api::{Backend, Renderer, SceneBuilder};
//! use ppsl_runtime::scene::ParamValue;
//!
//! let mut b = SceneBuilder::new(96, 64);
//! let m = b.material_source(
//!     "shiny",
//!     "surface lit(varying N: vec3 in [-1, 1], uniform L: vec3 unit = vec3(0.0, 0.0, 1.0)) -> float {
//!          return max(dot(normalize(N), L), 0.0);
//!      }",
//!     &[("L", ParamValue::Direction([0.3, 0.5, 1.0]))],
//! );
//! b.sphere([0.0, 0.0, 0.0], 1.0, m);
//! let rendered = Renderer::new(b.build())?.render(Backend::Jit)?;
//! let centre = rendered.image().get_pixel(48, 32).0;
//! assert!(centre[0] > 150, "{centre:?}"); // facing the light
//! assert_eq!(rendered.image().get_pixel(0, 0).0, [0, 0, 0]); // the background
//! # Ok::<(), ppsl_runtime::Error>(())
//! ```

mod bind;
mod builder;
mod shader;
mod shader_file;

use std::path::Path;
use std::time::Instant;

use ppsl_compiler::arch::Machine;
use ppsl_compiler::diag::{Code, Diagnostics};
use ppsl_compiler::span::SourceMap;

pub use builder::{SceneBuilder, smooth_mesh};
pub use shader::Shader;
pub use shader_file::{
    ShaderFile, bind_set, compile_path, load_textures, machine_program, machine_program_reserved,
};

use crate::frame::machine::{
    GeometrySource, MachineFrame, MachineFrameError, MachineOptions, ProgramCache,
};
use crate::frame::material::FrameMaterial;
use crate::frame::{Frame, FrameError, FrameOptions, FrameStats};
use crate::geometry::camera::EyeCamera;
use crate::scene::Scene;
use crate::{Error, Result};

/// Which machine makes the frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Backend {
    /// The modeled Pixel-Planes 5 (the simulator, `crate::frame::machine`): its frame time
    /// in the stats.
    Machine,
    /// The CPU reference rasterizer and the Cranelift JIT.
    Jit,
}

impl Backend {
    pub fn name(self) -> &'static str {
        match self {
            Backend::Machine => "machine",
            Backend::Jit => "jit",
        }
    }
}

/// Warnings (of a scene and its shaders, a shader file, a binding), with the sources they
/// point into: what succeeded but deserves a look.
#[derive(Debug, Clone, Default)]
pub struct Warnings {
    /// The warnings, in the order they were found.
    pub diagnostics: Diagnostics,
    /// The sources the warnings point into.
    pub sources: SourceMap,
}

impl From<FrameError> for Error {
    fn from(e: FrameError) -> Self {
        let code = match e {
            FrameError::Camera(_) => Code::CameraUnusable,
            FrameError::MissingMaterial { .. } => Code::UnknownMaterial,
            FrameError::Jit { .. } => Code::JitFailed,
        };
        Error::nowhere("scene", code, e.to_string())
    }
}

impl From<MachineFrameError> for Error {
    fn from(e: MachineFrameError) -> Self {
        let code = match &e {
            MachineFrameError::Frame(f) => return f.clone().into(),
            MachineFrameError::Reserve(_) => Code::ReserveTooLarge,
            MachineFrameError::Refused(r) => {
                return Error::nowhere(
                    "machine",
                    Code::MachineMaterialRefused,
                    format!("{e}: {}", first_error(&r.diagnostics)),
                );
            }
            MachineFrameError::Collision(_) => Code::StoreBlockCollision,
            MachineFrameError::Geometry { error, .. } => {
                return Error::nowhere(
                    "machine",
                    Code::GeometryPassFailed,
                    format!(
                        "{e} ({}); the CPU reference's G-buffer can stand in for it: `--geometry reference` (`GeometrySource::Reference`)",
                        error.code().as_str()
                    ),
                );
            }
            MachineFrameError::Sim(_) => Code::MachineFrameFailed,
        };
        Error::nowhere("machine", code, e.to_string())
    }
}

/// The first error's message of a refusal (what the frame's error quotes).
fn first_error(d: &Diagnostics) -> String {
    d.iter()
        .find(|d| d.severity == ppsl_compiler::diag::Severity::Error)
        .map(|d| format!("{} ({})", d.message, d.code.as_str()))
        .unwrap_or_default()
}

/// A scene with its materials compiled and bound, ready to render any number of times.
#[derive(Debug)]
pub struct Renderer {
    scene: Scene,
    materials: Vec<FrameMaterial>,
    options: FrameOptions,
    threads: Option<usize>,
    load_ms: f64,
    /// The machine `Backend::Machine` models, and how its frames are made.
    machine: Machine,
    machine_options: MachineOptions,
    /// The machine frames' shading programs, compiled once per (shader, binding).
    programs: ProgramCache,
}

impl Renderer {
    /// Loads the scene file at `path` (its meshes, textures and shaders), applies `--set`
    /// style `overrides` and compiles and binds every material once. Returns the renderer
    /// and the warnings (scene and shader), with the sources they point into.
    ///
    /// ```
    /// use ppsl_runtime::api::{Backend, Renderer};
    ///
    /// let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
    ///     .join("../shaders/scenes/torus_sphere_plane.toml");
    /// let (renderer, _warnings) = Renderer::load(&path, &["spec=16".to_string()])?;
    /// assert!(renderer.scene().objects.len() >= 3);
    /// assert!(renderer.load_ms() > 0.0);
    /// # Ok::<(), ppsl_runtime::Error>(())
    /// ```
    pub fn load(path: &Path, overrides: &[String]) -> Result<(Renderer, Warnings)> {
        let start = Instant::now();
        let mut sources = SourceMap::new();
        let (scene, mut warnings) = match crate::scene::load_scene(path, &mut sources) {
            Ok(loaded) => loaded,
            Err(diagnostics) => {
                return Err(Error::diagnosed(diagnostics, sources));
            }
        };
        let (mut renderer, more) = Renderer::with_sources(scene, sources, overrides)?;
        warnings.extend(more.diagnostics);
        renderer.load_ms = start.elapsed().as_secs_f64() * 1e3;
        Ok((
            renderer,
            Warnings {
                diagnostics: warnings,
                sources: more.sources,
            },
        ))
    }

    /// Compiles and binds every material of `scene` (each shader once). Warnings are
    /// dropped; [`Renderer::with_sources`] returns them.
    pub fn new(scene: Scene) -> Result<Renderer> {
        Renderer::with_sources(scene, SourceMap::new(), &[]).map(|(r, _)| r)
    }

    /// Compiles and binds every material of `scene` with `--set`-style overrides
    /// (`NAME=VALUE` for every material whose shader declares `NAME`,
    /// `MATERIAL.NAME=VALUE` for one). `sources` holds the scene file when it came from one,
    /// so that diagnostics point into it; the shaders' files are added to it. Returns the
    /// renderer and the warnings, with the sources they point into.
    pub fn with_sources(
        scene: Scene,
        mut sources: SourceMap,
        overrides: &[String],
    ) -> Result<(Renderer, Warnings)> {
        let start = Instant::now();
        let camera = EyeCamera::of_scene(&scene).map_err(FrameError::from)?;
        let overrides = match crate::scene::parse_overrides(overrides, &mut sources) {
            Ok(o) => o,
            Err(diagnostics) => {
                return Err(Error::diagnosed(diagnostics, sources));
            }
        };
        match crate::scene::bind_materials(
            &scene,
            &mut sources,
            camera.world_to_eye.as_mat4(),
            &overrides,
        ) {
            Ok((bound, warnings)) => Ok((
                Renderer {
                    load_ms: start.elapsed().as_secs_f64() * 1e3,
                    ..Renderer::with_materials(scene, bind::frame_materials(bound))
                },
                Warnings {
                    diagnostics: warnings,
                    sources,
                },
            )),
            Err(diagnostics) => Err(Error::diagnosed(diagnostics, sources)),
        }
    }

    /// A renderer for materials bound elsewhere (indexed like `scene.materials`).
    pub fn with_materials(scene: Scene, materials: Vec<FrameMaterial>) -> Renderer {
        Renderer {
            scene,
            materials,
            options: FrameOptions::default(),
            threads: None,
            load_ms: 0.0,
            machine: Machine::default(),
            machine_options: MachineOptions::default(),
            programs: ProgramCache::new(),
        }
    }

    /// Wall time spent loading the scene and compiling and binding its materials, in ms.
    pub fn load_ms(&self) -> f64 {
        self.load_ms
    }

    /// Renders on `machine` (default Pixel-Planes 5): regions of its array size, and with
    /// `Backend::Machine` its memory, renderers and timing.
    pub fn machine(mut self, machine: &Machine) -> Self {
        let bits = self.options.output_bits;
        self.options = FrameOptions {
            output_bits: bits,
            ..FrameOptions::for_machine(machine)
        };
        self.machine = machine.clone();
        self
    }

    /// Where a machine frame's G-buffer comes from (default: the geometry pass in microcode).
    pub fn geometry(mut self, source: GeometrySource) -> Self {
        self.machine_options.geometry = source;
        self
    }

    /// How machine frames are made (geometry source, pass order, judging).
    pub fn machine_options(mut self, options: MachineOptions) -> Self {
        self.machine_options = options;
        self
    }

    /// The machine `Backend::Machine` models.
    pub fn machine_model(&self) -> &Machine {
        &self.machine
    }

    /// Output codes of `bits` bits (default 8).
    pub fn output_bits(mut self, bits: u32) -> Self {
        self.options.output_bits = bits.clamp(1, 16);
        self
    }

    /// Renders on `threads` threads (default: rayon's global pool, one per core).
    pub fn threads(mut self, threads: usize) -> Self {
        self.threads = Some(threads.max(1));
        self
    }

    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The bound materials, indexed like the scene's.
    pub fn materials(&self) -> &[FrameMaterial] {
        &self.materials
    }

    pub fn options(&self) -> &FrameOptions {
        &self.options
    }

    /// Makes one frame.
    pub fn render(&self, backend: Backend) -> Result<Rendered> {
        if backend == Backend::Machine {
            let made = self.render_machine()?;
            return Ok(Rendered {
                frame: made.frame,
                backend,
            });
        }
        let run = || crate::frame::render(&self.scene, &self.materials, &self.options);
        let frame = self.on_pool(|| run().map_err(Error::from))?;
        Ok(Rendered { frame, backend })
    }

    /// Makes one frame on the modeled machine, with every shaded pixel's verdict when the
    /// machine options ask for judging (`validate SCENE`).
    pub fn render_machine(&self) -> Result<MachineFrame> {
        self.on_pool(|| {
            crate::frame::machine::render(
                &self.scene,
                &self.materials,
                &self.options,
                &self.machine,
                &self.machine_options,
                &self.programs,
            )
            .map_err(Error::from)
        })
    }

    /// The machine frame's passes: its layout and one program per material group, compiled
    /// for the scene's view (or taken from the cache, so a render after this compiles
    /// nothing), no frame simulated.
    pub fn frame_passes(&self) -> Result<crate::frame::machine::FramePasses> {
        let view = EyeCamera::of_scene(&self.scene)
            .map_err(FrameError::from)?
            .view;
        let group_of = crate::frame::group_materials(&self.materials);
        self.on_pool(|| {
            crate::frame::machine::frame_passes(
                &self.materials,
                &group_of,
                &view,
                &self.machine,
                &self.options,
                &self.programs,
            )
            .map_err(Error::from)
        })
    }

    /// The frame's pixel-memory contract (`ppsl render SCENE.toml --emit memmap`), titled
    /// `title`: [`Renderer::frame_passes`] laid out, no frame simulated.
    pub fn frame_memmap(&self, title: &str) -> Result<crate::memmap::frame::FrameMemMap> {
        let passes = self.frame_passes()?;
        Ok(crate::memmap::frame::FrameMemMap::of(
            title,
            &passes,
            &self.materials,
            &self.machine,
        ))
    }

    /// Runs `f` on the renderer's threads.
    fn on_pool<T: Send>(&self, f: impl FnOnce() -> Result<T> + Send) -> Result<T> {
        match self.threads {
            Some(n) => {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .build()
                    .map_err(|e| {
                        Error::nowhere(
                            "render",
                            Code::JitFailed,
                            format!("cannot start {n} threads: {e}"),
                        )
                    })?;
                pool.install(f)
            }
            None => f(),
        }
    }
}

/// A rendered frame.
#[derive(Debug, Clone)]
pub struct Rendered {
    pub frame: Frame,
    pub backend: Backend,
}

impl Rendered {
    /// The picture as an image.
    pub fn image(&self) -> image::RgbImage {
        image::RgbImage::from_raw(self.frame.width, self.frame.height, self.frame.rgb.clone())
            .unwrap_or_else(|| image::RgbImage::new(self.frame.width, self.frame.height))
    }

    pub fn stats(&self) -> &FrameStats {
        &self.frame.stats
    }

    /// Writes the picture as a PNG (fast compression); returns the wall time in ms.
    pub fn save_png(&self, path: &Path) -> Result<f64> {
        let start = Instant::now();
        crate::frame::image::write_png(&self.frame, path)
            .map_err(|e| Error::nowhere("render", Code::JitFailed, e))?;
        Ok(start.elapsed().as_secs_f64() * 1e3)
    }
}
