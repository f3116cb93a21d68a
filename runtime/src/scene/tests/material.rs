//! Unit tests of material binding on scenes built in code.

use std::path::PathBuf;
use std::sync::Arc;

use glam::{Mat4, Vec3};
use ppsl_compiler::diag::Code;
use ppsl_compiler::ir::ConstValue;
use ppsl_compiler::span::SourceMap;

use super::super::model::{
    Camera, Material, MaterialId, MaterialParam, Mesh, Object, ParamValue, Scene, Screen,
    ShaderSource, Shape,
};
use super::*;

fn shader(name: &str) -> ShaderSource {
    ShaderSource::Path(
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../shaders")
            .join(name),
    )
}

fn param(name: &str, value: ParamValue) -> MaterialParam {
    MaterialParam {
        name: name.into(),
        value,
        span: None,
    }
}

fn material(name: &str, shader: ShaderSource, params: Vec<MaterialParam>) -> Material {
    Material {
        name: name.into(),
        shader,
        surface: None,
        params,
        span: None,
    }
}

fn sphere(material: u32) -> Object {
    Object {
        shape: Shape::Sphere {
            center: Vec3::ZERO,
            radius: 1.0,
        },
        model: Mat4::IDENTITY,
        material: MaterialId(material),
        span: None,
    }
}

fn scene(materials: Vec<Material>, objects: Vec<Object>) -> Scene {
    Scene {
        screen: Screen::default(),
        camera: Camera::default(),
        background: [0.0; 3],
        objects,
        materials,
    }
}

fn codes(d: &Diagnostics) -> Vec<&'static str> {
    d.iter().map(|d| d.code.as_str()).collect()
}

#[test]
fn phong_binds_uniforms_varying_constants_and_eye_space_directions() {
    let s = scene(
        vec![material(
            "red",
            shader("phong.ppsl"),
            vec![
                param("kd", ParamValue::Number(0.25)),
                param("spec", ParamValue::Number(32.0)),
                param("L", ParamValue::Direction([1.0, 0.0, 0.0])),
            ],
        )],
        vec![sphere(0)],
    );
    // A camera turned 90° about y: world +x is eye +z.
    let world_to_eye = Mat4::from_rotation_y(std::f32::consts::FRAC_PI_2);
    let mut sources = SourceMap::new();
    let (bound, warnings) = bind_materials(&s, &mut sources, world_to_eye, &[]).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    let m = &bound[0];
    let p = |n: &str| m.surface.param_index(n).unwrap();
    assert_eq!(m.binding.value(p("spec")), Some(ConstValue::Int(32)));
    assert_eq!(m.binding.value(p("light")), Some(ConstValue::Float(0.9)));
    let Some(ConstValue::Vec3(l)) = m.binding.value(p("L")) else {
        panic!("L unbound")
    };
    let expected = world_to_eye.transform_vector3(Vec3::X);
    for k in 0..3 {
        assert!((l[k] - f64::from(expected[k])).abs() < 1e-6, "{l:?}");
    }
    assert!((l[2] + 1.0).abs() < 1e-6, "{l:?}");
    assert_eq!(m.normal, Some(p("N")));
    assert_eq!(
        m.varying_constants,
        vec![
            (p("kd"), ConstValue::Float(0.25)),
            (p("ks"), ConstValue::Float(0.5))
        ]
    );
    assert!(m.uv.is_none());
}

#[test]
fn points_take_the_whole_transform() {
    let s = scene(
        vec![material(
            "lamp",
            shader("positional.ppsl"),
            vec![param("light_pos", ParamValue::Point([1.0, 2.0, 3.0]))],
        )],
        vec![sphere(0)],
    );
    let world_to_eye = Mat4::from_translation(Vec3::new(0.0, 0.0, -5.0));
    let (bound, _) = bind_materials(&s, &mut SourceMap::new(), world_to_eye, &[]).unwrap();
    let m = &bound[0];
    let p = m.surface.param_index("light_pos").unwrap();
    assert_eq!(m.binding.value(p), Some(ConstValue::Vec3([1.0, 2.0, -2.0])));
}

#[test]
fn one_shader_compiles_once_and_equal_uniforms_share_a_key() {
    let s = scene(
        vec![
            material(
                "a",
                shader("phong.ppsl"),
                vec![param("kd", ParamValue::Number(0.2))],
            ),
            material(
                "b",
                shader("phong.ppsl"),
                vec![param("kd", ParamValue::Number(0.9))],
            ),
            material(
                "c",
                shader("phong.ppsl"),
                vec![param("spec", ParamValue::Number(8.0))],
            ),
        ],
        vec![sphere(0), sphere(1), sphere(2)],
    );
    let mut sources = SourceMap::new();
    let (bound, _) = bind_materials(&s, &mut sources, Mat4::IDENTITY, &[]).unwrap();
    let phong = sources
        .files()
        .filter(|(_, f)| f.name.ends_with("phong.ppsl"))
        .count();
    assert_eq!(phong, 1, "phong.ppsl loaded once");
    assert!(Arc::ptr_eq(&bound[0].surface, &bound[1].surface));
    assert_eq!(bound[0].key, bound[1].key, "kd is a varying");
    assert_ne!(bound[0].key, bound[2].key, "spec is a uniform");
}

#[test]
fn errors_name_the_material_and_parameter() {
    let s = scene(
        vec![material(
            "bad",
            shader("phong.ppsl"),
            vec![
                param("nope", ParamValue::Number(1.0)),
                param("spec", ParamValue::Number(2.5)),
                param("light", ParamValue::Number(3.0)),
                param("L", ParamValue::Bool(true)),
            ],
        )],
        vec![sphere(0)],
    );
    let err = bind_materials(&s, &mut SourceMap::new(), Mat4::IDENTITY, &[]).unwrap_err();
    let found = codes(&err);
    for code in ["E1021", "E1022", "E1023"] {
        assert!(found.contains(&code), "{found:?}");
    }
    let wrong: Vec<_> = err
        .iter()
        .filter(|d| d.code == Code::MaterialWrongType)
        .collect();
    assert_eq!(wrong.len(), 2);
    assert!(
        wrong.iter().any(
            |d| d.message == "material `bad`: `spec` is an int, but the value is the float 2.5"
        ),
        "{wrong:?}"
    );
}

#[test]
fn a_needed_value_without_default_is_missing() {
    let text = "surface s(varying N: vec3 unit, varying k: float, uniform c: vec3) -> float { return k * dot(N, c); }";
    let s = scene(
        vec![material(
            "m",
            ShaderSource::Text {
                name: "inline.ppsl".into(),
                text: text.into(),
            },
            vec![],
        )],
        vec![sphere(0)],
    );
    let err = bind_materials(&s, &mut SourceMap::new(), Mat4::IDENTITY, &[]).unwrap_err();
    assert_eq!(codes(&err), vec!["E1020", "E1020"]);
    assert!(
        err.iter()
            .any(|d| d.message.contains("the varying `k` (a float)"))
    );
    assert!(
        err.iter()
            .any(|d| d.message.contains("the uniform `c` (a vec3)"))
    );
}

#[test]
fn uv_needs_a_fallback_on_a_mesh_without_texture_coordinates() {
    let mesh = Arc::new(Mesh {
        positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
        normals: vec![Vec3::Z; 3],
        uvs: None,
        triangles: vec![[0, 1, 2]],
        degenerate_skipped: 0,
    });
    let object = |shape| Object {
        shape,
        model: Mat4::IDENTITY,
        material: MaterialId(0),
        span: None,
    };
    let on_sphere = scene(
        vec![material("g", shader("gardner.ppsl"), vec![])],
        vec![sphere(0)],
    );
    let (bound, _) =
        bind_materials(&on_sphere, &mut SourceMap::new(), Mat4::IDENTITY, &[]).unwrap();
    assert_eq!(bound[0].uv.map(|u| u.fallback), Some(None));
    let on_mesh = scene(
        vec![material("g", shader("gardner.ppsl"), vec![])],
        vec![object(Shape::Mesh(mesh.clone()))],
    );
    let err = bind_materials(&on_mesh, &mut SourceMap::new(), Mat4::IDENTITY, &[]).unwrap_err();
    assert_eq!(codes(&err), vec!["E1020"]);
    let with_fallback = scene(
        vec![material(
            "g",
            shader("gardner.ppsl"),
            vec![param("uv", ParamValue::Vec2([0.5, 0.25]))],
        )],
        vec![object(Shape::Mesh(mesh))],
    );
    let (bound, _) =
        bind_materials(&with_fallback, &mut SourceMap::new(), Mat4::IDENTITY, &[]).unwrap();
    assert_eq!(
        bound[0].uv.map(|u| u.fallback),
        Some(Some(ConstValue::Vec2([0.5, 0.25])))
    );
}

#[test]
fn overrides_apply_everywhere_or_to_one_material_and_unknown_names_fail() {
    let s = scene(
        vec![
            material("a", shader("phong.ppsl"), vec![]),
            material("b", shader("toon.ppsl"), vec![]),
        ],
        vec![sphere(0), sphere(1)],
    );
    let mut sources = SourceMap::new();
    let texts = vec!["L=0,1,0".to_string(), "a.spec=16".to_string()];
    let overrides = parse_overrides(&texts, &mut sources).unwrap();
    let (bound, _) = bind_materials(&s, &mut sources, Mat4::IDENTITY, &overrides).unwrap();
    for m in &bound {
        let l = m.surface.param_index("L").unwrap();
        assert_eq!(m.binding.value(l), Some(ConstValue::Vec3([0.0, 1.0, 0.0])));
    }
    let spec = bound[0].surface.param_index("spec").unwrap();
    assert_eq!(bound[0].binding.value(spec), Some(ConstValue::Int(16)));

    for bad in ["zzz=1", "c.spec=1", "b.spec=1", "spec"] {
        let mut sources = SourceMap::new();
        let result = parse_overrides(&[bad.to_string()], &mut sources)
            .and_then(|o| bind_materials(&s, &mut sources, Mat4::IDENTITY, &o));
        let err = result.unwrap_err();
        assert_eq!(codes(&err), vec!["E1025"], "{bad}");
    }
}

#[test]
fn an_unused_material_warns_and_a_missing_shader_fails() {
    let s = scene(
        vec![
            material("used", shader("phong.ppsl"), vec![]),
            material("spare", shader("phong.ppsl"), vec![]),
        ],
        vec![sphere(0)],
    );
    let (_, warnings) = bind_materials(&s, &mut SourceMap::new(), Mat4::IDENTITY, &[]).unwrap();
    assert_eq!(codes(&warnings), vec!["W1000"]);
    let s = scene(
        vec![material("m", shader("no-such.ppsl"), vec![])],
        vec![sphere(0)],
    );
    let err = bind_materials(&s, &mut SourceMap::new(), Mat4::IDENTITY, &[]).unwrap_err();
    assert_eq!(codes(&err), vec!["E1000"]);
}

#[test]
fn images_become_the_texture_table_and_the_key_names_the_file() {
    let tiles = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shaders/scenes/tiles.png");
    let spelled_otherwise =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shaders/scenes/../scenes/tiles.png");
    let textured = |name: &str, image: PathBuf| {
        material(
            name,
            shader("textured.ppsl"),
            vec![param("tex", ParamValue::Image(image))],
        )
    };
    let s = scene(
        vec![
            textured("a", tiles.clone()),
            textured("b", spelled_otherwise),
        ],
        vec![sphere(0), sphere(1)],
    );
    let (bound, _) = bind_materials(&s, &mut SourceMap::new(), Mat4::IDENTITY, &[]).unwrap();
    let m = &bound[0];
    let tex = m.surface.param_index("tex").unwrap();
    assert_eq!(
        m.binding.texture(tex),
        Some(ppsl_compiler::ir::binding::TextureId(0))
    );
    assert_eq!(m.textures.textures.len(), 1);
    let expected = crate::textures::load_png(&tiles).unwrap();
    assert_eq!(m.textures.textures[0], expected);
    assert_eq!(bound[0].key, bound[1].key);

    let s = scene(
        vec![material("c", shader("textured.ppsl"), vec![])],
        vec![sphere(0)],
    );
    let err = bind_materials(&s, &mut SourceMap::new(), Mat4::IDENTITY, &[]).unwrap_err();
    assert_eq!(codes(&err), vec!["E1020"]);
}

#[test]
fn overrides_of_varyings_are_checked_against_their_range() {
    let s = scene(
        vec![material("a", shader("phong.ppsl"), vec![])],
        vec![sphere(0)],
    );
    let mut sources = SourceMap::new();
    let o = parse_overrides(&["kd=0.3".to_string()], &mut sources).unwrap();
    let (bound, _) = bind_materials(&s, &mut sources, Mat4::IDENTITY, &o).unwrap();
    let kd = bound[0].surface.param_index("kd").unwrap();
    assert!(
        bound[0]
            .varying_constants
            .contains(&(kd, ConstValue::Float(0.3)))
    );
    let mut sources = SourceMap::new();
    let o = parse_overrides(&["kd=3".to_string()], &mut sources).unwrap();
    let err = bind_materials(&s, &mut sources, Mat4::IDENTITY, &o).unwrap_err();
    assert_eq!(codes(&err), vec!["E1023"]);
}
