//! The synthesiser's sound: pitch, envelopes, the filter, and that random
//! patches stay finite and within full scale.

use raytro_engine::test_support::Rng;
use raytro_synth::{RATE, Song, Synth};

fn parse(src: &str) -> Song {
    Song::parse(src).unwrap_or_else(|e| {
        panic!(
            "{}:{}: {} `{}`\n{src}",
            e.line,
            e.column,
            e.message,
            e.found(src)
        )
    })
}

fn render(song: &Song, frames: usize) -> Vec<[f32; 2]> {
    let mut slot = Box::new(std::mem::MaybeUninit::uninit());
    let synth = Synth::init(&mut slot, song);
    let mut out = vec![[0.0f32; 2]; frames];
    synth.render(&mut out);
    out
}

/// A song of one patch playing one held note from the start for `steps` sixteenths.
fn one_note(patch: &str, note: &str, steps: usize) -> String {
    let held = " _".repeat(steps - 1);
    format!("pulse t\npatch p\n{patch}\npattern a\n  {note}{held} .\ntrack t p\n  0 a\n")
}

/// The amplitude of frequency `f` in `x` (Hann-windowed DFT, normalised so a
/// sine of amplitude 1 gives 1).
fn amplitude(x: &[f32], f: f64) -> f64 {
    let n = x.len() as f64;
    let (mut re, mut im) = (0.0f64, 0.0f64);
    for (i, &v) in x.iter().enumerate() {
        let w = 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / n).cos();
        let a = 2.0 * std::f64::consts::PI * f * i as f64 / RATE as f64;
        re += w * v as f64 * a.cos();
        im += w * v as f64 * a.sin();
    }
    4.0 * (re * re + im * im).sqrt() / n
}

fn left(x: &[[f32; 2]]) -> Vec<f32> {
    x.iter().map(|f| f[0]).collect()
}

fn midi_hz(midi: i32) -> f64 {
    440.0 * 2f64.powf((midi - 69) as f64 / 12.0)
}

#[test]
fn a_note_sounds_at_its_pitch() {
    // (patch, note, MIDI number): the DFT's peak within 1 Hz of the note.
    for (wave, note, midi) in [
        ("saw", "A4", 69),
        ("sine", "C3", 48),
        ("square", "F#5", 78),
        ("triangle", "E2", 40),
    ] {
        let song = parse(&one_note(
            &format!("  wave {wave}\n  env 0.01 0 1 0.01"),
            note,
            24,
        ));
        let x = left(&render(&song, RATE as usize * 3));
        let x = &x[RATE as usize / 2..RATE as usize * 5 / 2];
        let want = midi_hz(midi);
        // A coarse scan 20 Hz either side, then a fine one around its peak.
        let peak = |from: f64, to: f64, step: f64| {
            let mut best = (from, 0.0);
            let mut f = from;
            while f <= to {
                let a = amplitude(x, f);
                if a > best.1 {
                    best = (f, a);
                }
                f += step;
            }
            best
        };
        let coarse = peak(want - 20.0, want + 20.0, 0.5);
        let best = peak(coarse.0 - 0.5, coarse.0 + 0.5, 0.01);
        assert!(
            (best.0 - want).abs() < 1.0,
            "{wave} {note}: peak at {:.2} Hz, want {want:.2} Hz",
            best.0
        );
    }
}

#[test]
fn the_key_and_a_transposition_set_the_pitch() {
    let src = "patch p\n  wave sine\n  key A3\n  env 0.01 0 1 0.01\npattern a\n  X _ _ _ _ _ _ _ _ _ _ _ _ _ _ _\ntrack t p\n  0 a+7\n";
    let x = left(&render(&parse(src), RATE as usize * 2));
    let x = &x[RATE as usize / 4..RATE as usize * 7 / 4];
    let want = midi_hz(57 + 7);
    assert!(
        amplitude(x, want) > 20.0 * amplitude(x, midi_hz(57)),
        "no E4 from key A3 + 7"
    );
}

/// Envelope 0.1 s attack, 0.2 s decay to 0.5, 0.3 s release; the note is held 8 steps (1 s).
const ENV: &str = "  wave square\n  env 0.1 0.2 0.5 0.3\n  gain 0.5";

#[test]
fn the_envelope_reaches_its_levels_at_the_stated_times() {
    let song = parse(&one_note(ENV, "A6", 8));
    // (time, level): the end of the attack, the end of the decay, the
    // sustain, halfway through the release, its end; halfway up and down.
    for (t, want) in [
        (0.0, 0.0),
        (0.05, 0.5),
        (0.1, 1.0),
        (0.2, 0.625),
        (0.3, 0.5),
        (0.9, 0.5),
        (1.0, 0.5),
        (1.15, 0.125),
        (1.3, 0.0),
        (2.0, 0.0),
    ] {
        let got = song.pulse(t);
        assert!((got - want).abs() < 1e-3, "pulse({t}) = {got}, want {want}");
    }
}

#[test]
fn the_rendered_amplitude_follows_the_envelope() {
    // A square wave of amplitude 1 at the centre: |x| = level · gain · √½,
    // away from the wave's edges.
    let song = parse(&one_note(ENV, "A6", 8));
    let x = left(&render(&song, RATE as usize * 2));
    let scale = 0.5 * std::f32::consts::FRAC_1_SQRT_2;
    for t in [0.05f32, 0.1, 0.2, 0.3, 0.6, 1.0, 1.1, 1.2] {
        let n = (t * RATE as f32) as usize;
        let want = song.pulse(n as f32 / RATE as f32) * scale;
        // The samples near n that are not next to a sign change.
        let near: Vec<f32> = (n - 10..n + 10)
            .filter(|&i| (i - 3..=i + 3).all(|j| x[j].signum() == x[i].signum()))
            .map(|i| x[i].abs())
            .collect();
        assert!(near.len() >= 5, "t {t}: too few samples away from edges");
        let got = near.iter().sum::<f32>() / near.len() as f32;
        assert!(
            (got - want).abs() <= 0.01 * scale,
            "t {t}: amplitude {got}, want {want}"
        );
    }
    let tail = &x[(1.31 * RATE as f32) as usize..];
    assert!(
        tail.iter().all(|v| v.abs() < 1e-3),
        "sound after the release"
    );
}

#[test]
fn the_low_pass_filter_has_its_response_at_two_frequencies() {
    // Butterworth (resonance 1 - √½, k = √2) at 1 kHz. The filter is the
    // bilinear state-variable one with pre-warped cutoff, so its gain is the
    // analogue one at w = tan(πf/RATE) / tan(π·1000/RATE).
    let res = 1.0 - std::f64::consts::FRAC_1_SQRT_2;
    let k = 2.0 - 2.0 * res;
    let warp = |f: f64| (std::f64::consts::PI * f / RATE as f64).tan();
    for (note, midi) in [("A5", 81), ("A7", 105)] {
        let f = midi_hz(midi);
        let plain = parse(&one_note("  wave sine\n  env 0.001 0 1 0.01", note, 24));
        let filtered = parse(&one_note(
            &format!("  wave sine\n  env 0.001 0 1 0.01\n  filter low 1000 {res}"),
            note,
            24,
        ));
        let span = RATE as usize / 4..RATE as usize * 5 / 4;
        let a = amplitude(&left(&render(&plain, RATE as usize * 2))[span.clone()], f);
        let b = amplitude(&left(&render(&filtered, RATE as usize * 2))[span], f);
        let w = warp(f) / warp(1000.0);
        let want = 1.0 / ((1.0 - w * w).powi(2) + (k * w).powi(2)).sqrt();
        let (got_db, want_db) = (20.0 * (b / a).log10(), 20.0 * want.log10());
        assert!(
            (got_db - want_db).abs() < 0.05,
            "{note}: {got_db:.2} dB, want {want_db:.2} dB"
        );
    }
}

#[test]
fn the_high_pass_filter_and_resonance_shape_the_response() {
    // A resonant high-pass at 1 kHz (resonance 0.75: k = 0.5, gain 1/k = 6 dB
    // at the cutoff) passes A7 and cuts A3.
    let k = 0.5f64;
    let warp = |f: f64| (std::f64::consts::PI * f / RATE as f64).tan();
    for (note, midi) in [("A3", 57), ("A7", 105), ("B5", 83)] {
        let f = midi_hz(midi);
        let plain = parse(&one_note(
            "  wave sine\n  env 0.001 0 1 0.01\n  gain 0.2",
            note,
            24,
        ));
        let filtered = parse(&one_note(
            "  wave sine\n  env 0.001 0 1 0.01\n  gain 0.2\n  filter high 1000 0.75",
            note,
            24,
        ));
        let span = RATE as usize / 4..RATE as usize * 5 / 4;
        let a = amplitude(&left(&render(&plain, RATE as usize * 2))[span.clone()], f);
        let b = amplitude(&left(&render(&filtered, RATE as usize * 2))[span], f);
        let w = warp(f) / warp(1000.0);
        let want = w * w / ((1.0 - w * w).powi(2) + (k * w).powi(2)).sqrt();
        let (got_db, want_db) = (20.0 * (b / a).log10(), 20.0 * want.log10());
        assert!(
            (got_db - want_db).abs() < 0.05,
            "{note}: {got_db:.2} dB, want {want_db:.2} dB"
        );
    }
}

/// The project's seeded generator (the engine's test support), with the
/// two draws these tests need.
trait Draws {
    /// 10^u for u uniform in [lo, hi]: many magnitudes.
    fn magnitude(&mut self, lo: f64, hi: f64) -> f64;
    fn pick<'a>(&mut self, of: &[&'a str]) -> &'a str;
}

impl Draws for Rng {
    fn magnitude(&mut self, lo: f64, hi: f64) -> f64 {
        10f64.powf(self.range(lo, hi))
    }
    fn pick<'a>(&mut self, of: &[&'a str]) -> &'a str {
        of[(self.unit() * of.len() as f64) as usize % of.len()]
    }
}

#[test]
fn random_patches_never_give_nan_or_exceed_full_scale() {
    let mut rng = Rng(0x05EE_D0F5_04E6);
    let waves = ["sine", "triangle", "saw", "square", "noise", "off"];
    let steps = [
        "C-1", "A0", "E2", "A4", "C#6", "G9", "x", "X", ".", "_", "_", "_",
    ];
    for case in 0..40 {
        let mut src = format!(
            "bpm {:.3}\nmaster {:.4}\ndelay {:.3} {:.3} {:.3}\nreverb {:.3} {:.3}\ntail 0.5\n",
            rng.range(20.0, 400.0),
            rng.magnitude(-2.0, 1.0),
            rng.range(0.0, 80.0),
            rng.range(-1.0, 2.0),
            rng.range(-1.0, 2.0),
            rng.range(-1.0, 2.0),
            rng.range(-1.0, 2.0)
        );
        for p in 0..3 {
            src += &format!(
                "patch p{p}\n  wave {}\n  wave2 {} {:.3} {:.4}\n  width {:.3}\n  noise {:.4}\n  sweep {:.3} {:.6}\n  env {:.6} {:.6} {:.3} {:.6}\n  filter {} {:.3} {:.4}\n  fenv {:.3} {:.6}\n  gain {:.4}\n  pan {:.3}\n  delay {:.3}\n  reverb {:.3}\n  vibrato {:.3} {:.3}\n",
                rng.pick(&waves),
                rng.pick(&waves),
                rng.range(-60.0, 60.0),
                rng.magnitude(-3.0, 1.0),
                rng.range(-0.5, 1.5),
                rng.magnitude(-3.0, 1.0),
                rng.range(-12.0, 12.0),
                rng.magnitude(-6.0, 1.0),
                rng.magnitude(-6.0, 1.5),
                rng.magnitude(-6.0, 1.5),
                rng.range(-0.5, 1.5),
                rng.magnitude(-6.0, 1.0),
                rng.pick(&["off", "low", "high", "band"]),
                rng.magnitude(0.0, 6.0),
                rng.range(-1.0, 2.0),
                rng.range(-12.0, 12.0),
                rng.magnitude(-6.0, 1.0),
                rng.magnitude(-3.0, 1.5),
                rng.range(-2.0, 2.0),
                rng.range(0.0, 3.0),
                rng.range(0.0, 3.0),
                rng.range(0.0, 20.0),
                rng.range(0.0, 60.0),
            );
        }
        for p in 0..3 {
            let lanes = 1 + (rng.unit() * 4.0) as usize % 4;
            src += &format!("pattern a{p}\n");
            for _ in 0..lanes {
                let lane: Vec<&str> = (0..16).map(|_| rng.pick(&steps)).collect();
                src += &format!("  {}\n", lane.join(" "));
            }
        }
        for p in 0..3 {
            src += &format!("track t{p} p{p}\n  0 a{p} a{} x2\n", (p + 1) % 3);
        }
        let song = parse(&src);
        let frames = song.frames().min(RATE as usize * 4);
        let out = render(&song, frames);
        for (i, f) in out.iter().enumerate() {
            for &v in f {
                assert!(
                    v.is_finite() && v.abs() <= 1.0,
                    "case {case}: sample {v} at frame {i}\n{src}"
                );
            }
        }
    }
}

#[test]
fn to_i16_rounds_clamps_and_silences_nan() {
    use raytro_synth::to_i16;
    assert_eq!(to_i16(0.0), 0);
    assert_eq!(to_i16(1.0), 32767);
    assert_eq!(to_i16(-1.0), -32767);
    assert_eq!(to_i16(0.5), 16384);
    assert_eq!(to_i16(7.0), 32767);
    assert_eq!(to_i16(f32::NEG_INFINITY), -32767);
    assert_eq!(to_i16(f32::NAN), 0);
}
