//! Per-thread working memory of the subdivision: the point grid of one
//! block, which points are traced, and the lists of squares and points each
//! level works through.

use super::GRID;
use crate::features::Sample;

/// A square of the point grid, corners inclusive (narrower at the right and
/// bottom edges of a frame whose size is not a multiple of the square size).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) struct Square {
    pub(super) x0: u8,
    pub(super) y0: u8,
    pub(super) x1: u8,
    pub(super) y1: u8,
}

/// A square waiting to be filled or split, and the square whose corners
/// its weak layer is interpolated from (itself when its corners trace the
/// whole tree: a level-0 square, or one split where the weak layer varies).
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Queued {
    pub(super) square: Square,
    pub(super) weak_from: Square,
}

/// Per-thread working memory for [`super::render_band`]; allocate once, reuse.
pub struct Scratch {
    pub(super) samples: [Sample; GRID * GRID],
    /// `stamp[i] == generation` when grid point `i` is traced for this block.
    stamp: [u32; GRID * GRID],
    generation: u32,
    pub(super) squares: [Queued; GRID * GRID],
    pub(super) next: [Queued; GRID * GRID],
    /// Grid indices waiting to be traced and their pixel coordinates.
    pub(super) todo: [u16; GRID * GRID],
    /// Per grid index queued in a layered fill's refinement: the square its
    /// weak layer is interpolated from, or none to trace its whole tree.
    pub(super) weak_from: [Option<Square>; GRID * GRID],
    /// `todo` in the order traced: the whole trees first.
    pub(super) order: [u16; GRID * GRID],
    pub(super) points: [(u16, u16); GRID * GRID],
    /// The weak layer's colour given to the points of `order` that trace
    /// only the strong layer, in that order.
    pub(super) weak: [[f32; 3]; GRID * GRID],
    /// Every grid index traced for the current block (including the carried
    /// column), for the final pass.
    done: [u16; GRID * GRID],
    n_done: usize,
}

impl Default for Scratch {
    fn default() -> Self {
        Self::new()
    }
}

impl Scratch {
    pub fn new() -> Self {
        Scratch {
            samples: [Sample::default(); GRID * GRID],
            stamp: [0; GRID * GRID],
            generation: 0,
            squares: [Queued::default(); GRID * GRID],
            next: [Queued::default(); GRID * GRID],
            todo: [0; GRID * GRID],
            weak_from: [None; GRID * GRID],
            order: [0; GRID * GRID],
            done: [0; GRID * GRID],
            n_done: 0,
            points: [(0, 0); GRID * GRID],
            weak: [[0.0; 3]; GRID * GRID],
        }
    }

    /// Starts a block: no point is traced yet, except the column carried
    /// from the block before when `carried`.
    pub(super) fn begin_block(&mut self, carried: bool) {
        self.generation += 1;
        debug_assert!(!carried || self.stamp[0] == self.generation, "carried column is stamped");
        if !carried {
            self.n_done = 0;
        }
    }

    /// Queues grid point `(gx, gy)` for tracing unless it is traced already.
    pub(super) fn want(&mut self, gx: usize, gy: usize, n: &mut usize) {
        let i = gy * GRID + gx;
        if self.stamp[i] != self.generation {
            self.stamp[i] = self.generation;
            self.todo[*n] = i as u16;
            *n += 1;
            self.done[self.n_done] = i as u16;
            self.n_done += 1;
        }
    }

    /// [`Scratch::want`] for a refinement point of a layered fill, whose
    /// weak layer comes from the corners of `weak_from`, or with `None` from
    /// its own whole tree, which wins when two squares queue the point.
    pub(super) fn want_layer(&mut self, gx: usize, gy: usize, n: &mut usize, weak_from: Option<Square>) {
        let i = gy * GRID + gx;
        if self.stamp[i] != self.generation {
            self.want(gx, gy, n);
            self.weak_from[i] = weak_from;
        } else if weak_from.is_none() {
            // Harmless for a point traced already: only queued ones are read.
            self.weak_from[i] = None;
        }
    }

    /// The grid indices traced for this block.
    pub(super) fn done(&self) -> &[u16] {
        &self.done[..self.n_done]
    }

    /// Moves the traced points of grid column `col` to column 0, stamped for
    /// the next block.
    pub(super) fn carry(&mut self, col: usize, grid_h: usize) {
        let next = self.generation + 1;
        self.n_done = 0;
        for gy in 0..=grid_h {
            let (from, to) = (gy * GRID + col, gy * GRID);
            if self.stamp[from] == self.generation {
                self.samples[to] = self.samples[from];
                self.stamp[to] = next;
                self.done[self.n_done] = to as u16;
                self.n_done += 1;
            }
        }
    }
}
