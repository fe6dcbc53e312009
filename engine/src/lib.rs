//! The raytro engine: everything a frame is made of, and nothing about
//! windows, files or threads. `no_std` without an allocator, so the player
//! and the 64 KiB build share it unchanged.
//!
//! A frame is a pure function of time: [`timeline::Timeline::eval`] gives the
//! [`frame::Moment`] at `t`; [`frame::Frame`] prepares it for one image size;
//! the caller renders its bands (on as many threads as it likes) with
//! [`frame::Frame::render_band`]. The design follows M. Luňák, "Graphics intro
//! 64kB using ray tracing" (Brno University of Technology, 2008).
#![cfg_attr(not(test), no_std)]

pub mod camera;
pub mod color;
pub mod fixed;
pub mod font;
pub mod frame;
pub mod reference;
pub mod scene;
pub mod shapes;
pub mod simd;
pub mod subdivision;
pub mod timeline;
pub mod tracer;
pub mod vec;

#[cfg(test)]
pub(crate) mod test_support;

pub use glam;
pub use simd::{InLanes, Isa};
