//! Support shared by the integration tests. The random shader generator the differential
//! suite runs lives in the runtime ([`ppsl_runtime::fuzz`]), where `ppsl fuzz` runs it too.
