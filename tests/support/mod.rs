//! Shared harness of the integration tests.

// Each test binary uses a different part of the harness.
#[allow(dead_code)]
pub mod frames;
#[allow(dead_code)]
pub mod launch;
#[allow(dead_code)]
pub mod x11;
#[allow(dead_code)]
pub mod wine;
