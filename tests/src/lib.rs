//! Support shared by the integration tests: the random shader generator ([`shadergen`]).

pub mod shadergen;
