//! The soundtrack as it leaves the programs: ALSA's `file` plugin (set up in
//! a private HOME's `.asoundrc`) captures what the player and the 64 KiB
//! build play, under Xvfb with openbox while frames render on every core,
//! and the capture must be one unbroken span of `raytro render --audio`:
//! from `--start` (where the picture waits for the sound) to the intro's end
//! (or round a loop), no frame missing, repeated or changed. Without a sound
//! device, or without libasound, a program plays silent, says so in one line
//! and exits 0 at the end; `--mute` and `--hold` play nothing. Those plugins
//! take sound as fast as it comes, so they never run dry: a stand-in
//! libasound that plays in real time (support/fake_alsa.c) shows the player
//! keeping its device fed while frames render on every core, and counting an
//! underrun it is made to cause. Where Xvfb is not installed these tests say
//! SKIPPED.

mod support;

use raytro_synth::RATE;
use std::path::{Path, PathBuf};
use std::process::Command;
use support::frames::assert_escape_quits;
use support::launch::{display, open, packed, run_to_end, scratch, skip, PATIENCE, RAYTRO};
use support::x11;

/// Seconds of the intro the playing tests hear: the last ones.
const TAIL: f32 = 3.0;

/// The tests that play take turns: each renders frames on every core, and
/// the synthesiser catching up with `--start` needs a share of them.
static TURN: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn turn() -> std::sync::MutexGuard<'static, ()> {
    TURN.lock().unwrap_or_else(|e| e.into_inner())
}

type Stereo = [i16; 2];

/// The intro's length, seconds.
fn duration() -> f32 {
    raytro::intro::builtin().duration()
}

/// The frames of a 16-bit stereo WAV file at [`RATE`], checking its header.
fn read_wav(path: &Path) -> Vec<Stereo> {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(&bytes[..4], b"RIFF");
    assert_eq!(&bytes[8..16], b"WAVEfmt ");
    let u16_at = |i: usize| u16::from_le_bytes([bytes[i], bytes[i + 1]]);
    let u32_at = |i: usize| u32::from_le_bytes(bytes[i..i + 4].try_into().unwrap());
    assert_eq!((u16_at(20), u16_at(22), u32_at(24), u16_at(32), u16_at(34)), (1, 2, RATE, 4, 16), "PCM, stereo, RATE, 16 bits");
    assert_eq!(&bytes[36..40], b"data");
    assert_eq!(u32_at(40) as usize, bytes.len() - 44);
    assert_eq!(u32_at(4) as usize, bytes.len() - 8);
    raw(&bytes[44..])
}

fn raw(bytes: &[u8]) -> Vec<Stereo> {
    bytes.chunks_exact(4).map(|f| [i16::from_le_bytes([f[0], f[1]]), i16::from_le_bytes([f[2], f[3]])]).collect()
}

/// `raytro render --audio` of the built-in intro.
fn soundtrack(dir: &Path) -> Vec<Stereo> {
    let wav = dir.join("intro.wav");
    let mut c = Command::new(RAYTRO);
    c.args(["render", "--audio"]).arg(&wav);
    let out = x11::run(c, PATIENCE).unwrap_or_else(|e| panic!("{e}"));
    assert!(out.status.success(), "render --audio: {}", out.stderr);
    read_wav(&wav)
}

/// A HOME whose `.asoundrc` makes the default device write what it plays to
/// `capture` (raw 16-bit frames); `default` names another PCM if given.
fn home(dir: &Path, name: &str, device: Option<&str>) -> (PathBuf, PathBuf) {
    let home = dir.join(name);
    std::fs::create_dir_all(&home).unwrap();
    let capture = home.join("capture.raw");
    let rc = match device {
        None => format!("pcm.!default {{ type file; slave.pcm \"null\"; file \"{}\"; format \"raw\" }}\n", capture.display()),
        Some(other) => format!("pcm.!default {{ type {other} }}\n"),
    };
    std::fs::write(home.join(".asoundrc"), rc).unwrap();
    (home, capture)
}

/// Where `capture` begins in `track`: the first match at or after frame
/// `from`, within 10 s. Panics with where it looked if there is none.
fn offset(track: &[Stereo], capture: &[Stereo], from: usize) -> usize {
    let key = &capture[..capture.len().min(4800)];
    assert!(key.iter().any(|f| *f != [0, 0]), "the capture starts with 0.1 s of silence");
    let last = (from + 10 * RATE as usize).min(track.len() - key.len());
    (from..=last).find(|&i| &track[i..i + key.len()] == key).unwrap_or_else(|| {
        panic!("the first {} captured frames are nowhere in the soundtrack from {:.2} s to {:.2} s", key.len(), from as f32 / RATE as f32, last as f32 / RATE as f32)
    })
}

/// Asserts that `capture` is `track` from `start` seconds, or at most
/// `late` seconds after, to its end: one span, in full.
fn assert_plays_to_the_end(track: &[Stereo], capture: &[Stereo], start: f32, late: f32, what: &str) {
    assert!(!capture.is_empty(), "{what}: nothing was played");
    let at = offset(track, capture, (start * RATE as f32) as usize);
    let after = (at as f32 / RATE as f32) - start;
    eprintln!("{what}: sound from {:.3} s ({after:.3} s after --start), {} frames", at as f32 / RATE as f32, capture.len());
    assert!((0.0..late).contains(&after), "{what}: sound started {after:.3} s after --start");
    let span = &track[at..];
    let same = span.iter().zip(capture).take_while(|(a, b)| a == b).count();
    assert_eq!(same, span.len().min(capture.len()), "{what}: the capture leaves the soundtrack {:.3} s after it starts", same as f32 / RATE as f32);
    assert_eq!(capture.len(), span.len(), "{what}: the capture ends {:.3} s before the intro does", (span.len() as f32 - capture.len() as f32) / RATE as f32);
}

#[test]
fn render_audio_is_the_whole_intro_and_the_same_bytes_every_time() {
    let dir = scratch("sound-render");
    let a = soundtrack(&dir);
    assert_eq!(a.len() as u64, raytro::audio::intro_frames(duration()), "the soundtrack lasts as long as the timeline");
    let again = std::fs::read(dir.join("intro.wav")).unwrap();
    let b = soundtrack(&dir);
    assert!(a == b, "two renders differ");
    assert_eq!(std::fs::read(dir.join("intro.wav")).unwrap(), again);
    let peak = a.iter().flat_map(|f| f.iter()).map(|s| s.unsigned_abs()).max().unwrap();
    assert!(peak > 1000, "the soundtrack is all but silent (peak {peak})");
}

#[test]
fn the_song_and_the_timeline_end_together() {
    let song = raytro::audio::builtin();
    let (music, picture) = (song.duration(), duration());
    assert!((music - picture).abs() < 1e-3, "the song's music lasts {music} s, the timeline {picture} s");
}

#[test]
fn player_plays_the_soundtrack_unbroken_to_the_end() {
    let _turn = turn();
    let dir = scratch("sound-player");
    let Some(display) = display(&dir) else { return };
    let track = soundtrack(&dir);
    let (home, capture) = home(&dir, "home", None);
    let start = duration() - TAIL;
    // Full resolution at a large size: frames keep every core busy.
    let args = ["--start", &start.to_string(), "--size", "960x540", "--scale", "1"];
    let stderr = run_to_end(&display, Path::new(RAYTRO), &args, &[("HOME", home.to_str().unwrap())]);
    assert_eq!(stderr, "", "a run with sound prints nothing");
    // The picture waits at its first moment, --start, until the sound is there.
    assert_plays_to_the_end(&track, &raw(&std::fs::read(&capture).unwrap()), start, 0.1, "the player");
}

/// A libasound that plays in real time and can run dry (support/fake_alsa.c),
/// built with the C compiler the build needs anyway; the directory to put
/// first on `LD_LIBRARY_PATH`.
fn real_time_device(dir: &Path) -> PathBuf {
    let lib = dir.join("real-time-alsa");
    std::fs::create_dir_all(&lib).unwrap();
    let source = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/support/fake_alsa.c");
    let out = Command::new("cc").args(["-shared", "-fPIC", "-O2", "-o"]).arg(lib.join("libasound.so.2")).arg(&source).output();
    let out = out.unwrap_or_else(|e| panic!("cannot run cc: {e}"));
    assert!(out.status.success(), "cc {}: {}", source.display(), String::from_utf8_lossy(&out.stderr));
    lib
}

/// Plays the last [`TAIL`] seconds at full resolution on the real-time
/// device, with `--fps`; its stderr and what the device played.
fn play_on_real_time_device(dir: &Path, display: &x11::Display, stall: Option<u32>) -> (String, Vec<Stereo>) {
    let lib = real_time_device(dir);
    let capture = dir.join("capture.raw");
    let start = (duration() - TAIL).to_string();
    let stall = stall.map(|s| s.to_string());
    let mut env = vec![("LD_LIBRARY_PATH", lib.to_str().unwrap()), ("RAYTRO_FAKE_ALSA_OUT", capture.to_str().unwrap())];
    if let Some(s) = &stall {
        env.push(("RAYTRO_FAKE_ALSA_STALL", s));
    }
    let args = ["--start", &start, "--size", "960x540", "--scale", "1", "--fps"];
    let stderr = run_to_end(display, Path::new(RAYTRO), &args, &env);
    (stderr, raw(&std::fs::read(&capture).unwrap()))
}

#[test]
fn on_a_real_time_device_the_player_never_runs_dry() {
    let _turn = turn();
    let dir = scratch("sound-real-time");
    let Some(display) = display(&dir) else { return };
    let track = soundtrack(&dir);
    let (stderr, capture) = play_on_real_time_device(&dir, &display, None);
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 2, "the --fps summary and the sound's line: {stderr}");
    assert_eq!(lines[1], "sound: 0 underruns", "while frames render on every core");
    assert_plays_to_the_end(&track, &capture, duration() - TAIL, 0.1, "the player on a real-time device");
}

#[test]
fn an_underrun_is_counted_and_the_sound_goes_on_unbroken() {
    let _turn = turn();
    let dir = scratch("sound-underrun");
    let Some(display) = display(&dir) else { return };
    let track = soundtrack(&dir);
    // One write a second in waits 0.4 s, four times the device's buffer.
    let (stderr, capture) = play_on_real_time_device(&dir, &display, Some(RATE));
    assert_eq!(stderr.lines().last(), Some("sound: 1 underrun"), "{stderr}");
    // The gap is silence in time, not lost music: the rest follows on.
    assert_plays_to_the_end(&track, &capture, duration() - TAIL, 0.1, "the player after an underrun");
}

#[test]
fn looped_player_goes_on_from_the_start_without_a_gap() {
    let _turn = turn();
    let dir = scratch("sound-loop");
    let Some(display) = display(&dir) else { return };
    let track = soundtrack(&dir);
    let (home, capture) = home(&dir, "home", None);
    let start = duration() - 1.0;
    let (mut app, window) = open(&display, Path::new(RAYTRO), &["--start", &start.to_string(), "--loop", "--size", "320x180"], &[("HOME", home.to_str().unwrap())]);
    // Past the end and well into the second time round.
    let heard = |c: &Path| std::fs::metadata(c).map_or(0, |m| m.len() / 4);
    let enough = x11::poll(PATIENCE, || (heard(&capture) > 4 * RATE as u64).then_some(()));
    assert!(enough.is_some(), "4 s of sound did not come: {} frames; stderr: {}", heard(&capture), app.stderr());
    assert_escape_quits(&display, window, &mut app);
    let capture = raw(&std::fs::read(&capture).unwrap());
    let at = offset(&track, &capture, (start * RATE as f32) as usize);
    let first = track.len() - at;
    assert!(capture.len() > first + RATE as usize, "the loop was not heard: {} frames", capture.len());
    assert!(capture[..first] == track[at..], "the first time round is not the soundtrack's end");
    let again = &capture[first..];
    let same = again.iter().zip(&track).take_while(|(a, b)| a == b).count();
    assert_eq!(same, again.len(), "after the loop the sound leaves the soundtrack at {:.3} s", same as f32 / RATE as f32);
}

#[test]
fn without_a_sound_device_the_player_plays_silent_in_one_line() {
    let _turn = turn();
    let dir = scratch("sound-none");
    let Some(display) = display(&dir) else { return };
    let (home, _) = home(&dir, "home", Some("no_such_plugin"));
    let start = (duration() - 1.5).to_string();
    let stderr = run_to_end(&display, Path::new(RAYTRO), &["--start", &start, "--size", "320x180"], &[("HOME", home.to_str().unwrap())]);
    assert_eq!(stderr.lines().count(), 1, "one line: {stderr}");
    assert!(stderr.starts_with("raytro: no sound: ") && stderr.contains("playing silent"), "{stderr}");
}

#[test]
fn without_libasound_the_player_plays_silent_in_one_line() {
    let _turn = turn();
    let dir = scratch("sound-nolib");
    let Some(display) = display(&dir) else { return };
    let Some(library) = libasound() else { return };
    // A private mount namespace where the library is an empty file.
    let probe = Command::new("unshare").args(["-m", "--propagation", "private", "true"]).status();
    if !probe.is_ok_and(|s| s.success()) {
        skip("cannot make a mount namespace (unshare -m) to hide libasound");
        return;
    }
    let start = (duration() - 1.5).to_string();
    let script = format!("mount --bind /dev/null '{}' && exec \"$0\" \"$@\"", library.display());
    let args = ["-m", "--propagation", "private", "sh", "-c", &script, RAYTRO, "--start", &start, "--size", "320x180"];
    let stderr = run_to_end(&display, Path::new("unshare"), &args, &[]);
    assert_eq!(stderr.lines().count(), 1, "one line: {stderr}");
    assert!(stderr.contains("no sound: cannot load libasound.so.2") && stderr.contains("playing silent"), "{stderr}");
}

/// The file `libasound.so.2` resolves to here, if installed.
fn libasound() -> Option<PathBuf> {
    let found = ["/usr/lib/x86_64-linux-gnu/libasound.so.2", "/usr/lib64/libasound.so.2", "/usr/lib/libasound.so.2"]
        .iter()
        .find_map(|p| std::fs::canonicalize(p).ok());
    if found.is_none() {
        skip("libasound.so.2 not found");
    }
    found
}

#[test]
fn mute_and_hold_play_nothing() {
    let _turn = turn();
    let dir = scratch("sound-mute");
    let Some(display) = display(&dir) else { return };
    let (home, capture) = home(&dir, "home", None);
    let start = (duration() - 1.5).to_string();
    let stderr = run_to_end(&display, Path::new(RAYTRO), &["--mute", "--start", &start, "--size", "320x180"], &[("HOME", home.to_str().unwrap())]);
    assert_eq!(stderr, "", "--mute prints nothing");
    assert!(!capture.exists(), "--mute opened the sound device");

    let (mut app, window) = open(&display, Path::new(RAYTRO), &["--hold", "3", "--size", "320x180"], &[("HOME", home.to_str().unwrap())]);
    std::thread::sleep(std::time::Duration::from_millis(500));
    assert_escape_quits(&display, window, &mut app);
    assert!(!capture.exists(), "--hold opened the sound device");
}

#[test]
fn packed_intro_plays_the_soundtrack_unbroken_to_the_end() {
    let _turn = turn();
    let exe = packed();
    let dir = scratch("sound-64k");
    let Some(display) = display(&dir) else { return };
    let track = soundtrack(&dir);
    let (home, capture) = home(&dir, "home", None);
    // The picture waits at --start until the synthesiser has got there.
    let start = duration() - TAIL;
    let stderr = run_to_end(&display, &exe, &["--start", &start.to_string()], &[("HOME", home.to_str().unwrap())]);
    assert_eq!(stderr, "", "a run with sound prints nothing");
    assert_plays_to_the_end(&track, &raw(&std::fs::read(&capture).unwrap()), start, 0.001, "raytro-64k");
}

#[test]
fn packed_intro_without_a_sound_device_plays_silent_in_one_line() {
    let _turn = turn();
    let exe = packed();
    let dir = scratch("sound-64k-none");
    let Some(display) = display(&dir) else { return };
    let (home, _) = home(&dir, "home", Some("no_such_plugin"));
    let start = (duration() - 1.5).to_string();
    let stderr = run_to_end(&display, &exe, &["--start", &start], &[("HOME", home.to_str().unwrap())]);
    assert_eq!(stderr.lines().count(), 1, "one line: {stderr}");
    assert!(stderr.starts_with("raytro-64k: no sound: ") && stderr.contains("playing silent"), "{stderr}");
}
