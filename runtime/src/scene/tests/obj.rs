//! Unit tests of OBJ loading: fanning, normals, texture coordinates, errors at their lines,
//! degenerate triangles.

use glam::{Vec2, Vec3};

use super::*;

fn load(text: &str) -> Mesh {
    parse_obj(text.as_bytes()).unwrap_or_else(|e| panic!("{e:?}"))
}

fn fails(text: &str) -> ObjError {
    parse_obj(text.as_bytes()).expect_err("the mesh should not load")
}

fn close(a: Vec3, b: Vec3) -> bool {
    (a - b).length() < 1e-6
}

#[test]
fn polygons_are_fanned_from_their_first_vertex() {
    let m = load("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv -1 1 0\nf 1 2 3 4 5\n");
    assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3], [0, 3, 4]]);
    assert_eq!(m.positions.len(), 5);
    assert_eq!(m.degenerate_skipped, 0);
    assert!(m.uvs.is_none());
}

#[test]
fn smooth_normals_of_an_octahedron_are_the_analytic_ones() {
    let text = "v 1 0 0\nv -1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nv 0 0 -1\n\
                f 1 3 5\nf 3 2 5\nf 2 4 5\nf 4 1 5\nf 3 1 6\nf 2 3 6\nf 4 2 6\nf 1 4 6\n";
    let m = load(text);
    assert_eq!(m.triangles.len(), 8);
    for (p, n) in m.positions.iter().zip(&m.normals) {
        // Each vertex of a regular octahedron touches four equal faces: its normal is its
        // direction from the center.
        assert!(close(*n, p.normalize()), "{p} {n}");
    }
}

#[test]
fn smooth_normals_are_weighted_by_area() {
    // A triangle of area 0.5 in z = 0 and one of area 1 in x = 0, sharing the origin.
    let m = load("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nv 0 2 0\nf 1 2 3\nf 1 5 4\n");
    let origin = m.positions.iter().position(|p| *p == Vec3::ZERO).unwrap();
    let expected = (Vec3::Z * 0.5 + Vec3::X * 1.0).normalize();
    assert!(close(m.normals[origin], expected), "{}", m.normals[origin]);
}

#[test]
fn texture_coordinates_and_given_normals_are_kept_normalized() {
    let m =
        load("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 2\nf 1/1/1 2/2/1 3/3/1\n");
    let uvs = m.uvs.as_ref().expect("uvs");
    for (p, uv) in m.positions.iter().zip(uvs) {
        assert_eq!(*uv, Vec2::new(p.x, p.y));
    }
    assert!(m.normals.iter().all(|n| close(*n, Vec3::Z)));
}

#[test]
fn an_index_out_of_range_is_reported_at_its_line() {
    let e = fails("v 0 0 0\nv 1 0 0\n# a comment\nv 0 1 0\nf 1 2 3\nf 1 2 9\n");
    assert_eq!(e.code, Code::MeshIndexOutOfRange);
    assert_eq!(e.line, Some(6));
    assert_eq!(
        e.message,
        "this face refers to vertex 9, but the file has 3 vertices"
    );
    let e = fails("v 0 0 0\nv 1 0 0\nf 1 2 -3\nv 0 1 0\n");
    assert_eq!((e.code, e.line), (Code::MeshIndexOutOfRange, Some(3)));
    let e = fails("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/2\n");
    assert_eq!((e.code, e.line), (Code::MeshIndexOutOfRange, Some(5)));
    let e = fails("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n");
    assert_eq!((e.code, e.line), (Code::MeshIndexOutOfRange, Some(4)));
}

#[test]
fn malformed_lines_are_reported_at_their_line() {
    let e = fails("v 0 0 0\nv 1 0\nv 0 1 0\nf 1 2 3\n");
    assert_eq!((e.code, e.line), (Code::MalformedMesh, Some(2)));
    let e = fails("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 x 3\n");
    assert_eq!((e.code, e.line), (Code::MalformedMesh, Some(4)));
    let e = fails("v 0 0 0\nhello world\n");
    assert_eq!((e.code, e.line), (Code::MalformedMesh, Some(2)));
    let e = fails("v 0 0 0\n\u{0}\u{ff}");
    assert_eq!(e.code, Code::MalformedMesh);
    let e = parse_obj(b"v 0 0 0\n\xff\n").unwrap_err();
    assert_eq!((e.code, e.line), (Code::MalformedMesh, Some(2)));
}

#[test]
fn non_finite_coordinates_are_errors_at_their_line() {
    let e = fails("v 0 0 0\nv 1 0 0\nv 0 inf 0\nf 1 2 3\n");
    assert_eq!((e.code, e.line), (Code::SceneNotFinite, Some(3)));
    let e = fails("v 0 0 0\nv NaN 0 0\nv 0 1 0\nf 1 2 3\n");
    assert_eq!((e.code, e.line), (Code::SceneNotFinite, Some(2)));
}

#[test]
fn degenerate_triangles_are_skipped_and_counted() {
    let m = load("v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 4\nf 1 1 4\n");
    assert_eq!(m.triangles.len(), 1);
    assert_eq!(m.degenerate_skipped, 2);
    let e = fails("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n");
    assert_eq!(e.code, Code::EmptyMesh);
    let e = fails("v 0 0 0\nv 1 0 0\n");
    assert_eq!(e.code, Code::EmptyMesh);
}

#[test]
fn the_shipped_meshes_load() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shaders/models");
    for (name, triangles) in [
        ("tetrahedron.obj", 4),
        ("torus.obj", 3200),
        ("teapot.obj", 6320),
    ] {
        let m = load_obj(&dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e:?}"));
        assert_eq!(
            m.triangles.len() + m.degenerate_skipped,
            triangles,
            "{name}"
        );
        assert_eq!(m.normals.len(), m.positions.len());
        assert!(m.normals.iter().all(|n| (n.length() - 1.0).abs() < 1e-5));
    }
}
