//! The per-pixel reference: every pixel traced, row by row, with no
//! subdivision. The error of every adaptive setting is measured against it.

use crate::tracer::{Stats, Tracer};
use crate::Isa;

/// Traces every pixel of the rows starting at `y0` that `out` holds
/// (`out.len()` is a multiple of the frame width).
pub fn render_rows(tracer: &Tracer, isa: Isa, y0: u32, out: &mut [u32], stats: &mut Stats) {
    let w = tracer.width as usize;
    if w == 0 {
        return;
    }
    for (dy, row) in out.chunks_mut(w).enumerate() {
        tracer.trace_row(isa, 0, y0 + dy as u32, row, stats);
    }
}
