//! Random input never panics the scene loader or the OBJ reader, and every diagnostic's span
//! lies inside the file it names: random bytes, and random text made of the formats' own words
//! (so that the walk gets past the TOML parser and tobj, into the checks after them).

use std::path::Path;

use glam::Mat4;
use ppsl_compiler::span::SourceMap;
use ppsl_runtime::scene::obj::parse_obj;
use ppsl_runtime::scene::{bind_materials, parse_scene};
use proptest::prelude::*;

/// Loads `text` as a scene file in the shipped scenes' folder and, when it loads, binds it;
/// checks every span.
fn load_and_bind(text: &str) {
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shaders/scenes");
    let mut sources = SourceMap::new();
    let diags = match parse_scene("fuzz.toml", text, &base, &mut sources) {
        Ok((scene, mut warnings)) => {
            match bind_materials(&scene, &mut sources, Mat4::IDENTITY, &[]) {
                Ok((_, w)) => warnings.extend(w),
                Err(e) => warnings.extend(e),
            }
            warnings
        }
        Err(e) => e,
    };
    for d in diags.iter() {
        let file = sources.get(d.span().file);
        let r = d.span().range();
        assert!(r.start <= r.end && r.end <= file.text.len(), "{d:?}");
        assert!(
            file.text.is_char_boundary(r.start) && file.text.is_char_boundary(r.end),
            "{d:?}"
        );
    }
}

fn header() -> impl Strategy<Value = &'static str> {
    prop::sample::select(vec![
        "[screen]",
        "[camera]",
        "[[object]]",
        "[material.m]",
        "[material.n]",
        "[lights]",
    ])
}

fn key() -> impl Strategy<Value = &'static str> {
    prop::sample::select(vec![
        "width",
        "height",
        "position",
        "look_at",
        "up",
        "near",
        "far",
        "fov_y_deg",
        "background",
        "mesh",
        "sphere",
        "plane",
        "translate",
        "rotate_deg",
        "scale",
        "fit",
        "material",
        "shader",
        "surface",
        "kd",
        "spec",
        "L",
        "N",
        "uv",
        "tex",
        "bands",
        "é",
    ])
}

fn value() -> impl Strategy<Value = &'static str> {
    prop::sample::select(vec![
        "0",
        "-1",
        "3",
        "1e40",
        "0.5",
        "nan",
        "inf",
        "true",
        "\"m\"",
        "\"n\"",
        "\"../phong.ppsl\"",
        "\"../toon.ppsl\"",
        "\"../checker.ppsl\"",
        "\"../models/tetrahedron.obj\"",
        "\"../models/none.obj\"",
        "\"phong\"",
        "[0.0, 1.0, 0.0]",
        "[0, 0, 0]",
        "[0, 0, 4]",
        "[1, 2]",
        "[1, \"a\"]",
        "{ radius = 1.0 }",
        "{ center = [0, 0, 0], radius = -1 }",
        "{ size = 2, normal = [0, 0, 0] }",
        "{ size = 2 }",
        "{ direction = [0, 1, 0] }",
        "{ point = [1, 2, 3] }",
        "{ image = \"tiles.png\" }",
        "{ image = 3 }",
        "{}",
        "1979-05-27",
    ])
}

/// A scene-like line: a header, or `key = value`, now and then broken.
fn scene_line() -> impl Strategy<Value = String> {
    prop_oneof![
        header().prop_map(str::to_string),
        (key(), value()).prop_map(|(k, v)| format!("{k} = {v}")),
        (key(), value()).prop_map(|(k, v)| format!("{k} = {v}").chars().rev().collect()),
    ]
}

fn obj_word() -> impl Strategy<Value = &'static str> {
    prop::sample::select(vec![
        "v", "vt", "vn", "f", "l", "p", "o", "g", "s", "usemtl", "mtllib", "#", "0", "1", "2", "3",
        "4", "-1", "-5", "0.5", "1e39", "nan", "inf", "1/1", "2/2/2", "3//1", "1/", "/", "x", "\n",
        "\n", "\n", " ", " ", " ",
    ])
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_as_a_scene_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        load_and_bind(&String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn random_scene_lines_never_panic(lines in prop::collection::vec(scene_line(), 0..40)) {
        load_and_bind(&lines.join("\n"));
    }

    #[test]
    fn random_bytes_as_a_mesh_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        let _ = parse_obj(&bytes);
    }

    #[test]
    fn random_mesh_words_never_panic(words in prop::collection::vec(obj_word(), 0..120)) {
        let text = words.join(" ");
        if let Err(e) = parse_obj(text.as_bytes())
            && let Some(line) = e.line
        {
            prop_assert!(line >= 1 && line <= text.lines().count().max(1), "{e:?}");
        }
    }
}
