//! Unit tests of the scene file reader: defaults, every key read, transforms folded into the
//! model matrix, paths resolved against the scene's folder, meshes shared.

use std::path::Path;

use glam::Vec3;
use ppsl_compiler::span::SourceMap;

use super::*;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn parse(text: &str) -> Result<(Scene, Diagnostics), Diagnostics> {
    let base = repo().join("shaders/scenes");
    parse_scene("test.toml", text, &base, &mut SourceMap::new())
}

fn codes(d: &Diagnostics) -> Vec<&'static str> {
    d.iter().map(|d| d.code.as_str()).collect()
}

#[test]
fn an_empty_file_is_the_defaults() {
    let (scene, warnings) = parse("").unwrap();
    assert!(warnings.is_empty());
    assert_eq!(scene.screen, Screen::default());
    assert_eq!(scene.camera, Camera::default());
    assert_eq!(scene.background, [0.0; 3]);
    assert!(scene.objects.is_empty() && scene.materials.is_empty());
}

#[test]
fn every_key_is_read() {
    let text = r#"
background = [0.1, 0.2, 0.3]
[screen]
width = 640
height = 480
[camera]
position = [0.0, 1.0, 4.0]
look_at = [0.0, 0.5, 0.0]
up = [0.0, 1.0, 0.0]
fov_y_deg = 30
near = 0.5
far = 50.0

[[object]]
mesh = "../models/tetrahedron.obj"
translate = [1.0, 2.0, 3.0]
scale = 2
material = "b"

[[object]]
mesh = "../models/tetrahedron.obj"
fit = 1.0
material = "a"

[[object]]
sphere = { center = [1.5, 0.5, 0.0], radius = 0.5 }
scale = [1.0, 2.0, 1.0]
rotate_deg = [0.0, 90.0, 0.0]
material = "a"

[[object]]
plane = { point = [0.0, 0.0, 0.0], normal = [0.0, 2.0, 0.0], size = 20.0 }
material = "b"

[material.b]
shader = "../phong.ppsl"
kd = 0.8
spec = 64
flag = true
L = { direction = [0.3, 0.6, 0.75] }
P0 = { point = [1, 2, 3] }
uv0 = [0.5, 0.5]
tex = { image = "t.png" }

[material.a]
shader = "../toon.ppsl"
surface = "toon"
"#;
    let (scene, warnings) = parse(text).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    assert_eq!(scene.background, [0.1, 0.2, 0.3]);
    assert_eq!((scene.screen.width, scene.screen.height), (640, 480));
    let c = scene.camera;
    assert_eq!(c.position, Some(Vec3::new(0.0, 1.0, 4.0)));
    assert_eq!(c.look_at, Some(Vec3::new(0.0, 0.5, 0.0)));
    assert_eq!((c.fov_y_deg, c.near, c.far), (30.0, 0.5, 50.0));
    // Materials in name order: a, b.
    let names: Vec<&str> = scene.materials.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["a", "b"]);
    assert_eq!(scene.materials[0].surface.as_deref(), Some("toon"));
    let b = &scene.materials[1];
    assert_eq!(
        b.shader,
        ShaderSource::Path(normalize(&repo().join("shaders/phong.ppsl")))
    );
    let value = |n: &str| b.params.iter().find(|p| p.name == n).unwrap().value.clone();
    assert_eq!(value("kd"), ParamValue::Number(0.8));
    assert_eq!(value("spec"), ParamValue::Number(64.0));
    assert_eq!(value("flag"), ParamValue::Bool(true));
    assert_eq!(value("L"), ParamValue::Direction([0.3, 0.6, 0.75]));
    assert_eq!(value("P0"), ParamValue::Point([1.0, 2.0, 3.0]));
    assert_eq!(value("uv0"), ParamValue::Vec2([0.5, 0.5]));
    assert_eq!(
        value("tex"),
        ParamValue::Image(normalize(&repo().join("shaders/scenes/t.png")))
    );
    assert!(b.params.iter().all(|p| p.span.is_some()));

    assert_eq!(scene.objects.len(), 4);
    let o = &scene.objects;
    assert_eq!(
        (o[0].material, o[1].material),
        (MaterialId(1), MaterialId(0))
    );
    // One mesh loaded once, shared by both objects.
    let (Shape::Mesh(m0), Shape::Mesh(m1)) = (&o[0].shape, &o[1].shape) else {
        panic!("meshes")
    };
    assert!(Arc::ptr_eq(m0, m1));
    assert_eq!(
        o[0].model.transform_point3(Vec3::ONE),
        Vec3::new(3.0, 4.0, 5.0)
    );
    // The tetrahedron's vertices are at distance √3 from its center: fit 1 scales by 1/√3.
    let fitted = o[1].model.transform_point3(Vec3::ONE);
    assert!((fitted.length() - 1.0).abs() < 1e-6, "{fitted}");
    let Shape::Sphere { center, radius } = o[2].shape else {
        panic!("sphere")
    };
    assert_eq!((center, radius), (Vec3::new(1.5, 0.5, 0.0), 0.5));
    // Scaled in y by 2, turned about y: y stays y.
    assert!((o[2].model.transform_vector3(Vec3::Y) - Vec3::new(0.0, 2.0, 0.0)).length() < 1e-6);
    let Shape::Plane { normal, size, .. } = o[3].shape else {
        panic!("plane")
    };
    assert_eq!((normal, size), (Vec3::Y, 20.0));
}

#[test]
fn errors_are_collected_and_spanned() {
    let text = r#"
colour = 1
[camera]
near = 0.0
[[object]]
sphere = { radius = -1.0 }
plane = {}
material = "nope"
[[object]]
material = "m"
[material.m]
shader = "../phong.ppsl"
kd = nan
"#;
    let err = parse(text).unwrap_err();
    let found = codes(&err);
    for code in ["E1002", "E1007", "E1009", "E1005", "E1006", "E1004"] {
        assert!(found.contains(&code), "{code} missing from {found:?}");
    }
    for d in err.iter() {
        let r = d.span().range();
        assert!(r.end <= text.len() && r.start <= r.end, "{d:?}");
    }
    let unknown = err.iter().find(|d| d.code.as_str() == "E1002").unwrap();
    assert_eq!(&text[unknown.span().range()], "colour");
}

#[test]
fn paths_normalize_lexically_keeping_leading_parents() {
    assert_eq!(
        normalize(Path::new("../../a/./b/../c")),
        Path::new("../../a/c")
    );
    assert_eq!(normalize(Path::new("a/../../b")), Path::new("../b"));
    assert_eq!(normalize(Path::new("/x/y/../z")), Path::new("/x/z"));
}

#[test]
fn a_missing_scene_file_is_an_error_not_a_panic() {
    let err = load_scene(Path::new("no/such/scene.toml"), &mut SourceMap::new()).unwrap_err();
    assert_eq!(codes(&err), ["E1000"]);
}

#[test]
fn a_scene_file_that_is_not_utf8_is_an_error_at_the_bad_byte() {
    let dir = std::env::temp_dir().join(format!("ppsl-scene-utf8-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.toml");
    std::fs::write(&path, b"[screen]\nwidth = \xff\n").unwrap();
    let mut sources = SourceMap::new();
    let err = load_scene(&path, &mut sources).unwrap_err();
    let d = err.iter().next().unwrap();
    assert_eq!(d.code.as_str(), "E1001");
    let text = &sources.get(d.span().file).text;
    assert_eq!(&text[d.span().range()], "\u{fffd}");
    std::fs::remove_dir_all(&dir).ok();
}
