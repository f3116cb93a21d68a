//! Scene files: TOML read into a [`Scene`]. The document is parsed by the `toml` crate into
//! its spanned tables (`toml::de::DeTable`), and walked here key by key, so that every error
//! has the span of the key or value it is about, is worded in the format's terms, and all of a
//! file's errors are reported at once. The scene file is added to the caller's [`SourceMap`]:
//! its diagnostics render like a shader's (and with them, once materials are bound).
//!
//! Relative paths (meshes, shaders, images) resolve against the scene file's folder. Meshes
//! are loaded once per path ([`Arc<Mesh>`]). The format, its defaults and its extensions are
//! documented in `docs/scenes.md`.

pub use ppsl_compiler::driver::normalize;
use std::collections::HashMap;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::Vec3;
use ppsl_compiler::diag::{Code, Diagnostic, Diagnostics};
use ppsl_compiler::span::{FileId, SourceMap, Span};
use toml::Spanned;
use toml::de::{DeTable, DeValue};

use super::material::io_reason;
use super::model::{
    Camera, Material, MaterialId, MaterialParam, Mesh, Object, ParamValue, Scene, Screen,
    ShaderSource, Shape,
};
use super::obj::parse_obj;
use super::transform::Placement;

/// The largest screen side, in pixels (16 K: well past any real screen, small enough that a
/// frame's buffers fit in memory).
pub const MAX_SCREEN_SIDE: u32 = 16384;

type Value<'i> = Spanned<DeValue<'i>>;

/// Reads the scene file at `path` (its name in diagnostics as given). Returns the scene and
/// its warnings, or every error found.
pub fn load_scene(
    path: &Path,
    sources: &mut SourceMap,
) -> Result<(Scene, Diagnostics), Diagnostics> {
    let name = path.display().to_string();
    let text = match std::fs::read(path) {
        Ok(bytes) => match String::from_utf8(bytes) {
            Ok(text) => text,
            Err(e) => {
                let valid = e.utf8_error().valid_up_to();
                let text = String::from_utf8_lossy(e.as_bytes()).into_owned();
                // The first bad byte is one replacement character in the text shown.
                let width = text[valid..].chars().next().map_or(0, char::len_utf8);
                let id = sources.add_text(name.clone(), text);
                return Err(Diagnostic::new(
                    Code::SceneSyntax,
                    Span::new(id, valid, valid + width),
                    format!("the scene file `{name}` is not UTF-8 text"),
                )
                .with_label("not UTF-8")
                .into());
            }
        },
        Err(e) => {
            let id = sources.add_text(name.clone(), "");
            return Err(Diagnostic::new(
                Code::SceneUnreadable,
                Span::new(id, 0, 0),
                format!("cannot read the scene file `{name}`: {}", io_reason(&e)),
            )
            .into());
        }
    };
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    parse_scene(&name, &text, &base, sources)
}

/// Reads scene text named `name` whose relative paths resolve against `base_dir`.
pub fn parse_scene(
    name: &str,
    text: &str,
    base_dir: &Path,
    sources: &mut SourceMap,
) -> Result<(Scene, Diagnostics), Diagnostics> {
    let file = sources.add_text(name, text);
    let root = match DeTable::parse(text) {
        Ok(root) => root,
        Err(e) => {
            let range = e.span().unwrap_or(0..0);
            let message = e.message().trim().trim_end_matches('.').to_string();
            return Err(Diagnostic::new(
                Code::SceneSyntax,
                Span::new(file, range.start, range.end),
                format!("this is not valid TOML: {message}"),
            )
            .into());
        }
    };
    let mut reader = Reader {
        file,
        name: name.to_string(),
        base: base_dir.to_path_buf(),
        sources,
        diags: Diagnostics::new(),
        meshes: HashMap::new(),
    };
    let scene = reader.scene(root.get_ref());
    let diags = reader.diags;
    match scene {
        Some(scene) if !diags.has_errors() => Ok((scene, diags)),
        _ => Err(diags),
    }
}

struct Reader<'s> {
    file: FileId,
    /// The scene file's name as given, for naming the paths it holds in diagnostics.
    name: String,
    base: PathBuf,
    sources: &'s mut SourceMap,
    diags: Diagnostics,
    /// Meshes by canonical path, with the warning of each given once.
    meshes: HashMap<PathBuf, Arc<Mesh>>,
}

/// An object's shape key as read, for "several shapes" errors.
struct ShapeKey {
    key: &'static str,
    span: Span,
}

impl Reader<'_> {
    fn span(&self, r: Range<usize>) -> Span {
        Span::new(self.file, r.start, r.end)
    }

    fn error(&mut self, code: Code, range: Range<usize>, message: impl Into<String>) -> Diagnostic {
        Diagnostic::new(code, self.span(range), message)
    }

    fn push(&mut self, d: Diagnostic) {
        self.diags.push(d);
    }

    fn scene(&mut self, root: &DeTable) -> Option<Scene> {
        self.known_keys(
            root,
            "the scene file",
            &["screen", "camera", "background", "object", "material"],
        );
        let screen = match root.get("screen") {
            Some(v) => self.screen(v),
            None => Some(Screen::default()),
        };
        let camera = match root.get("camera") {
            Some(v) => self.camera(v),
            None => Some(Camera::default()),
        };
        let background = match root.get("background") {
            Some(v) => self.color(v, "background"),
            None => Some([0.0; 3]),
        };
        let (materials, names) = match root.get("material") {
            Some(v) => self.materials(v),
            None => (Vec::new(), Vec::new()),
        };
        let mut objects = Vec::new();
        if let Some(v) = root.get("object") {
            match v.get_ref() {
                DeValue::Array(items) => {
                    for item in items.iter() {
                        if let Some(o) = self.object(item, &names) {
                            objects.push(o);
                        }
                    }
                }
                other => {
                    let d = self
                        .error(
                            Code::SceneWrongType,
                            v.span(),
                            format!(
                                "`object` must be an array of tables, but it is {}",
                                describe(other)
                            ),
                        )
                        .with_note("write each object as its own `[[object]]` section");
                    self.push(d);
                }
            }
        }
        Some(Scene {
            screen: screen?,
            camera: camera?,
            background: background?,
            objects,
            materials,
        })
    }

    /// E1002 for every key of `table` not in `allowed`.
    fn known_keys(&mut self, table: &DeTable, what: &str, allowed: &[&str]) {
        for (key, _) in table.iter() {
            if !allowed.contains(&key.get_ref().as_ref()) {
                let list: Vec<String> = allowed.iter().map(|k| format!("`{k}`")).collect();
                let d = self
                    .error(
                        Code::SceneUnknownKey,
                        key.span(),
                        format!("{what} has no key `{}`", key.get_ref()),
                    )
                    .with_label("unknown key")
                    .with_note(format!("its keys: {}", list.join(", ")));
                self.push(d);
            }
        }
    }

    fn table<'t, 'i>(&mut self, v: &'t Value<'i>, what: &str) -> Option<&'t DeTable<'i>> {
        match v.get_ref() {
            DeValue::Table(t) => Some(t),
            other => {
                let d = self.error(
                    Code::SceneWrongType,
                    v.span(),
                    format!("`{what}` must be a table, but it is {}", describe(other)),
                );
                self.push(d);
                None
            }
        }
    }

    fn wrong(&mut self, v: &Value, what: &str, expected: &str) {
        let d = self
            .error(
                Code::SceneWrongType,
                v.span(),
                format!(
                    "`{what}` must be {expected}, but it is {}",
                    describe(v.get_ref())
                ),
            )
            .with_label(format!("expected {expected}"));
        self.push(d);
    }

    /// A number (integer or float), finite.
    fn number(&mut self, v: &Value, what: &str) -> Option<f64> {
        match v.get_ref() {
            DeValue::Integer(i) => match i64::from_str_radix(i.as_str(), i.radix()) {
                Ok(x) => Some(x as f64),
                Err(_) => {
                    let d = self.error(
                        Code::SceneNotFinite,
                        v.span(),
                        format!("`{what}`: the integer is too large"),
                    );
                    self.push(d);
                    None
                }
            },
            DeValue::Float(f) => match f.as_str().parse::<f64>() {
                Ok(x) if x.is_finite() => Some(x),
                _ => {
                    let d = self
                        .error(
                            Code::SceneNotFinite,
                            v.span(),
                            format!(
                                "`{what}` must be a finite number, but it is `{}`",
                                f.as_str()
                            ),
                        )
                        .with_label("not finite");
                    self.push(d);
                    None
                }
            },
            _ => {
                self.wrong(v, what, "a number");
                None
            }
        }
    }

    /// An integer.
    fn integer(&mut self, v: &Value, what: &str) -> Option<i64> {
        match v.get_ref() {
            DeValue::Integer(i) => match i64::from_str_radix(i.as_str(), i.radix()) {
                Ok(x) => Some(x),
                Err(_) => {
                    let d = self.error(
                        Code::SceneNotFinite,
                        v.span(),
                        format!("`{what}`: the integer is too large"),
                    );
                    self.push(d);
                    None
                }
            },
            _ => {
                self.wrong(v, what, "an integer");
                None
            }
        }
    }

    fn string(&mut self, v: &Value, what: &str) -> Option<String> {
        match v.get_ref() {
            DeValue::String(s) => Some(s.to_string()),
            _ => {
                self.wrong(v, what, "a string");
                None
            }
        }
    }

    /// An array of `n` numbers (each checked finite).
    fn numbers(&mut self, v: &Value, what: &str, n: usize) -> Option<Vec<f64>> {
        let expected = match n {
            2 => "an array of two numbers, like [0.0, 1.0]",
            _ => "an array of three numbers, like [0.0, 1.0, 0.0]",
        };
        let DeValue::Array(items) = v.get_ref() else {
            self.wrong(v, what, expected);
            return None;
        };
        if items.len() != n {
            let d = self
                .error(
                    Code::SceneWrongType,
                    v.span(),
                    format!(
                        "`{what}` must be {expected}, but it has {} elements",
                        items.len()
                    ),
                )
                .with_label(format!("expected {n} numbers"));
            self.push(d);
            return None;
        }
        let mut out = Vec::with_capacity(n);
        let mut ok = true;
        for item in items.iter() {
            match self.number(item, what) {
                Some(x) => out.push(x),
                None => ok = false,
            }
        }
        ok.then_some(out)
    }

    fn vec3(&mut self, v: &Value, what: &str) -> Option<Vec3> {
        let a = self.numbers(v, what, 3)?;
        Some(Vec3::new(a[0] as f32, a[1] as f32, a[2] as f32))
    }

    fn color(&mut self, v: &Value, what: &str) -> Option<[f32; 3]> {
        let a = self.numbers(v, what, 3)?;
        if a.iter().any(|c| !(0.0..=1.0).contains(c)) {
            let d = self
                .error(
                    Code::SceneWrongType,
                    v.span(),
                    format!("`{what}` is a linear RGB color: each component lies in [0, 1]"),
                )
                .with_label("outside [0, 1]");
            self.push(d);
            return None;
        }
        Some([a[0] as f32, a[1] as f32, a[2] as f32])
    }

    fn screen(&mut self, v: &Value) -> Option<Screen> {
        let t = self.table(v, "screen")?;
        self.known_keys(t, "`[screen]`", &["width", "height"]);
        let mut screen = Screen::default();
        let mut ok = true;
        for (key, slot) in [("width", &mut screen.width), ("height", &mut screen.height)] {
            let Some(v) = t.get(key) else { continue };
            let what = format!("screen.{key}");
            match self.integer(v, &what) {
                Some(x) if x >= 1 && x <= i64::from(MAX_SCREEN_SIDE) => *slot = x as u32,
                Some(x) => {
                    let d = self
                        .error(
                            Code::BadScreen,
                            v.span(),
                            format!(
                                "`{what}` is {x}: a screen side is between 1 and {MAX_SCREEN_SIDE} pixels"
                            ),
                        )
                        .with_label(if x < 1 { "no pixels" } else { "too large" });
                    self.push(d);
                    ok = false;
                }
                None => ok = false,
            }
        }
        ok.then_some(screen)
    }

    fn camera(&mut self, v: &Value) -> Option<Camera> {
        let t = self.table(v, "camera")?;
        self.known_keys(
            t,
            "`[camera]`",
            &["position", "look_at", "up", "fov_y_deg", "near", "far"],
        );
        let mut camera = Camera::default();
        let errors = self.diags.error_count();
        let position = t
            .get("position")
            .map(|v| (self.vec3(v, "camera.position"), v.span()));
        let look_at = t
            .get("look_at")
            .map(|v| (self.vec3(v, "camera.look_at"), v.span()));
        let up = t.get("up").map(|v| (self.vec3(v, "camera.up"), v.span()));
        let fov = t
            .get("fov_y_deg")
            .map(|v| (self.number(v, "camera.fov_y_deg"), v.span()));
        let near = t
            .get("near")
            .map(|v| (self.number(v, "camera.near"), v.span()));
        let far = t
            .get("far")
            .map(|v| (self.number(v, "camera.far"), v.span()));
        if self.diags.error_count() > errors {
            return None;
        }
        camera.position = position.as_ref().and_then(|p| p.0);
        camera.look_at = look_at.as_ref().and_then(|p| p.0);
        if let Some((Some(u), _)) = up {
            camera.up = u;
        }
        if let Some((Some(f), _)) = fov {
            camera.fov_y_deg = f as f32;
        }
        if let Some((Some(n), _)) = near {
            camera.near = n as f32;
        }
        if let Some((Some(f), _)) = far {
            camera.far = f as f32;
        }
        let at = |s: &Option<(Option<f64>, Range<usize>)>| s.as_ref().map(|x| x.1.clone());
        let whole = v.span();
        if !(camera.fov_y_deg > 0.0 && camera.fov_y_deg < 180.0) {
            let d = self
                .error(
                    Code::BadCamera,
                    at(&fov).unwrap_or(whole.clone()),
                    format!(
                        "`camera.fov_y_deg` is {}: a field of view lies strictly between 0 and 180 degrees",
                        camera.fov_y_deg
                    ),
                )
                .with_label("no view");
            self.push(d);
        }
        if camera.near <= 0.0 {
            let d = self
                .error(
                    Code::BadCamera,
                    at(&near).unwrap_or(whole.clone()),
                    format!("`camera.near` is {}: the near plane must lie in front of the eye (near > 0)", camera.near),
                )
                .with_label("not in front of the eye");
            self.push(d);
        } else if camera.near >= camera.far {
            let span = at(&far).or(at(&near)).unwrap_or(whole.clone());
            let d = self
                .error(
                    Code::BadCamera,
                    span,
                    format!(
                        "the near plane ({}) must be nearer than the far plane ({})",
                        camera.near, camera.far
                    ),
                )
                .with_label("near ≥ far");
            self.push(d);
        }
        if camera.up.length_squared() == 0.0 {
            let range = up.as_ref().map(|u| u.1.clone()).unwrap_or(whole.clone());
            let d = self
                .error(
                    Code::BadCamera,
                    range,
                    "`camera.up` is the zero vector: it gives no direction",
                )
                .with_label("zero");
            self.push(d);
        } else if let (Some(p), Some(l)) = (camera.position, camera.look_at) {
            let p_span = position
                .as_ref()
                .map(|x| x.1.clone())
                .unwrap_or(whole.clone());
            let l_span = look_at
                .as_ref()
                .map(|x| x.1.clone())
                .unwrap_or(whole.clone());
            let view = l - p;
            if view.length_squared() == 0.0 {
                let d = self
                    .error(
                        Code::BadCamera,
                        l_span,
                        "the camera looks at its own position: `look_at` equals `position`",
                    )
                    .with_label("the same point")
                    .with_secondary(self.span(p_span), "the camera's position");
                self.push(d);
            } else if view.normalize().cross(camera.up.normalize()).length() < 1e-6 {
                let range = up.as_ref().map(|u| u.1.clone()).unwrap_or(l_span);
                let d = self
                    .error(
                        Code::BadCamera,
                        range,
                        "`camera.up` is parallel to the view direction (from `position` to `look_at`): it says nothing about which way is up",
                    )
                    .with_label("along the view")
                    .with_note("the default `up` is [0, 1, 0]; give one that is not along the view");
                self.push(d);
            }
        }
        (self.diags.error_count() == errors).then_some(camera)
    }

    /// The `[material.NAME]` tables, in the file's (lexicographic) order, with their names.
    fn materials(&mut self, v: &Value) -> (Vec<Material>, Vec<String>) {
        let Some(t) = self.table(v, "material") else {
            return (Vec::new(), Vec::new());
        };
        let mut materials = Vec::new();
        let mut names = Vec::new();
        for (key, value) in t.iter() {
            let name = key.get_ref().to_string();
            names.push(name.clone());
            let what = format!("material.{name}");
            let Some(body) = self.table(value, &what) else {
                continue;
            };
            if let Some(m) = self.material(&name, self.span(key.span()), body) {
                materials.push(m);
            }
        }
        (materials, names)
    }

    fn material(&mut self, name: &str, at: Span, body: &DeTable) -> Option<Material> {
        let errors = self.diags.error_count();
        let shader = match body.get("shader") {
            Some(v) => self.string(v, &format!("material.{name}.shader")),
            None => {
                let d = Diagnostic::new(
                    Code::SceneWrongType,
                    at,
                    format!("material `{name}` has no `shader`"),
                )
                .with_label("no shader")
                .with_note("add `shader = \"path/to/file.ppsl\"` (relative to the scene file)");
                self.push(d);
                None
            }
        };
        let surface = body
            .get("surface")
            .and_then(|v| self.string(v, &format!("material.{name}.surface")));
        let mut params = Vec::new();
        for (key, value) in body.iter() {
            let pname = key.get_ref().as_ref();
            if pname == "shader" || pname == "surface" {
                continue;
            }
            let what = format!("material.{name}.{pname}");
            if let Some(v) = self.param_value(value, &what) {
                params.push(MaterialParam {
                    name: pname.to_string(),
                    value: v,
                    span: Some(self.span(value.span())),
                });
            }
        }
        if self.diags.error_count() > errors {
            return None;
        }
        Some(Material {
            name: name.to_string(),
            shader: ShaderSource::Path(self.resolve(&shader?)),
            surface,
            params,
            span: Some(at),
        })
    }

    fn param_value(&mut self, v: &Value, what: &str) -> Option<ParamValue> {
        match v.get_ref() {
            DeValue::Boolean(b) => Some(ParamValue::Bool(*b)),
            DeValue::Integer(_) | DeValue::Float(_) => self.number(v, what).map(ParamValue::Number),
            DeValue::Array(items) if items.len() == 2 => {
                let a = self.numbers(v, what, 2)?;
                Some(ParamValue::Vec2([a[0], a[1]]))
            }
            DeValue::Array(items) if items.len() == 3 => {
                let a = self.numbers(v, what, 3)?;
                Some(ParamValue::Vec3([a[0], a[1], a[2]]))
            }
            DeValue::Table(t) => {
                self.known_keys(
                    t,
                    &format!("the value of `{what}`"),
                    &["direction", "point", "image"],
                );
                let kinds: Vec<_> = t
                    .iter()
                    .filter(|(k, _)| {
                        ["direction", "point", "image"].contains(&k.get_ref().as_ref())
                    })
                    .collect();
                if kinds.len() != 1 {
                    let d = self
                        .error(
                            Code::SceneWrongType,
                            v.span(),
                            format!(
                                "the value of `{what}` is a table of one key: `{{ direction = [x, y, z] }}`, `{{ point = [x, y, z] }}` or `{{ image = \"file.png\" }}`"
                            ),
                        )
                        .with_label(if kinds.is_empty() { "no value" } else { "more than one" });
                    self.push(d);
                    return None;
                }
                let (key, inner) = kinds[0];
                let a = |r: &mut Self| r.numbers(inner, what, 3).map(|a| [a[0], a[1], a[2]]);
                match key.get_ref().as_ref() {
                    "direction" => a(self).map(ParamValue::Direction),
                    "point" => a(self).map(ParamValue::Point),
                    _ => self
                        .string(inner, &format!("{what}.image"))
                        .map(|p| ParamValue::Image(self.resolve(&p))),
                }
            }
            _ => {
                self.wrong(
                    v,
                    what,
                    "a number, a bool, an array of two or three numbers, or a `{ direction }`, `{ point }` or `{ image }` table",
                );
                None
            }
        }
    }

    fn object(&mut self, item: &Value, materials: &[String]) -> Option<Object> {
        let t = self.table(item, "object")?;
        let at = self.span(item.span());
        self.known_keys(
            t,
            "an `[[object]]`",
            &[
                "mesh",
                "sphere",
                "plane",
                "translate",
                "rotate_deg",
                "scale",
                "fit",
                "material",
            ],
        );
        let errors = self.diags.error_count();
        let mut shapes: Vec<ShapeKey> = Vec::new();
        let mut shape = None;
        for key in ["mesh", "sphere", "plane"] {
            let Some((k, v)) = t.get_key_value(key) else {
                continue;
            };
            shapes.push(ShapeKey {
                key,
                span: self.span(k.span()),
            });
            if shapes.len() > 1 {
                continue;
            }
            shape = match key {
                "mesh" => self.mesh(v),
                "sphere" => self.sphere(v),
                _ => self.plane(v),
            };
        }
        match shapes.as_slice() {
            [] => {
                let d = Diagnostic::new(Code::ObjectShape, at, "this object has no shape")
                    .with_label("no `mesh`, `sphere` or `plane`")
                    .with_note("give it one of `mesh = \"file.obj\"`, `sphere = { center, radius }`, `plane = { point, normal, size }`");
                self.push(d);
            }
            [_] => {}
            [first, rest @ ..] => {
                for other in rest {
                    let d = Diagnostic::new(
                        Code::ObjectShape,
                        other.span,
                        format!(
                            "this object has both a `{}` and a `{}`: an object has one shape",
                            first.key, other.key
                        ),
                    )
                    .with_label("a second shape")
                    .with_secondary(first.span, "the first")
                    .with_note("make each shape its own `[[object]]`");
                    self.push(d);
                }
            }
        }
        let mut placement = Placement::default();
        if let Some(v) = t.get("translate") {
            placement.translate = self.vec3(v, "translate").unwrap_or(Vec3::ZERO);
        }
        if let Some(v) = t.get("rotate_deg") {
            placement.rotate_deg = self.vec3(v, "rotate_deg").unwrap_or(Vec3::ZERO);
        }
        if let Some(v) = t.get("scale") {
            let scale = match v.get_ref() {
                DeValue::Array(_) => self.vec3(v, "scale"),
                _ => self.number(v, "scale").map(|s| Vec3::splat(s as f32)),
            };
            if let Some(s) = scale {
                if s.x == 0.0 || s.y == 0.0 || s.z == 0.0 {
                    let d = self
                        .error(
                            Code::BadShapeValue,
                            v.span(),
                            "`scale` has a zero factor: it would flatten the object",
                        )
                        .with_label("zero");
                    self.push(d);
                }
                placement.scale = s;
            }
        }
        if let Some(v) = t.get("fit")
            && let Some(f) = self.number(v, "fit")
        {
            if f > 0.0 {
                placement.fit = Some(f as f32);
            } else {
                let d = self
                        .error(
                            Code::BadShapeValue,
                            v.span(),
                            format!("`fit` is {f}: it is the bounding radius to scale the shape to, and must be positive"),
                        )
                        .with_label("not positive");
                self.push(d);
            }
        }
        let material = match t.get("material") {
            Some(v) => match self.string(v, "material") {
                Some(name) => match materials.iter().position(|m| *m == name) {
                    Some(i) => Some(MaterialId(i as u32)),
                    None => {
                        let list: Vec<String> =
                            materials.iter().map(|m| format!("`{m}`")).collect();
                        let mut d = self
                            .error(
                                Code::UnknownMaterial,
                                v.span(),
                                format!("the scene has no material `{name}`"),
                            )
                            .with_label("not defined");
                        d = if list.is_empty() {
                            d.with_note(format!("define it in a `[material.{name}]` section"))
                        } else {
                            d.with_note(format!("its materials: {}", list.join(", ")))
                        };
                        self.push(d);
                        None
                    }
                },
                None => None,
            },
            None => {
                let d = Diagnostic::new(Code::SceneWrongType, at, "this object has no `material`")
                    .with_label("no material")
                    .with_note("add `material = \"NAME\"` naming a `[material.NAME]` section");
                self.push(d);
                None
            }
        };
        if self.diags.error_count() > errors {
            return None;
        }
        let shape = shape?;
        Some(Object {
            model: placement.model(&shape),
            shape,
            material: material?,
            span: Some(at),
        })
    }

    fn sphere(&mut self, v: &Value) -> Option<Shape> {
        let t = self.table(v, "sphere")?;
        self.known_keys(t, "`sphere`", &["center", "radius"]);
        let center = match t.get("center") {
            Some(c) => self.vec3(c, "sphere.center")?,
            None => Vec3::ZERO,
        };
        let radius = match t.get("radius") {
            Some(r) => {
                let x = self.number(r, "sphere.radius")?;
                if x <= 0.0 {
                    let d = self
                        .error(
                            Code::BadShapeValue,
                            r.span(),
                            format!("`sphere.radius` is {x}: a radius must be positive"),
                        )
                        .with_label("not positive");
                    self.push(d);
                    return None;
                }
                x as f32
            }
            None => 1.0,
        };
        Some(Shape::Sphere { center, radius })
    }

    fn plane(&mut self, v: &Value) -> Option<Shape> {
        let t = self.table(v, "plane")?;
        self.known_keys(t, "`plane`", &["point", "normal", "size"]);
        let point = match t.get("point") {
            Some(c) => self.vec3(c, "plane.point")?,
            None => Vec3::ZERO,
        };
        let normal = match t.get("normal") {
            Some(n) => {
                let x = self.vec3(n, "plane.normal")?;
                match x.try_normalize() {
                    Some(u) => u,
                    None => {
                        let d = self
                            .error(
                                Code::BadShapeValue,
                                n.span(),
                                "`plane.normal` is the zero vector: it gives the plane no facing",
                            )
                            .with_label("zero");
                        self.push(d);
                        return None;
                    }
                }
            }
            None => Vec3::Y,
        };
        let size = match t.get("size") {
            Some(s) => {
                let x = self.number(s, "plane.size")?;
                if x <= 0.0 {
                    let d = self
                        .error(
                            Code::BadShapeValue,
                            s.span(),
                            format!("`plane.size` is {x}: a square's side must be positive"),
                        )
                        .with_label("not positive");
                    self.push(d);
                    return None;
                }
                x as f32
            }
            None => 10.0,
        };
        Some(Shape::Plane {
            point,
            normal,
            size,
        })
    }

    /// A mesh by path, loaded once per canonical path; its errors put the OBJ file into the
    /// source map so that they show the offending line.
    fn mesh(&mut self, v: &Value) -> Option<Shape> {
        let written = self.string(v, "mesh")?;
        let path = self.resolve(&written);
        let display = self.display(&written);
        let at = self.span(v.span());
        let canonical = match std::fs::canonicalize(&path) {
            Ok(c) => c,
            Err(e) => {
                let d = Diagnostic::new(
                    Code::SceneUnreadable,
                    at,
                    format!("cannot read the mesh `{display}`: {}", io_reason(&e)),
                )
                .with_label("this mesh")
                .with_note("a mesh path is relative to the scene file's folder");
                self.push(d);
                return None;
            }
        };
        if let Some(m) = self.meshes.get(&canonical) {
            return Some(Shape::Mesh(m.clone()));
        }
        let bytes = match std::fs::read(&canonical) {
            Ok(b) => b,
            Err(e) => {
                let d = Diagnostic::new(
                    Code::SceneUnreadable,
                    at,
                    format!("cannot read the mesh `{display}`: {}", io_reason(&e)),
                )
                .with_label("this mesh");
                self.push(d);
                return None;
            }
        };
        match parse_obj(&bytes) {
            Ok(mesh) => {
                if mesh.degenerate_skipped > 0 {
                    let d = Diagnostic::new(
                        Code::DegenerateTriangles,
                        at,
                        format!(
                            "the mesh `{display}` has {} zero-area triangle{}, skipped",
                            mesh.degenerate_skipped,
                            if mesh.degenerate_skipped == 1 {
                                ""
                            } else {
                                "s"
                            }
                        ),
                    )
                    .with_label("this mesh");
                    self.push(d);
                }
                let mesh = Arc::new(mesh);
                self.meshes.insert(canonical, mesh.clone());
                Some(Shape::Mesh(mesh))
            }
            Err(e) => {
                let mut d = match e.line {
                    Some(line) => {
                        let text = String::from_utf8_lossy(&bytes).into_owned();
                        let file = self.sources.add_text(display.clone(), text);
                        let source = self.sources.get(file);
                        let starts = source.line_starts();
                        let start = starts.get(line - 1).copied().unwrap_or(0);
                        let end = starts
                            .get(line)
                            .map_or(source.text.len(), |&s| s.saturating_sub(1))
                            .max(start);
                        let end = source.text[start..end].trim_end_matches('\r').len() + start;
                        Diagnostic::new(e.code, Span::new(file, start, end), e.message.clone())
                            .with_secondary(at, "the mesh of this object")
                    }
                    None => {
                        // An empty mesh's message is worded to follow the mesh's name.
                        let sep = if e.code == Code::EmptyMesh { " " } else { ": " };
                        let message = format!("the mesh `{display}`{sep}{}", e.message);
                        Diagnostic::new(e.code, at, message).with_label("this mesh")
                    }
                };
                if e.code == Code::EmptyMesh {
                    d = d.with_note("an object's mesh needs at least one triangle of nonzero area");
                }
                self.push(d);
                None
            }
        }
    }

    /// A path from the scene file, resolved against its folder.
    fn resolve(&self, written: &str) -> PathBuf {
        let p = Path::new(written);
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            // Lexically (`a/b/../c` is `a/c`), so that diagnostics name files as a user
            // would write them.
            normalize(&self.base.join(p))
        }
    }

    /// How diagnostics name a file the scene file refers to: relative to the scene file's
    /// name, as the user would write it from where they named the scene.
    fn display(&self, written: &str) -> String {
        let p = Path::new(written);
        if p.is_absolute() {
            return written.to_string();
        }
        let dir = Path::new(&self.name).parent().unwrap_or(Path::new(""));
        normalize(&dir.join(p)).display().to_string()
    }
}

/// A TOML value's kind in the format's words.
fn describe(v: &DeValue) -> String {
    match v {
        DeValue::String(s) => format!("the string \"{s}\""),
        DeValue::Integer(i) => format!("the integer {}", i.as_str()),
        DeValue::Float(f) => format!("the number {}", f.as_str()),
        DeValue::Boolean(b) => format!("the boolean {b}"),
        DeValue::Datetime(_) => "a date".to_string(),
        DeValue::Array(a) => format!("an array of {} elements", a.len()),
        DeValue::Table(_) => "a table".to_string(),
    }
}

#[cfg(test)]
#[path = "tests/file.rs"]
mod tests;
