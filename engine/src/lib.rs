//! The raytro engine: everything a frame is made of, and nothing about
//! windows, files or threads. `no_std` without an allocator, so the player
//! and the 64 KiB build share it unchanged.
//!
//! A frame is a pure function of time: [`timeline::Timeline::eval`] gives the
//! [`timeline::Moment`] at `t`; [`frame::Frame`] prepares its scene and texts
//! for one image size and hands out its bands, which the caller renders (on
//! as many threads as it likes) with [`frame::Frame::render_band`]. Inside a
//! band the subdivision asks the tracer for points; what a point carries
//! between the two is [`features`]. The modules and the path of `t` to a
//! pixel are drawn in docs/architecture.md. The design follows M. Luňák,
//! "Graphics intro 64kB using ray tracing" (Brno University of Technology, 2008).
#![cfg_attr(not(test), no_std)]

pub mod camera;
pub mod color;
pub mod features;
pub mod fixed;
pub mod font;
pub mod frame;
pub mod governor;
pub mod present;
pub mod reference;
pub mod scene;
pub mod shapes;
pub mod simd;
pub mod subdivision;
pub mod timeline;
pub mod tracer;
pub mod upscale;
pub mod vec;

#[cfg(any(test, feature = "testing"))]
pub mod test_support;

pub use glam;
pub use simd::{InLanes, Isa};
