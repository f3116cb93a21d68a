//! Unit tests of sema.
