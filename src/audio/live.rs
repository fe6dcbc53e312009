//! The player's sound: one thread renders the song from frame 0 into
//! memory, another writes it from where the picture starts with the sound
//! writer both builds share (`raytro_pcm::writer`), and the picture clock
//! follows what the device has played (`raytro_pcm::clock`). A `--song`
//! file is watched and a good edit replaces the music where it plays.

use super::source::load;
use super::wav::intro_frames;
use raytro_pcm::Pcm;
use raytro_pcm::clock::{Follow, SoundState, State};
use raytro_pcm::writer::{self, Ended, Feed, Next, CHUNK, LATENCY_US};
use raytro_synth::{to_i16, Song, Synth, RATE};
use std::mem::MaybeUninit;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering::Relaxed};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime};

/// How often a `--song` file is checked for changes.
const POLL: Duration = Duration::from_millis(250);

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
    /// Where the sound is, for the picture clock.
    state: SoundState,
    /// The sound: intro time the device has played (unwrapped) at a wall
    /// time, seconds from `epoch`.
    heard: Mutex<Option<(f64, f64)>>,
    /// The origin of the wall times in `heard`.
    epoch: Instant,
    /// Times the device ran dry so far.
    underruns: AtomicU32,
}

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
        let shared = Arc::new(Shared::new(&song, options, epoch));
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
        let state = shared.state.get();
        // The sound starts where the picture first asks.
        let start = if state == State::Waiting { *shared.start.lock().unwrap_or_else(|e| e.into_inner()).get_or_insert(wall) } else { wall };
        let t = follow.picture(state, start, seconds(now), || get(&shared.heard));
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
        (shared.state.get() == State::Playing).then(|| shared.underruns.load(Relaxed))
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
    fn new(song: &Song, options: &Options, epoch: Instant) -> Shared {
        Shared {
            stop: AtomicBool::new(false),
            finish: AtomicBool::new(false),
            looped: options.looped,
            end: AtomicU64::new(intro_frames(options.duration).max(1)),
            current: Mutex::new(Arc::new(Rendered::new(song))),
            next: Mutex::new(None),
            start: Mutex::new(None),
            state: SoundState::new(),
            heard: Mutex::new(None),
            epoch,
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

    /// Frame `frame` of the unwrapped intro in the song: wrapped when looping.
    fn wrap(&self, frame: u64) -> u64 {
        if self.looped { frame % self.end.load(Relaxed) } else { frame }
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
    let mut first = [[0i16; 2]; CHUNK];
    // Start where the picture waits, once the music is rendered that far.
    let origin = loop {
        if shared.stopped() {
            return;
        }
        if let Some(t) = get(&shared.start) {
            let frame = (t * RATE as f64).round() as u64;
            if get_arc(&shared.current).fill(shared.wrap(frame), &mut first) {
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
    match writer::write(&mut pcm, &mut Playing { shared }, origin, RATE) {
        Ok(Ended::PlayedOut | Ended::Stopped) => {}
        Err(e) => silent(shared, e),
    }
}

/// The rendered song as the writer's feed.
struct Playing<'a> {
    shared: &'a Shared,
}

impl Feed for Playing<'_> {
    fn next(&mut self, at: u64, chunk: &mut [[i16; 2]; CHUNK]) -> Next {
        let shared = self.shared;
        if shared.quit() {
            return Next::Stop;
        }
        let end = shared.end.load(Relaxed);
        if !shared.looped && at >= end {
            return Next::End;
        }
        let from = shared.wrap(at);
        let n = CHUNK.min((end.max(from + 1) - from) as usize);
        let chunk = &mut chunk[..n];
        let next = get_opt(&shared.next);
        if let Some(next) = next.filter(|next| next.fill(from, chunk)) {
            set(&shared.current, next);
            set(&shared.next, None);
        } else if !get_arc(&shared.current).fill(from, chunk) {
            // Not rendered yet (the synthesiser is far faster than real time: not expected).
            return if shared.stopped() { Next::Stop } else { Next::Wait };
        }
        Next::Frames(n)
    }

    fn now(&self) -> f64 {
        self.shared.epoch.elapsed().as_secs_f64()
    }

    fn sleep(&self, seconds: f64) {
        std::thread::sleep(Duration::from_secs_f64(seconds));
    }

    fn heard(&mut self, frame: u64, at: f64) {
        set(&self.shared.heard, Some((frame as f64 / RATE as f64, at)));
        self.shared.state.set(State::Playing);
    }

    fn underruns(&mut self, count: u32) {
        self.shared.underruns.store(count, Relaxed);
    }
}

fn get_opt<T>(m: &Mutex<Option<Arc<T>>>) -> Option<Arc<T>> {
    m.lock().unwrap_or_else(|e| e.into_inner()).clone()
}

/// No sound: the picture goes on alone, and the user is told in one line.
fn silent(shared: &Shared, e: raytro_pcm::SoundError) {
    shared.state.set(State::Silent);
    eprintln!("raytro: {}", String::from_utf8_lossy(&e.silent_line().concat()));
}
