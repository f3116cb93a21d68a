//! The limits that keep inlining and unrolling finite and fast: past one, compilation stops
//! with E0502 instead of hanging or exhausting memory.

/// Size limits of one surface.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Limits {
    /// The most iterations one loop nest may unroll to (the product of the trip counts of the
    /// loops around a body, counted before unrolling).
    pub max_unrolled_iterations: u64,
    /// The most IR values a surface may have while it is built.
    pub max_values: usize,
    /// The most expression nodes sema walks for one surface (inlining multiplies them even
    /// when common subexpressions keep the values few).
    pub max_work: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_unrolled_iterations: 16_384,
            max_values: 65_536,
            max_work: 4_000_000,
        }
    }
}
