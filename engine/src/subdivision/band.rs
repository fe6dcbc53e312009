//! The bands of rows a frame is rendered in: the unit of work a caller
//! hands to its threads. Their height follows the square size, so that
//! every band starts on square corners and no square straddles two bands.

use super::Settings;
use core::ops::Range;

/// Target height of a band (a block of the subdivision is as high as its band).
const BAND_TARGET: u32 = 32;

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
    pub(crate) fn new(width: u32, height: u32, settings: &Settings) -> Bands {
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
