//! The LZMA packing the stub used before the context-mixing model, kept as
//! the comparison row of `cargo xtask dist`: raw LZMA1 through liblzma
//! (crate `liblzma-sys`, bundled xz sources), preset 9e, a dictionary
//! covering the payload, no end marker, with the same search over the
//! literal-coder and match-finder settings as before.

use crate::calls;
use liblzma_sys as sys;
use std::ops::Range;

/// Raw LZMA1 with a known size and no end marker (liblzma 5.4+).
const LZMA_FILTER_LZMA1EXT: sys::lzma_vli = 0x4000_0000_0000_0002;

/// One encoder setting: literal coder `lc`, `lp`, `pb`; match finder `bt`
/// (hashing 2, 3 or 4 bytes) and `nice_len`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setting {
    pub lc: u32,
    pub lp: u32,
    pub pb: u32,
    pub bt: u32,
    pub nice_len: u32,
}

/// The raw LZMA1 stream of `data` with `s` (no end marker).
pub fn compress(data: &[u8], s: Setting) -> Result<Vec<u8>, String> {
    let len = u32::try_from(data.len()).map_err(|_| "payload over 4 GiB")?;
    // SAFETY: `opts` and `filters` outlive the call; the output buffer is
    // passed with its true size and liblzma reports how much it filled.
    unsafe {
        let mut opts: sys::lzma_options_lzma = std::mem::zeroed();
        if sys::lzma_lzma_preset(&mut opts, 9 | sys::LZMA_PRESET_EXTREME) != 0 {
            return Err("liblzma has no preset 9e".into());
        }
        opts.dict_size = len.next_power_of_two().max(4096);
        (opts.lc, opts.lp, opts.pb, opts.nice_len) = (s.lc, s.lp, s.pb, s.nice_len);
        opts.mf = match s.bt {
            2 => sys::LZMA_MF_BT2,
            3 => sys::LZMA_MF_BT3,
            _ => sys::LZMA_MF_BT4,
        };
        opts.ext_size_low = len;
        let filters = [
            sys::lzma_filter { id: LZMA_FILTER_LZMA1EXT, options: (&raw mut opts).cast() },
            sys::lzma_filter { id: sys::LZMA_VLI_UNKNOWN, options: std::ptr::null_mut() },
        ];
        let mut out = vec![0u8; data.len() + data.len() / 2 + 4096];
        let mut used = 0;
        let (input, output) = ((data.as_ptr(), data.len()), (out.as_mut_ptr(), out.len()));
        let ret = sys::lzma_raw_buffer_encode(filters.as_ptr(), std::ptr::null(), input.0, input.1, output.0, &mut used, output.1);
        if ret != sys::LZMA_OK {
            return Err(format!("liblzma failed to compress (error {ret})"));
        }
        out.truncate(used);
        Ok(out)
    }
}

/// The smallest LZMA stream of the payload as the stub packed it before:
/// the best `lc`/`lp`/`pb` on the plain payload, then bt2..bt4 and
/// `nice_len` 128 or 273, with and without the branch filter on `code`.
/// Returns the stream's size and a description of the setting.
pub fn best(payload: &[u8], code: Range<usize>) -> Result<(usize, String), String> {
    let mut grid = Vec::new();
    for lc in 0..=4 {
        for lp in 0..=2u32.min(4 - lc) {
            for pb in 0..=2 {
                grid.push(Setting { lc, lp, pb, bt: 4, nice_len: 273 });
            }
        }
    }
    let sizes = crate::parallel::parallel_map(&grid, |s| compress(payload, *s).map(|d| d.len()));
    let (mut best, mut size) = (grid[0], usize::MAX);
    for (s, n) in grid.iter().zip(sizes) {
        let n = n?;
        if n < size {
            (best, size) = (*s, n);
        }
    }
    let mut filtered = payload.to_vec();
    calls::encode(&mut filtered[code]);
    let mut tries = Vec::new();
    for (input, filter) in [(payload, false), (&filtered[..], true)] {
        for bt in [2, 3, 4] {
            for nice_len in [128, 273] {
                tries.push((input, filter, Setting { bt, nice_len, ..best }));
            }
        }
    }
    let sizes = crate::parallel::parallel_map(&tries, |(input, _, s)| compress(input, *s).map(|d| d.len()));
    let mut pick = (usize::MAX, String::new());
    for ((_, filter, s), n) in tries.iter().zip(sizes) {
        let n = n?;
        if n < pick.0 {
            let f = if *filter { "branch filter" } else { "no filter" };
            pick = (n, format!("lc={} lp={} pb={} bt{} nice {}, {f}", s.lc, s.lp, s.pb, s.bt, s.nice_len));
        }
    }
    Ok(pick)
}
