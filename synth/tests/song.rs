//! The built-in song parses and renders.

use raytro_synth::{RATE, Song, Synth};

const INTRO: &str = include_str!("../../assets/intro.song");

fn parse(src: &str) -> Song {
    Song::parse(src).unwrap_or_else(|e| panic!("{}:{}: {} `{}`", e.line, e.column, e.message, e.found(src)))
}

#[test]
fn the_intro_song_parses_and_lasts_at_least_90_seconds() {
    let song = parse(INTRO);
    assert!(song.duration() >= 90.0, "{} s", song.duration());
    assert!(song.frames() as f32 >= song.duration() * RATE as f32);
    assert_eq!(song.bpm(), 120.0);
}

#[test]
fn a_small_song_renders_within_full_scale() {
    let song = parse("patch p\n  wave saw\npattern a\n  C4 _ _ . E4 _ _ .\ntrack t p\n  0 a\n");
    let mut synth = Box::new(std::mem::MaybeUninit::uninit());
    let synth = Synth::init(&mut synth, &song);
    let mut out = vec![[0.0f32; 2]; song.frames()];
    synth.render(&mut out);
    let peak = out.iter().flatten().fold(0.0f32, |m, x| m.max(x.abs()));
    assert!(peak > 0.1 && peak <= 1.0, "peak {peak}");
}
