//! Wavefront OBJ meshes, read with tobj: polygons fanned into triangles, one index per vertex
//! (a vertex is a distinct position/`vt`/`vn` triple), `vt` as [`Mesh::uvs`], the file's
//! normals normalized or, where it has none, smooth area-weighted ones. Zero-area triangles
//! are dropped and counted. Errors carry the line they are about: tobj does not report lines,
//! so when it fails, or a check after it fails, the offending line is found here.

use std::io::Cursor;
use std::path::Path;

use glam::{Vec2, Vec3};
use ppsl_compiler::diag::Code;

use super::model::Mesh;

/// Why a mesh could not be loaded, with the 1-based line of the file it is about when there is
/// one.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ObjError {
    pub code: Code,
    pub message: String,
    pub line: Option<usize>,
}

impl ObjError {
    fn new(code: Code, line: Option<usize>, message: impl Into<String>) -> Self {
        ObjError {
            code,
            message: message.into(),
            line,
        }
    }
}

/// The first words of lines an OBJ file may have (geometry this loader uses, and statements
/// it ignores: grouping, smoothing, materials, free-form geometry).
const KNOWN_STATEMENTS: &[&str] = &[
    "v",
    "vt",
    "vn",
    "vp",
    "f",
    "l",
    "p",
    "o",
    "g",
    "s",
    "mg",
    "usemtl",
    "mtllib",
    "usemap",
    "maplib",
    "shadow_obj",
    "trace_obj",
    "lod",
    "bevel",
    "c_interp",
    "d_interp",
    "cstype",
    "deg",
    "bmat",
    "step",
    "curv",
    "curv2",
    "surf",
    "parm",
    "trim",
    "hole",
    "scrv",
    "sp",
    "end",
    "con",
    "ctech",
    "stech",
    "call",
    "csh",
];

/// How tobj reads every file: one index per vertex, polygons fanned, points and lines
/// dropped.
fn load_options() -> tobj::LoadOptions {
    tobj::LoadOptions {
        single_index: true,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
    }
}

/// Loads the OBJ file at `path`. `Err` has no line when the file cannot be read.
pub fn load_obj(path: &Path) -> Result<Mesh, ObjError> {
    let bytes = std::fs::read(path).map_err(|e| {
        ObjError::new(
            Code::SceneUnreadable,
            None,
            format!(
                "cannot read the mesh `{}`: {}",
                path.display(),
                super::material::io_reason(&e)
            ),
        )
    })?;
    parse_obj(&bytes)
}

/// Reads OBJ text (any bytes: anything that is not OBJ is an error, never a panic).
pub fn parse_obj(bytes: &[u8]) -> Result<Mesh, ObjError> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let line = 1 + bytes[..e.valid_up_to()]
            .iter()
            .filter(|&&b| b == b'\n')
            .count();
        ObjError::new(
            Code::MalformedMesh,
            Some(line),
            "this line is not UTF-8 text",
        )
    })?;
    check_statements(text)?;
    let options = load_options();
    let no_materials = |_: &Path| Err(tobj::LoadError::OpenFileFailed);
    let models = match tobj::load_obj_buf(&mut Cursor::new(text), &options, no_materials) {
        Ok((models, _)) => models,
        Err(e) => return Err(locate(text, e)),
    };
    let mut mesh = Mesh::default();
    let mut has_uvs = true;
    let mut given_normals: Vec<Vec3> = Vec::new();
    let mut has_normals = true;
    for model in &models {
        let m = &model.mesh;
        let base = mesh.positions.len() as u32;
        let count = m.positions.len() / 3;
        mesh.positions.extend(
            m.positions
                .chunks_exact(3)
                .map(|p| Vec3::new(p[0], p[1], p[2])),
        );
        // A model some of whose faces lack `vt` (or `vn`) has fewer of them than positions:
        // the mesh then has none (and computed normals).
        if m.texcoords.len() / 2 == count && count > 0 {
            let uvs = mesh.uvs.get_or_insert_with(Vec::new);
            uvs.extend(m.texcoords.chunks_exact(2).map(|t| Vec2::new(t[0], t[1])));
        } else if count > 0 {
            has_uvs = false;
        }
        if m.normals.len() / 3 == count && count > 0 {
            given_normals.extend(
                m.normals
                    .chunks_exact(3)
                    .map(|n| Vec3::new(n[0], n[1], n[2])),
            );
        } else if count > 0 {
            has_normals = false;
        }
        mesh.triangles.extend(
            m.indices
                .chunks_exact(3)
                .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
        );
    }
    if !has_uvs {
        mesh.uvs = None;
    }
    check_finite(text, &mesh.positions, "v", 3)?;
    if let Some(uvs) = &mesh.uvs {
        let flat: Vec<Vec3> = uvs.iter().map(|t| t.extend(0.0)).collect();
        check_finite(text, &flat, "vt", 2)?;
    }
    if has_normals {
        check_finite(text, &given_normals, "vn", 3)?;
    }
    let before = mesh.triangles.len();
    let positions = &mesh.positions;
    mesh.triangles.retain(|&[a, b, c]| {
        let (a, b, c) = (
            positions[a as usize],
            positions[b as usize],
            positions[c as usize],
        );
        (b - a).cross(c - a).length_squared() > 0.0
    });
    mesh.degenerate_skipped = before - mesh.triangles.len();
    if mesh.triangles.is_empty() {
        // Worded to follow the mesh's name: "the mesh `x.obj` has no triangles …".
        let message = if before == 0 {
            "has no triangles (no `f` line with three or more vertices)".to_string()
        } else {
            format!("has {before} triangles, all of zero area")
        };
        return Err(ObjError::new(Code::EmptyMesh, None, message));
    }
    let smooth = smooth_normals(&mesh.positions, &mesh.triangles);
    mesh.normals = if has_normals && !given_normals.is_empty() {
        // The file's normals, normalized; a zero one is replaced by the smooth normal.
        given_normals
            .iter()
            .zip(&smooth)
            .map(|(n, s)| n.try_normalize().unwrap_or(*s))
            .collect()
    } else {
        smooth
    };
    Ok(mesh)
}

/// Smooth per-vertex normals: the sum of the adjacent faces' normals weighted by their areas
/// (the cross product's length is twice the area), normalized. A vertex on no triangle gets
/// +z (nothing reads it).
pub fn smooth_normals(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<Vec3> {
    let mut sums = vec![Vec3::ZERO; positions.len()];
    for &[a, b, c] in triangles {
        let (pa, pb, pc) = (
            positions[a as usize],
            positions[b as usize],
            positions[c as usize],
        );
        let n = (pb - pa).cross(pc - pa);
        for v in [a, b, c] {
            sums[v as usize] += n;
        }
    }
    sums.into_iter()
        .map(|n| n.try_normalize().unwrap_or(Vec3::Z))
        .collect()
}

/// tobj skips lines it does not know; a line that is no OBJ statement at all is an error here.
fn check_statements(text: &str) -> Result<(), ObjError> {
    for (i, line) in text.lines().enumerate() {
        let Some(first) = line.split_whitespace().next() else {
            continue;
        };
        if first.starts_with('#') || KNOWN_STATEMENTS.contains(&first) {
            continue;
        }
        return Err(ObjError::new(
            Code::MalformedMesh,
            Some(i + 1),
            format!("`{}` is not an OBJ statement", truncate(first)),
        ));
    }
    Ok(())
}

/// The error of a tobj failure, at the line that caused it.
fn locate(text: &str, e: tobj::LoadError) -> ObjError {
    use tobj::LoadError as E;
    let index_error = |what: &str, plural: &str, slot: usize| {
        out_of_range_line(text, slot).map_or_else(
            || {
                ObjError::new(
                    Code::MeshIndexOutOfRange,
                    None,
                    format!("a face refers to a {what} the file does not have"),
                )
            },
            |(line, index, count)| {
                let counted = if count == 1 { what } else { plural };
                ObjError::new(
                    Code::MeshIndexOutOfRange,
                    Some(line),
                    format!(
                        "this face refers to {what} {index}, but the file has {count} {counted}"
                    ),
                )
            },
        )
    };
    match e {
        E::FaceVertexOutOfBounds | E::FaceColorOutOfBounds => index_error("vertex", "vertices", 0),
        E::FaceTexCoordOutOfBounds => index_error("texture coordinate", "texture coordinates", 1),
        E::FaceNormalOutOfBounds => index_error("normal", "normals", 2),
        other => {
            let what = match other {
                E::PositionParseError | E::ScalingByZeroError | E::ColorParseError => {
                    "a vertex (`v`) line needs three numbers (and optionally a nonzero w or an RGB color)"
                }
                E::TexcoordParseError => "a texture-coordinate (`vt`) line needs two numbers",
                E::NormalParseError => "a normal (`vn`) line needs three numbers",
                E::FaceParseError | E::InvalidPolygon => {
                    "a face (`f`) line needs vertex indices `v`, `v/vt`, `v//vn` or `v/vt/vn`"
                }
                E::MaterialParseError => "a `usemtl` line needs a material name",
                _ => "this line is not valid OBJ",
            };
            ObjError::new(Code::MalformedMesh, failing_line(text, e), what)
        }
    }
}

/// The 1-based line at which tobj's parse first fails: the shortest prefix of the file that
/// fails to parse (parse errors stop tobj at the line; index errors, found only once the
/// whole file is read, are not counted, so "fails" grows monotonically with the prefix).
fn failing_line(text: &str, e: tobj::LoadError) -> Option<usize> {
    let starts: Vec<usize> = std::iter::once(0)
        .chain(text.match_indices('\n').map(|(i, _)| i + 1))
        .collect();
    let options = load_options();
    let fails = |lines: usize| {
        let end = starts.get(lines).copied().unwrap_or(text.len());
        match tobj::load_obj_buf(&mut Cursor::new(&text[..end]), &options, |_| {
            Err(tobj::LoadError::OpenFileFailed)
        }) {
            Err(err) => err == e,
            Ok(_) => false,
        }
    };
    let (mut lo, mut hi) = (0, starts.len());
    if !fails(hi) {
        return None;
    }
    while lo + 1 < hi {
        let mid = (lo + hi) / 2;
        if fails(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some(hi)
}

/// The first face (line, index as written, count) whose index in `slot` (0 vertex, 1 texture
/// coordinate, 2 normal) is out of range: positive indices against the file's count (as tobj
/// resolves them), negative ones against the count so far.
fn out_of_range_line(text: &str, slot: usize) -> Option<(usize, i64, usize)> {
    let keyword = ["v", "vt", "vn"][slot];
    let total = text
        .lines()
        .filter(|l| l.split_whitespace().next() == Some(keyword))
        .count();
    let mut so_far = 0usize;
    for (i, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some(k) if k == keyword => so_far += 1,
            Some("f") => {
                for word in words {
                    let Some(part) = word.split('/').nth(slot) else {
                        continue;
                    };
                    if part.is_empty() {
                        continue;
                    }
                    let Ok(index) = part.parse::<i64>() else {
                        continue;
                    };
                    let ok = if index > 0 {
                        (index as u64) <= total as u64
                    } else {
                        index < 0 && index.unsigned_abs() <= so_far as u64
                    };
                    if !ok {
                        return Some((i + 1, index, total));
                    }
                }
            }
            _ => {}
        }
    }
    None
}

/// Fails at the first `keyword` line with a NaN or infinite number, when `values` (what tobj
/// read) has one.
fn check_finite(text: &str, values: &[Vec3], keyword: &str, n: usize) -> Result<(), ObjError> {
    if values.iter().all(|v| v.is_finite()) {
        return Ok(());
    }
    let line = text.lines().enumerate().find_map(|(i, line)| {
        let mut words = line.split_whitespace();
        (words.next() == Some(keyword)
            && words
                .take(n)
                .any(|w| w.parse::<f32>().is_ok_and(|x| !x.is_finite())))
        .then_some(i + 1)
    });
    Err(ObjError::new(
        Code::SceneNotFinite,
        line,
        format!("a `{keyword}` line with a NaN or infinite number"),
    ))
}

fn truncate(word: &str) -> String {
    if word.chars().count() > 24 {
        format!("{}…", word.chars().take(24).collect::<String>())
    } else {
        word.to_string()
    }
}

#[cfg(test)]
#[path = "tests/obj.rs"]
mod tests;
