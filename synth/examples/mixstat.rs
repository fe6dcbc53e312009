//! The mix measures of a soundtrack WAV (`raytro render --audio FILE`), as
//! `docs/song.md` states its goals: integrated loudness and true peak
//! (ITU-R BS.1770 / EBU R128, the `ebur128` crate), the share of energy
//! below 30 Hz and at 2-6 kHz (Welch: Hann windows of 8192, half
//! overlapping), L/R correlation and balance over 30-90 % of the song, the
//! last 100 ms; and, with a second path, a spectrogram as a PNG.
//!
//! ```text
//! cargo run --release -p raytro-synth --example mixstat -- intro.wav [spectrogram.png]
//! ```

use std::f64::consts::PI;
use std::io::BufWriter;

/// 16-bit stereo PCM from a WAV file: its rate and frames.
fn read_wav(path: &str) -> Result<(u32, Vec<[f64; 2]>), String> {
    let b = std::fs::read(path).map_err(|e| format!("{path}: {e}"))?;
    if b.len() < 12 || &b[..4] != b"RIFF" || &b[8..12] != b"WAVE" {
        return Err(format!("{path}: not a WAV file"));
    }
    let (mut at, mut rate, mut format) = (12, 0, (0u16, 0u16));
    while at + 8 <= b.len() {
        let len = u32::from_le_bytes(b[at + 4..at + 8].try_into().unwrap()) as usize;
        let body = &b[at + 8..(at + 8 + len).min(b.len())];
        match &b[at..at + 4] {
            b"fmt " if body.len() >= 16 => {
                rate = u32::from_le_bytes(body[4..8].try_into().unwrap());
                format = (u16::from_le_bytes([body[2], body[3]]), u16::from_le_bytes([body[14], body[15]]));
            }
            b"data" => {
                if format != (2, 16) {
                    return Err(format!("{path}: want 16-bit stereo, got {} channels of {} bits", format.0, format.1));
                }
                let s = |i: usize| i16::from_le_bytes([body[i], body[i + 1]]) as f64 / 32768.0;
                return Ok((rate, (0..body.len() / 4).map(|f| [s(4 * f), s(4 * f + 2)]).collect()));
            }
            _ => {}
        }
        at += 8 + len + (len & 1);
    }
    Err(format!("{path}: no data"))
}

/// In-place radix-2 FFT of `re`, `im` (length a power of two).
fn fft(re: &mut [f64], im: &mut [f64]) {
    let n = re.len();
    let mut j = 0;
    for i in 1..n {
        let mut bit = n >> 1;
        while j & bit != 0 {
            j ^= bit;
            bit >>= 1;
        }
        j |= bit;
        if i < j {
            re.swap(i, j);
            im.swap(i, j);
        }
    }
    let mut len = 2;
    while len <= n {
        let (wr, wi) = ((2.0 * PI / len as f64).cos(), -(2.0 * PI / len as f64).sin());
        for start in (0..n).step_by(len) {
            let (mut cr, mut ci) = (1.0, 0.0);
            for k in 0..len / 2 {
                let (a, b) = (start + k, start + k + len / 2);
                let (tr, ti) = (re[b] * cr - im[b] * ci, re[b] * ci + im[b] * cr);
                (re[b], im[b]) = (re[a] - tr, im[a] - ti);
                re[a] += tr;
                im[a] += ti;
                (cr, ci) = (cr * wr - ci * wi, cr * wi + ci * wr);
            }
        }
        len <<= 1;
    }
}

/// The power spectrum (bins 0 to n/2) of `n` frames of both channels from `start`, Hann-windowed.
fn power(x: &[[f64; 2]], start: usize, n: usize) -> Vec<f64> {
    let mut p = vec![0.0; n / 2 + 1];
    for c in 0..2 {
        let w = |i: usize| 0.5 - 0.5 * (2.0 * PI * i as f64 / n as f64).cos();
        let mut re: Vec<f64> = (0..n).map(|i| x.get(start + i).map_or(0.0, |f| f[c]) * w(i)).collect();
        let mut im = vec![0.0; n];
        fft(&mut re, &mut im);
        for (k, v) in p.iter_mut().enumerate() {
            *v += re[k] * re[k] + im[k] * im[k];
        }
    }
    p
}

fn db(x: f64) -> f64 {
    20.0 * x.max(1e-12).log10()
}

fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|v| v * v).sum::<f64>() / x.len().max(1) as f64).sqrt()
}

/// Loudness and true peak by EBU R128.
fn loudness(rate: u32, x: &[[f64; 2]]) -> (f64, f64) {
    let mut meter = ebur128::EbuR128::new(2, rate, ebur128::Mode::I | ebur128::Mode::TRUE_PEAK).expect("a stereo meter");
    let pcm: Vec<f64> = x.iter().flatten().copied().collect();
    meter.add_frames_f64(&pcm).expect("frames");
    let lufs = meter.loudness_global().expect("loudness");
    let peak = (0..2).map(|c| meter.true_peak(c).expect("true peak")).fold(0.0, f64::max);
    (lufs, db(peak))
}

/// The share (percent) of the energy below 30 Hz and at 2-6 kHz.
fn bands(rate: u32, x: &[[f64; 2]]) -> (f64, f64) {
    const N: usize = 8192;
    let mut total = vec![0.0; N / 2 + 1];
    for start in (0..x.len().saturating_sub(N) + 1).step_by(N / 2) {
        for (t, p) in total.iter_mut().zip(power(x, start, N)) {
            *t += p;
        }
    }
    let hz = |k: usize| k as f64 * rate as f64 / N as f64;
    let sum: f64 = total.iter().sum();
    let share = |lo: f64, hi: f64| 100.0 * total.iter().enumerate().filter(|(k, _)| (lo..hi).contains(&hz(*k))).map(|(_, p)| p).sum::<f64>() / sum;
    (share(0.0, 30.0), share(2000.0, 6000.0))
}

/// L/R correlation and balance (dB, left over right) of `x`.
fn stereo(x: &[[f64; 2]]) -> (f64, f64) {
    let (l, r): (Vec<f64>, Vec<f64>) = x.iter().map(|f| (f[0], f[1])).unzip();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (ml, mr) = (mean(&l), mean(&r));
    let (mut lr, mut ll, mut rr) = (0.0, 0.0, 0.0);
    for (a, b) in l.iter().zip(&r) {
        lr += (a - ml) * (b - mr);
        ll += (a - ml) * (a - ml);
        rr += (b - mr) * (b - mr);
    }
    (lr / (ll * rr).sqrt(), db(rms(&l)) - db(rms(&r)))
}

/// A spectrogram: time across, 20 Hz to 20 kHz up on a log scale, -100 to 0 dB.
fn spectrogram(rate: u32, x: &[[f64; 2]], path: &str) -> Result<(), String> {
    const N: usize = 4096;
    let (width, height) = (960usize, 360usize);
    let mut img = vec![0u8; width * height * 3];
    let scale = 1.0 / (N as f64 * N as f64 * 0.25);
    for col in 0..width {
        let p = power(x, col * x.len().saturating_sub(N) / width, N);
        for row in 0..height {
            let hz = 20.0 * 1000f64.powf(1.0 - row as f64 / (height - 1) as f64);
            let k = ((hz * N as f64 / rate as f64).round() as usize).min(N / 2);
            let level = ((10.0 * (p[k] * scale).max(1e-14).log10() + 100.0) / 100.0).clamp(0.0, 1.0);
            let i = (row * width + col) * 3;
            // Dark blue through magenta to yellow.
            img[i..i + 3].copy_from_slice(&[(255.0 * level.sqrt()) as u8, (255.0 * level * level) as u8, (255.0 * (0.4 + 0.6 * level) * (1.0 - level)) as u8]);
        }
    }
    let file = std::fs::File::create(path).map_err(|e| format!("{path}: {e}"))?;
    let mut enc = png::Encoder::new(BufWriter::new(file), width as u32, height as u32);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.write_header().and_then(|mut w| w.write_image_data(&img)).map_err(|e| format!("{path}: {e}"))
}

/// A level in dBFS, or silence when every sample is 0.
fn last(rms: f64) -> String {
    if rms == 0.0 { "silence (every sample 0)".to_string() } else { format!("{:.1} dBFS", db(rms)) }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(wav) = args.first() else {
        eprintln!("usage: mixstat FILE.wav [SPECTROGRAM.png]");
        std::process::exit(2);
    };
    let (rate, x) = read_wav(wav).unwrap_or_else(|e| {
        eprintln!("mixstat: {e}");
        std::process::exit(2)
    });
    let (lufs, peak) = loudness(rate, &x);
    let (low, presence) = bands(rate, &x);
    let main = &x[x.len() * 3 / 10..x.len() * 9 / 10];
    let (corr, balance) = stereo(main);
    let tail: Vec<f64> = x[x.len() - rate as usize / 10..].iter().flatten().copied().collect();
    let rows = [
        ("integrated loudness", format!("{lufs:.2} LUFS"), (-15.5..=-12.5).contains(&lufs), "-14 ± 1.5 LUFS"),
        ("true peak", format!("{peak:.2} dBTP"), peak <= -1.0, "≤ -1 dBTP"),
        ("energy below 30 Hz", format!("{low:.2} %"), low <= 1.5, "≤ 1.5 %"),
        ("energy at 2-6 kHz", format!("{presence:.2} %"), presence >= 4.0, "≥ 4 %"),
        ("L/R correlation, 30-90 %", format!("{corr:.3}"), corr <= 0.8, "≤ 0.8"),
        ("balance, 30-90 %", format!("{balance:+.2} dB"), balance.abs() <= 0.5, "within 0.5 dB"),
        ("last 100 ms", last(rms(&tail)), db(rms(&tail)) <= -50.0, "≤ -50 dBFS"),
    ];
    println!("| measure | {wav} | goal | met |\n|---|---|---|---|");
    for (name, value, met, goal) in rows {
        println!("| {name} | {value} | {goal} | {} |", if met { "yes" } else { "no" });
    }
    if let Some(png) = args.get(1) {
        spectrogram(rate, &x, png).unwrap_or_else(|e| {
            eprintln!("mixstat: {e}");
            std::process::exit(1)
        });
    }
}
