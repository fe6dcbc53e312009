//! Packing: the ELF is branch-filtered and LZMA-compressed (trying filter and
//! literal-coder variants), then baked into the unpacker stub; the smallest
//! finished executable wins. Every candidate is decoded again with the
//! stub's own decoder before it is used.

use crate::calls;
use crate::elf::{self, Elf};
use crate::lzma::{self, Props};
use std::ops::Range;
use std::path::Path;
use std::process::Command;

use liblzma_sys as sys;

/// Raw LZMA1 with a known size and no end marker (liblzma 5.4+).
const LZMA_FILTER_LZMA1EXT: sys::lzma_vli = 0x4000_0000_0000_0002;

/// How the encoder searches for matches; the decoder does not care.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Search {
    /// Binary-tree match finder hashing this many bytes (2, 3 or 4).
    pub bt: u32,
    /// Matches this long are taken without looking further.
    pub nice_len: u32,
}

impl Search {
    /// liblzma's 9e choice.
    pub const DEFAULT: Search = Search { bt: 4, nice_len: 273 };
}

/// How the payload is stored: the filter and the LZMA parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Method {
    pub props: Props,
    pub search: Search,
    /// The file range that went through the branch filter (the code).
    pub branches: Option<Range<usize>>,
}

impl Method {
    /// Short human-readable form, e.g. `LZMA lc=3 lp=0 pb=0, branch filter on 0x1120..0x9f20`.
    pub fn describe(&self) -> String {
        let (Props { lc, lp, pb }, Search { bt, nice_len }) = (self.props, self.search);
        let filter = match &self.branches {
            None => "no branch filter".to_string(),
            Some(r) => format!("branch filter on {:#x}..{:#x}", r.start, r.end),
        };
        format!("LZMA lc={lc} lp={lp} pb={pb} (bt{bt}, nice {nice_len}), {filter}")
    }
}

/// A compressed payload with the method that restores it.
pub struct Packed {
    pub method: Method,
    pub data: Vec<u8>,
}

/// Compresses `data` as a raw LZMA1 stream with the strongest settings:
/// preset 9e, a dictionary covering the whole input, and `search`. With
/// `end_marker` the stream ends with one (the classic LZMA1 filter).
pub fn compress(data: &[u8], props: Props, search: Search, end_marker: bool) -> Result<Vec<u8>, String> {
    let len = u32::try_from(data.len()).map_err(|_| "payload over 4 GiB")?;
    // SAFETY: `opts` and `filters` outlive the call; the output buffer is
    // passed with its true size and liblzma reports how much it filled.
    unsafe {
        let mut opts: sys::lzma_options_lzma = std::mem::zeroed();
        if sys::lzma_lzma_preset(&mut opts, 9 | sys::LZMA_PRESET_EXTREME) != 0 {
            return Err("liblzma has no preset 9e".into());
        }
        opts.dict_size = len.next_power_of_two().max(4096);
        opts.lc = props.lc;
        opts.lp = props.lp;
        opts.pb = props.pb;
        opts.nice_len = search.nice_len;
        opts.mf = match search.bt {
            2 => sys::LZMA_MF_BT2,
            3 => sys::LZMA_MF_BT3,
            _ => sys::LZMA_MF_BT4,
        };
        opts.ext_size_low = len;
        let id = if end_marker { sys::LZMA_FILTER_LZMA1 } else { LZMA_FILTER_LZMA1EXT };
        let filters = [
            sys::lzma_filter { id, options: (&raw mut opts).cast() },
            sys::lzma_filter { id: sys::LZMA_VLI_UNKNOWN, options: std::ptr::null_mut() },
        ];
        let mut out = vec![0u8; data.len() + data.len() / 2 + 4096];
        let mut used = 0;
        let ret = sys::lzma_raw_buffer_encode(
            filters.as_ptr(),
            std::ptr::null(),
            data.as_ptr(),
            data.len(),
            out.as_mut_ptr(),
            &mut used,
            out.len(),
        );
        if ret != sys::LZMA_OK {
            return Err(format!("liblzma failed to compress (error {ret})"));
        }
        out.truncate(used);
        Ok(out)
    }
}

/// What gets packed: the ELF without its section headers and what follows
/// the last segment (the loader reads neither), and the file range of the
/// code, taken from the section headers before they go.
pub fn image(elf: &[u8]) -> Result<(Vec<u8>, Range<usize>), String> {
    let code = code_range(elf)?;
    let image = elf::strip_to_segments(elf)?;
    let code = code.start.min(image.len())..code.end.min(image.len());
    Ok((image, code))
}

/// The executable part of the file that the branch filter should cover.
fn code_range(payload: &[u8]) -> Result<Range<usize>, String> {
    let sections = Elf::parse(payload)?.sections()?;
    let code: Vec<_> = sections.iter().filter(|s| s.executable && !s.file.is_empty()).collect();
    Ok(match (code.first(), code.last()) {
        (Some(first), Some(last)) => first.file.start..last.file.end,
        _ => 0..payload.len(),
    })
}

/// Applies `method`'s filter and compresses.
pub fn pack_with(payload: &[u8], method: &Method) -> Result<Packed, String> {
    let mut filtered = payload.to_vec();
    if let Some(r) = &method.branches {
        calls::encode(&mut filtered[r.clone()]);
    }
    Ok(Packed { method: method.clone(), data: compress(&filtered, method.props, method.search, false)? })
}

/// What the stub does: decode, then undo the filter.
pub fn unpack(packed: &Packed, len: usize) -> Result<Vec<u8>, lzma::Corrupt> {
    let Props { lc, lp, .. } = packed.method.props;
    let mut out = vec![0; len];
    let mut probs = vec![0; lzma::probs_len(lc, lp)];
    lzma::decode(&packed.data, &mut out, &mut probs, packed.method.props)?;
    if let Some(r) = &packed.method.branches {
        calls::decode(&mut out[r.clone()]);
    }
    Ok(out)
}

/// Two packings, without and with the branch filter. The literal-coder
/// parameters are those that compress the unfiltered payload best (the
/// filter barely moves that optimum, and this keeps the search short); then
/// a few match-finder settings are tried for each (worth ~0.1%). The filter
/// costs stub code, so the caller builds both and keeps the smaller.
pub fn candidates(payload: &[u8], code: Range<usize>) -> Result<Vec<Packed>, String> {
    // lc+lp <= 4 is liblzma's limit; pb and lp beyond 2 never pay on x86.
    let mut grid = Vec::new();
    for lc in 0..=4 {
        for lp in 0..=2u32.min(4 - lc) {
            for pb in 0..=2 {
                grid.push(Method { props: Props { lc, lp, pb }, search: Search::DEFAULT, branches: None });
            }
        }
    }
    let props = smallest(parallel_map(&grid, |m| pack_with(payload, m)))?.method.props;
    let mut all = Vec::new();
    for branches in [None, Some(code)] {
        let mut tries = Vec::new();
        for bt in [2, 3, 4] {
            for nice_len in [128, 273] {
                tries.push(Method { props, search: Search { bt, nice_len }, branches: branches.clone() });
            }
        }
        all.push(smallest(parallel_map(&tries, |m| pack_with(payload, m)))?);
    }
    for p in &all {
        if unpack(p, payload.len()).as_deref() != Ok(payload) {
            return Err(format!("packed payload does not decode back ({})", p.method.describe()));
        }
    }
    Ok(all)
}

/// The shortest packing (the first of equals); errors pass through.
fn smallest(packings: Vec<Result<Packed, String>>) -> Result<Packed, String> {
    let mut best: Option<Packed> = None;
    for p in packings {
        let p = p?;
        if best.as_ref().is_none_or(|b| p.data.len() < b.data.len()) {
            best = Some(p);
        }
    }
    best.ok_or_else(|| "nothing to choose from".to_string())
}

/// Runs `f` over `items` on all cores, keeping the order.
fn parallel_map<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let chunk = items.len().div_ceil(threads).max(1);
    std::thread::scope(|s| {
        let handles: Vec<_> =
            items.chunks(chunk).map(|c| s.spawn(|| c.iter().map(&f).collect::<Vec<_>>())).collect();
        handles.into_iter().flat_map(|h| h.join().expect("packer thread panicked")).collect()
    })
}

/// Builds the stub around `packed` (in `work`, a scratch directory) and
/// returns the finished executable's bytes.
pub fn build_stub(root: &Path, work: &Path, packed: &Packed, unpacked_len: usize) -> Result<Vec<u8>, String> {
    std::fs::create_dir_all(work).map_err(|e| format!("{}: {e}", work.display()))?;
    let stream = work.join("payload.lzma");
    // Rewrite only on change so cargo's fingerprint stays fresh.
    if std::fs::read(&stream).ok().as_deref() != Some(&packed.data[..]) {
        std::fs::write(&stream, &packed.data).map_err(|e| format!("{}: {e}", stream.display()))?;
    }
    let Props { lc, lp, pb } = packed.method.props;
    let branches = match &packed.method.branches {
        None => "none".to_string(),
        Some(r) => format!("{} {}", r.start, r.end),
    };
    let stub_dir = root.join("packer/stub");
    let target = work.join("target");
    let status = Command::new(std::env::var_os("CARGO").unwrap_or("cargo".into()))
        .current_dir(&stub_dir)
        .args(["build", "--release", "--quiet"])
        .env("CARGO_TARGET_DIR", &target)
        // Absolute addresses are shorter than RIP-relative ones (-64 bytes);
        // set here so that the stub's size does not depend on RUSTFLAGS.
        .env("CARGO_ENCODED_RUSTFLAGS", "-Crelocation-model=static")
        .env_remove("RUSTFLAGS")
        .env("RAYTRO_PACKED", &stream)
        .env("RAYTRO_UNPACKED_LEN", unpacked_len.to_string())
        .env("RAYTRO_LZMA_PROPS", format!("{lc},{lp},{pb}"))
        .env("RAYTRO_BRANCHES", branches)
        .status()
        .map_err(|e| format!("cannot run cargo: {e}"))?;
    if !status.success() {
        return Err("building the unpacker stub failed".into());
    }
    let linked = target.join("release/raytro-unpacker");
    let bytes = std::fs::read(&linked).map_err(|e| format!("{}: {e}", linked.display()))?;
    elf::strip_to_segments(&bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic test data: the top bytes of the engine's seeded generator.
    pub fn noise(len: usize, seed: u64) -> Vec<u8> {
        let mut rng = raytro_engine::test_support::Rng(seed);
        (0..len).map(|_| (rng.next_u64() >> 56) as u8).collect()
    }

    fn text(len: usize) -> Vec<u8> {
        let words = ["sphere ", "plane ", "camera ", "at ", "0.25 ", "ease ", "in-out\n", "light ", "12 "];
        let n = noise(len, 7);
        let mut out = Vec::new();
        let mut i = 0;
        while out.len() < len {
            out.extend_from_slice(words[n[i % len] as usize % words.len()].as_bytes());
            i += 1;
        }
        out.truncate(len);
        out
    }

    fn own_elf() -> Vec<u8> {
        std::fs::read(std::env::current_exe().unwrap()).unwrap()
    }

    const PROPS: Props = Props { lc: 3, lp: 0, pb: 2 };

    fn round_trip(data: &[u8], props: Props) {
        round_trip_with(data, props, Search::DEFAULT);
    }

    fn round_trip_with(data: &[u8], props: Props, search: Search) {
        for end_marker in [false, true] {
            let packed = compress(data, props, search, end_marker).unwrap();
            let mut out = vec![0xAA; data.len()];
            let mut probs = vec![0; lzma::probs_len(props.lc, props.lp)];
            assert_eq!(lzma::decode(&packed, &mut out, &mut probs, props), Ok(()));
            assert!(out == data, "{} bytes, {props:?}, end marker {end_marker}", data.len());
        }
    }

    #[test]
    fn decodes_liblzma_streams() {
        round_trip(&[], PROPS);
        round_trip(&[42], PROPS);
        round_trip(&noise(65536, 1), PROPS);
        round_trip(&vec![0; 65536], PROPS);
        round_trip(&text(65536), PROPS);
        round_trip(&noise(1000, 3).repeat(40), PROPS);
        round_trip(&own_elf(), PROPS);
    }

    #[test]
    fn decodes_every_literal_coder_setting() {
        let data = [text(20000), noise(3000, 9), own_elf()[..30000].to_vec()].concat();
        for (lc, lp, pb) in [(0, 0, 0), (1, 0, 0), (0, 2, 2), (4, 0, 1), (0, 4, 4), (2, 2, 3)] {
            round_trip(&data, Props { lc, lp, pb });
        }
    }

    #[test]
    fn decodes_every_match_finder_setting() {
        let data = [text(20000), own_elf()[..40000].to_vec()].concat();
        for bt in [2, 3, 4] {
            for nice_len in [8, 128, 273] {
                round_trip_with(&data, PROPS, Search { bt, nice_len });
            }
        }
    }

    #[test]
    fn corrupt_input_is_an_error_not_a_crash() {
        let data = own_elf()[..65536].to_vec();
        let packed = compress(&data, PROPS, Search::DEFAULT, false).unwrap();
        let mut out = vec![0; data.len()];
        let mut probs = vec![0; lzma::probs_len(3, 0)];
        let mut decode = |input: &[u8], out: &mut [u8]| lzma::decode(input, out, &mut probs, PROPS);
        // Truncated streams run out of input before the output is full.
        for cut in [0, 1, 4, 5, 100, packed.len() / 2, packed.len() - 8] {
            assert_eq!(decode(&packed[..cut], &mut out), Err(lzma::Corrupt), "cut at {cut}");
        }
        // A stream must start with a zero byte.
        let mut bad = packed.clone();
        bad[0] = 1;
        assert_eq!(decode(&bad, &mut out), Err(lzma::Corrupt));
        // Flipped bits and random streams decode to something or fail, but
        // must never panic, and damage is seen (error or different bytes);
        // the last bytes are left alone, as a flip there may not matter.
        let mut seen = 0;
        for (i, n) in noise(200, 5).chunks(2).enumerate() {
            let mut bad = packed.clone();
            let at = 1 + (i * 97 + n[0] as usize) % (packed.len() * 9 / 10);
            bad[at] ^= 1 << (n[1] % 8);
            if decode(&bad, &mut out).is_err() || out != data {
                seen += 1;
            }
            let mut random = noise(packed.len(), i as u64 + 11);
            random[0] = 0;
            let _ = decode(&random, &mut out);
        }
        assert_eq!(seen, 100);
        // Asking for far more output than the stream holds runs out of
        // input (a few extra bytes may still come from the final flush).
        let mut longer = vec![0; data.len() + 1000];
        assert_eq!(decode(&packed, &mut longer), Err(lzma::Corrupt));
    }

    #[test]
    fn rejects_bad_props() {
        let mut out = [0; 4];
        let mut probs = vec![0; lzma::probs_len(3, 0)];
        let stream = compress(b"abcd", PROPS, Search::DEFAULT, false).unwrap();
        assert!(lzma::decode(&stream, &mut out, &mut probs, Props { lc: 4, lp: 0, pb: 2 }).is_err());
        assert!(lzma::decode(&stream, &mut out, &mut probs[..100], PROPS).is_err());
        assert!(lzma::decode(&stream, &mut out, &mut probs, Props { lc: 3, lp: 0, pb: 5 }).is_err());
    }

    #[test]
    fn branch_filter_is_exactly_invertible() {
        let mut tricky = vec![0xE8; 40];
        tricky.extend([0x0F, 0x85, 0xE8, 0xE9, 0, 0, 0x0F, 0x80, 0xFF, 0xE8, 0, 0xFF, 0xE9, 0xFF, 0xFF]);
        for data in [noise(10000, 4), own_elf(), tricky, vec![0xE9; 7], vec![0x0F; 9], vec![]] {
            let mut x = data.clone();
            calls::encode(&mut x);
            calls::decode(&mut x);
            assert!(x == data);
        }
        // Near displacements become absolute targets; far ones stay.
        let mut x = vec![0x90, 0xE8, 0x10, 0, 0, 0, 0xE9, 0xF0, 0xFF, 0xFF, 0xFF];
        x.extend([0x0F, 0x84, 0, 0, 0, 0, 0xE8, 0x78, 0x56, 0x34, 0x12, 0x90, 0x90]);
        calls::encode(&mut x);
        assert_eq!(x[..11], [0x90, 0xE8, 0x16, 0, 0, 0, 0xE9, 0xFB, 0xFF, 0xFF, 0xFF]);
        assert_eq!(x[11..], [0x0F, 0x84, 17, 0, 0, 0, 0xE8, 0x78, 0x56, 0x34, 0x12, 0x90, 0x90]);
    }

    #[test]
    fn branch_filter_helps_on_code() {
        // The code alone: how much else the test binary holds varies.
        let elf = own_elf();
        let code = elf[code_range(&elf).unwrap()].to_vec();
        let plain = pack_with(&code, &Method { props: PROPS, search: Search::DEFAULT, branches: None }).unwrap();
        let filtered = pack_with(&code, &Method { props: PROPS, search: Search::DEFAULT, branches: Some(0..code.len()) }).unwrap();
        assert!(filtered.data.len() * 100 < plain.data.len() * 99, "{} vs {}", filtered.data.len(), plain.data.len());
    }

    #[test]
    fn candidates_restore_the_payload() {
        let elf = elf::strip_to_segments(&own_elf()).unwrap()[..200_000].to_vec();
        let best = candidates(&elf, 4096..150_000).unwrap();
        assert_eq!(best.len(), 2);
        for p in &best {
            assert_eq!(unpack(p, elf.len()).unwrap(), elf);
            assert!(p.data.len() < elf.len() / 2, "{}", p.method.describe());
        }
    }

    #[test]
    fn packed_shell_runs_with_its_arguments_environment_and_status() {
        let (sh, code) = image(&std::fs::read("/bin/sh").unwrap()).unwrap();
        let root = crate::root();
        let work = root.join("target/xtask-test");
        for (i, packed) in candidates(&sh, code).unwrap().iter().enumerate() {
            let exe = build_stub(&root, &work.join("stub"), packed, sh.len()).unwrap();
            assert!(exe.len() < packed.data.len() + 4096, "stub of {} bytes", exe.len() - packed.data.len());
            let path = work.join(format!("packed-sh-{i}"));
            crate::write_executable(&path, &exe).unwrap();
            let script = r#"echo "$0|$1|$RAYTRO_TEST|$(readlink /proc/$$/exe)"; exit 7"#;
            let out = Command::new(&path)
                .args(["-c", script, "zero", "one two"])
                .env("RAYTRO_TEST", "env ok")
                .output()
                .unwrap();
            assert_eq!(out.status.code(), Some(7), "{}", packed.method.describe());
            // The shell runs from the in-memory file, not from a path on disk.
            let stdout = String::from_utf8_lossy(&out.stdout);
            assert_eq!(stdout, "zero|one two|env ok|/memfd:raytro-64k (deleted)\n");
        }
    }
}
