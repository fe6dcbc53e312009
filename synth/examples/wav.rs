//! Renders a song to a 16-bit stereo WAV file and prints its real-time factor:
//! `cargo run --release -p raytro-synth --example wav -- assets/intro.song out.wav`.

use std::io::Write;
use std::time::Instant;

use raytro_synth::{RATE, Song, Synth, to_i16};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [song_path, wav_path] = &args[..] else {
        eprintln!("usage: wav SONG OUT.wav");
        std::process::exit(2);
    };
    let text =
        std::fs::read_to_string(song_path).unwrap_or_else(|e| fail(&format!("{song_path}: {e}")));
    let song = Song::parse(&text).unwrap_or_else(|e| {
        let found = e.found(&text);
        let found = if found.is_empty() {
            String::new()
        } else {
            format!(" `{found}`")
        };
        fail(&format!(
            "{song_path}:{}:{}: {}{found}",
            e.line, e.column, e.message
        ))
    });
    let frames = song.frames();
    let mut synth = Box::new(std::mem::MaybeUninit::uninit());
    let synth = Synth::init(&mut synth, &song);
    let mut samples = vec![[0.0f32; 2]; frames];
    let start = Instant::now();
    for chunk in samples.chunks_mut(4096) {
        synth.render(chunk);
    }
    let seconds = start.elapsed().as_secs_f64();
    let audio = frames as f64 / RATE as f64;
    eprintln!(
        "{audio:.2} s of audio in {seconds:.3} s: {:.0}x real time",
        audio / seconds
    );

    let mut data = Vec::with_capacity(frames * 4);
    for f in &samples {
        for &x in f {
            data.extend_from_slice(&to_i16(x).to_le_bytes());
        }
    }
    let mut out = Vec::with_capacity(44 + data.len());
    out.extend_from_slice(b"RIFF");
    out.extend_from_slice(&(36 + data.len() as u32).to_le_bytes());
    out.extend_from_slice(b"WAVEfmt ");
    out.extend_from_slice(&16u32.to_le_bytes());
    out.extend_from_slice(&1u16.to_le_bytes());
    out.extend_from_slice(&2u16.to_le_bytes());
    out.extend_from_slice(&RATE.to_le_bytes());
    out.extend_from_slice(&(RATE * 4).to_le_bytes());
    out.extend_from_slice(&4u16.to_le_bytes());
    out.extend_from_slice(&16u16.to_le_bytes());
    out.extend_from_slice(b"data");
    out.extend_from_slice(&(data.len() as u32).to_le_bytes());
    out.extend_from_slice(&data);
    std::fs::File::create(wav_path)
        .and_then(|mut f| f.write_all(&out))
        .unwrap_or_else(|e| fail(&format!("{wav_path}: {e}")));
}

fn fail(message: &str) -> ! {
    eprintln!("error: {message}");
    std::process::exit(1);
}
