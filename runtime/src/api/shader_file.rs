//! A shader file behind the front door: compile it (a path or source text), choose its
//! surface, bind uniform values (typed, or `NAME=VALUE` text as `--set` gives them), give its
//! texture parameters images, and make the machine program or the JIT [`Shader`] of a
//! binding. Every step returns [`crate::Error`] with the diagnostics of what is wrong; the
//! command line's `build`, `check`, `profile` and `validate` are clients of these functions.

use std::path::Path;

use ppsl_compiler::Compilation;
use ppsl_compiler::analysis::Accuracy;
use ppsl_compiler::arch::Machine;
use ppsl_compiler::back::pxpl::{MachineProgram, compile_machine_textured, reserved_machine};
use ppsl_compiler::diag::{Code, Diagnostic, Diagnostics};
use ppsl_compiler::driver::{Compiler, FsLoader};
use ppsl_compiler::interp::{MipTexture, TextureTable};
use ppsl_compiler::ir::binding::{Binding, parse_set};
use ppsl_compiler::ir::{ConstValue, Surface, Type, View};
use ppsl_compiler::span::{FileId, SourceMap, Span};

use super::{Shader, Warnings};
use crate::{Error, Result};

/// A compiled shader file and the surface chosen from it.
///
/// ```
/// use ppsl_compiler::analysis::Accuracy;
/// use ppsl_compiler::arch::Machine;
/// use ppsl_compiler::ir::ConstValue;
/// use ppsl_runtime::api::ShaderFile;
///
/// let (file, _warnings) = ShaderFile::from_source(
///     "dim.ppsl",
///     "surface dim(varying x: float in [0, 1], uniform k: float in [0, 1] = 0.5) -> float {
///          return x * k;
///      }",
///     None,
/// )?;
/// let binding = file.bind(&[("k", ConstValue::Float(0.25))])?;
/// let textures = file.textures(&binding, &[])?;
/// let program = file.machine_program(&binding, &textures, &Machine::default(), Accuracy::default())?;
/// assert!(program.stats.to_text().contains("clocks"));
/// let out = file.shader(binding)?.shade(&[&[1.0]])?;
/// assert_eq!(out[0], vec![0.25]);
/// # Ok::<(), ppsl_runtime::Error>(())
/// ```
#[derive(Debug)]
pub struct ShaderFile {
    compilation: Compilation,
    index: usize,
}

impl ShaderFile {
    /// Compiles the shader file at `path` (its imports relative to it) and chooses the
    /// surface named `surface`, or the file's only one. Returns the warnings of the compile.
    ///
    /// ```
    /// use ppsl_runtime::api::ShaderFile;
    ///
    /// let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shaders/phong.ppsl");
    /// let (file, _warnings) = ShaderFile::from_path(&path, None)?;
    /// assert_eq!(file.surface().name, "phong");
    /// let missing = ShaderFile::from_path(std::path::Path::new("no/such.ppsl"), None);
    /// assert!(matches!(missing, Err(ppsl_runtime::Error::Read { .. })));
    /// # Ok::<(), ppsl_runtime::Error>(())
    /// ```
    pub fn from_path(path: &Path, surface: Option<&str>) -> Result<(ShaderFile, Warnings)> {
        ShaderFile::from_compilation(compile_path(path)?, surface)
    }

    /// Compiles the source text `text` (named `name` in diagnostics; imports relative to the
    /// current directory) and chooses the surface named `surface`, or its only one.
    ///
    /// ```
    /// use ppsl_runtime::api::ShaderFile;
    ///
    /// let two = "surface a() -> float { return 0.0; } surface b() -> float { return 1.0; }";
    /// let (b, _) = ShaderFile::from_source("two.ppsl", two, Some("b"))?;
    /// assert_eq!(b.surface().name, "b");
    /// let e = ShaderFile::from_source("two.ppsl", two, None).unwrap_err();
    /// let (d, _) = e.diagnostics().expect("diagnostics");
    /// assert!(d.iter().any(|d| d.message == "`two.ppsl` has 2 surfaces"));
    /// # Ok::<(), ppsl_runtime::Error>(())
    /// ```
    pub fn from_source(
        name: &str,
        text: &str,
        surface: Option<&str>,
    ) -> Result<(ShaderFile, Warnings)> {
        let base = std::env::current_dir().unwrap_or_default();
        let c = Compiler::new(FsLoader).compile_bytes_in(name, None, &base, text.as_bytes());
        ShaderFile::from_compilation(c, surface)
    }

    /// Chooses the surface named `surface` (or the only one) of a compilation. Errors in
    /// the compilation, or a surface that is not there, are [`Error::Diagnostics`] holding
    /// every diagnostic of the compile (the choice's last).
    ///
    /// ```
    /// use ppsl_runtime::api::ShaderFile;
    ///
    /// let c = ppsl_compiler::compile_source("bad.ppsl", "surface s() -> float { return q; }");
    /// let e = ShaderFile::from_compilation(c, None).unwrap_err();
    /// let (d, sources) = e.diagnostics().expect("diagnostics");
    /// assert_eq!(d.iter().next().map(|d| d.code.as_str()), Some("E0200"));
    /// assert_eq!(sources.get(Default::default()).name, "bad.ppsl");
    /// ```
    pub fn from_compilation(
        compilation: Compilation,
        surface: Option<&str>,
    ) -> Result<(ShaderFile, Warnings)> {
        let mut diagnostics = compilation.diagnostics.clone();
        let chosen = match &compilation.module {
            Some(module) if diagnostics.error_count() == 0 => {
                choose_surface(&compilation, &module.surfaces, surface)
            }
            _ => return Err(Error::diagnosed(diagnostics, compilation.sources)),
        };
        match chosen {
            Ok(index) => {
                let warnings = Warnings {
                    diagnostics,
                    sources: compilation.sources.clone(),
                };
                Ok((ShaderFile { compilation, index }, warnings))
            }
            Err(d) => {
                diagnostics.push(d);
                Err(Error::diagnosed(diagnostics, compilation.sources))
            }
        }
    }

    /// The chosen surface.
    pub fn surface(&self) -> &Surface {
        match &self.compilation.module {
            Some(module) => &module.surfaces[self.index],
            // `from_compilation` only keeps a compilation that has a module, and `index` is
            // a position in its surfaces.
            None => unreachable!("a shader file without a module"),
        }
    }

    /// The sources the surface's spans (and its diagnostics) point into.
    pub fn sources(&self) -> &SourceMap {
        &self.compilation.sources
    }

    /// The whole compilation (every surface of the file, its diagnostics).
    pub fn compilation(&self) -> &Compilation {
        &self.compilation
    }

    /// Binds typed uniform values (the others at their defaults). The binding's warnings
    /// (a `unit` value not of unit length) are in [`Binding::warnings`].
    ///
    /// ```
    /// use ppsl_compiler::ir::ConstValue;
    /// use ppsl_runtime::api::ShaderFile;
    ///
    /// let (file, _) = ShaderFile::from_source(
    ///     "k.ppsl",
    ///     "surface k(uniform k: float in [0, 1] = 0.5) -> float { return k; }",
    ///     None,
    /// )?;
    /// assert!(file.bind(&[("k", ConstValue::Float(0.75))]).is_ok());
    /// let e = file.bind(&[("k", ConstValue::Float(3.0))]).unwrap_err();
    /// assert!(matches!(e, ppsl_runtime::Error::Binding { .. }), "{e:?}");
    /// # Ok::<(), ppsl_runtime::Error>(())
    /// ```
    pub fn bind(&self, values: &[(&str, ConstValue)]) -> Result<Binding> {
        let overrides: Vec<(String, ConstValue)> =
            values.iter().map(|(n, v)| (n.to_string(), *v)).collect();
        Binding::new(self.surface(), &overrides).map_err(|errors| Error::Binding {
            what: self.surface().name.clone(),
            errors,
        })
    }

    /// Binds `NAME=VALUE` texts as `--set` gives them ([`bind_set`]).
    pub fn bind_set(&self, set: &[String]) -> Result<Binding> {
        bind_set(self.surface(), set)
    }

    /// The texture table of the surface: `images` for the texture parameters they name, the
    /// default test texture for the others ([`load_textures`] reads them from PNG files).
    /// A name that is no texture parameter of the surface is an E0606 diagnostic.
    ///
    /// ```
    /// use ppsl_runtime::api::ShaderFile;
    ///
    /// let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shaders/textured.ppsl");
    /// let (file, _) = ShaderFile::from_path(&path, None)?;
    /// let binding = file.bind(&[])?;
    /// let tiles = ppsl_runtime::textures::load_png(
    ///     &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shaders/scenes/tiles.png"),
    /// )?;
    /// let e = file.textures(&binding, &[("amb", tiles.clone())]);
    /// let e = e.unwrap_err();
    /// let (d, _) = e.diagnostics().expect("diagnostics");
    /// assert!(d.iter().any(|d| d.message == "`amb`: `amb` is a `float`, not a texture"));
    /// assert!(file.textures(&binding, &[("tex", tiles)]).is_ok());
    /// # Ok::<(), ppsl_runtime::Error>(())
    /// ```
    pub fn textures(
        &self,
        binding: &Binding,
        images: &[(&str, MipTexture)],
    ) -> Result<TextureTable> {
        let mut given = Vec::new();
        let mut diagnostics = Diagnostics::new();
        for (name, image) in images {
            match texture_param(self.surface(), name, "") {
                Ok(p) => given.push((p, image.clone())),
                Err(d) => diagnostics.push(d),
            }
        }
        if !diagnostics.is_empty() {
            return Err(Error::diagnosed(diagnostics, self.sources().clone()));
        }
        Ok(crate::textures::table(self.surface(), binding, &given))
    }

    /// [`load_textures`] for the chosen surface.
    pub fn load_textures(
        &self,
        binding: &Binding,
        files: &[(&str, &Path)],
    ) -> Result<TextureTable> {
        load_textures(self.surface(), self.sources(), binding, files)
    }

    /// [`machine_program`] for the chosen surface.
    pub fn machine_program(
        &self,
        binding: &Binding,
        textures: &TextureTable,
        machine: &Machine,
        target: Accuracy,
    ) -> Result<MachineProgram> {
        machine_program(
            self.surface(),
            self.sources(),
            binding,
            textures,
            machine,
            target,
        )
    }

    /// The JIT's compiled shader of the surface bound to `binding` (default textures).
    ///
    /// ```
    /// use ppsl_runtime::api::ShaderFile;
    ///
    /// let (file, _) = ShaderFile::from_source(
    ///     "twice.ppsl",
    ///     "surface twice(varying x: float in [0, 1]) -> float { return x * 2.0; }",
    ///     None,
    /// )?;
    /// let shader = file.shader(file.bind(&[])?)?;
    /// assert_eq!(shader.shade(&[&[0.25]])?[0], vec![0.5]);
    /// # Ok::<(), ppsl_runtime::Error>(())
    /// ```
    pub fn shader(&self, binding: Binding) -> Result<Shader> {
        Shader::new(self.surface(), binding)
    }
}

/// Compiles the shader file at `path`, its imports relative to it. A file that cannot be read
/// at all (missing, a directory, no permission) is [`Error::Read`]; a named pipe or
/// `/dev/stdin` is read like a file, its imports relative to the current directory.
///
/// ```
/// let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shaders/phong.ppsl");
/// let c = ppsl_runtime::api::compile_path(&path)?;
/// assert_eq!(c.diagnostics.error_count(), 0);
/// assert!(ppsl_runtime::api::compile_path(path.parent().unwrap()).is_err()); // a directory
/// # Ok::<(), ppsl_runtime::Error>(())
/// ```
pub fn compile_path(path: &Path) -> Result<Compilation> {
    let read = |message: String| Error::Read {
        path: path.to_path_buf(),
        message,
    };
    if path.is_dir() {
        return Err(read("it is a directory".into()));
    }
    let bytes = std::fs::read(path).map_err(|e| read(e.to_string()))?;
    // A regular file has a canonical path (imports of it are recognized as the same file);
    // a pipe's (`/dev/stdin`, `<(…)`) names nothing lasting.
    let canonical = std::fs::canonicalize(path)
        .ok()
        .filter(|p| p.metadata().is_ok_and(|m| m.is_file()));
    let base = match &canonical {
        Some(p) => p.parent().map(Path::to_path_buf).unwrap_or_default(),
        None => std::env::current_dir().unwrap_or_default(),
    };
    Ok(Compiler::new(FsLoader).compile_bytes_in(
        &path.display().to_string(),
        canonical,
        &base,
        &bytes,
    ))
}

/// The index of the surface `name` names, or of the only one.
fn choose_surface(
    c: &Compilation,
    surfaces: &[Surface],
    name: Option<&str>,
) -> std::result::Result<usize, Diagnostic> {
    let root = Span::new(FileId(0), 0, 0);
    let names: Vec<String> = surfaces.iter().map(|s| format!("`{}`", s.name)).collect();
    let file = &c.sources.get(FileId(0)).name;
    match (name, surfaces) {
        (Some(name), _) => surfaces.iter().position(|s| s.name == name).ok_or_else(|| {
            let d = Diagnostic::new(
                Code::UnknownSurface,
                root,
                format!("`{file}` has no surface `{name}`"),
            );
            if names.is_empty() {
                d
            } else {
                d.with_note(format!("its surfaces: {}", names.join(", ")))
            }
        }),
        (None, [_]) => Ok(0),
        (None, []) => Err(Diagnostic::new(
            Code::UnknownSurface,
            root,
            format!("`{file}` has no surface"),
        )),
        (None, _) => Err(Diagnostic::new(
            Code::UnknownSurface,
            root,
            format!("`{file}` has {} surfaces", surfaces.len()),
        )
        .with_note(format!(
            "choose one with `--surface NAME`: {}",
            names.join(", ")
        ))),
    }
}

/// Binds `NAME=VALUE` texts (`spec=32`, `L=0,0.6,0.8`), each checked against the parameter's
/// type and range; the others at their defaults. Every text that does not parse is one error
/// of [`Error::Binding`]; when all parse, every value that does not bind is.
///
/// ```
/// use ppsl_runtime::api::ShaderFile;
///
/// let (file, _) = ShaderFile::from_source(
///     "k.ppsl",
///     "surface k(uniform k: float in [0, 1] = 0.5) -> float { return k; }",
///     None,
/// )?;
/// assert!(file.bind_set(&["k=0.25".to_string()]).is_ok());
/// let e = file.bind_set(&["k=half".to_string(), "q=1".to_string()]).unwrap_err();
/// assert!(matches!(e, ppsl_runtime::Error::Binding { ref errors, .. } if errors.len() == 2));
/// let e = file.bind_set(&["k=2".to_string()]).unwrap_err(); // out of its range
/// assert!(matches!(e, ppsl_runtime::Error::Binding { ref errors, .. } if errors.len() == 1));
/// # Ok::<(), ppsl_runtime::Error>(())
/// ```
pub fn bind_set(surface: &Surface, set: &[String]) -> Result<Binding> {
    let mut overrides = Vec::new();
    let mut errors = Vec::new();
    for text in set {
        match parse_set(surface, text) {
            Ok(o) => overrides.push(o),
            Err(e) => errors.push(e),
        }
    }
    if !errors.is_empty() {
        return Err(Error::Binding {
            what: surface.name.clone(),
            errors,
        });
    }
    Binding::new(surface, &overrides).map_err(|errors| Error::Binding {
        what: surface.name.clone(),
        errors,
    })
}

/// The texture table of `surface` with the PNG `files` for the texture parameters they
/// name ([`crate::textures::load_png`]), the default test texture for the others. A name
/// that is no texture parameter, or an image that cannot be read or has a size the machine
/// cannot address, is an E0606 diagnostic at the parameter; all of them are reported.
///
/// ```
/// use ppsl_runtime::api::ShaderFile;
///
/// let (file, _) = ShaderFile::from_source(
///     "t.ppsl",
///     "surface t(uniform tex: texture, varying uv: vec2 in [0, 1]) -> vec3 { return sample(tex, uv); }",
///     None,
/// )?;
/// let binding = file.bind(&[])?;
/// let e = file.load_textures(&binding, &[("tex", std::path::Path::new("missing.png"))]).unwrap_err();
/// let (d, _) = e.diagnostics().expect("diagnostics");
/// assert_eq!(d.iter().next().map(|d| d.code.as_str()), Some("E0606"));
/// # Ok::<(), ppsl_runtime::Error>(())
/// ```
pub fn load_textures(
    surface: &Surface,
    sources: &SourceMap,
    binding: &Binding,
    files: &[(&str, &Path)],
) -> Result<TextureTable> {
    let mut given = Vec::new();
    let mut diagnostics = Diagnostics::new();
    for (name, file) in files {
        let p = match texture_param(surface, name, "`--texture ") {
            Ok(p) => p,
            Err(d) => {
                diagnostics.push(d);
                continue;
            }
        };
        match crate::textures::load_png(file) {
            Ok(t) => given.push((p, t)),
            Err(e) => diagnostics.push(
                Diagnostic::new(e.code(), surface.params[p].span, e.to_string())
                    .with_label("this texture")
                    .with_note(crate::textures::RULE),
            ),
        }
    }
    if !diagnostics.is_empty() {
        return Err(Error::diagnosed(diagnostics, sources.clone()));
    }
    Ok(crate::textures::table(surface, binding, &given))
}

/// The index of the texture parameter `name` of `surface`, or why there is none (E0606;
/// `flag` heads the message as the caller named the texture, e.g. "`--texture ").
fn texture_param(
    surface: &Surface,
    name: &str,
    flag: &str,
) -> std::result::Result<usize, Diagnostic> {
    let (open, close) = if flag.is_empty() {
        ("`".to_string(), "`".to_string())
    } else {
        (flag.to_string(), "=…`".to_string())
    };
    let Some((p, param)) = surface
        .params
        .iter()
        .enumerate()
        .find(|(_, p)| p.name == name)
    else {
        return Err(Diagnostic::new(
            Code::BadTexture,
            surface.span,
            format!(
                "{open}{name}{close}: `{}` has no parameter `{name}`",
                surface.name
            ),
        ));
    };
    if param.ty != Type::Texture {
        return Err(Diagnostic::new(
            Code::BadTexture,
            param.span,
            format!(
                "{open}{name}{close}: `{name}` is a `{}`, not a texture",
                param.ty.as_str()
            ),
        )
        .with_label("not a texture"));
    }
    Ok(p)
}

/// The machine program of `surface` bound to `binding` with `textures` on `machine` at
/// `target` (for the default view). A surface the backend refuses is [`Error::Refused`]
/// with its diagnostics; the program's warnings are in [`MachineProgram::warnings`].
///
/// ```
/// use ppsl_compiler::analysis::Accuracy;
/// use ppsl_compiler::arch::Machine;
/// use ppsl_runtime::api::ShaderFile;
///
/// let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shaders/phong.ppsl");
/// let (file, _) = ShaderFile::from_path(&path, None)?;
/// let binding = file.bind(&[])?;
/// let textures = file.textures(&binding, &[])?;
/// let tiny = Machine { memory_bits: 40, ..Machine::default() };
/// let e = file.machine_program(&binding, &textures, &tiny, Accuracy::default()).unwrap_err();
/// assert!(matches!(e, ppsl_runtime::Error::Refused { .. }));
/// # Ok::<(), ppsl_runtime::Error>(())
/// ```
pub fn machine_program(
    surface: &Surface,
    sources: &SourceMap,
    binding: &Binding,
    textures: &TextureTable,
    machine: &Machine,
    target: Accuracy,
) -> Result<MachineProgram> {
    machine_program_reserved(
        surface,
        sources,
        binding,
        textures,
        machine,
        &View::default(),
        0,
        target,
    )
}

/// [`machine_program`] for `view` on `machine` less its top `reserve` bits
/// ([`reserved_machine`]): what `ppsl build --reserve R` makes, and what a machine frame
/// compiles each (shader, binding) with (its view, its reserve), so the two are one program.
/// A reserve that leaves no memory is error E1203.
#[allow(clippy::too_many_arguments)]
pub fn machine_program_reserved(
    surface: &Surface,
    sources: &SourceMap,
    binding: &Binding,
    textures: &TextureTable,
    machine: &Machine,
    view: &View,
    reserve: u32,
    target: Accuracy,
) -> Result<MachineProgram> {
    let reduced = reserved_machine(machine, reserve)
        .map_err(|e| Error::nowhere("machine", Code::ReserveTooLarge, e.to_string()))?;
    compile_machine_textured(surface, binding, textures, &reduced, view, target).map_err(
        |diagnostics| Error::Refused {
            what: surface.name.clone(),
            diagnostics,
            sources: Box::new(sources.clone()),
        },
    )
}
