//! What `raytro render` and `raytro scene` write without a window: PNG
//! images (and the PSNR of one image against another, which the benches
//! and tests use), and the scene at a moment as JSON.

pub mod image;
pub mod scene_json;
