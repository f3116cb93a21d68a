//! `ppsl bench paper`: the stages of TR92-034's timing table that the shipped shaders cover on
//! the machine, measured in clocks of the compiled program beside the paper's hand-coded
//! microseconds. A stage's clocks are those of the source lines that compute it (the
//! backend's per-line profile of `shaders/phong.ppsl`); every row is at the program's output
//! quality (8-bit channels, the stated bound in LSBs).

use serde::Serialize;

use ppsl_compiler::target::Machine;

use super::bench::phong_compiled;

/// One row of the table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PaperRow {
    pub stage: String,
    pub paper_us: f64,
    pub ppsl_us: f64,
    pub ratio: f64,
    /// The most on-chip bits live during the stage.
    pub bits: u32,
    pub error_bound_lsb: f64,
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

/// Stages the library has shaders for but the machine backend does not compile yet.
const NOT_YET: [(&str, f64, &str); 5] = [
    (
        "eye and reflection vector, true eye vector",
        310.0,
        "shaders/true_eye.ppsl",
    ),
    ("positional source", 504.0, "shaders/positional.ppsl"),
    ("spot source", 640.0, "shaders/spot.ppsl"),
    (
        "Gardner procedural texture, 5 cosine terms per set",
        500.0,
        "shaders/gardner.ppsl",
    ),
    (
        "64×64 MIP-mapped image texture, whole frame",
        33_000.0,
        "shaders/textured.ppsl",
    ),
];

/// Measures the table on `machine`.
pub fn table(machine: &Machine) -> Result<PaperTable, String> {
    let (c, mp) = phong_compiled(machine)?;
    let bound = mp
        .stats
        .outputs
        .first()
        .map_or(f64::NAN, |o| o.error_bound_lsb);
    let us = |clocks: u64| machine.clocks_to_us(clocks);
    let mut rows = Vec::new();
    for (stage, paper_us, belongs) in PHONG_STAGES {
        let (mut clocks, mut bits) = (0u64, 0u32);
        for p in &mp.profile {
            let file = c.sources.get(p.span.file);
            let (line, _) = file.line_col(p.span.start as usize);
            let text = file.text.lines().nth(line - 1).unwrap_or("");
            if belongs(text) {
                clocks += p.clocks;
                bits = bits.max(p.peak_bits);
            }
        }
        let ppsl_us = us(clocks);
        rows.push(PaperRow {
            stage: stage.into(),
            paper_us,
            ppsl_us,
            ratio: ppsl_us / paper_us,
            bits,
            error_bound_lsb: bound,
        });
    }
    let total = us(mp.stats.clocks);
    let whole = |stage: &str, paper_us: f64, ppsl_us: f64| PaperRow {
        stage: stage.into(),
        paper_us,
        ppsl_us,
        ratio: ppsl_us / paper_us,
        bits: mp.stats.peak_bits,
        error_bound_lsb: bound,
    };
    rows.push(whole("Phong, one infinite light + ambient", 462.0, total));
    // As in the paper: each renderer shades its regions one after another.
    let per_renderer = machine.regions_per_renderer() as f64;
    rows.push(whole(
        "whole 1280×1024 frame of that Phong (regions per renderer × pass)",
        2310.0,
        total * per_renderer,
    ));
    let skipped = NOT_YET
        .iter()
        .map(|&(stage, paper_us, shader)| Skipped {
            stage: stage.into(),
            paper_us,
            reason: format!("not measured by this table yet ({shader})"),
        })
        .collect();
    Ok(PaperTable { rows, skipped })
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
    }
}
