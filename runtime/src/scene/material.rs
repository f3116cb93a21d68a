//! Materials bound to shaders: each distinct shader of a scene compiled once, the surface a
//! material names chosen, its values checked against the surface's parameters and turned into
//! what a shading pass needs — a uniform [`Binding`] with its [`TextureTable`], constants for
//! the varyings the geometry does not supply, and a [`ShadingKey`] that is equal for two
//! materials the frame can shade in one pass.
//!
//! The geometry supplies a `varying N: vec3` (the eye-space surface normal) for every
//! primitive, and a `varying uv: vec2` for spheres, planes and meshes with texture
//! coordinates; the built-in inputs (`screen`, `depth`, `P`, `I`) come from the geometry pass
//! too. Every other varying is a constant over the material's objects: the material's value or
//! the parameter's default. `{ direction = … }` and `{ point = … }` values are world space and
//! are taken to eye space here (a direction by the rotation part of `world_to_eye`, and
//! normalized when the parameter is `unit`; a point by the whole transform).
//!
//! Errors name the material, the parameter and its type, at the value's place in the scene
//! file with the parameter's declaration beside it; shader and scene files share one
//! [`SourceMap`], so both render together.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Arc;

use glam::{Mat4, Vec3};
use ppsl_compiler::diag::{Code, Diagnostic, Diagnostics};
use ppsl_compiler::interp::{MipTexture, TextureTable};
use ppsl_compiler::ir::binding::{Binding, BindingErrorKind, TextureId, check_value, parse_value};
use ppsl_compiler::ir::print::{const_text, range_text};
use ppsl_compiler::ir::{ConstValue, ParamId, ParamKind, ParamRange, Surface, Type};
use ppsl_compiler::span::{SourceMap, Span};
use ppsl_compiler::{Compiler, FsLoader};

use super::model::{Material, MaterialId, ParamValue, Scene, ShaderSource, Shape};

/// The varying the geometry fills with the eye-space surface normal.
pub const NORMAL_VARYING: &str = "N";
/// The varying the geometry fills with texture coordinates where the primitive has them.
pub const UV_VARYING: &str = "uv";

/// One scene material, bound: everything the shading of its pixels needs.
#[derive(Debug, Clone)]
pub struct BoundMaterial {
    /// The material's index in [`Scene::materials`].
    pub id: MaterialId,
    pub name: String,
    /// Which distinct shader of the scene (materials sharing a shader file share its number
    /// and its compiled surfaces).
    pub shader: usize,
    /// The checked surface (shared by every material of the same shader and surface).
    pub surface: Arc<Surface>,
    /// A value for every uniform; texture parameters bound to entries of `textures`.
    pub binding: Binding,
    pub textures: TextureTable,
    /// Values of varyings the geometry does not supply, constant over the material's objects
    /// (checked against their ranges, `unit` ones normalized), in parameter order.
    pub varying_constants: Vec<(ParamId, ConstValue)>,
    /// The `varying N: vec3` the geometry fills with the eye-space normal, if the surface has
    /// one.
    pub normal: Option<ParamId>,
    /// The `varying uv: vec2` the geometry fills where the primitive has coordinates.
    pub uv: Option<UvVarying>,
    /// Equal for two materials with the same shader, surface, uniform values and textures:
    /// the frame shades them in one pass (they may differ in varyings).
    pub key: ShadingKey,
}

/// A surface's `uv` varying: filled by the geometry for spheres, planes and meshes with `vt`;
/// `fallback` (the material's value or the default) for meshes without. Binding fails when an
/// object of the material needs the fallback and there is none.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UvVarying {
    pub param: ParamId,
    pub fallback: Option<ConstValue>,
}

/// What makes two bound materials one shading pass: shader, surface, and the bits of every
/// uniform value and the file of every texture.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ShadingKey {
    shader: usize,
    surface: String,
    uniforms: Vec<KeyEntry>,
}

#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
enum KeyEntry {
    Varying,
    Value(Vec<u64>),
    Texture(PathBuf),
}

/// One `--set` given for a scene: `NAME=VALUE` for every material whose shader declares
/// `NAME`, or `MATERIAL.NAME=VALUE` for one. Made by [`parse_overrides`], which gives each a
/// place in a `command line` file of the source map so that its errors render like others.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// The material it is limited to.
    pub material: Option<String>,
    pub name: String,
    /// The value text, read as the parameter's type (see
    /// [`ppsl_compiler::ir::binding::parse_value`]); for a texture, a PNG path.
    pub value: String,
    /// The whole `--set` text.
    pub span: Span,
    pub value_span: Span,
}

/// Reads `--set` texts for a scene. Each is shown in diagnostics as a line `--set TEXT` of a
/// file named `command line` added to `sources`.
pub fn parse_overrides(
    texts: &[String],
    sources: &mut SourceMap,
) -> Result<Vec<Override>, Diagnostics> {
    if texts.is_empty() {
        return Ok(Vec::new());
    }
    let mut text = String::new();
    let mut starts = Vec::new();
    for t in texts {
        text.push_str("--set ");
        starts.push(text.len());
        text.push_str(t);
        text.push('\n');
    }
    let file = sources.add_text("command line", text);
    let mut out = Vec::new();
    let mut diags = Diagnostics::new();
    for (t, &start) in texts.iter().zip(&starts) {
        let span = Span::new(file, start, start + t.len());
        let Some((lhs, value)) = t.split_once('=') else {
            diags.push(
                Diagnostic::new(
                    Code::BadOverride,
                    span,
                    format!("`--set {t}` is not of the form NAME=VALUE or MATERIAL.NAME=VALUE"),
                )
                .with_label("no `=`"),
            );
            continue;
        };
        let (material, name) = match lhs.trim().split_once('.') {
            Some((m, n)) => (Some(m.trim().to_string()), n.trim().to_string()),
            None => (None, lhs.trim().to_string()),
        };
        if name.is_empty() || material.as_ref().is_some_and(|m| m.is_empty()) {
            diags.push(
                Diagnostic::new(
                    Code::BadOverride,
                    span,
                    format!("`--set {t}` names no parameter"),
                )
                .with_label("expected NAME=VALUE or MATERIAL.NAME=VALUE"),
            );
            continue;
        }
        let value_start = start + lhs.len() + 1;
        out.push(Override {
            material,
            name,
            value: value.trim().to_string(),
            span,
            value_span: Span::new(file, value_start, start + t.len()),
        });
    }
    if diags.has_errors() {
        Err(diags)
    } else {
        Ok(out)
    }
}

/// Binds every material of `scene` (one [`BoundMaterial`] per entry of
/// [`Scene::materials`], in order). Compiles each distinct shader once, its files added to
/// `sources` (which should already hold the scene file, so that every diagnostic renders from
/// it). `world_to_eye` takes `{ direction }` and `{ point }` values to eye space.
/// `overrides` apply over the materials' values.
///
/// Returns the bound materials and the warnings (the shaders' own, W0001 for a `unit` value
/// normalized, W1000 for a material no object uses), or every error found.
pub fn bind_materials(
    scene: &Scene,
    sources: &mut SourceMap,
    world_to_eye: Mat4,
    overrides: &[Override],
) -> Result<(Vec<BoundMaterial>, Diagnostics), Diagnostics> {
    let mut binder = Binder {
        sources,
        world_to_eye,
        diags: Diagnostics::new(),
        shaders: Vec::new(),
        images: HashMap::new(),
        code_span: None,
        unknown_surfaces: false,
    };
    let mut used_overrides = vec![false; overrides.len()];
    let mut bound = Vec::new();
    for (i, material) in scene.materials.iter().enumerate() {
        let id = MaterialId(i as u32);
        let uses = scene.objects.iter().filter(|o| o.material == id).count();
        if uses == 0 {
            let span = binder.material_span(material);
            binder.diags.push(
                Diagnostic::new(
                    Code::UnusedMaterial,
                    span,
                    format!("no object uses the material `{}`", material.name),
                )
                .with_label("defined here"),
            );
        }
        let applying: Vec<(usize, &Override)> = overrides
            .iter()
            .enumerate()
            .filter(|(_, o)| o.material.as_deref().is_none_or(|m| m == material.name))
            .collect();
        if let Some(b) = binder.bind(scene, id, material, &applying, &mut used_overrides) {
            bound.push(b);
        }
    }
    for (o, used) in overrides.iter().zip(&used_overrides) {
        // A material whose shader did not compile could have had the parameter: say nothing
        // rather than something that may be wrong.
        if *used || binder.unknown_surfaces {
            continue;
        }
        let message = match &o.material {
            Some(m) if !scene.materials.iter().any(|x| &x.name == m) => {
                let names: Vec<String> = scene
                    .materials
                    .iter()
                    .map(|x| format!("`{}`", x.name))
                    .collect();
                format!(
                    "`--set {m}.{}`: the scene has no material `{m}` (its materials: {})",
                    o.name,
                    names.join(", ")
                )
            }
            Some(m) => format!(
                "`--set {m}.{}`: the shader of material `{m}` has no parameter `{}`",
                o.name, o.name
            ),
            None => format!(
                "`--set {}`: no material's shader has a parameter `{}`",
                o.name, o.name
            ),
        };
        binder
            .diags
            .push(Diagnostic::new(Code::BadOverride, o.span, message).with_label("set here"));
    }
    let diags = binder.diags;
    if diags.has_errors() || bound.len() != scene.materials.len() {
        Err(diags)
    } else {
        Ok((bound, diags))
    }
}

/// One distinct shader and what compiling it gave.
struct Shader {
    source: ShaderKey,
    /// The surfaces, `None` when the shader has errors.
    surfaces: Option<Vec<Arc<Surface>>>,
    /// The shader's root file, for diagnostics about the file as a whole.
    root: Span,
}

#[derive(Debug, Clone, PartialEq, Eq)]
enum ShaderKey {
    Path(PathBuf),
    Text { name: String, text: String },
}

struct Binder<'s> {
    sources: &'s mut SourceMap,
    world_to_eye: Mat4,
    diags: Diagnostics,
    shaders: Vec<Shader>,
    /// PNGs by path, loaded once per binding.
    images: HashMap<PathBuf, Result<MipTexture, String>>,
    code_span: Option<Span>,
    /// Whether some material's surface is unknown (its shader failed to compile or has no
    /// such surface).
    unknown_surfaces: bool,
}

/// A material's value for one parameter, with where it came from.
struct Given<'a> {
    value: GivenValue<'a>,
    span: Span,
}

enum GivenValue<'a> {
    Scene(&'a ParamValue),
    Text(&'a str),
}

impl Binder<'_> {
    /// A span for diagnostics about `material` (materials built in code have none: they
    /// share an empty file named `<scene built in code>`; the message names the material).
    fn material_span(&mut self, material: &Material) -> Span {
        if let Some(span) = material.span {
            return span;
        }
        *self.code_span.get_or_insert_with(|| {
            let file = self.sources.add_text("<scene built in code>", "");
            Span::new(file, 0, 0)
        })
    }

    fn bind(
        &mut self,
        scene: &Scene,
        id: MaterialId,
        material: &Material,
        overrides: &[(usize, &Override)],
        used_overrides: &mut [bool],
    ) -> Option<BoundMaterial> {
        let at = self.material_span(material);
        let surface = self
            .shader(&material.shader, at, &material.name)
            .and_then(|shader| Some((shader, self.surface(shader, material, at)?)));
        let Some((shader, surface)) = surface else {
            self.unknown_surfaces = true;
            return None;
        };
        let errors_before = self.diags.error_count();

        // What each parameter is given: the material's values, then the overrides over them.
        let mut given: Vec<Option<Given>> = (0..surface.params.len()).map(|_| None).collect();
        for p in &material.params {
            let span = p.span.unwrap_or(at);
            match surface.param_index(&p.name) {
                Some(i) => {
                    given[i] = Some(Given {
                        value: GivenValue::Scene(&p.value),
                        span,
                    })
                }
                None => {
                    let names: Vec<String> = surface
                        .params
                        .iter()
                        .map(|q| format!("`{}`", q.name))
                        .collect();
                    self.diags.push(
                        Diagnostic::new(
                            Code::UnknownMaterialParam,
                            span,
                            format!(
                                "material `{}`: the surface `{}` has no parameter `{}`",
                                material.name, surface.name, p.name
                            ),
                        )
                        .with_label("not a parameter of the shader")
                        .with_secondary(surface.span, "the surface")
                        .with_note(format!("its parameters: {}", names.join(", "))),
                    );
                }
            }
        }
        for &(k, o) in overrides {
            if let Some(i) = surface.param_index(&o.name) {
                used_overrides[k] = true;
                given[i] = Some(Given {
                    value: GivenValue::Text(&o.value),
                    span: o.value_span,
                });
            }
        }

        let objects: Vec<_> = scene.objects.iter().filter(|o| o.material == id).collect();
        let mut uniform_values = Vec::new();
        let mut images: Vec<(usize, PathBuf)> = Vec::new();
        let mut varying_constants = Vec::new();
        let mut normal = None;
        let mut uv = None;
        for (i, param) in surface.params.iter().enumerate() {
            let what = format!("material `{}`: `{}`", material.name, param.name);
            let is_normal = param.kind == ParamKind::Varying && param.name == NORMAL_VARYING;
            let is_uv = param.kind == ParamKind::Varying && param.name == UV_VARYING;
            if is_normal || is_uv {
                let ty = if is_normal { Type::Vec3 } else { Type::Vec2 };
                if param.ty != ty {
                    self.diags.push(
                        Diagnostic::new(
                            Code::GeometryParamType,
                            param.span,
                            format!(
                                "{what} is declared {}, but the geometry supplies it as a {ty}",
                                with_article(param.ty)
                            ),
                        )
                        .with_label(format!("declare it `varying {}: {ty}`", param.name))
                        .with_secondary(at, "the material"),
                    );
                    continue;
                }
            }
            if is_normal {
                if let Some(g) = &given[i] {
                    self.diags.push(
                        Diagnostic::new(
                            Code::GeometryParamType,
                            g.span,
                            format!(
                                "{what} is the surface normal, which the geometry supplies: a material cannot set it"
                            ),
                        )
                        .with_label("leave this out")
                        .with_secondary(param.span, "declared here"),
                    );
                }
                normal = Some(i);
                continue;
            }
            if param.ty == Type::Texture {
                match &given[i] {
                    Some(g) => {
                        if let Some(path) = self.image_value(&what, surface.as_ref(), i, g) {
                            images.push((i, path));
                        }
                    }
                    None => self.missing(material, surface.as_ref(), i, at),
                }
                continue;
            }
            let value = match &given[i] {
                Some(g) => self.value(&what, surface.as_ref(), i, g),
                None => param.default,
            };
            if is_uv {
                let needing: Vec<_> = objects.iter().filter(|o| !supplies_uv(&o.shape)).collect();
                if value.is_none()
                    && given[i].is_none()
                    && let Some(o) = needing.first()
                {
                    let span = o.span.unwrap_or(at);
                    self.diags.push(
                            Diagnostic::new(
                                Code::MaterialValueMissing,
                                span,
                                format!(
                                    "material `{}` needs `uv` (a vec2), but this mesh has no texture coordinates (`vt`) and the material gives no `uv`",
                                    material.name
                                ),
                            )
                            .with_label("a mesh without `vt`")
                            .with_secondary(param.span, "`uv` is declared here")
                            .with_note("give the material a constant `uv = [u, v]`, or use a mesh with texture coordinates"),
                        );
                }
                uv = Some(UvVarying {
                    param: i,
                    fallback: value,
                });
                continue;
            }
            match (param.kind, value) {
                (_, None) => {
                    if given[i].is_none() {
                        self.missing(material, surface.as_ref(), i, at);
                    }
                }
                (ParamKind::Uniform, Some(v)) => uniform_values.push((param.name.clone(), v)),
                (ParamKind::Varying, Some(v)) => varying_constants.push((i, v)),
            }
        }
        if self.diags.error_count() > errors_before {
            return None;
        }
        let mut binding = match Binding::new(&surface, &uniform_values) {
            Ok(b) => b,
            Err(errors) => {
                // Every value was checked above; what is left is reported as it stands.
                for e in errors {
                    let d = e
                        .to_diagnostic()
                        .unwrap_or_else(|| Diagnostic::new(e.code(), at, e.to_string()));
                    self.diags.push(d.with_secondary(at, "in this material"));
                }
                return None;
            }
        };
        let mut table = TextureTable::default();
        for (k, (p, path)) in images.iter().enumerate() {
            let texture = match self.images.get(path) {
                Some(Ok(t)) => t.clone(),
                _ => return None,
            };
            if binding
                .bind_texture(&surface, &surface.params[*p].name, TextureId(k as u32))
                .is_err()
            {
                return None;
            }
            table.textures.push(texture);
        }
        let key = ShadingKey {
            shader,
            surface: surface.name.clone(),
            uniforms: surface
                .params
                .iter()
                .enumerate()
                .map(|(p, param)| match param.kind {
                    ParamKind::Varying => KeyEntry::Varying,
                    ParamKind::Uniform => match images.iter().find(|(q, _)| *q == p) {
                        // One file however the scene spells its path.
                        Some((_, path)) => KeyEntry::Texture(
                            std::fs::canonicalize(path).unwrap_or_else(|_| path.clone()),
                        ),
                        None => KeyEntry::Value(
                            binding
                                .value(p)
                                .map(|v| v.components().iter().map(|c| c.to_bits()).collect())
                                .unwrap_or_default(),
                        ),
                    },
                })
                .collect(),
        };
        Some(BoundMaterial {
            id,
            name: material.name.clone(),
            shader,
            surface,
            binding,
            textures: table,
            varying_constants,
            normal,
            uv,
            key,
        })
    }

    /// The index of `source`'s compiled shader, compiling it on first use; `None` when it has
    /// errors (reported once, at its first use).
    fn shader(&mut self, source: &ShaderSource, at: Span, material: &str) -> Option<usize> {
        let key = match source {
            ShaderSource::Path(p) => match std::fs::canonicalize(p) {
                Ok(c) => ShaderKey::Path(c),
                Err(e) => {
                    self.diags.push(
                        Diagnostic::new(
                            Code::SceneUnreadable,
                            at,
                            format!(
                                "material `{material}`: cannot read the shader `{}`: {}",
                                p.display(),
                                io_reason(&e)
                            ),
                        )
                        .with_label("this material's shader")
                        .with_note("a shader path is relative to the scene file's folder"),
                    );
                    return None;
                }
            },
            ShaderSource::Text { name, text } => ShaderKey::Text {
                name: name.clone(),
                text: text.clone(),
            },
        };
        if let Some(i) = self.shaders.iter().position(|s| s.source == key) {
            return self.shaders[i].surfaces.is_some().then_some(i);
        }
        let first = self.sources.len();
        let sources = std::mem::take(self.sources);
        let compiler = Compiler::new(FsLoader);
        let c = match source {
            ShaderSource::Path(p) => compiler.compile_path_into(p, sources),
            ShaderSource::Text { name, text } => {
                let base = std::env::current_dir().unwrap_or_default();
                compiler.compile_source_into(name, text, &base, sources)
            }
        };
        *self.sources = c.sources;
        self.diags.extend(c.diagnostics);
        let root = Span::new(ppsl_compiler::span::FileId(first as u32), 0, 0);
        let surfaces = c
            .module
            .map(|m| m.surfaces.into_iter().map(Arc::new).collect());
        self.shaders.push(Shader {
            source: key,
            surfaces,
            root,
        });
        let i = self.shaders.len() - 1;
        self.shaders[i].surfaces.is_some().then_some(i)
    }

    /// The surface `material.surface` names, or the shader's only one (E0208 otherwise).
    fn surface(&mut self, shader: usize, material: &Material, at: Span) -> Option<Arc<Surface>> {
        let s = &self.shaders[shader];
        let surfaces = s.surfaces.as_deref().unwrap_or(&[]);
        let names: Vec<String> = surfaces.iter().map(|s| format!("`{}`", s.name)).collect();
        let file = self.sources.get(s.root.file).name.clone();
        let found = match &material.surface {
            Some(name) => surfaces.iter().find(|s| &s.name == name).cloned(),
            None if surfaces.len() == 1 => Some(surfaces[0].clone()),
            None => None,
        };
        if found.is_some() {
            return found;
        }
        let message = match (&material.surface, surfaces.len()) {
            (Some(name), _) => format!(
                "material `{}`: `{file}` has no surface `{name}`",
                material.name
            ),
            (None, 0) => format!("material `{}`: `{file}` has no surface", material.name),
            (None, n) => format!(
                "material `{}`: `{file}` has {n} surfaces; say which with `surface = \"NAME\"`",
                material.name
            ),
        };
        let mut d = Diagnostic::new(Code::UnknownSurface, at, message).with_label("this material");
        if !names.is_empty() {
            d = d.with_note(format!("its surfaces: {}", names.join(", ")));
        }
        self.diags.push(d);
        None
    }

    /// E1020 for a parameter with no value.
    fn missing(&mut self, material: &Material, surface: &Surface, i: ParamId, at: Span) {
        let param = &surface.params[i];
        let example = match param.ty {
            Type::Bool => "true".to_string(),
            Type::Int => "1".to_string(),
            Type::Float => "0.5".to_string(),
            Type::Vec2 => "[0.0, 0.0]".to_string(),
            Type::Vec3 => "[0.0, 0.0, 1.0]".to_string(),
            Type::Texture => "{ image = \"file.png\" }".to_string(),
        };
        let kind = match param.kind {
            ParamKind::Uniform => "uniform",
            ParamKind::Varying => "varying",
        };
        self.diags.push(
            Diagnostic::new(
                Code::MaterialValueMissing,
                at,
                format!(
                    "material `{}` gives no value for the {kind} `{}` ({}), and it has no default",
                    material.name,
                    param.name,
                    with_article(param.ty)
                ),
            )
            .with_label("in this material")
            .with_secondary(param.span, "declared here")
            .with_note(format!("add `{} = {example}` to the material", param.name)),
        );
    }

    /// A texture parameter's image path, its PNG loaded (errors reported).
    fn image_value(
        &mut self,
        what: &str,
        surface: &Surface,
        i: ParamId,
        g: &Given,
    ) -> Option<PathBuf> {
        let param = &surface.params[i];
        let path = match g.value {
            GivenValue::Scene(ParamValue::Image(p)) => p.clone(),
            GivenValue::Text(t) => PathBuf::from(t),
            GivenValue::Scene(other) => {
                self.diags.push(
                    Diagnostic::new(
                        Code::MaterialWrongType,
                        g.span,
                        format!("{what} is a texture, but the value is {}", describe(other)),
                    )
                    .with_label("expected `{ image = \"file.png\" }`")
                    .with_secondary(param.span, "declared here"),
                );
                return None;
            }
        };
        let loaded = self.images.entry(path.clone()).or_insert_with(|| {
            // The image crate's own message for a missing file names the OS error; say it
            // as the other scene errors do.
            match std::fs::metadata(&path) {
                Err(e) => Err(format!(
                    "cannot read the image `{}`: {}",
                    path.display(),
                    io_reason(&e)
                )),
                Ok(_) => crate::textures::load_png(&path),
            }
        });
        if let Err(message) = loaded {
            let message = format!("{what}: {message}");
            self.diags.push(
                Diagnostic::new(Code::BadMaterialImage, g.span, message)
                    .with_label("this image")
                    .with_note("a texture is a PNG whose width and height are powers of two; its path is relative to the scene file's folder"),
            );
            return None;
        }
        Some(path)
    }

    /// A given value for a non-texture parameter, as the parameter's type, in eye space,
    /// checked against the range (errors and W0001 reported).
    fn value(
        &mut self,
        what: &str,
        surface: &Surface,
        i: ParamId,
        g: &Given,
    ) -> Option<ConstValue> {
        let param = &surface.params[i];
        let wrong = |found: &str| {
            Diagnostic::new(
                Code::MaterialWrongType,
                g.span,
                format!(
                    "{what} is {}, but the value is {found}",
                    with_article(param.ty)
                ),
            )
            .with_label(format!("expected {}", with_article(param.ty)))
            .with_secondary(param.span, "declared here")
        };
        let value = match g.value {
            GivenValue::Text(text) => match parse_value(surface, i, text) {
                Ok(v) => v,
                Err(e) => {
                    self.diags.push(
                        Diagnostic::new(Code::BadOverride, g.span, format!("{what}: {e}"))
                            .with_label("set here")
                            .with_secondary(param.span, "declared here"),
                    );
                    return None;
                }
            },
            GivenValue::Scene(v) => match self.convert(v, param.ty, param.range) {
                Some(c) => c,
                None => {
                    self.diags.push(wrong(&describe(v)));
                    return None;
                }
            },
        };
        match check_value(surface, i, value) {
            Ok((v, warning)) => {
                if let Some(length) = warning {
                    self.diags.push(
                        Diagnostic::new(
                            Code::UnitDefaultNotUnit,
                            g.span,
                            format!(
                                "{what} has length {}, more than 1 % from 1; it was normalized",
                                (length * 1e4).round() / 1e4
                            ),
                        )
                        .with_label("this value")
                        .with_secondary(param.span, "declared `unit` here"),
                    );
                }
                Some(v)
            }
            Err(kind) => {
                let d = match kind {
                    BindingErrorKind::WrongType { found, .. } => wrong(&with_article(found)),
                    BindingErrorKind::OutOfRange { value, range } => Diagnostic::new(
                        Code::MaterialOutOfRange,
                        g.span,
                        format!(
                            "{what} ({}) is {}, outside its range `{}`",
                            with_article(param.ty),
                            const_text(&value),
                            range_text(&range)
                        ),
                    )
                    .with_label("out of range")
                    .with_secondary(param.span, "declared here"),
                    BindingErrorKind::ZeroUnit => Diagnostic::new(
                        Code::MaterialOutOfRange,
                        g.span,
                        format!(
                            "{what} is declared `unit`, but the value is the zero vector, which has no direction"
                        ),
                    )
                    .with_label("zero")
                    .with_secondary(param.span, "declared here"),
                    other => Diagnostic::new(
                        Code::MaterialWrongType,
                        g.span,
                        format!("{what}: {other:?}"),
                    ),
                };
                self.diags.push(d);
                None
            }
        }
    }

    /// A scene value as a value of type `ty` (`None` when it is not one); directions and
    /// points taken to eye space.
    fn convert(&self, v: &ParamValue, ty: Type, range: Option<ParamRange>) -> Option<ConstValue> {
        let v3 = |a: [f64; 3]| Vec3::new(a[0] as f32, a[1] as f32, a[2] as f32);
        let back = |v: Vec3| ConstValue::Vec3([f64::from(v.x), f64::from(v.y), f64::from(v.z)]);
        Some(match (v, ty) {
            (ParamValue::Bool(b), Type::Bool) => ConstValue::Bool(*b),
            (ParamValue::Number(x), Type::Int) => {
                if x.fract() != 0.0 || x.abs() > 2f64.powi(53) {
                    return None;
                }
                ConstValue::Int(*x as i64)
            }
            (ParamValue::Number(x), Type::Float) => ConstValue::Float(*x),
            (ParamValue::Vec2(a), Type::Vec2) => ConstValue::Vec2(*a),
            (ParamValue::Vec3(a), Type::Vec3) => ConstValue::Vec3(*a),
            (ParamValue::Direction(a), Type::Vec3) => {
                let d = self.world_to_eye.transform_vector3(v3(*a));
                // A `unit` direction is normalized here, silently: the scene gives a direction,
                // not a vector of some length. A zero one is left for the range check to refuse.
                if range == Some(ParamRange::Unit) && d.length() > 0.0 {
                    back(d.normalize())
                } else {
                    back(d)
                }
            }
            (ParamValue::Point(a), Type::Vec3) => back(self.world_to_eye.transform_point3(v3(*a))),
            _ => return None,
        })
    }
}

/// Whether the geometry pass supplies `uv` for a shape.
fn supplies_uv(shape: &Shape) -> bool {
    match shape {
        Shape::Mesh(m) => m.uvs.is_some(),
        Shape::Sphere { .. } | Shape::Plane { .. } => true,
    }
}

/// "a float", "an int".
fn with_article(ty: Type) -> String {
    match ty {
        Type::Int => "an int".to_string(),
        other => format!("a {other}"),
    }
}

/// A scene value's kind in the language's words.
fn describe(v: &ParamValue) -> String {
    match v {
        ParamValue::Bool(b) => format!("the bool {b}"),
        ParamValue::Number(x) if x.fract() == 0.0 => format!("the number {x}"),
        ParamValue::Number(x) => format!("the float {x}"),
        ParamValue::Vec2(_) => "a vec2".to_string(),
        ParamValue::Vec3(_) => "a vec3".to_string(),
        ParamValue::Direction(_) => "a direction (a vec3)".to_string(),
        ParamValue::Point(_) => "a point (a vec3)".to_string(),
        ParamValue::Image(_) => "an image".to_string(),
    }
}

/// An I/O error in the user's words.
pub(crate) fn io_reason(e: &std::io::Error) -> String {
    match e.kind() {
        std::io::ErrorKind::NotFound => "no such file".to_string(),
        _ => e.to_string(),
    }
}

#[cfg(test)]
#[path = "tests/material.rs"]
mod tests;
