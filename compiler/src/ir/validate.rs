//! Checks the IR's invariants (see the module doc of [`super`]); run after sema in debug
//! builds and in tests, so that a sema bug shows up as a clear failure, not a backend crash.
