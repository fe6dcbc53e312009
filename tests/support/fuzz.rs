//! What the fuzz tests of the text formats share (`timeline_input.rs`,
//! `song_input.rs`): the seeded configuration, scratch files, collecting
//! failures into a corpus, the one-line located error, and byte mutations.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use std::path::{Path, PathBuf};

/// Cases per property test: enough to find what the corpus holds, few
/// enough for `cargo test`.
const CASES: u32 = 256;

/// `RAYTRO_FUZZ_CASES=N` runs more cases (`cases` is the default); with
/// `RAYTRO_FUZZ_COLLECT=DIR` the failing inputs are written to DIR instead of
/// failing the test (to grow the corpus).
pub fn config_with(seed: u64, cases: u32) -> Config {
    let cases = std::env::var("RAYTRO_FUZZ_CASES").ok().and_then(|n| n.parse().ok()).unwrap_or(cases);
    Config { cases, rng_seed: RngSeed::Fixed(seed), failure_persistence: None, max_shrink_iters: 2000, ..Config::default() }
}

/// [`config_with`] the default number of cases.
pub fn config(seed: u64) -> Config {
    config_with(seed, CASES)
}

/// A scratch file of this test process.
pub fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("raytro-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// A failure: collected into `RAYTRO_FUZZ_COLLECT` as `KIND-HASH.EXT` (and
/// its message beside it) when that is set, else failed.
pub fn failure(kind: &str, ext: &str, src: &[u8], message: String) -> Result<(), TestCaseError> {
    let Ok(dir) = std::env::var("RAYTRO_FUZZ_COLLECT") else { return Err(TestCaseError::fail(message)) };
    std::fs::create_dir_all(&dir).unwrap();
    let hash = src.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ b as u64).wrapping_mul(0x100_0000_01b3));
    std::fs::write(Path::new(&dir).join(format!("{kind}-{hash:016x}.{ext}")), src).unwrap();
    std::fs::write(Path::new(&dir).join(format!("{kind}-{hash:016x}.txt")), message).unwrap();
    Ok(())
}

/// One line, `PATH:LINE:COLUMN: reason`.
pub fn located(path: &Path, e: &str) -> Result<(), String> {
    let prefix = format!("{}:", path.display());
    let rest = e.strip_prefix(&prefix).ok_or_else(|| format!("error without the file: {e}"))?;
    let mut parts = rest.splitn(3, ':');
    let (line, column) = (parts.next().unwrap_or(""), parts.next().unwrap_or(""));
    let reason = parts.next().unwrap_or("");
    if line.parse::<u32>().is_err() || column.parse::<u32>().is_err() || !reason.starts_with(' ') || reason.trim().is_empty() {
        return Err(format!("error without line and column: {e}"));
    }
    if e.contains('\n') {
        return Err(format!("error of more than one line: {e}"));
    }
    Ok(())
}

/// Byte mutations: flipped bits, interesting bytes and words, deletions and
/// duplications, huge exponents.
pub fn mutation() -> impl Strategy<Value = Vec<(u8, usize, usize, u8)>> {
    prop::collection::vec((0u8..6, any::<usize>(), any::<usize>(), any::<u8>()), 1..6)
}

/// `src` with the mutations `ops` applied; op 2 inserts one of `words`.
pub fn mutate(src: &[u8], ops: &[(u8, usize, usize, u8)], words: &[&[u8]]) -> Vec<u8> {
    let mut out = src.to_vec();
    for &(op, a, b, byte) in ops {
        if out.is_empty() {
            break;
        }
        let i = a % out.len();
        match op {
            0 => out[i] ^= 1 << (byte % 8),
            1 => out[i] = byte,
            2 => {
                let w = words[b % words.len()];
                out.splice(i..i, w.iter().copied());
            }
            3 => {
                let end = (i + b % 64).min(out.len());
                out.drain(i..end);
            }
            4 => {
                let end = (i + b % 256).min(out.len());
                let copy = out[i..end].to_vec();
                out.splice(end..end, copy);
            }
            _ => {
                // A digit made huge: insert an exponent after it.
                if let Some(d) = out[i..].iter().position(u8::is_ascii_digit) {
                    let at = i + d + 1;
                    out.splice(at..at, b"e38".iter().copied());
                }
            }
        }
    }
    out
}
