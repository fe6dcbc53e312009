//! Packing: the ELF, branch-filtered or not, is compressed by the
//! context-mixing model (`cm`, trying the model variants of
//! [`cm::choices`]), then baked into the unpacker stub; the smallest
//! finished executable wins. Every candidate is decoded again with the
//! stub's own decoder before it is used.

use crate::calls;
use crate::cm;
use crate::parallel::parallel_map;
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

    fn own_elf() -> Vec<u8> {
        std::fs::read(std::env::current_exe().unwrap()).unwrap()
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
        let code = elf[code_range(&elf).unwrap()][..300_000].to_vec();
        let model = cm::choices().remove(0);
        let plain = pack_with(&code, &Method { model: model.clone(), branches: None });
        let filtered = pack_with(&code, &Method { model, branches: Some(0..code.len()) });
        assert!(filtered.data.len() * 100 < plain.data.len() * 99, "{} vs {}", filtered.data.len(), plain.data.len());
    }

    #[test]
    fn candidates_restore_the_payload() {
        let elf = elf::strip_to_segments(&own_elf()).unwrap()[..200_000].to_vec();
        let best = candidates(&elf, 4096..150_000).unwrap();
        assert_eq!(best.len(), 2);
        for p in &best {
            assert_eq!(unpack(p, elf.len()), elf);
            assert!(p.data.len() < elf.len() / 2, "{}", p.method.describe());
        }
    }

    /// The stub, built around a packed /bin/sh, runs it from memory with
    /// its arguments, environment and exit status, and what runs is the
    /// packed image byte for byte (read back through /proc/PID/exe).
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
            let copy = work.join(format!("unpacked-sh-{i}"));
            let script = r#"cat /proc/$$/exe > "$2"; echo "$0|$1|$RAYTRO_TEST|$(readlink /proc/$$/exe)"; exit 7"#;
            let out = Command::new(&path)
                .args(["-c", script, "zero", "one two"])
                .arg(&copy)
                .env("RAYTRO_TEST", "env ok")
                .output()
                .unwrap();
            assert_eq!(out.status.code(), Some(7), "{}", packed.method.describe());
            // The shell runs from the in-memory file, not from a path on disk.
            let stdout = String::from_utf8_lossy(&out.stdout);
            assert_eq!(stdout, "zero|one two|env ok|/memfd:raytro-64k (deleted)\n");
            assert!(std::fs::read(&copy).unwrap() == sh, "the stub unpacked other bytes than it was given");
        }
    }

    /// `target/dist/raytro-64k` unpacks to exactly the presenter it was
    /// built from: the running intro's /proc/PID/exe is read back while it
    /// renders a large frame. Needs `cargo xtask dist` first (as `cargo
    /// xtask test` does).
    #[test]
    fn the_packed_intro_unpacks_to_the_presenter_byte_for_byte() {
        let root = crate::root();
        let (packed, elf) = (root.join("target/dist/raytro-64k"), root.join("target/release/raytro-64k"));
        assert!(packed.exists() && elf.exists(), "build them with `cargo xtask dist` (`cargo xtask test` does)");
        let (image, _) = image(&std::fs::read(&elf).unwrap()).unwrap();
        let mut child = Command::new(&packed)
            .args(["--frame", "40", "4096x4096"])
            .stdout(std::process::Stdio::null())
            .spawn()
            .unwrap();
        let exe = format!("/proc/{}/exe", child.id());
        let start = std::time::Instant::now();
        let running = loop {
            let target = std::fs::read_link(&exe).map(|p| p.display().to_string()).unwrap_or_default();
            if target.starts_with("/memfd:raytro-64k") {
                break std::fs::read(&exe);
            }
            assert!(start.elapsed().as_secs() < 30, "the intro never ran from memory ({target})");
            std::thread::sleep(std::time::Duration::from_millis(5));
        };
        let _ = child.kill();
        let _ = child.wait();
        assert!(running.unwrap() == image, "the running intro differs from {}", elf.display());
    }
}
