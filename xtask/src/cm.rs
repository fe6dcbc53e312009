//! The context-mixing packer's encoder: the stub's model
//! (`packer/stub/src/cm.rs`, compiled here too) driving the arithmetic
//! encoder that mirrors the stub's decoder, and the pack-time choice of
//! the model's contexts and rates for a payload.

pub use crate::cm_model::{decode, Model, Params, MAX_CONTEXTS};
use std::mem::MaybeUninit;

/// A model variant the packer may choose: [`Params`] with owned contexts.
#[derive(Clone, Debug, PartialEq)]
pub struct Choice {
    pub contexts: Vec<u8>,
    pub mixers: Vec<u8>,
    pub table_bits: u32,
    pub limit: u32,
    pub rate: i32,
}

/// The contexts found best on the presenter by a greedy search (`cargo
/// xtask cm-search`, docs/64k.md): orders 0 to 4, 6 and 8, and sparse
/// masks (bit `j`: the byte `j + 1` back).
pub const CONTEXTS: [u8; 19] =
    [0x00, 0x01, 0x03, 0x07, 0x0F, 0x1F, 0x3F, 0x7F, 0xFF, 0x02, 0x04, 0x05, 0x06, 0x09, 0x0B, 0xC1, 0x88, 0x31, 0x0C];

/// The mixers' weight-set selectors: the current byte's bits, and each of
/// the last three bytes.
pub const MIXERS: [u8; 4] = [0, 1, 2, 3];

impl Choice {
    /// The model parameters this choice stands for.
    pub fn params(&self) -> Params<'_> {
        Params { contexts: &self.contexts, mixers: &self.mixers, table_bits: self.table_bits, limit: self.limit, rate: self.rate }
    }

    /// The form the stub's build script reads: `BITS LIMIT RATE C,C,... M,M,...`.
    pub fn to_env(&self) -> String {
        let list = |v: &[u8]| v.iter().map(|c| c.to_string()).collect::<Vec<_>>().join(",");
        format!("{} {} {} {} {}", self.table_bits, self.limit, self.rate, list(&self.contexts), list(&self.mixers))
    }

    /// Short human-readable form.
    pub fn describe(&self) -> String {
        let contexts: Vec<String> = self.contexts.iter().map(|c| format!("{c:02x}")).collect();
        let (n, bits, limit, rate) = (self.contexts.len(), self.table_bits, self.limit, self.rate);
        let mixers = self.mixers.iter().map(|m| if *m == 0 { "bits".into() } else { format!("byte {m}") });
        let mixers = mixers.collect::<Vec<_>>().join(", ");
        format!("CM {n} contexts [{}], 2^{bits} slots each, counter limit {limit}; mixers by {mixers}, rate {rate}", contexts.join(" "))
    }
}

/// The variants tried at pack time: the counters' adaptation limit and
/// the mixer's rate around the values best on the presenter.
pub fn choices() -> Vec<Choice> {
    let mut all = Vec::new();
    for limit in [4, 5] {
        for rate in [10, 12] {
            all.push(Choice { contexts: CONTEXTS.to_vec(), mixers: MIXERS.to_vec(), table_bits: 19, limit, rate });
        }
    }
    all
}

/// Greedy search for the contexts of `data`, from [`CONTEXTS`]: each round
/// tries adding every mask of up to three bytes (and a few denser ones) and
/// removing each context, keeps the best change while it saves over 40
/// bytes, and prints it. At 2^18 slots per context, for speed.
pub fn search(data: &[u8]) {
    let base = choices().remove(0);
    let size = |contexts: &Vec<u8>| compress(data, Params { contexts, table_bits: 18, ..base.params() }).len();
    let mut set = CONTEXTS.to_vec();
    let mut best = size(&set);
    println!("start: {best} bytes with {set:02x?}");
    let dense = [0x0F, 0x1E, 0x1F, 0x33, 0x3E, 0x3F, 0x55, 0x77, 0x7E, 0x7F, 0xAA, 0xBB, 0xDD, 0xEE, 0xF0, 0xF8, 0xFC, 0xFE, 0xFF];
    let pool: Vec<u8> = (0..=255u8).filter(|m| m.count_ones() <= 3 || dense.contains(m)).collect();
    loop {
        let mut tries: Vec<Vec<u8>> = Vec::new();
        for &c in pool.iter().filter(|c| !set.contains(c) && set.len() < MAX_CONTEXTS) {
            tries.push([&set[..], &[c]].concat());
        }
        for i in 0..set.len() {
            let mut fewer = set.clone();
            fewer.remove(i);
            tries.push(fewer);
        }
        let sizes = crate::parallel::parallel_map(&tries, size);
        let Some((i, &n)) = sizes.iter().enumerate().min_by_key(|(_, n)| **n) else { return };
        println!("best change: {n} bytes with {:02x?}", tries[i]);
        if n + 40 > best {
            return;
        }
        (best, set) = (n, tries[i].clone());
    }
}

/// A fresh model over fresh counters, on the heap (it is several MB).
pub fn with_model<R>(params: Params, f: impl FnOnce(&mut Model) -> R) -> R {
    let mut slots = vec![0u32; params.slots()];
    let mut state: Box<MaybeUninit<Model>> = Box::new_uninit();
    f(Model::init(&mut state, params, &mut slots))
}

/// Compresses `data`; [`decode`] with a fresh model of the same `params`
/// restores it.
pub fn compress(data: &[u8], params: Params) -> Vec<u8> {
    with_model(params, |model| {
        let (mut low, mut high) = (0u32, u32::MAX);
        let mut out = Vec::with_capacity(data.len() / 2);
        for &byte in data {
            for k in (0..8).rev() {
                let bit = (byte >> k & 1) as u32;
                let mid = low + ((high - low) >> 12) * model.p();
                if bit == 1 { high = mid } else { low = mid + 1 }
                model.update(bit);
                while (low ^ high) >> 24 == 0 {
                    out.push((high >> 24) as u8);
                    low <<= 8;
                    high = high << 8 | 0xFF;
                }
            }
        }
        // Any value in [low, high] ends the stream; the decoder reads zeros
        // past the end, so the one with the most trailing zero bytes is
        // taken and those bytes are left out.
        let end = if low & 0xFF_FFFF == 0 { low } else { (low | 0xFF_FFFF) + 1 };
        out.extend_from_slice(&end.to_be_bytes());
        while out.last() == Some(&0) {
            out.pop();
        }
        out
    })
}

/// Decodes with a fresh model (what the stub does).
pub fn decompress(packed: &[u8], len: usize, params: Params) -> Vec<u8> {
    let mut out = vec![0; len];
    with_model(params, |model| decode(packed, &mut out, model));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noise(len: usize, seed: u64) -> Vec<u8> {
        let mut rng = raytro_engine::test_support::Rng(seed);
        (0..len).map(|_| (rng.next_u64() >> 56) as u8).collect()
    }

    /// Text from a small vocabulary, picked at random: repetitive but not periodic.
    fn text(len: usize) -> Vec<u8> {
        let words = ["sphere ", "plane ", "camera ", "at ", "0.25 ", "ease ", "in-out\n", "light ", "12 ", "the "];
        let mut out = Vec::new();
        for n in noise(len, 7) {
            if out.len() >= len {
                break;
            }
            out.extend_from_slice(words[n as usize % words.len()].as_bytes());
        }
        out.truncate(len);
        out
    }

    fn round_trip(name: &str, data: &[u8], params: Params) -> usize {
        let packed = compress(data, params);
        assert!(decompress(&packed, data.len(), params) == data, "{name}: {} bytes do not round-trip", data.len());
        packed.len()
    }

    #[test]
    fn round_trips_small_and_degenerate_inputs() {
        let p = choices()[0].clone();
        assert_eq!(round_trip("empty", b"", p.params()), 0);
        assert!(round_trip("one byte", b"a", p.params()) <= 2);
        round_trip("0xFF", &[0xFF], p.params());
        round_trip("short", b"abcabcabcabc", p.params());
        // 100 KB of zeros cost next to nothing; random bytes barely grow.
        assert!(round_trip("zeros", &vec![0; 100_000], p.params()) < 100);
        let random = noise(200_000, 3);
        assert!(round_trip("random", &random, p.params()) < random.len() + random.len() / 50);
    }

    #[test]
    fn round_trips_a_mebibyte_of_text_and_a_second_elf() {
        let p = choices()[0].clone();
        let t = text(1 << 20);
        assert!(round_trip("text", &t, p.params()) < t.len() / 5);
        let ls = std::fs::read("/bin/ls").unwrap();
        assert!(round_trip("/bin/ls", &ls, p.params()) < ls.len() / 2);
    }

    #[test]
    fn round_trips_with_few_or_many_contexts_and_mixers() {
        let data = [text(30_000), noise(2_000, 5), std::fs::read("/bin/ls").unwrap()[..40_000].to_vec()].concat();
        let all: Vec<u8> = (0..MAX_CONTEXTS as u8).map(|c| c.wrapping_mul(37)).collect();
        for (contexts, mixers, table_bits) in [(&[][..], &[][..], 4), (&[0][..], &[0][..], 4), (&all[..], &[0, 1, 2, 8][..], 12)] {
            let params = Params { contexts, mixers, table_bits, limit: 255, rate: 1 };
            round_trip("mixed", &data, params);
        }
    }

    /// The real payload, as `cargo xtask dist` packs it (it builds it first).
    #[test]
    fn round_trips_the_presenter() {
        let elf = crate::root().join("target/release/raytro-64k");
        let elf = std::fs::read(&elf).unwrap_or_else(|e| panic!("{}: {e}: build it with `cargo xtask dist`", elf.display()));
        let (image, code) = crate::pack::image(&elf).unwrap();
        let filtered = crate::pack::filtered(&image, &Some(code));
        let p = choices()[0].clone();
        assert!(round_trip("presenter", &filtered, p.params()) < image.len() * 2 / 5);
    }

    #[test]
    fn damaged_streams_decode_without_panicking() {
        let p = choices()[0].clone();
        let data = text(20_000);
        let packed = compress(&data, p.params());
        for cut in [0, 1, 5, packed.len() / 2] {
            assert!(decompress(&packed[..cut], data.len(), p.params()) != data, "cut at {cut}");
        }
        let mut flipped = packed.clone();
        flipped[packed.len() / 3] ^= 4;
        assert!(decompress(&flipped, data.len(), p.params()) != data);
        assert_eq!(decompress(&noise(5000, 9), 30_000, p.params()).len(), 30_000);
    }
}
