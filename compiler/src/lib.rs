//! ppsl compiler
