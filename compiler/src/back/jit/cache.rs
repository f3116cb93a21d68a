//! A compile cache: compiled surfaces keyed by their IR text (without spans, which do not
//! change the code), so that re-running a shader — another binding, another frame — does
//! not compile it again.

use std::collections::HashMap;
use std::collections::hash_map::DefaultHasher;
use std::hash::{Hash, Hasher};
use std::sync::Arc;

use super::{JitError, JitFunction};
use crate::ir::Surface;
use crate::ir::print::print_surface;

/// Compiled surfaces by IR text.
#[derive(Debug, Default)]
pub struct JitCache {
    /// By hash of the text; the text itself settles collisions.
    entries: HashMap<u64, Vec<(String, Arc<JitFunction>)>>,
    hits: usize,
    misses: usize,
}

impl JitCache {
    pub fn new() -> Self {
        Self::default()
    }

    /// The compiled form of `surface`, compiling it on first use.
    pub fn get_or_compile(&mut self, surface: &Surface) -> Result<Arc<JitFunction>, JitError> {
        let text = print_surface(surface, None);
        let mut hasher = DefaultHasher::new();
        text.hash(&mut hasher);
        let bucket = self.entries.entry(hasher.finish()).or_default();
        if let Some((_, f)) = bucket.iter().find(|(t, _)| *t == text) {
            self.hits += 1;
            return Ok(Arc::clone(f));
        }
        let f = Arc::new(JitFunction::compile(surface)?);
        self.misses += 1;
        bucket.push((text, Arc::clone(&f)));
        Ok(f)
    }

    /// Lookups answered without compiling.
    pub fn hits(&self) -> usize {
        self.hits
    }

    /// Compilations made.
    pub fn misses(&self) -> usize {
        self.misses
    }

    pub fn len(&self) -> usize {
        self.entries.values().map(Vec::len).sum()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}
