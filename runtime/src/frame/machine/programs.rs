//! The shading passes of a machine frame: one program per (shader, binding) — the groups of
//! [`crate::frame::group_materials`] — compiled for the scene's `ir::View` (its camera sets
//! `P`'s and `I`'s ranges, so formats and clocks follow it) on the machine less the frame's
//! reserved bits (the program `ppsl build --reserve R` makes), and cached across frames.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use ppsl_compiler::analysis::Accuracy;
use ppsl_compiler::arch::Machine;
use ppsl_compiler::back::pxpl::{MachineProgram, compile_machine_textured};
use ppsl_compiler::diag::Diagnostics;
use ppsl_compiler::ir::View;
use rayon::prelude::*;

use crate::frame::material::FrameMaterial;

/// One shading pass of a frame: a group's program and the materials it shades.
#[derive(Debug, Clone)]
pub struct PassProgram {
    /// The group's index ([`crate::frame::group_materials`]).
    pub group: usize,
    pub program: Arc<MachineProgram>,
    /// The materials (scene indices) the pass shades: their ids are `index + 1`.
    pub materials: Vec<usize>,
    /// The surface's name.
    pub surface: String,
}

/// Programs compiled for frames, by what they were made from (surface text, uniform block,
/// texture table, view, machine, output bits): a renderer compiles each once.
#[derive(Debug, Default)]
pub struct ProgramCache {
    programs: Mutex<HashMap<String, Arc<MachineProgram>>>,
}

/// A material the machine refused.
#[derive(Debug, Clone)]
pub struct Refused {
    pub material: String,
    pub surface: String,
    pub diagnostics: Diagnostics,
}

impl ProgramCache {
    pub fn new() -> ProgramCache {
        ProgramCache::default()
    }

    /// How many programs the cache holds.
    pub fn len(&self) -> usize {
        self.programs.lock().map_or(0, |p| p.len())
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// What a program is made from, as a key.
fn key(mat: &FrameMaterial, view: &View, machine: &Machine, target: &Accuracy) -> String {
    let (text, uniforms, tex) = mat.shading_key();
    format!("{text}\u{0}{uniforms:?}\u{0}{tex}\u{0}{view:?}\u{0}{machine:?}\u{0}{target:?}")
}

/// The passes of a frame: for each group that some material of `used` belongs to, its
/// program on `reduced` (the machine less the reserve) for `view`, from `cache` or compiled
/// (groups in parallel). Passes come in group order.
pub fn passes(
    materials: &[FrameMaterial],
    group_of: &[usize],
    used: &[bool],
    view: &View,
    reduced: &Machine,
    target: Accuracy,
    cache: &ProgramCache,
) -> Result<Vec<PassProgram>, Box<Refused>> {
    let groups = group_of.iter().copied().max().map_or(0, |g| g + 1);
    let wanted: Vec<(usize, usize)> = (0..groups)
        .filter_map(|g| {
            let first = (0..materials.len()).find(|&m| group_of[m] == g && used[m])?;
            Some((g, first))
        })
        .collect();
    let compiled: Vec<Result<PassProgram, Box<Refused>>> = wanted
        .par_iter()
        .map(|&(g, m)| {
            let mat = &materials[m];
            let key = key(mat, view, reduced, &target);
            let cached = cache
                .programs
                .lock()
                .ok()
                .and_then(|p| p.get(&key).cloned());
            let program = match cached {
                Some(p) => p,
                None => {
                    let mp = compile_machine_textured(
                        &mat.surface,
                        &mat.binding,
                        &mat.textures,
                        reduced,
                        view,
                        target,
                    )
                    .map_err(|diagnostics| {
                        Box::new(Refused {
                            material: mat.name.clone(),
                            surface: mat.surface.name.clone(),
                            diagnostics,
                        })
                    })?;
                    let mp = Arc::new(mp);
                    if let Ok(mut p) = cache.programs.lock() {
                        p.insert(key, mp.clone());
                    }
                    mp
                }
            };
            Ok(PassProgram {
                group: g,
                program,
                materials: (0..materials.len()).filter(|&k| group_of[k] == g).collect(),
                surface: mat.surface.name.clone(),
            })
        })
        .collect();
    compiled.into_iter().collect()
}
