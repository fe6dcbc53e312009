//! The context-mixing packer's encoder: the stub's model
//! (`packer/stub/src/cm.rs`, compiled here too) driving the arithmetic
//! encoder that mirrors the stub's decoder, and the pack-time choice of
//! the model's contexts and rates for a payload.

pub use crate::cm_model::{decode, Model, Params};
use std::mem::MaybeUninit;

/// A model variant the packer may choose: [`Params`] with owned contexts.
#[derive(Clone, Debug, PartialEq)]
pub struct Choice {
    pub contexts: Vec<u8>,
    pub table_bits: u32,
    pub limit: u32,
    pub rate: i32,
}

/// The contexts found best on the presenter (docs/64k.md has the search):
/// orders 0 to 4, 6 and 8, and sparse masks over the last four bytes.
pub const CONTEXTS: [u8; 15] = [0x00, 0x01, 0x03, 0x07, 0x0F, 0x1F, 0x3F, 0x7F, 0xFF, 0x02, 0x04, 0x05, 0x06, 0x09, 0x0B];

impl Choice {
    /// The model parameters this choice stands for.
    pub fn params(&self) -> Params<'_> {
        Params { contexts: &self.contexts, table_bits: self.table_bits, limit: self.limit, rate: self.rate }
    }

    /// The form the stub's build script reads: `BITS LIMIT RATE C,C,...`.
    pub fn to_env(&self) -> String {
        let contexts: Vec<String> = self.contexts.iter().map(|c| c.to_string()).collect();
        format!("{} {} {} {}", self.table_bits, self.limit, self.rate, contexts.join(","))
    }

    /// Short human-readable form.
    pub fn describe(&self) -> String {
        let contexts: Vec<String> = self.contexts.iter().map(|c| format!("{c:02x}")).collect();
        let (n, bits, limit, rate) = (self.contexts.len(), self.table_bits, self.limit, self.rate);
        format!("CM {n} contexts [{}], 2^{bits} slots each, counter limit {limit}, mixer rate {rate}", contexts.join(" "))
    }
}

/// The variants tried at pack time: the counters' adaptation limit and
/// the mixer's rate around the values best on the presenter.
pub fn choices() -> Vec<Choice> {
    let mut all = Vec::new();
    for limit in [5, 6, 7] {
        for rate in [10, 14] {
            all.push(Choice { contexts: CONTEXTS.to_vec(), table_bits: 20, limit, rate });
        }
    }
    all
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

    const P: Params = Params { contexts: &[0, 1, 3, 7, 15, 0x3f, 0xff, 2, 5], table_bits: 18, limit: 60, rate: 4 };

    #[test]
    fn round_trips_small_inputs() {
        for data in [&b""[..], b"a", b"abcabcabcabc", &[0u8; 1000], &[0xFF; 333]] {
            let packed = compress(data, P);
            assert_eq!(decompress(&packed, data.len(), P), data);
        }
    }
}
