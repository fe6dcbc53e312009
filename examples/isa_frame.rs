//! One frame on a chosen instruction set, written as `raytro render` writes
//! it: `raytro render` always takes the fastest set, and docs/hashes.sh
//! checks with this that every set gives its PNG byte for byte.
//!
//!     cargo run --release --example isa_frame -- ISA T WxH OUT.png [QUALITY]
//!
//! ISA is portable, sse2, avx2 or avx512; an unsupported one exits 3.

use raytro::engine::subdivision::{Settings, LADDER};
use raytro::engine::Isa;
use raytro::headless::image;
use raytro::{audio, intro, render};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = || -> ! {
        eprintln!("usage: isa_frame ISA T WxH OUT.png [QUALITY]");
        std::process::exit(2)
    };
    let [isa, t, size, out, rest @ ..] = &args[..] else { usage() };
    let isa = match isa.as_str() {
        "portable" => Isa::Portable,
        "sse2" => Isa::Sse2,
        "avx2" => Isa::Avx2,
        "avx512" => Isa::Avx512,
        _ => usage(),
    };
    if !isa.supported() {
        eprintln!("isa_frame: this CPU has no {}", isa.name());
        std::process::exit(3);
    }
    let t: f32 = t.parse().unwrap_or_else(|_| usage());
    let (w, h) = size.split_once('x').and_then(|(w, h)| Some((w.parse().ok()?, h.parse().ok()?))).unwrap_or_else(|| usage());
    let mut settings = Settings { isa, ..Settings::default() };
    if let Some(q) = rest.first() {
        let q: usize = q.parse().unwrap_or_else(|_| usage());
        settings = LADDER[q].apply(&settings);
    }
    let (pixels, _) = render::render_at(&intro::builtin(), &audio::builtin(), t, w, h, &settings);
    if let Err(e) = image::write_png(std::path::Path::new(out), &pixels, w, h) {
        eprintln!("isa_frame: {e}");
        std::process::exit(1);
    }
}
