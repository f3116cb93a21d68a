//! The geometry pass against the CPU reference: coverage and depth identical, fields within
//! their bound.
