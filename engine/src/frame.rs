//! A frame ready to render: a scene and its texts prepared for one image
//! size (tracer data and text layout), cut into bands of rows that it hands
//! out and renders into slices the caller owns, on whichever threads the
//! caller runs.

use crate::color::encode;
use crate::fixed::List;
use crate::font::Layout;
use crate::scene::Scene;
use crate::simd::{Portable, Real};
use crate::subdivision::{render_band, Scratch, Settings};
use crate::timeline::{Text, MAX_TEXTS};
use crate::tracer::{Stats, Tracer};
use core::ops::Range;

/// Largest image side the engine accepts (pixel coordinates are 16-bit).
pub const MAX_SIDE: u32 = 16384;
/// Target height of a band (a block of the subdivision is as high as its band).
const BAND_TARGET: u32 = 32;

pub struct Frame<'a> {
    pub tracer: Tracer,
    texts: List<Layout<'a>, MAX_TEXTS>,
}

/// The bands of a frame at one square size: every band but the last has
/// the same number of rows, and band `i` is the `i`-th run of
/// [`Bands::stride`] pixels of the frame's row-major buffer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Bands {
    width: u32,
    height: u32,
    band_height: u32,
}

/// One band: its index and its rows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Band {
    pub index: u32,
    /// First row.
    pub y: u32,
    pub rows: u32,
}

impl Bands {
    /// Rows per band: the largest multiple of the square size up to 32, so
    /// that a frame has enough bands to spread evenly over the threads (a
    /// 768-row frame has 24). Bands then start on square corners.
    fn new(width: u32, height: u32, settings: &Settings) -> Bands {
        let s = settings.square_side();
        Bands { width, height, band_height: s * (BAND_TARGET / s).max(1) }
    }

    /// Number of bands.
    pub fn count(&self) -> u32 {
        self.height.div_ceil(self.band_height)
    }

    /// Band `index` (below [`Bands::count`]).
    pub fn get(&self, index: u32) -> Band {
        debug_assert!(index < self.count());
        let y = index * self.band_height;
        Band { index, y, rows: self.band_height.min(self.height - y) }
    }

    /// Pixels of a full band; 0 for an empty frame.
    pub fn stride(&self) -> usize {
        (self.band_height * self.width) as usize
    }

    /// Where band `band` lies in the frame's row-major buffer.
    pub fn pixels(&self, band: Band) -> Range<usize> {
        let start = (band.y * self.width) as usize;
        start..start + (band.rows * self.width) as usize
    }

    /// The bands of `out` (the frame's buffer), each with its slice.
    pub fn split<'o>(&self, out: &'o mut [u32]) -> impl Iterator<Item = (Band, &'o mut [u32])> + use<'o> {
        debug_assert_eq!(out.len(), (self.width * self.height) as usize);
        let bands = *self;
        out.chunks_mut(self.stride().max(1)).enumerate().map(move |(i, rows)| (bands.get(i as u32), rows))
    }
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
