//! Images on disk and their comparison: PNG writing and reading, PSNR and the
//! other error figures reported against the per-pixel reference.

use raytro_engine::color::{pack, unpack};
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

/// Writes `pixels` (`0x00RRGGBB`, row-major) as an 8-bit RGB PNG.
pub fn write_png(path: &Path, pixels: &[u32], width: u32, height: u32) -> Result<(), String> {
    let fail = |e: &dyn std::fmt::Display| format!("{}: cannot write the image: {e}", path.display());
    let file = File::create(path).map_err(|e| fail(&e))?;
    let mut encoder = png::Encoder::new(BufWriter::new(file), width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(|e| fail(&e))?;
    writer.write_image_data(&to_rgb(pixels)).map_err(|e| fail(&e))?;
    writer.finish().map_err(|e| fail(&e))
}

/// Reads an 8-bit RGB or RGBA PNG as `0x00RRGGBB` pixels.
pub fn read_png(path: &Path) -> Result<(Vec<u32>, u32, u32), String> {
    let fail = |e: &dyn std::fmt::Display| format!("{}: cannot read the image: {e}", path.display());
    let decoder = png::Decoder::new(std::io::BufReader::new(File::open(path).map_err(|e| fail(&e))?));
    let mut reader = decoder.read_info().map_err(|e| fail(&e))?;
    let mut data = vec![0; reader.output_buffer_size().unwrap_or(0)];
    let info = reader.next_frame(&mut data).map_err(|e| fail(&e))?;
    let channels = match (info.color_type, info.bit_depth) {
        (png::ColorType::Rgb, png::BitDepth::Eight) => 3,
        (png::ColorType::Rgba, png::BitDepth::Eight) => 4,
        other => return Err(fail(&format!("unsupported PNG format {other:?}"))),
    };
    let pixels = data[..info.buffer_size()]
        .chunks(channels)
        .map(|c| pack(c[0] as u32, c[1] as u32, c[2] as u32))
        .collect();
    Ok((pixels, info.width, info.height))
}

/// Interleaved RGB bytes of `0x00RRGGBB` pixels.
pub fn to_rgb(pixels: &[u32]) -> Vec<u8> {
    pixels.iter().flat_map(|&p| unpack(p).map(|c| c as u8)).collect()
}

/// Difference of an image against a reference of the same size.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Difference {
    /// Peak signal-to-noise ratio over all channels, dB (infinite if equal).
    pub psnr: f64,
    /// Largest absolute difference of any channel, 0 to 255.
    pub max_abs: u32,
    /// Share of pixels with a channel off by more than 2/255.
    pub off_by_more_than_2: f64,
}

/// Compares `image` with `reference` channel by channel.
pub fn compare(image: &[u32], reference: &[u32]) -> Difference {
    assert_eq!(image.len(), reference.len(), "images of different sizes");
    let (mut sq, mut max_abs, mut off) = (0u64, 0u32, 0usize);
    for (&a, &b) in image.iter().zip(reference) {
        let mut worst = 0;
        for s in [16, 8, 0] {
            let d = ((a >> s & 0xff) as i32 - (b >> s & 0xff) as i32).unsigned_abs();
            sq += (d * d) as u64;
            worst = worst.max(d);
        }
        max_abs = max_abs.max(worst);
        off += (worst > 2) as usize;
    }
    let mse = sq as f64 / (image.len().max(1) * 3) as f64;
    let psnr = if mse == 0.0 { f64::INFINITY } else { 10.0 * (255.0f64 * 255.0 / mse).log10() };
    Difference { psnr, max_abs, off_by_more_than_2: off as f64 / image.len().max(1) as f64 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn psnr_of_equal_images_is_infinite_and_of_known_error_is_exact() {
        let a = vec![0x102030; 100];
        assert_eq!(compare(&a, &a).psnr, f64::INFINITY);
        // Every channel off by 1: MSE 1, PSNR = 20 log10(255) = 48.13 dB.
        let b = vec![0x112131; 100];
        let e = compare(&b, &a);
        assert!((e.psnr - 48.1308).abs() < 1e-3, "psnr {}", e.psnr);
        assert_eq!((e.max_abs, e.off_by_more_than_2), (1, 0.0));
    }

    #[test]
    fn png_round_trip() {
        let dir = std::env::temp_dir().join(format!("raytro-png-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("a.png");
        let pixels: Vec<u32> = (0..6 * 4).map(|i| i * 0x010203).collect();
        write_png(&path, &pixels, 6, 4).unwrap();
        assert_eq!(read_png(&path).unwrap(), (pixels, 6, 4));
        std::fs::remove_dir_all(dir).unwrap();
    }
}
