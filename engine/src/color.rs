//! Output encoding: shading is done in linear floats; a colour is scaled by
//! the frame's fade, clamped to [0, 1] (NaN becomes 0), quantised to 12 bits
//! and mapped through the sRGB transfer curve to 8 bits per channel.

use crate::simd::{Real, LANES};

include!(concat!(env!("OUT_DIR"), "/srgb.rs"));

/// Linear channel values to 8-bit sRGB, lane by lane.
#[inline(always)]
pub fn encode<R: Real>(c: R) -> [u32; LANES] {
    // `max` first: it maps NaN to 0, then `min` caps infinities.
    let x = c.max(R::splat(0.0)).min(R::splat(1.0)) * R::splat((SRGB.len() - 1) as f32) + R::splat(0.5);
    // Truncated in the vector: the indices are 0 ..= len - 1.
    x.value_as_bits().to_array().map(|i| SRGB[(i.to_bits() as usize).min(SRGB.len() - 1)] as u32)
}

/// Packs 8-bit channels as `0x00RRGGBB`, the layout of the frame buffers.
#[inline(always)]
pub fn pack(r: u32, g: u32, b: u32) -> u32 {
    r << 16 | g << 8 | b
}

/// Channels of a packed colour.
#[inline(always)]
pub fn unpack(c: u32) -> [u32; 3] {
    [c >> 16 & 0xff, c >> 8 & 0xff, c & 0xff]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simd::Portable;

    #[test]
    fn endpoints_and_midtone() {
        let e = encode(Portable([0.0, 1.0, 0.5, 0.2140, -1.0, 2.0, f32::NAN, f32::INFINITY]));
        assert_eq!(e[0], 0);
        assert_eq!(e[1], 255);
        // sRGB(0.5) = 0.7354 -> 188; sRGB(0.214) = 0.5 -> 128 (within one step).
        assert!((e[2] as i32 - 188).abs() <= 1, "0.5 -> {}", e[2]);
        assert!((e[3] as i32 - 128).abs() <= 1, "0.214 -> {}", e[3]);
        assert_eq!(&e[4..], &[0, 255, 0, 255], "out of range and NaN are clamped");
    }

    #[test]
    fn table_is_monotonic() {
        assert!(SRGB.windows(2).all(|w| w[0] <= w[1]));
    }
}
