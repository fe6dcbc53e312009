//! Packing: the ELF, branch-filtered or not, is compressed by the
//! context-mixing model (`cm`, trying the model variants of
//! [`cm::choices`]), then baked into the unpacker stub; the smallest
//! finished executable wins. Every candidate is decoded again with the
//! stub's own decoder before it is used.

use crate::calls;
use crate::cm;
use crate::elf::{self, Elf};
use std::ops::Range;
use std::path::Path;
use std::process::Command;

/// How the payload is stored: the filter and the model.
#[derive(Clone, Debug, PartialEq)]
pub struct Method {
    pub model: cm::Choice,
    /// The file range that went through the branch filter (the code).
    pub branches: Option<Range<usize>>,
}

impl Method {
    /// Short human-readable form, e.g. `CM 15 contexts ..., branch filter on 0x1120..0x9f20`.
    pub fn describe(&self) -> String {
        let filter = match &self.branches {
            None => "no branch filter".to_string(),
            Some(r) => format!("branch filter on {:#x}..{:#x}", r.start, r.end),
        };
        format!("{}, {filter}", self.model.describe())
    }
}

/// A compressed payload with the method that restores it.
pub struct Packed {
    pub method: Method,
    pub data: Vec<u8>,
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

/// The payload with `branches` filtered.
pub fn filtered(payload: &[u8], branches: &Option<Range<usize>>) -> Vec<u8> {
    let mut filtered = payload.to_vec();
    if let Some(r) = branches {
        calls::encode(&mut filtered[r.clone()]);
    }
    filtered
}

/// Applies `method`'s filter and compresses.
pub fn pack_with(payload: &[u8], method: &Method) -> Packed {
    let data = cm::compress(&filtered(payload, &method.branches), method.model.params());
    Packed { method: method.clone(), data }
}

/// What the stub does: decode, then undo the filter.
pub fn unpack(packed: &Packed, len: usize) -> Vec<u8> {
    let mut out = cm::decompress(&packed.data, len, packed.method.model.params());
    if let Some(r) = &packed.method.branches {
        calls::decode(&mut out[r.clone()]);
    }
    out
}

/// Two packings, without and with the branch filter, each with the model
/// variant that compresses it best. The filter costs stub code, so the
/// caller builds both and keeps the smaller file.
pub fn candidates(payload: &[u8], code: Range<usize>) -> Result<Vec<Packed>, String> {
    let mut tries = Vec::new();
    for branches in [None, Some(code)] {
        for model in cm::choices() {
            tries.push(Method { model, branches: branches.clone() });
        }
    }
    let packed = parallel_map(&tries, |m| pack_with(payload, m));
    let mut all: Vec<Packed> = Vec::new();
    for p in packed {
        match all.iter_mut().find(|b| b.method.branches == p.method.branches) {
            Some(b) if p.data.len() < b.data.len() => *b = p,
            Some(_) => {}
            None => all.push(p),
        }
    }
    let checks = parallel_map(&all, |p| unpack(p, payload.len()) == payload);
    if let Some((p, _)) = all.iter().zip(checks).find(|(_, ok)| !ok) {
        return Err(format!("packed payload does not decode back ({})", p.method.describe()));
    }
    Ok(all)
}

/// Runs `f` over `items` on all cores, keeping the order.
pub fn parallel_map<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let next = std::sync::atomic::AtomicUsize::new(0);
    let mut out: Vec<(usize, R)> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads.min(items.len()))
            .map(|_| {
                s.spawn(|| {
                    let mut done = Vec::new();
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some(item) = items.get(i) else { return done };
                        done.push((i, f(item)));
                    }
                })
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().expect("packer thread panicked")).collect()
    });
    out.sort_by_key(|(i, _)| *i);
    out.into_iter().map(|(_, r)| r).collect()
}

/// Builds the stub around `packed` (in `work`, a scratch directory) and
/// returns the finished executable's bytes.
pub fn build_stub(root: &Path, work: &Path, packed: &Packed, unpacked_len: usize) -> Result<Vec<u8>, String> {
    std::fs::create_dir_all(work).map_err(|e| format!("{}: {e}", work.display()))?;
    let stream = work.join("payload.cm");
    // Rewrite only on change so cargo's fingerprint stays fresh.
    if std::fs::read(&stream).ok().as_deref() != Some(&packed.data[..]) {
        std::fs::write(&stream, &packed.data).map_err(|e| format!("{}: {e}", stream.display()))?;
    }
    let branches = match &packed.method.branches {
        None => "none".to_string(),
        Some(r) => format!("{} {}", r.start, r.end),
    };
    let target = work.join("target");
    let status = Command::new(std::env::var_os("CARGO").unwrap_or("cargo".into()))
        .current_dir(root.join("packer/stub"))
        .args(["build", "--release", "--quiet"])
        .env("CARGO_TARGET_DIR", &target)
        // Absolute addresses are shorter than RIP-relative ones (-64 bytes);
        // set here so that the stub's size does not depend on RUSTFLAGS.
        .env("CARGO_ENCODED_RUSTFLAGS", "-Crelocation-model=static")
        .env_remove("RUSTFLAGS")
        .env("RAYTRO_PACKED", &stream)
        .env("RAYTRO_UNPACKED_LEN", unpacked_len.to_string())
        .env("RAYTRO_MODEL", packed.method.model.to_env())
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
