//! A frame ready to render: a scene and its texts prepared for one image
//! size (tracer data and text layout), cut into bands of rows that it hands
//! out and renders into slices the caller owns, on whichever threads the
//! caller runs.

use crate::color::encode;
use crate::fixed::List;
use crate::font::Layout;
use crate::scene::Scene;
use crate::simd::{Portable, Real};
pub use crate::subdivision::{Band, Bands};
use crate::subdivision::{render_band, Scratch, Settings};
use crate::timeline::{Text, MAX_TEXTS};
use crate::tracer::{Stats, Tracer};

/// Largest image side the engine accepts (pixel coordinates are 16-bit).
pub const MAX_SIDE: u32 = 16384;

pub struct Frame<'a> {
    pub tracer: Tracer,
    texts: List<Layout<'a>, MAX_TEXTS>,
}

impl<'a> Frame<'a> {
    /// Prepares `scene` and its `texts` for a `width × height` image (each at
    /// most [`MAX_SIDE`]).
    pub fn new(scene: &Scene, texts: &[Text<'a>], width: u32, height: u32) -> Frame<'a> {
        debug_assert!(width <= MAX_SIDE && height <= MAX_SIDE);
        let tracer = Tracer::new(scene, width, height);
        let mut layouts = List::new();
        let fade = scene.fade.clamp(0.0, 1.0);
        for t in texts {
            let c = t.color;
            let rgb = [c.x, c.y, c.z].map(|v| encode(Portable::splat(v))[0] as u8);
            let (w, h) = (width as f32, height as f32);
            let layout = Layout::centered(t.text, t.position.x * w, t.position.y * h, t.size * h, rgb, t.alpha * fade);
            let _ = layouts.push(layout);
        }
        Frame { tracer, texts: layouts }
    }

    pub fn width(&self) -> u32 {
        self.tracer.width
    }
    pub fn height(&self) -> u32 {
        self.tracer.height
    }

    /// The bands this frame is rendered in with `settings`.
    pub fn bands(&self, settings: &Settings) -> Bands {
        Bands::new(self.width(), self.height(), settings)
    }

    /// Renders band `band` (see [`Frame::bands`]) into `out`, which holds
    /// exactly that band's rows.
    pub fn render_band(&self, settings: &Settings, band: u32, out: &mut [u32], scratch: &mut Scratch) -> Stats {
        let band = self.bands(settings).get(band);
        let stats = render_band(&self.tracer, settings, band, out, scratch);
        self.draw_texts(band, out);
        stats
    }

    /// Renders band `band` tracing every pixel: the reference for `render_band`.
    pub fn render_reference_band(&self, settings: &Settings, band: u32, out: &mut [u32]) -> Stats {
        let band = self.bands(settings).get(band);
        let stats = crate::reference::render_rows(&self.tracer, settings.isa, band.y, out);
        self.draw_texts(band, out);
        stats
    }

    fn draw_texts(&self, band: Band, out: &mut [u32]) {
        for t in self.texts.iter() {
            t.draw(out, self.width(), band.y);
        }
    }

    /// Renders the whole frame on this thread, band after band.
    pub fn render(&self, settings: &Settings, out: &mut [u32], scratch: &mut Scratch) -> Stats {
        let mut stats = Stats::default();
        for (band, rows) in self.bands(settings).split(out) {
            stats.add(&self.render_band(settings, band.index, rows, scratch));
        }
        stats
    }

    /// The per-pixel reference of the whole frame on this thread.
    pub fn render_reference(&self, settings: &Settings, out: &mut [u32]) -> Stats {
        let mut stats = Stats::default();
        for (band, rows) in self.bands(settings).split(out) {
            stats.add(&self.render_reference_band(settings, band.index, rows));
        }
        stats
    }
}
