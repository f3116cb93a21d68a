//! `ppsl bench paper`: the stages of TR92-034's timing table that the shipped shaders cover on
//! the machine, measured in clocks of the compiled program beside the paper's hand-coded
//! microseconds. A stage's clocks are those of the source lines that compute it (the
//! backend's per-line profile of `shaders/phong.ppsl`, and of the library's P/I shaders for their
//! stages); every row is at the program's output
//! quality (8-bit channels, the stated bound in LSBs).

use serde::Serialize;

use ppsl_compiler::Compilation;
use ppsl_compiler::arch::Machine;
use ppsl_compiler::back::pxpl::MachineProgram;

use super::sim::phong_compiled;

/// One row of the table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PaperRow {
    pub stage: String,
    pub paper_us: f64,
    pub ppsl_us: f64,
    pub ratio: f64,
    /// The stage's µs on the same machine with `overlap_transfers` (its transfers placed for
    /// that), and its ratio to the paper's.
    pub overlapped_us: f64,
    pub overlapped_ratio: f64,
    /// The most on-chip bits live during the stage.
    pub bits: u32,
    pub error_bound_lsb: f64,
}

impl PaperRow {
    /// A row: the ratio follows from the two times.
    fn new(stage: &str, paper_us: f64, ppsl_us: f64, bits: u32, error_bound_lsb: f64) -> Self {
        PaperRow {
            stage: stage.into(),
            paper_us,
            ppsl_us,
            ratio: ppsl_us / paper_us,
            overlapped_us: ppsl_us,
            overlapped_ratio: ppsl_us / paper_us,
            bits,
            error_bound_lsb,
        }
    }
}

/// A stage of the paper's table that no shipped shader runs on the machine yet.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Skipped {
    pub stage: String,
    pub paper_us: f64,
    pub reason: String,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PaperTable {
    pub rows: Vec<PaperRow>,
    pub skipped: Vec<Skipped>,
    /// The geometry pass's rows (a complete triangle, its three normals).
    pub geometry: Vec<super::geometry::GeometryRow>,
}

/// A stage of the table: its name, the paper's µs, and which source lines compute it.
type Stage = (&'static str, f64, fn(&str) -> bool);

/// The Phong stages, each a predicate on the text of a line of `shaders/phong.ppsl`.
const PHONG_STAGES: [Stage; 3] = [
    ("normalize surface normals", 154.0, |l| {
        l.contains("normalize(")
    }),
    (
        "eye and reflection vector, approximate (constant) eye vector",
        35.0,
        |l| l.contains("reflect("),
    ),
    (
        "infinite point source (spec = 128) + ambient source",
        229.0 + 44.0,
        |l| !l.contains("normalize(") && !l.contains("reflect("),
    ),
];

/// Stages measured on a library shader of their own (the whole shader's source lines that
/// compute the stage: its file, relative to the workspace root, and a line predicate). The
/// true-eye row counts the reflection line, where `I` is derived from the QEE's slopes. The Gardner
/// row counts the texture alone: the perspective `uv` (its parameter line), the fades, the
/// twenty `qcos` calls (the library's lines) and the pattern, but not the diffuse lighting,
/// the tint (the two lines naming `diffuse`) nor the output conversion (the surface header).
/// A stage measured on its own shader: name, the paper's µs, file, line predicate.
type ShaderStage = (&'static str, f64, &'static str, fn(&str) -> bool);

const SHADER_STAGES: [ShaderStage; 4] = [
    (
        "eye and reflection vector, true eye vector (I derived)",
        310.0,
        "shaders/true_eye.ppsl",
        |l| l.contains("reflect("),
    ),
    (
        "positional source (light vector, diffuse, specular)",
        504.0,
        "shaders/positional.ppsl",
        |l| !l.contains("normalize(N)") && !l.contains("reflect("),
    ),
    (
        "spot source (light vector, falloff, diffuse, specular)",
        640.0,
        "shaders/spot.ppsl",
        |l| !l.contains("normalize(N)") && !l.contains("reflect("),
    ),
    (
        "Gardner texture, 5 cosine terms per set: uv, fades, pattern (unlit)",
        500.0,
        "shaders/gardner.ppsl",
        |l| !l.contains("diffuse") && !l.contains("surface "),
    ),
];

/// Stages measured per frame on a shader of their own (a renderer shades its regions one
/// after another, so the frame's time is the regions per renderer times the pass's lines).
/// The image-texture row counts the texture alone: the perspective `uv` (its parameter line)
/// and the `sample` (the MIP-mapped lookup at the default 64×64 test texture, the paper's
/// size), not the lighting nor the output conversion.
const FRAME_STAGES: [ShaderStage; 1] = [(
    "64×64 MIP-mapped image texture, whole frame",
    33_000.0,
    "shaders/textured.ppsl",
    |l| l.contains("sample(") || l.contains("varying uv"),
)];

/// Compiles a library shader (at its defaults) from the workspace's `shaders/`.
fn library_compiled(
    machine: &Machine,
    file: &str,
) -> Result<(Compilation, MachineProgram), crate::Error> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(file);
    super::sim::first_surface_at_defaults(ppsl_compiler::compile_path(&path), machine, file)
}

/// Clocks and the most live bits of the profile lines of `mp` that `belongs` picks.
fn stage_of(c: &Compilation, mp: &MachineProgram, belongs: fn(&str) -> bool) -> (u64, u32) {
    let (mut clocks, mut bits) = (0u64, 0u32);
    for p in &mp.profile {
        let file = c.sources.get(p.span.file);
        let (line, _) = file.line_col(p.span.start as usize);
        let text = file.text.lines().nth(line.saturating_sub(1)).unwrap_or("");
        if belongs(text) {
            clocks += p.clocks;
            bits = bits.max(p.peak_bits);
        }
    }
    (clocks, bits)
}

/// Measures the table on `machine`, and each shading row again with overlapped transfers.
pub fn table(machine: &Machine) -> Result<PaperTable, crate::Error> {
    let (mut rows, skipped) = shading_rows(machine)?;
    let overlapped = Machine {
        overlap_transfers: true,
        ..machine.clone()
    };
    let (with_overlap, _) = if machine.overlap_transfers {
        (rows.clone(), Vec::new())
    } else {
        shading_rows(&overlapped)?
    };
    for r in &mut rows {
        if let Some(o) = with_overlap.iter().find(|o| o.stage == r.stage) {
            r.overlapped_us = o.ppsl_us;
            r.overlapped_ratio = o.ratio;
        }
    }
    let geometry = super::geometry::rows(machine)?;
    Ok(PaperTable {
        rows,
        skipped,
        geometry,
    })
}

/// The shading rows on `machine`, and the stages it could not measure.
fn shading_rows(machine: &Machine) -> Result<(Vec<PaperRow>, Vec<Skipped>), crate::Error> {
    let (c, mp) = phong_compiled(machine)?;
    let bound = mp
        .stats
        .outputs
        .first()
        .map_or(f64::NAN, |o| o.error_bound_lsb);
    let us = |clocks: u64| machine.clocks_to_us(clocks);
    let mut rows = Vec::new();
    for (stage, paper_us, belongs) in PHONG_STAGES {
        let (clocks, bits) = stage_of(&c, &mp, belongs);
        rows.push(PaperRow::new(stage, paper_us, us(clocks), bits, bound));
    }
    let total = us(mp.stats.clocks);
    let whole = |stage: &str, paper_us: f64, ppsl_us: f64| {
        PaperRow::new(stage, paper_us, ppsl_us, mp.stats.peak_bits, bound)
    };
    rows.push(whole("Phong, one infinite light + ambient", 462.0, total));
    // As in the paper: each renderer shades its regions one after another.
    let per_renderer = machine.regions_per_renderer() as f64;
    rows.push(whole(
        "whole 1280×1024 frame of that Phong (regions per renderer × pass)",
        2310.0,
        total * per_renderer,
    ));
    let mut skipped: Vec<Skipped> = Vec::new();
    let stages = SHADER_STAGES
        .iter()
        .map(|s| (s, 1.0))
        .chain(FRAME_STAGES.iter().map(|s| (s, per_renderer)));
    for (&(stage, paper_us, file, belongs), times) in stages {
        match library_compiled(machine, file) {
            Ok((c, mp)) => {
                let (clocks, bits) = stage_of(&c, &mp, belongs);
                let bound = mp
                    .stats
                    .outputs
                    .first()
                    .map_or(f64::NAN, |o| o.error_bound_lsb);
                rows.push(PaperRow::new(
                    stage,
                    paper_us,
                    us(clocks) * times,
                    bits,
                    bound,
                ));
            }
            Err(reason) => skipped.push(Skipped {
                stage: stage.into(),
                paper_us,
                reason: format!("{file}: {reason}"),
            }),
        }
    }
    Ok((rows, skipped))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_phong_stages_add_up_to_the_whole_pass() {
        let machine = Machine::default();
        let t = table(&machine).unwrap();
        let stages: f64 = t.rows[..3].iter().map(|r| r.ppsl_us).sum();
        let whole = t.rows[3].ppsl_us;
        // The stages cover every line but the surface header, whose code is the output
        // conversion: a few dozen clocks.
        assert!(
            stages <= whole && whole - stages < 5.0,
            "{stages} vs {whole}"
        );
        assert!(t.rows.iter().all(|r| r.ppsl_us > 0.0 && r.bits <= 208));
        assert_eq!(t.rows[4].ppsl_us, 5.0 * whole);
        // Phong does not spill: overlap changes nothing there. Spot spills: its stage is
        // faster with overlapped transfers, and never slower anywhere.
        assert_eq!(t.rows[3].overlapped_us, whole);
        assert!(
            t.rows.iter().all(|r| r.overlapped_us <= r.ppsl_us),
            "{:?}",
            t.rows
        );
        let spot = t.rows.iter().find(|r| r.stage.contains("spot")).unwrap();
        assert!(spot.overlapped_us < spot.ppsl_us, "{spot:?}");
        // The P/I stages that run on the machine (spilled) have rows of their own.
        for stage in [
            "true eye vector",
            "positional source",
            "spot source",
            "Gardner texture",
            "image texture",
        ] {
            assert!(
                t.rows.iter().any(|r| r.stage.contains(stage)),
                "{stage}: {:?}",
                t.skipped
            );
        }
        // The Gardner row is the texture alone: less than the whole shader by at least its
        // lighting line, and more than its qcos calls.
        let gardner = t.rows.iter().find(|r| r.stage.contains("Gardner")).unwrap();
        let (c, mp) = library_compiled(&machine, "shaders/gardner.ppsl").unwrap();
        let (lighting, _) = stage_of(&c, &mp, |l| l.contains("let diffuse"));
        let (qcos, _) = stage_of(&c, &mp, |l| {
            [
                "let t = fract",
                "let u = 4.0",
                "let s = 1.0",
                "let q = 1.0",
                "select(-q",
            ]
            .iter()
            .any(|k| l.contains(k))
        });
        assert!(lighting > 0 && qcos > 0);
        let whole = machine.clocks_to_us(mp.stats.clocks);
        assert!(gardner.ppsl_us <= whole - machine.clocks_to_us(lighting));
        assert!(gardner.ppsl_us > machine.clocks_to_us(qcos));
        assert!(t.skipped.iter().all(|s| !s.stage.contains("Gardner")));
        assert!(t.skipped.is_empty(), "{:?}", t.skipped);
        // The image texture is per frame: five regions per renderer of its lines.
        let tex = t.rows.iter().find(|r| r.stage.contains("image")).unwrap();
        let (c, mp) = library_compiled(&machine, "shaders/textured.ppsl").unwrap();
        let (sample, _) = stage_of(&c, &mp, |l| l.contains("sample("));
        assert!(tex.ppsl_us >= 5.0 * machine.clocks_to_us(sample));
        // The geometry rows: a complete Phong triangle under the paper's 8 µs, its normals
        // three plane equations of Phong's 21-bit normal format (6 setup clocks, the guard
        // bits, 21 bits each).
        let [tri, normals] = &t.geometry[..] else {
            panic!("{:?}", t.geometry)
        };
        assert!(tri.ppsl_us < 8.0, "{tri:?}");
        assert_eq!(normals.formats, ["N.x s1.19", "N.y s1.19", "N.z s1.19"]);
        assert!(
            normals.clocks >= 3 * 29 && normals.clocks <= 3 * 36,
            "{normals:?}"
        );
        assert!(normals.clocks < tri.clocks);
    }
}
