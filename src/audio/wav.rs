//! The intro's whole soundtrack at once, and as a WAV file
//! (`raytro render --audio`).

use raytro_pcm::writer::CHUNK;
use raytro_synth::{to_i16, Song, Synth, RATE};
use std::mem::MaybeUninit;

/// Frames of sound in an intro `duration` seconds long.
pub fn intro_frames(duration: f32) -> u64 {
    (duration as f64 * RATE as f64).round() as u64
}

/// The intro's whole soundtrack, `frames` long: the song from frame 0, cut
/// there or followed by silence.
pub fn soundtrack(song: &Song, frames: u64) -> Vec<[i16; 2]> {
    let mut out = vec![[0i16; 2]; frames as usize];
    let music = song.frames().min(out.len());
    let mut synth = Box::new(MaybeUninit::uninit());
    let synth = Synth::init(&mut synth, song);
    let mut block = [[0.0f32; 2]; CHUNK];
    for part in out[..music].chunks_mut(CHUNK) {
        let block = &mut block[..part.len()];
        synth.render(block);
        for (o, s) in part.iter_mut().zip(block.iter()) {
            *o = [to_i16(s[0]), to_i16(s[1])];
        }
    }
    out
}

/// A 16-bit stereo WAV file of `frames` at [`RATE`].
pub fn wav(frames: &[[i16; 2]]) -> Vec<u8> {
    let data = (frames.len() * 4) as u32;
    let mut out = Vec::with_capacity(44 + data as usize);
    let mut put = |b: &[u8]| out.extend_from_slice(b);
    put(b"RIFF");
    put(&(36 + data).to_le_bytes());
    put(b"WAVEfmt ");
    put(&16u32.to_le_bytes()); // the format chunk's size
    put(&1u16.to_le_bytes()); // integer PCM
    put(&2u16.to_le_bytes()); // channels
    put(&RATE.to_le_bytes());
    put(&(RATE * 4).to_le_bytes()); // bytes per second
    put(&4u16.to_le_bytes()); // bytes per frame
    put(&16u16.to_le_bytes()); // bits per sample
    put(b"data");
    put(&data.to_le_bytes());
    for f in frames {
        put(&f[0].to_le_bytes());
        put(&f[1].to_le_bytes());
    }
    out
}
