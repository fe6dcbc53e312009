//! Context-mixing model and decoder of the packed intro.
//!
//! The payload is coded one bit at a time, most significant first. Each
//! context model hashes some of the last eight bytes (a byte mask, so sparse
//! contexts come free) with the bits of the current byte seen so far into
//! its own table of adaptive counters; the counters' predictions are mixed
//! in the logistic domain by a few online mixers (weights trained on the
//! coding error, each picking its weight set by one context) whose outputs
//! are averaged, refined by an SSE stage on the partial byte, and drive a
//! carryless 32-bit binary arithmetic coder. The approach is
//! the one of PAQ and lpaq (M. Mahoney) and of Crinkler's masked contexts;
//! the code is the project's own.
//!
//! This file is compiled into the unpacker stub (`no_std`, decoding) and
//! into the xtask (encoding, tests), so both run the same model arithmetic:
//! integers only, so the two agree bit for bit.

/// Most context models a model may have.
pub const MAX_CONTEXTS: usize = 24;
/// Most mixers a model may have.
pub const MAX_MIXERS: usize = 4;
/// A mixer's inputs: one per context and a bias (after them).
const INPUTS: usize = MAX_CONTEXTS + 1;
/// Slots of one hash line: the 15 partial-nibble states (index 0 unused).
const LINE: usize = 16;

/// Which contexts and rates the packer chose for a payload.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Params<'a> {
    /// One context model per entry: bit `j` selects the byte `j + 1` back.
    pub contexts: &'a [u8],
    /// One mixer per entry, by what selects its weight set: 0 the bits of
    /// the current byte so far, `k` the byte `k` back. Their outputs are
    /// averaged.
    pub mixers: &'a [u8],
    /// log2 of the slots per context model.
    pub table_bits: u32,
    /// Counters adapt at 1/(n + 1.5) until `n` reaches this (at most 255).
    pub limit: u32,
    /// Mixer learning rate.
    pub rate: i32,
}

impl Params<'_> {
    /// Slots in the shared counter table for these parameters.
    pub const fn slots(&self) -> usize {
        self.contexts.len() << self.table_bits
    }
}

/// The logistic function 4096 / (1 + e^-x) at x = -8, -7.5, ... 8.
const SQUASH: [i32; 33] = [
    1, 2, 4, 6, 10, 17, 27, 45, 74, 120, 194, 311, 488, 747, 1102, 1546, 2048, 2550, 2994, 3349, 3608, 3785, 3902,
    3976, 4022, 4051, 4069, 4079, 4086, 4090, 4092, 4094, 4095,
];

/// P(1) in 12 bits from a logit in 1/256 units (±2047), interpolated.
fn squash(x: i32) -> i32 {
    let x = x.clamp(-2047, 2047);
    let (i, w) = (((x >> 7) + 16) as usize, x & 127);
    (SQUASH[i] * (128 - w) + SQUASH[i + 1] * w + 64) >> 7
}

/// The model's state: counters, mixer weights, the SSE table and the
/// byte history. Tables are sized for [`MAX_CONTEXTS`] and [`MAX_MIXERS`]
/// so that the state needs no allocator; the counters live in the
/// caller's zeroed slice.
pub struct Model<'a> {
    params: Params<'a>,
    slots: &'a mut [u32],
    /// Logit of each 12-bit probability, the inverse of `squash`.
    stretch: [i16; 4096],
    rates: [u16; 256],
    /// Per mixer, 256 weight sets of one weight per input.
    weights: [[[i32; INPUTS]; 256]; MAX_MIXERS],
    /// SSE: 33 buckets by logit, for each partial byte.
    sse: [[u16; 33]; 256],
    masks: [u64; MAX_CONTEXTS],
    /// Per context: hash of the masked history, then of the line's nibble.
    hashes: [u64; MAX_CONTEXTS],
    lines: [usize; MAX_CONTEXTS],
    checks: [u8; MAX_CONTEXTS],
    inputs: [i32; INPUTS],
    /// Per mixer: the weight set of this bit and its output (a logit).
    selected: [usize; MAX_MIXERS],
    mixed: [i32; MAX_MIXERS],
    /// The last eight bytes, the latest in the low byte.
    history: u64,
    /// The current byte's bits so far behind a leading 1.
    partial: u32,
    /// 1 / mixers in 16 bits.
    average: u32,
    sse_at: usize,
    sse_w: i32,
    p: i32,
}

impl<'a> Model<'a> {
    /// Fills `model` in place (it is too large to move around cheaply) for
    /// `params`; `slots` must hold [`Params::slots`] zeros.
    pub fn init<'m>(model: &'m mut core::mem::MaybeUninit<Model<'a>>, params: Params<'a>, slots: &'a mut [u32]) -> &'m mut Model<'a> {
        // What makes every index of `at` in range: a line of 16 slots fits
        // a context's table, and every context has its table.
        let (bits, contexts, mixers) = (params.table_bits, params.contexts.len(), params.mixers.len());
        assert!((4..32).contains(&bits) && slots.len() >= params.slots() && contexts <= MAX_CONTEXTS && mixers <= MAX_MIXERS);
        // SAFETY: every field is an integer array or a reference; the
        // references are written before use and the rest is zeroed.
        let m = unsafe {
            core::ptr::write_bytes(model.as_mut_ptr(), 0, 1);
            let p = model.as_mut_ptr();
            core::ptr::addr_of_mut!((*p).params).write(params);
            core::ptr::addr_of_mut!((*p).slots).write(slots);
            &mut *p
        };
        // stretch(p) is the least logit that squashes to p or more.
        let mut x = -2047;
        for (p, s) in m.stretch.iter_mut().enumerate() {
            while x < 2047 && squash(x) < p as i32 {
                x += 1;
            }
            *s = x as i16;
        }
        for (n, r) in m.rates.iter_mut().enumerate() {
            *r = (131072 / (2 * n as u32 + 3)) as u16;
        }
        m.weights.as_flattened_mut().as_flattened_mut().fill((1 << 16) / 4);
        for row in m.sse.iter_mut() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = (squash((j as i32 - 16) * 128) * 16) as u16;
            }
        }
        for (mask, &c) in m.masks.iter_mut().zip(params.contexts) {
            for j in 0..8 {
                if c >> j & 1 == 1 {
                    *mask |= 0xFF << (8 * j);
                }
            }
        }
        m.average = 65536 / (params.mixers.len() as u32).max(1);
        m.partial = 1;
        m.next_byte();
        m.predict();
        m
    }

    /// The probability that the next bit is 1, in 12 bits (1..4095).
    pub fn p(&self) -> u32 {
        self.p as u32
    }

    /// Learns the coded bit and predicts the next one.
    pub fn update(&mut self, bit: u32) {
        let nib = self.nibble();
        let target = (bit as i32) << 16;
        for i in 0..self.contexts() {
            let (line, check) = (self.lines[i], self.checks[i]);
            let s = at_mut(self.slots, line + nib);
            let (p, count) = counter(*s, check);
            let p = p + (((target - p) * self.rates[count as usize & 255] as i32) >> 16);
            let count = (count + 1).min(self.params.limit);
            *s = (p as u32) << 16 | (check as u32) << 8 | count;
        }
        let n = self.contexts();
        for j in 0..self.params.mixers.len().min(MAX_MIXERS) {
            let err = ((bit as i32) << 12) - squash(self.mixed[j]);
            for (w, x) in self.weights[j][self.selected[j] & 255].iter_mut().zip(&self.inputs[..=n]) {
                *w += (x * err * self.params.rate) >> 14;
            }
        }
        for j in [self.sse_at, self.sse_at + 1] {
            let v = at_mut(self.sse.as_flattened_mut(), j);
            *v = (*v as i32 + ((target - *v as i32) >> 6)) as u16;
        }
        self.partial = self.partial << 1 | bit;
        if self.partial >= 256 {
            self.history = self.history << 8 | (self.partial & 0xFF) as u64;
            self.partial = 1;
            self.next_byte();
        } else if self.partial == 16 + (self.partial & 15) {
            self.next_nibble();
        }
        self.predict();
    }

    /// How many context models there are.
    fn contexts(&self) -> usize {
        self.params.contexts.len().min(MAX_CONTEXTS)
    }

    /// The current state's index within a line (1..15): the nibble's bits
    /// so far behind a leading 1.
    fn nibble(&self) -> usize {
        let p = self.partial as usize;
        if p < 16 {
            p
        } else {
            let k = p.ilog2() - 4;
            1 << k | p & ((1 << k) - 1)
        }
    }

    fn next_byte(&mut self) {
        for i in 0..self.contexts() {
            let h = (self.history & self.masks[i]).wrapping_add(i as u64 + 1);
            self.hashes[i] = h.wrapping_mul(0x9E37_79B9_7F4A_7C15);
        }
        self.next_nibble();
    }

    fn next_nibble(&mut self) {
        let bits = self.params.table_bits;
        for i in 0..self.contexts() {
            let h = (self.hashes[i] ^ self.partial as u64).wrapping_mul(0xD6E8_FEB8_6659_FD93);
            self.lines[i] = (i << bits) + ((h >> (64 - bits)) as usize & !(LINE - 1));
            self.checks[i] = (h >> 8) as u8;
        }
    }

    fn predict(&mut self) {
        let nib = self.nibble();
        for i in 0..self.contexts() {
            let (p, _) = counter(*at(self.slots, self.lines[i] + nib), self.checks[i]);
            self.inputs[i] = self.stretch[(p >> 4) as usize & 4095] as i32;
        }
        let n = self.contexts();
        self.inputs[n] = 256;
        let mut sum = 0;
        for j in 0..self.params.mixers.len().min(MAX_MIXERS) {
            let by = self.params.mixers[j] as u32;
            let set = if by == 0 { self.partial as usize } else { (self.history >> ((8 * by - 8) & 63)) as usize } & 255;
            self.selected[j] = set;
            let dot: i64 = self.weights[j][set].iter().zip(&self.inputs[..=n]).map(|(&w, &x)| w as i64 * x as i64).sum();
            self.mixed[j] = (dot >> 16).clamp(-2047, 2047) as i32;
            sum += self.mixed[j];
        }
        let mixed = (sum * self.average as i32) >> 16;
        let st = mixed + 2048;
        self.sse_w = st & 127;
        self.sse_at = (self.partial as usize & 255) * 33 + (st >> 7) as usize;
        let t = self.sse.as_flattened();
        let refined = (*at(t, self.sse_at) as i32 * (128 - self.sse_w) + *at(t, self.sse_at + 1) as i32 * self.sse_w) >> 11;
        self.p = ((squash(mixed) + 3 * refined) >> 2).clamp(1, 4095);
    }
}

/// `s[i]`, for an index in range by construction: checked in the xtask
/// (whose tests would catch a bad one), trusted in the stub, where a check
/// costs code and can never fail.
#[inline(always)]
fn at<T>(s: &[T], i: usize) -> &T {
    if super::CHECKED {
        &s[i]
    } else {
        // SAFETY: the callers' indices are in range by construction (lines
        // lie within the slots `init` checked, SSE buckets within the table).
        unsafe { s.get_unchecked(i) }
    }
}

/// `&mut s[i]`, as [`at`].
#[inline(always)]
fn at_mut<T>(s: &mut [T], i: usize) -> &mut T {
    if super::CHECKED {
        &mut s[i]
    } else {
        // SAFETY: as in `at`.
        unsafe { s.get_unchecked_mut(i) }
    }
}

/// A slot's probability (16 bits) and count; a slot of another context
/// (its check byte differs) or a fresh one reads as one half, never seen.
#[inline(always)]
fn counter(slot: u32, check: u8) -> (i32, u32) {
    if slot & 0xFF == 0 || (slot >> 8) as u8 != check { (1 << 15, 0) } else { ((slot >> 16) as i32, slot & 0xFF) }
}

/// Decodes `input` into all of `out` with `model` (fresh). A damaged or
/// short stream decodes to wrong bytes (reads past its end are zeros),
/// never to a panic or a hang.
pub fn decode(input: &[u8], out: &mut [u8], model: &mut Model) {
    let byte = |i: usize| input.get(i).copied().unwrap_or(0) as u32;
    let (mut low, mut high, mut x) = (0u32, u32::MAX, 0u32);
    let mut next = 0;
    while next < 4 {
        x = x << 8 | byte(next);
        next += 1;
    }
    for o in out.iter_mut() {
        for _ in 0..8 {
            let mid = low + ((high - low) >> 12) * model.p();
            let bit = (x <= mid) as u32;
            if bit == 1 { high = mid } else { low = mid + 1 }
            model.update(bit);
            while (low ^ high) >> 24 == 0 {
                low <<= 8;
                high = high << 8 | 0xFF;
                x = x << 8 | byte(next);
                next += 1;
            }
        }
        *o = model.history as u8;
    }
}
