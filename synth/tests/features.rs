//! The mix features: ducking under another track, ramps of a track's
//! parameters, unison spread across the stereo image, drive, the master's
//! fade, and echoes that start on their instrument's own side.

use raytro_synth::{RATE, Song, Synth};

fn parse(src: &str) -> Song {
    Song::parse(src).unwrap_or_else(|e| panic!("{}:{}: {} `{}`\n{src}", e.line, e.column, e.message, e.found(src)))
}

fn render(song: &Song, frames: usize) -> Vec<[f32; 2]> {
    let mut slot = Box::new(std::mem::MaybeUninit::uninit());
    let synth = Synth::init(&mut slot, song);
    let mut out = vec![[0.0f32; 2]; frames];
    synth.render(&mut out);
    out
}

fn rms(x: &[[f32; 2]], c: usize) -> f64 {
    (x.iter().map(|f| f[c] as f64 * f[c] as f64).sum::<f64>() / x.len() as f64).sqrt()
}

/// The amplitude of frequency `f` in channel 0 of `x` (Hann-windowed DFT, a sine of amplitude 1 gives 1).
fn amplitude(x: &[[f32; 2]], f: f64) -> f64 {
    let n = x.len() as f64;
    let (mut re, mut im) = (0.0f64, 0.0f64);
    for (i, v) in x.iter().enumerate() {
        let w = 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / n).cos();
        let a = 2.0 * std::f64::consts::PI * f * i as f64 / RATE as f64;
        re += w * v[0] as f64 * a.cos();
        im += w * v[0] as f64 * a.sin();
    }
    4.0 * (re * re + im * im).sqrt() / n
}

const MS: usize = RATE as usize / 1000;

/// A held A3 saw (one bar, 2 s at 120 bpm) and, with `extra` lines in its track.
fn held_saw(patch: &str, extra: &str) -> String {
    let held = " _".repeat(15);
    format!("patch p\n  wave saw\n  env 0 0 1 0.01\n{patch}\npattern a\n  A3{held}\ntrack t p\n  0 a\n{extra}")
}

#[test]
fn a_track_ducks_under_an_earlier_tracks_envelope() {
    let kick = "patch k\n  wave sine\n  gain 0\n  env 0.001 0.3 0 0.01\npattern b\n  X . . . . . . . X . . . . . . .\ntrack k k\n  0 b\n";
    let bass = |duck: &str| format!("{kick}patch p\n  wave saw\n  env 0 0 1 0.01\npattern a\n  A2 _ _ _ _ _ _ _ _ _ _ _ _ _ _ _\ntrack t p\n  0 a\n{duck}");
    let plain = render(&parse(&bass("")), RATE as usize * 2);
    let ducked = render(&parse(&bass("  duck k 0.9\n")), RATE as usize * 2);
    // 10 ms after the kick the bass is 0.1 of its level; 400 ms after, when the kick is over, all of it.
    let at = |x: &[[f32; 2]], ms: usize| rms(&x[ms * MS..(ms + 5) * MS], 0);
    let (hit, after) = (at(&ducked, 10) / at(&plain, 10), at(&ducked, 400) / at(&plain, 400));
    assert!((0.08..0.2).contains(&hit), "ducked to {hit} on the kick");
    assert!((after - 1.0).abs() < 1e-3, "{after} once the kick is over");
    // A track ducks only under one defined before it.
    let e = Song::parse(&format!("{}  duck t 1\n", bass(""))).unwrap_err();
    assert!(e.message.starts_with("unknown track"), "{}", e.message);
}

#[test]
fn ramps_move_the_cutoff_and_the_gain_over_the_bar() {
    let src = held_saw("  filter low 200 0.3", "  ramp cutoff 0 1 200 8000\n");
    let x = render(&parse(&src), RATE as usize * 2);
    // The 16th harmonic of A3 (3520 Hz): far above a 200 Hz cutoff, below 8 kHz.
    let (early, late) = (amplitude(&x[..RATE as usize / 10], 3520.0), amplitude(&x[RATE as usize * 19 / 10..], 3520.0));
    assert!(late > early * 100.0, "3520 Hz from {early} to {late}");
    let src = held_saw("  gain 1", "  ramp gain 0.25 0.75 0 1\n");
    let x = render(&parse(&src), RATE as usize * 2);
    let window = |s: f64| rms(&x[(s * RATE as f64) as usize..][..RATE as usize / 20], 0);
    // The patch's gain before the ramp, from 0 at its start, halfway at its middle, whole after.
    let (before, start, mid, full) = (window(0.2), window(0.5), window(0.975), window(1.7));
    assert!((before / full - 1.0).abs() < 0.02, "{before} before the ramp, {full} after");
    assert!(start < 0.1 * full, "{start} as it starts");
    assert!((mid / full - 0.5).abs() < 0.05, "{mid} of {full} halfway");
    // A ramp ending before it starts is an error at its end bar.
    let e = Song::parse(&held_saw("", "  ramp gain 2 1 0 1\n")).unwrap_err();
    assert_eq!((e.line, e.column, e.message), (9, 15, "the ramp ends before it starts"));
}

#[test]
fn unison_spreads_a_note_across_the_image() {
    let x = render(&parse(&held_saw("", "")), RATE as usize);
    assert!(x.iter().all(|f| f[0] == f[1]), "one copy in the middle: the same on both sides");
    let x = render(&parse(&held_saw("  unison 4 0.3 1", "")), RATE as usize);
    let (mut lr, mut ll, mut rr) = (0.0f64, 0.0f64, 0.0f64);
    for f in &x[RATE as usize / 2..] {
        lr += f[0] as f64 * f[1] as f64;
        ll += f[0] as f64 * f[0] as f64;
        rr += f[1] as f64 * f[1] as f64;
    }
    let corr = lr / (ll * rr).sqrt();
    assert!(corr < 0.7, "L/R correlation {corr}");
    let balance = (ll / rr).log10() * 10.0;
    assert!(balance.abs() < 0.5, "balance {balance} dB");
}

#[test]
fn drive_adds_odd_harmonics_and_keeps_full_scale() {
    let sine = |drive: &str| render(&parse(&format!("patch p\n  wave sine\n  gain 0.2\n  env 0 0 1 0.01\n{drive}\npattern a\n  A4 _ _ _\ntrack t p\n  0 a\n")), RATE as usize / 2);
    let (clean, driven) = (sine(""), sine("  drive 4"));
    let third = |x: &[[f32; 2]]| amplitude(&x[RATE as usize / 10..], 1320.0) / amplitude(&x[RATE as usize / 10..], 440.0);
    assert!(third(&clean) < 3e-3, "a clean sine: {}", third(&clean));
    assert!(third(&driven) > 0.05, "driven: {}", third(&driven));
}

#[test]
fn the_master_fades_to_silence() {
    let src = format!("fade 0.5 0.75\n{}", held_saw("  gain 1", ""));
    let x = render(&parse(&src), RATE as usize * 2);
    let before = rms(&x[RATE as usize * 8 / 10..RATE as usize * 9 / 10], 0);
    let during = rms(&x[RATE as usize * 12 / 10..RATE as usize * 13 / 10], 0);
    assert!(before > 0.1 && during < before * 0.5, "{before} then {during}");
    // From bar 0.75 (1.5 s) on, nothing at all.
    assert!(x[RATE as usize * 3 / 2..].iter().all(|f| f[0] == 0.0 && f[1] == 0.0));
}

#[test]
fn an_echo_starts_on_its_instruments_side() {
    // A short blip panned hard left or right into a 3-step (375 ms) echo.
    let blip = |pan: f32| format!("delay 3 0.5 0\npatch p\n  wave saw\n  env 0 0.02 0 0\n  gain 0.5\n  pan {pan}\n  delay 1\npattern a\n  A4 . . . . . . . . . . . . . . .\ntrack t p\n  0 a\n");
    for (pan, first) in [(-1.0, 0), (1.0, 1)] {
        let x = render(&parse(&blip(pan)), RATE as usize);
        let echo = |n: usize| &x[n * 375 * MS..][..50 * MS];
        let (one, two) = (echo(1), echo(2));
        assert!(rms(one, first) > 10.0 * rms(one, 1 - first), "pan {pan}: the first echo is on its side");
        assert!(rms(two, 1 - first) > 10.0 * rms(two, first), "pan {pan}: the second crosses over");
    }
}
