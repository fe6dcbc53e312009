//! The command line: `raytro` plays, `raytro render` writes PNGs headless,
//! `raytro scene` prints the evaluated scene as JSON, `raytro bench` measures
//! speed against error. Every mistake is one line naming the culprit.

use lexopt::{Arg, Parser};
use raytro_engine::frame::MAX_SIDE;
use raytro_engine::governor::Steps;
use raytro_engine::subdivision::{Rule, DEFAULT_SQUARE, LADDER, MAX_SQUARE};
use raytro_lex::NotSeconds;
use std::path::PathBuf;

pub const USAGE: &str = "\
raytro: a 64k intro, ray traced on the CPU in real time

USAGE:
    raytro [OPTIONS]                      play the intro in a window
    raytro render [OPTIONS] --out PATH    render frames to PNG files, headless
    raytro render --audio FILE.wav        write the soundtrack as a WAV file
    raytro scene [--time T]               print the scene at T as JSON
    raytro bench [--quick] [--out DIR]    measure speed against error [target/bench/]
    raytro bench --shown [OPTIONS]        measure the frames a viewer is shown

PLAYER OPTIONS:
    --fullscreen        start in borderless fullscreen
    --size WxH          window size [default: 1280x720]
    --start T           start at T seconds
    --hold T            show the frame at T and stay there
    --loop              start over at the end instead of exiting
    --square N          adaptive square size, 1 traces every pixel [default: 8]
    --scale S           auto (quality rungs, then resolution), or a fixed factor
                        0.1..1 at full quality [default: auto]
    --fps               show the frame rate in the title, print a summary on exit
                        (and, with sound, how often the sound device ran dry)
    --timeline FILE     play FILE instead of the built-in timeline (reloaded on change)
    --song FILE         play FILE instead of the built-in song (reloaded on change);
                        lights with a pulse follow its kick, also when muted
    --mute              no sound
    --threads N         render threads [default: all cores]
    -h, --help          print this help
    -V, --version       print the version

KEYS:
    F fullscreen, W window, Esc quit

RENDER OPTIONS:
    --time T            the moment to render [default: 0]
    --from A --to B     render every frame from A to B seconds ...
    --rate R            ... at R frames per second [default: 30]
    --size WxH          image size [default: 1280x720]
    --out PATH          PNG file, or a directory for --from/--to (frame_00000.png ...)
    --square N          adaptive square size [default: 8]
    --quality N         quality rung, 0 (the default) to 11 (cheapest); sets the square
    --rule RULE         refinement rule: improved or thesis [default: improved]
    --reference         trace every pixel (the per-pixel reference)
    --points            paint the points the subdivision traced magenta
    --audio FILE        also (or only) write the whole soundtrack, 16-bit stereo WAV
    --timeline FILE, --song FILE, --threads N   as for the player

BENCH --shown OPTIONS (the intro replayed in real time as the player plays it):
    --size WxH          window size [default: 1920x1080 and 1280x720]
    --rate HZ           refresh rate [default: 60]
    --scale S           auto (the player's governor) or a fixed factor
                        [default: both auto and 1 with square 8]
    --governor G        what the governor lowers: ladder (the player's: quality
                        rungs at full size, then the scale) or scale [default: ladder]
    --square N          adaptive square size [default: 8]
    --quick             eleven spans of 3 s (every shot, the glass approach and
                        the mirrors) instead of the whole intro
    --out DIR           where the table, CSV and chart go [default: target/bench-shown]

SCENE OPTIONS:
    --time T [default: 0], --timeline FILE, --song FILE (lights with a pulse follow its kick)
";

#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    Play(Play),
    Render(Render),
    Scene(Scene),
    Bench(Bench),
    Help,
    Version,
}

/// Internal resolution of the player.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scale {
    /// Lowered when frames are too slow, raised when there is time to spare.
    Auto,
    Fixed(f32),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Play {
    pub fullscreen: bool,
    pub size: (u32, u32),
    pub start: f32,
    pub hold: Option<f32>,
    pub looped: bool,
    pub square: u32,
    pub scale: Scale,
    pub fps: bool,
    pub timeline: Option<PathBuf>,
    pub threads: Option<usize>,
    /// No sound.
    pub mute: bool,
    pub song: Option<PathBuf>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Times {
    One(f32),
    /// From, to, frames per second.
    Range(f32, f32, f32),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Render {
    pub times: Times,
    pub size: (u32, u32),
    /// Frames go here; None with `--audio` alone.
    pub out: Option<PathBuf>,
    /// The soundtrack's WAV file.
    pub audio: Option<PathBuf>,
    pub song: Option<PathBuf>,
    pub square: u32,
    /// A rung of the engine's quality ladder, which sets the square too.
    pub quality: Option<u32>,
    pub rule: Rule,
    pub reference: bool,
    /// Paint the traced points instead of their colour.
    pub points: bool,
    pub timeline: Option<PathBuf>,
    pub threads: Option<usize>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    pub time: f32,
    pub timeline: Option<PathBuf>,
    pub song: Option<PathBuf>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Bench {
    pub quick: bool,
    /// `--shown`: the frames a viewer is shown, at `sizes` and `rate`, with
    /// the player's governor or a fixed `scale`, and `square`.
    pub shown: bool,
    pub size: Option<(u32, u32)>,
    pub rate: Option<f32>,
    pub scale: Option<Scale>,
    /// The steps the governor walks: the player's ladder, or the scale alone.
    pub governor: Option<Steps>,
    pub square: Option<u32>,
    /// Where the report goes; by default `target/bench` (quick: `target/bench-quick`;
    /// `--shown`: `target/bench-shown`, quick: `target/bench-shown-quick`).
    pub out: Option<PathBuf>,
    pub threads: Option<usize>,
}

pub const DEFAULT_SIZE: (u32, u32) = (1280, 720);

/// Parses the arguments after the program name.
pub fn parse(args: impl IntoIterator<Item = std::ffi::OsString>) -> Result<Command, String> {
    let mut args: Vec<_> = args.into_iter().collect();
    let sub = match args.first().and_then(|a| a.to_str()) {
        Some(s @ ("render" | "scene" | "bench")) => Some(s.to_string()),
        Some(s) if !s.starts_with('-') => return Err(format!("unknown command `{s}` (try `raytro --help`)")),
        _ => None,
    };
    if sub.is_some() {
        args.remove(0);
    }
    let mut p = Parser::from_args(args);
    match sub.as_deref() {
        Some("render") => parse_render(&mut p),
        Some("scene") => parse_scene(&mut p),
        Some("bench") => parse_bench(&mut p),
        _ => parse_play(&mut p),
    }
}

fn err(e: lexopt::Error) -> String {
    e.to_string()
}

/// The next option as `--long` or `-s`; a bare value is an error here.
fn next_option(p: &mut Parser) -> Result<Option<String>, String> {
    Ok(match p.next().map_err(err)? {
        None => None,
        Some(Arg::Long(l)) => Some(format!("--{l}")),
        Some(Arg::Short(c)) => Some(format!("-{c}")),
        Some(Arg::Value(v)) => return Err(format!("unexpected argument `{}` (try `raytro --help`)", v.to_string_lossy())),
    })
}

/// Options every command takes; false if `option` is not one of them.
fn common(option: &str, p: &mut Parser, timeline: &mut Option<PathBuf>, threads: &mut Option<usize>) -> Result<bool, String> {
    match option {
        "--timeline" => *timeline = Some(p.value().map_err(|_| "--timeline needs a file")?.into()),
        "--threads" => *threads = Some(count(p, "--threads", 1, 1024)? as usize),
        _ => return Ok(false),
    }
    Ok(true)
}

fn parse_play(p: &mut Parser) -> Result<Command, String> {
    let mut play = Play {
        fullscreen: false,
        size: DEFAULT_SIZE,
        start: 0.0,
        hold: None,
        looped: false,
        square: DEFAULT_SQUARE,
        scale: Scale::Auto,
        fps: false,
        timeline: None,
        threads: None,
        mute: false,
        song: None,
    };
    while let Some(arg) = next_option(p)? {
        if common(&arg, p, &mut play.timeline, &mut play.threads)? {
            continue;
        }
        match arg.as_str() {
            "-h" | "--help" => return Ok(Command::Help),
            "-V" | "--version" => return Ok(Command::Version),
            "--fullscreen" => play.fullscreen = true,
            "--size" => play.size = size(p)?,
            "--start" => play.start = time(p, "--start")?,
            "--hold" => play.hold = Some(time(p, "--hold")?),
            "--loop" => play.looped = true,
            "--square" => play.square = count(p, "--square", 1, MAX_SQUARE)?,
            "--scale" => play.scale = scale(p)?,
            "--fps" => play.fps = true,
            "--mute" => play.mute = true,
            "--song" => play.song = Some(song(p)?),
            other => return Err(unexpected(other)),
        }
    }
    Ok(Command::Play(play))
}

fn parse_render(p: &mut Parser) -> Result<Command, String> {
    let (mut time_at, mut from, mut to, mut rate) = (None, None, None, None);
    let mut r = Render {
        times: Times::One(0.0),
        size: DEFAULT_SIZE,
        out: None,
        audio: None,
        song: None,
        square: DEFAULT_SQUARE,
        quality: None,
        rule: Rule::Improved,
        reference: false,
        points: false,
        timeline: None,
        threads: None,
    };
    let mut out = None;
    while let Some(arg) = next_option(p)? {
        if common(&arg, p, &mut r.timeline, &mut r.threads)? {
            continue;
        }
        match arg.as_str() {
            "-h" | "--help" => return Ok(Command::Help),
            "--time" => time_at = Some(time(p, "--time")?),
            "--from" => from = Some(time(p, "--from")?),
            "--to" => to = Some(time(p, "--to")?),
            "--rate" => rate = Some(positive(p, "--rate", 1000.0)?),
            "--size" => r.size = size(p)?,
            "--out" => out = Some(path(p, "--out")?),
            "--square" => r.square = count(p, "--square", 1, MAX_SQUARE)?,
            "--quality" => r.quality = Some(count(p, "--quality", 0, LADDER.len() as u32 - 1)?),
            "--rule" => r.rule = rule(p)?,
            "--reference" => r.reference = true,
            "--points" => r.points = true,
            "--audio" => r.audio = Some(PathBuf::from(p.value().map_err(|_| "--audio needs a WAV file")?)),
            "--song" => r.song = Some(song(p)?),
            other => return Err(unexpected(other)),
        }
    }
    if r.quality.is_some() && r.square != DEFAULT_SQUARE {
        return Err("--quality sets the square size; give it or --square, not both".into());
    }
    r.out = out;
    if r.out.is_none() && (r.audio.is_none() || time_at.is_some() || from.is_some() || to.is_some()) {
        return Err("render needs --out PATH (a PNG file, or a directory with --from/--to), or --audio FILE.wav".into());
    }
    if r.points && r.reference {
        return Err("--points shows the subdivision's traced points; --reference traces every pixel".into());
    }
    r.times = render_times(time_at, from, to, rate)?;
    Ok(Command::Render(r))
}

/// The frames `--time`, or `--from`, `--to` and `--rate`, ask for.
fn render_times(time_at: Option<f32>, from: Option<f32>, to: Option<f32>, rate: Option<f32>) -> Result<Times, String> {
    match (time_at, from, to) {
        (Some(_), Some(_), _) | (Some(_), _, Some(_)) => Err("give either --time or --from/--to, not both".into()),
        (_, Some(a), Some(b)) if b < a => Err(format!("--to {b} is before --from {a}")),
        (_, Some(a), Some(b)) => Ok(Times::Range(a, b, rate.unwrap_or(30.0))),
        (_, Some(_), None) => Err("--from needs --to".into()),
        (_, None, Some(_)) => Err("--to needs --from".into()),
        (_, None, None) if rate.is_some() => Err("--rate goes with --from/--to".into()),
        (t, None, None) => Ok(Times::One(t.unwrap_or(0.0))),
    }
}

fn parse_scene(p: &mut Parser) -> Result<Command, String> {
    let mut s = Scene { time: 0.0, timeline: None, song: None };
    let mut threads = None;
    while let Some(arg) = next_option(p)? {
        if common(&arg, p, &mut s.timeline, &mut threads)? {
            continue;
        }
        match arg.as_str() {
            "-h" | "--help" => return Ok(Command::Help),
            "--time" => s.time = time(p, "--time")?,
            "--song" => s.song = Some(song(p)?),
            other => return Err(unexpected(other)),
        }
    }
    Ok(Command::Scene(s))
}

fn parse_bench(p: &mut Parser) -> Result<Command, String> {
    let mut b = Bench { quick: false, shown: false, size: None, rate: None, scale: None, governor: None, square: None, out: None, threads: None };
    let mut timeline = None;
    while let Some(arg) = next_option(p)? {
        if common(&arg, p, &mut timeline, &mut b.threads)? {
            if timeline.is_some() {
                return Err("bench measures the built-in intro; --timeline does not apply".into());
            }
            continue;
        }
        match arg.as_str() {
            "-h" | "--help" => return Ok(Command::Help),
            "--quick" => b.quick = true,
            "--out" => b.out = Some(path(p, "--out")?),
            "--shown" => b.shown = true,
            "--size" => b.size = Some(size(p)?),
            "--rate" => b.rate = Some(positive(p, "--rate", 1000.0)?),
            "--scale" => b.scale = Some(scale(p)?),
            "--governor" => b.governor = Some(governor(p)?),
            "--square" => b.square = Some(count(p, "--square", 1, MAX_SQUARE)?),
            other => return Err(unexpected(other)),
        }
    }
    let shown_only = [(b.size.is_some(), "--size"), (b.rate.is_some(), "--rate"), (b.scale.is_some(), "--scale"), (b.governor.is_some(), "--governor"), (b.square.is_some(), "--square")];
    if let Some((_, flag)) = shown_only.iter().find(|(given, _)| *given && !b.shown) {
        return Err(format!("{flag} goes with `bench --shown`"));
    }
    if b.governor.is_some() && matches!(b.scale, Some(Scale::Fixed(_))) {
        return Err("--governor goes with --scale auto, not a fixed scale".into());
    }
    Ok(Command::Bench(b))
}

fn song(p: &mut Parser) -> Result<PathBuf, String> {
    Ok(p.value().map_err(|_| "--song needs a file")?.into())
}

/// A path that is not empty.
fn path(p: &mut Parser, flag: &str) -> Result<PathBuf, String> {
    let v = p.value().map_err(|_| format!("{flag} needs a path"))?;
    if v.is_empty() {
        return Err(format!("{flag} needs a path, got an empty one"));
    }
    Ok(v.into())
}

fn unexpected(option: &str) -> String {
    format!("unknown option `{option}` (try `raytro --help`)")
}

fn text(p: &mut Parser, flag: &str) -> Result<String, String> {
    let v = p.value().map_err(|_| format!("{flag} needs a value"))?;
    v.into_string().map_err(|v| format!("{flag}: `{}` is not valid text", v.to_string_lossy()))
}

/// A time in seconds: finite and not negative. Read by the reader the 64
/// KiB build reads its times with (`raytro_lex::seconds`), on the number
/// grammar of the timeline, so that the same text is the same moment
/// everywhere.
fn time(p: &mut Parser, flag: &str) -> Result<f32, String> {
    let s = text(p, flag)?;
    match raytro_lex::seconds(&s) {
        Ok(t) => Ok(t),
        Err(NotSeconds::Negative) => Err(format!("{flag} {s}: times cannot be negative")),
        Err(NotSeconds::NotANumber) => Err(format!("{flag}: expected a time in seconds, got `{s}`")),
    }
}

fn positive(p: &mut Parser, flag: &str, max: f32) -> Result<f32, String> {
    let s = text(p, flag)?;
    match s.parse::<f32>() {
        Ok(v) if v > 0.0 && v <= max => Ok(v),
        _ => Err(format!("{flag}: expected a number above 0 and at most {max}, got `{s}`")),
    }
}

fn count(p: &mut Parser, flag: &str, min: u32, max: u32) -> Result<u32, String> {
    let s = text(p, flag)?;
    match s.parse::<u32>() {
        Ok(v) if (min..=max).contains(&v) => Ok(v),
        _ => Err(format!("{flag}: expected a whole number from {min} to {max}, got `{s}`")),
    }
}

fn scale(p: &mut Parser) -> Result<Scale, String> {
    let s = text(p, "--scale")?;
    match s.parse::<f32>() {
        _ if s == "auto" => Ok(Scale::Auto),
        Ok(v) if (0.1..=1.0).contains(&v) => Ok(Scale::Fixed(v)),
        _ => Err(format!("--scale: expected `auto` or a factor from 0.1 to 1, got `{s}`")),
    }
}

fn governor(p: &mut Parser) -> Result<Steps, String> {
    match text(p, "--governor")?.as_str() {
        "ladder" => Ok(Steps::Ladder),
        "scale" => Ok(Steps::Scales),
        other => Err(format!("--governor: expected `ladder` or `scale`, got `{other}`")),
    }
}

fn rule(p: &mut Parser) -> Result<Rule, String> {
    match text(p, "--rule")?.as_str() {
        "improved" => Ok(Rule::Improved),
        "thesis" => Ok(Rule::Thesis),
        other => Err(format!("--rule: expected `improved` or `thesis`, got `{other}`")),
    }
}

/// `WxH`, each side from 1 to [`MAX_SIDE`].
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("--size: expected WIDTHxHEIGHT like 1280x720, got `{s}`");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    // Digits only: `str::parse` would also take a sign (`+5x5`).
    let side = |d: &str| if !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()) { d.parse::<u64>().ok() } else { None };
    let (w, h) = (side(w).ok_or_else(bad)?, side(h).ok_or_else(bad)?);
    if w == 0 || h == 0 {
        return Err(format!("--size {s}: width and height must be at least 1"));
    }
    if w > MAX_SIDE as u64 || h > MAX_SIDE as u64 {
        return Err(format!("--size {s}: at most {MAX_SIDE} pixels per side"));
    }
    Ok((w as u32, h as u32))
}

fn size(p: &mut Parser) -> Result<(u32, u32), String> {
    parse_size(&text(p, "--size")?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(args: &[&str]) -> Result<Command, String> {
        parse(args.iter().map(|s| s.into()))
    }

    #[test]
    fn defaults_play() {
        let Command::Play(p) = run(&[]).unwrap() else { panic!("not play") };
        assert_eq!((p.size, p.square, p.scale, p.hold), (DEFAULT_SIZE, 8, Scale::Auto, None));
    }

    #[test]
    fn play_flags() {
        let Command::Play(p) = run(&["--fullscreen", "--size", "640x480", "--hold", "3.5", "--loop", "--fps", "--scale", "1"]).unwrap() else {
            panic!("not play")
        };
        assert!(p.fullscreen && p.looped && p.fps && !p.mute);
        assert_eq!((p.size, p.hold, p.scale), ((640, 480), Some(3.5), Scale::Fixed(1.0)));
    }

    #[test]
    fn render_range_and_single() {
        let Command::Render(r) = run(&["render", "--from", "1", "--to", "2", "--rate", "10", "--out", "d/"]).unwrap() else { panic!() };
        assert_eq!(r.times, Times::Range(1.0, 2.0, 10.0));
        let Command::Render(r) = run(&["render", "--time", "4", "--out", "f.png", "--square", "1"]).unwrap() else { panic!() };
        assert_eq!((r.times, r.square, r.quality), (Times::One(4.0), 1, None));
        let Command::Render(r) = run(&["render", "--out", "f.png", "--quality", "2"]).unwrap() else { panic!() };
        assert_eq!(r.quality, Some(2));
    }

    #[test]
    fn bench_shown_flags() {
        let Command::Bench(b) = run(&["bench", "--shown", "--size", "640x360", "--rate", "30", "--scale", "1", "--square", "16", "--quick"]).unwrap() else {
            panic!("not bench")
        };
        assert!(b.shown && b.quick);
        assert_eq!((b.size, b.rate, b.scale, b.square), (Some((640, 360)), Some(30.0), Some(Scale::Fixed(1.0)), Some(16)));
        let Command::Bench(b) = run(&["bench", "--shown"]).unwrap() else { panic!("not bench") };
        assert_eq!((b.size, b.rate, b.scale, b.governor, b.square), (None, None, None, None, None));
        let Command::Bench(b) = run(&["bench", "--shown", "--governor", "scale"]).unwrap() else { panic!("not bench") };
        assert_eq!(b.governor, Some(Steps::Scales));
    }

    #[test]
    fn sound_flags() {
        let Command::Play(p) = run(&["--mute", "--song", "my.song"]).unwrap() else { panic!("not play") };
        assert!(p.mute);
        assert_eq!(p.song, Some("my.song".into()));
        let Command::Render(r) = run(&["render", "--audio", "intro.wav"]).unwrap() else { panic!() };
        assert_eq!((r.audio, r.out), (Some("intro.wav".into()), None));
        let Command::Render(r) = run(&["render", "--from", "0", "--to", "1", "--out", "d", "--audio", "a.wav", "--song", "s.song"]).unwrap() else {
            panic!()
        };
        assert_eq!((r.audio, r.out, r.song), (Some("a.wav".into()), Some("d".into()), Some("s.song".into())));
    }

    #[test]
    fn bad_input_is_one_clear_line() {
        for (args, needle) in [
            (&["--bogus"][..], "unknown option `--bogus`"),
            (&["--size", "0x0"], "at least 1"),
            (&["--size", "abc"], "expected WIDTHxHEIGHT"),
            (&["--size", "100000x100000"], "at most 16384"),
            (&["--start", "-1"], "cannot be negative"),
            (&["--hold", "nan"], "expected a time"),
            (&["--square", "0"], "from 1 to 64"),
            (&["--scale", "2"], "--scale"),
            (&["render"], "needs --out"),
            (&["render", "--audio", "a.wav", "--time", "3"], "needs --out"),
            (&["render", "--audio"], "--audio needs"),
            (&["--song"], "--song needs a file"),
            (&["render", "--out", "x.png", "--time", "1", "--from", "0", "--to", "2"], "not both"),
            (&["render", "--out", "d", "--from", "3", "--to", "2"], "before"),
            (&["render", "--out", "x.png", "--points", "--reference"], "--reference traces every pixel"),
            (&["render", "--out", "x.png", "--quality", "100"], "--quality: expected a whole number from 0"),
            (&["render", "--out", "x.png", "--quality", "1", "--square", "4"], "not both"),
            (&["frobnicate"], "unknown command"),
            (&["bench", "--rate", "60"], "goes with `bench --shown`"),
            (&["bench", "--shown", "--rate", "0"], "above 0"),
            (&["bench", "--shown", "--size", "0x5"], "at least 1"),
            (&["bench", "--shown", "--scale", "3"], "--scale"),
            (&["bench", "--shown", "--governor", "fast"], "expected `ladder` or `scale`"),
            (&["bench", "--governor", "scale"], "goes with `bench --shown`"),
            (&["bench", "--shown", "--governor", "scale", "--scale", "0.5"], "not a fixed scale"),
            (&["--size"], "needs a value"),
        ] {
            let e = run(args).unwrap_err();
            assert!(e.contains(needle), "{args:?}: `{e}` does not mention `{needle}`");
            assert!(!e.contains('\n'), "{args:?}: more than one line: {e}");
        }
    }
}
