//! The per-pixel reference: every pixel traced, row by row, with no
//! subdivision. The error of every adaptive setting is measured against it.

use crate::simd::Real;
use crate::tracer::{Stats, Tracer};
use crate::{InLanes, Isa};

/// Traces every pixel of the rows starting at `y0` that `out` holds
/// (`out.len()` is a multiple of the frame width), in the lanes of `isa`.
pub fn render_rows(tracer: &Tracer, isa: Isa, y0: u32, out: &mut [u32]) -> Stats {
    /// Rows of pixels in the lanes of the chosen instruction set.
    struct Rows<'a>(&'a Tracer, u32, &'a mut [u32]);
    impl InLanes for Rows<'_> {
        type Output = Stats;
        #[inline(always)]
        fn run<R: Real>(self) -> Stats {
            let Rows(tracer, y0, out) = self;
            let mut stats = Stats::default();
            let w = tracer.width as usize;
            if w == 0 {
                return stats;
            }
            for (dy, row) in out.chunks_mut(w).enumerate() {
                tracer.trace_row_in::<R>(y0 + dy as u32, row, &mut stats);
            }
            stats
        }
    }
    isa.run(Rows(tracer, y0, out))
}
