//! The soundtrack around the synthesiser (`synth/`): the built-in song
//! (checked at build time) or a `--song` file, the whole soundtrack as PCM
//! and WAV, and the player's sound. While the intro plays, one thread
//! renders the song from frame 0 into memory, far ahead of playback; another
//! writes it to ALSA's default device from where the picture starts, and
//! measures what the device has played, the clock the picture follows
//! (`raytro_pcm::clock`). The picture waits at its first moment until the
//! sound is there (at `--start 80` the synthesiser first renders 80 s of
//! music: a second or two), so the two start together. The intro's length
//! is the timeline's: the song is cut there, or followed by silence if it
//! is shorter.

use raytro_pcm::clock::Follow;
use raytro_pcm::Pcm;
use raytro_synth::{to_i16, Error, Song, Synth, RATE};
use std::mem::MaybeUninit;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, AtomicU8, Ordering::Relaxed};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime};

/// Path of the built-in song, as error messages name it.
pub const BUILTIN_PATH: &str = "assets/intro.song";
/// The built-in song's text.
pub const BUILTIN: &str = include_str!("../assets/intro.song");
/// Frames rendered or written at a time.
const CHUNK: usize = 1024;
/// The device's buffer: enough to ride out a busy moment of the frame threads.
const LATENCY_US: u32 = 100_000;
/// How often a `--song` file is checked for changes.
const POLL: Duration = Duration::from_millis(250);

/// The built-in song. `build.rs` parses the same text and fails the build on
/// any error, so this cannot fail at run time.
pub fn builtin() -> Arc<Song> {
    Arc::new(Song::parse(BUILTIN).unwrap_or_else(|e| unreachable!("{}", describe(BUILTIN_PATH, BUILTIN, &e))))
}

/// `file:line:column: reason`, with the offending word quoted.
pub fn describe(path: &str, src: &str, e: &Error) -> String {
    let found = e.found(src);
    let found = if found.is_empty() { String::new() } else { format!(" `{found}`") };
    format!("{path}:{}:{}: {}{found}", e.line, e.column, e.message)
}

/// Reads and parses a song file; the error is one line.
pub fn load(path: &Path) -> Result<Arc<Song>, String> {
    raytro_synth::load(path).map(Arc::new)
}

/// The song of `--song FILE`, or the built-in one.
pub fn load_source(path: Option<&Path>) -> Result<Arc<Song>, String> {
    path.map_or_else(|| Ok(builtin()), load)
}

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

/// The song rendered so far: PCM from frame 0, growing as the synthesiser goes.
struct Rendered {
    pcm: Mutex<Vec<[i16; 2]>>,
    /// Frames of music; silence after them.
    music: usize,
    /// Set when a newer song replaces this one: stop rendering it.
    dropped: AtomicBool,
}

impl Rendered {
    fn new(song: &Song) -> Rendered {
        Rendered { pcm: Mutex::new(Vec::with_capacity(song.frames())), music: song.frames(), dropped: AtomicBool::new(false) }
    }

    /// Copies frames `from..from + out.len()` into `out`; false if the
    /// synthesiser has not got that far yet.
    fn fill(&self, from: u64, out: &mut [[i16; 2]]) -> bool {
        let pcm = self.pcm.lock().unwrap_or_else(|e| e.into_inner());
        let from = from as usize;
        let end = from + out.len();
        if end.min(self.music) > pcm.len() {
            return false;
        }
        let music = end.min(self.music).saturating_sub(from);
        out[..music].copy_from_slice(&pcm[from..from + music]);
        out[music..].fill([0; 2]);
        true
    }
}

/// What the player's threads share.
struct Shared {
    stop: AtomicBool,
    /// The picture reached the end: the writer plays out what is left.
    finish: AtomicBool,
    looped: bool,
    /// Frames in the intro (the timeline's length), where sound ends or loops.
    end: AtomicU64,
    /// The song being played, and a newer one rendering until it catches up.
    current: Mutex<Arc<Rendered>>,
    next: Mutex<Option<Arc<Rendered>>>,
    /// Where sound starts: the intro time the picture waits at.
    start: Mutex<Option<f64>>,
    /// [`WAITING`], [`PLAYING`] or [`SILENT`].
    state: AtomicU8,
    /// The sound: intro time the device has played (unwrapped) at an instant.
    heard: Mutex<Option<(f64, Instant)>>,
    /// Times the device ran dry so far.
    underruns: AtomicU32,
}

/// The writer has not played yet: the picture waits.
const WAITING: u8 = 0;
/// The device plays: the picture follows it.
const PLAYING: u8 = 1;
/// No sound (no device, or it failed): the picture runs on its own.
const SILENT: u8 = 2;

fn get<T: Copy>(m: &Mutex<T>) -> T {
    *m.lock().unwrap_or_else(|e| e.into_inner())
}

fn set<T>(m: &Mutex<T>, value: T) {
    *m.lock().unwrap_or_else(|e| e.into_inner()) = value;
}

/// The player's sound: the music (for the picture's sync), and the threads
/// that render and play it when sound is on.
pub struct Sound {
    song: Arc<Mutex<Arc<Song>>>,
    shared: Option<Arc<Shared>>,
    /// Whether sound was asked for (not muted).
    plays: bool,
    threads: Vec<JoinHandle<()>>,
    /// The picture's clock, from the first call of [`Sound::time`] on.
    follow: Option<Follow>,
    epoch: Instant,
}

/// How the player plays sound.
pub struct Options<'a> {
    /// Sound off: nothing is opened or rendered.
    pub mute: bool,
    pub looped: bool,
    /// The `--song` file, reloaded when it changes.
    pub watch: Option<&'a Path>,
    /// The intro's length, seconds.
    pub duration: f32,
}

impl Sound {
    /// Starts rendering `song` and, unless muted, playing it once the
    /// picture runs ([`Sound::time`]).
    pub fn start(song: Arc<Song>, options: &Options) -> Sound {
        let epoch = Instant::now();
        let mut sound =
            Sound { song: Arc::new(Mutex::new(song.clone())), shared: None, plays: !options.mute, threads: Vec::new(), follow: None, epoch };
        let watch = options.watch.map(Path::to_path_buf);
        let shared = Arc::new(Shared::new(&song, options));
        let (songs, s) = (sound.song.clone(), shared.clone());
        if options.mute {
            // The music still drives the picture's sync: a watched file is reloaded all the same.
            if let Some(path) = watch {
                sound.threads.push(std::thread::spawn(move || watch_song(&path, &songs, &s, false)));
                sound.shared = Some(shared);
            }
            return sound;
        }
        let first = get_arc(&shared.current);
        sound.threads.push(std::thread::spawn(move || {
            render(&song, &first, &s);
            if let Some(path) = watch {
                watch_song(&path, &songs, &s, true);
            }
        }));
        let s = shared.clone();
        sound.threads.push(std::thread::spawn(move || play(&s)));
        sound.shared = Some(shared);
        sound
    }

    /// The intro time to show at `now`: without sound `wall` (the player's
    /// own clock); with sound, the first moment until the sound starts there,
    /// then the sound's clock. Times are unwrapped by loops.
    pub fn time(&mut self, now: Instant, wall: f64) -> f64 {
        let seconds = |i: Instant| i.saturating_duration_since(self.epoch).as_secs_f64();
        let Some(shared) = self.shared.as_ref().filter(|_| self.plays) else { return wall };
        let follow = self.follow.get_or_insert_with(|| Follow::new(wall, seconds(now)));
        let t = match shared.state.load(Relaxed) {
            WAITING => {
                let t = *shared.start.lock().unwrap_or_else(|e| e.into_inner()).get_or_insert(wall);
                *follow = Follow::new(t, seconds(now));
                t
            }
            PLAYING => follow.at(seconds(now), get(&shared.heard).map(|(t, at)| (t, seconds(at)))),
            _ => follow.at(seconds(now), None),
        };
        if !shared.looped && t * RATE as f64 >= shared.end.load(Relaxed) as f64 {
            shared.finish.store(true, Relaxed);
        }
        t
    }

    /// The intro got a new length (its timeline was reloaded).
    pub fn set_duration(&self, duration: f32) {
        if let Some(shared) = &self.shared {
            shared.end.store(intro_frames(duration).max(1), Relaxed);
        }
    }

    /// How often the sound device has run dry, once sound has played
    /// (None when muted or silent): each is a gap the listener heard.
    pub fn underruns(&self) -> Option<u32> {
        let shared = self.shared.as_ref().filter(|_| self.plays)?;
        (shared.state.load(Relaxed) == PLAYING).then(|| shared.underruns.load(Relaxed))
    }

    /// The song the picture follows (`intro::moment`): the latest good one.
    pub fn song(&self) -> Arc<Song> {
        get_arc(&self.song)
    }
}

impl Drop for Sound {
    fn drop(&mut self) {
        if let Some(shared) = &self.shared {
            shared.stop.store(true, Relaxed);
        }
        for thread in self.threads.drain(..) {
            let _ = thread.join();
        }
    }
}

fn get_arc<T>(m: &Mutex<Arc<T>>) -> Arc<T> {
    m.lock().unwrap_or_else(|e| e.into_inner()).clone()
}

impl Shared {
    fn new(song: &Song, options: &Options) -> Shared {
        Shared {
            stop: AtomicBool::new(false),
            finish: AtomicBool::new(false),
            looped: options.looped,
            end: AtomicU64::new(intro_frames(options.duration).max(1)),
            current: Mutex::new(Arc::new(Rendered::new(song))),
            next: Mutex::new(None),
            start: Mutex::new(None),
            state: AtomicU8::new(WAITING),
            heard: Mutex::new(None),
            underruns: AtomicU32::new(0),
        }
    }

    fn stopped(&self) -> bool {
        self.stop.load(Relaxed)
    }

    /// Whether the writer stops now: the user quit before the end.
    fn quit(&self) -> bool {
        self.stopped() && !self.finish.load(Relaxed)
    }
}

/// Renders `song` from frame 0 into `into` until done, dropped or stopped.
fn render(song: &Song, into: &Rendered, shared: &Shared) {
    let mut synth = Box::new(MaybeUninit::uninit());
    let synth = Synth::init(&mut synth, song);
    let mut block = [[0.0f32; 2]; CHUNK];
    let mut pcm = [[0i16; 2]; CHUNK];
    let mut done = 0;
    while done < into.music && !shared.stopped() && !into.dropped.load(Relaxed) {
        let n = CHUNK.min(into.music - done);
        synth.render(&mut block[..n]);
        for (o, s) in pcm.iter_mut().zip(&block[..n]) {
            *o = [to_i16(s[0]), to_i16(s[1])];
        }
        into.pcm.lock().unwrap_or_else(|e| e.into_inner()).extend_from_slice(&pcm[..n]);
        done += n;
    }
}

/// Reloads the song file when it changes, until stopped: a good edit
/// replaces the music (and, when `play`, is rendered and played from where
/// the sound is once it has caught up); a broken one is one line on stderr.
fn watch_song(path: &Path, songs: &Mutex<Arc<Song>>, shared: &Shared, play: bool) {
    let mtime = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
    let mut seen: Option<SystemTime> = mtime(path);
    while !shared.stopped() {
        std::thread::sleep(POLL);
        let now = mtime(path);
        if now == seen {
            continue;
        }
        seen = now;
        match load(path) {
            Err(line) => eprintln!("raytro: {line}"),
            Ok(song) => {
                eprintln!("reloaded {}", path.display());
                set(songs, song.clone());
                if play {
                    let rendered = Arc::new(Rendered::new(&song));
                    if let Some(old) = shared.next.lock().unwrap_or_else(|e| e.into_inner()).replace(rendered.clone()) {
                        old.dropped.store(true, Relaxed);
                    }
                    render(&song, &rendered, shared);
                }
            }
        }
    }
}

/// Writes the sound to the default device from where the picture waits,
/// until the end (or forever when looping) or until stopped. Without a
/// device it says so in one line and returns: the picture goes on alone.
fn play(shared: &Shared) {
    let wrap = |frame: u64| {
        let end = shared.end.load(Relaxed);
        if shared.looped { frame % end } else { frame }
    };
    let mut block = [[0i16; 2]; CHUNK];
    // Start where the picture waits, once the music is rendered that far.
    let origin = loop {
        if shared.stopped() {
            return;
        }
        if let Some(t) = get(&shared.start) {
            let frame = (t * RATE as f64).round() as u64;
            if get_arc(&shared.current).fill(wrap(frame), &mut block) {
                break frame;
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    // The device is opened only once the picture runs: a player that fails
    // before it shows a frame (a display it cannot draw to) says one line.
    let mut pcm = match Pcm::open(RATE, LATENCY_US) {
        Ok(pcm) => pcm,
        Err(e) => return silent(shared, e),
    };
    let began = Instant::now();
    let mut written = 0u64;
    while !shared.quit() {
        let end = shared.end.load(Relaxed);
        let at = origin + written;
        if !shared.looped && at >= end {
            break;
        }
        let from = wrap(at);
        let n = CHUNK.min((end.max(from + 1) - from) as usize);
        let chunk = &mut block[..n];
        let next = get_opt(&shared.next);
        if let Some(next) = next.filter(|next| next.fill(from, chunk)) {
            set(&shared.current, next);
            set(&shared.next, None);
        } else if !get_arc(&shared.current).fill(from, chunk) {
            // Not rendered yet (the synthesiser is far faster than real time: not expected).
            if shared.stopped() {
                return;
            }
            std::thread::sleep(Duration::from_millis(1));
            continue;
        }
        let wrote = pcm.write(chunk);
        shared.underruns.store(pcm.underruns(), Relaxed);
        if let Err(e) = wrote {
            return silent(shared, e);
        }
        written += n as u64;
        let delay = pcm.delay();
        let played = written.saturating_sub(delay);
        set(&shared.heard, Some(((origin + played) as f64 / RATE as f64, Instant::now())));
        shared.state.store(PLAYING, Relaxed);
        if delay == 0 {
            // A device that keeps no queue (a file, a null sink) takes sound
            // as fast as it comes: hold it to real time.
            let ahead = played as f64 / RATE as f64 - began.elapsed().as_secs_f64();
            if ahead > 0.0 {
                std::thread::sleep(Duration::from_secs_f64(ahead));
            }
        }
    }
    if !shared.quit() {
        pcm.drain();
        set(&shared.heard, Some(((origin + written) as f64 / RATE as f64, Instant::now())));
    }
}

fn get_opt<T>(m: &Mutex<Option<Arc<T>>>) -> Option<Arc<T>> {
    m.lock().unwrap_or_else(|e| e.into_inner()).clone()
}

/// No sound: the picture goes on alone, and the user is told in one line.
fn silent(shared: &Shared, e: raytro_pcm::Error) {
    shared.state.store(SILENT, Relaxed);
    let (what, reason) = e.parts();
    let reason = String::from_utf8_lossy(reason);
    let reason = if reason.is_empty() { String::new() } else { format!(" ({reason})") };
    eprintln!("raytro: no sound: {what}{reason}; playing silent");
}
