//! `raytro`: plays the intro, or renders it headless. Exit status: 0 done,
//! 2 bad input (flags, sizes, times, timeline or song file), 1 anything else that
//! stopped it (no display, a file that cannot be written).

// On Windows a GUI program: a double click opens no console (see `console`).
#![cfg_attr(windows, windows_subsystem = "windows")]

use raytro::cli::{self, Command, Times};
use raytro::engine::frame::Frame;
use raytro::engine::governor::Steps;
use raytro::engine::subdivision::{Settings, LADDER};
use raytro::engine::timeline::Timeline;
use raytro::bench::{self, shown};
use raytro::headless::{image, scene_json};
use raytro::{audio, intro, player, render};
use std::path::Path;
use std::process::ExitCode;

/// Why a run stopped early.
enum Failure {
    /// The user's input is wrong: exit 2.
    Input(String),
    /// The environment failed us: exit 1.
    Runtime(String),
}

fn main() -> ExitCode {
    #[cfg(windows)]
    raytro::console::attach();
    // A panic is a bug; still, the user gets one line, not a backtrace.
    std::panic::set_hook(Box::new(|info| {
        let message = info.payload().downcast_ref::<&str>().map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_default();
        let at = info.location().map(|l| format!(" at {}:{}", l.file(), l.line())).unwrap_or_default();
        eprintln!("raytro: internal error{at}: {}", message.lines().next().unwrap_or(""));
    }));
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Input(m)) => {
            eprintln!("raytro: {m}");
            ExitCode::from(2)
        }
        Err(Failure::Runtime(m)) => {
            eprintln!("raytro: {m}");
            ExitCode::from(1)
        }
    }
}

fn run() -> Result<(), Failure> {
    let command = cli::parse(std::env::args_os().skip(1)).map_err(Failure::Input)?;
    let threads = match &command {
        Command::Play(p) => p.threads,
        Command::Render(r) => r.threads,
        Command::Bench(b) => b.threads,
        _ => None,
    };
    if let Some(n) = threads {
        rayon::ThreadPoolBuilder::new().num_threads(n).build_global().map_err(|e| Failure::Runtime(e.to_string()))?;
    }
    match command {
        Command::Help => {
            print_out(cli::USAGE.trim_end())
        }
        Command::Version => {
            print_out(&format!("raytro {}", env!("CARGO_PKG_VERSION")))
        }
        Command::Play(p) => {
            let source = intro::Source::new(p.timeline.clone());
            let timeline = source.load().map_err(Failure::Input)?;
            for t in [Some(p.start), p.hold].into_iter().flatten() {
                check_time(&timeline, t, if p.hold.is_some() { "--hold" } else { "--start" })?;
            }
            let song = audio::load_source(p.song.as_deref()).map_err(Failure::Input)?;
            player::run(&p, source, timeline, song).map_err(Failure::Runtime)
        }
        Command::Render(r) => render_command(&r),
        Command::Scene(s) => {
            let timeline = intro::Source::new(s.timeline).load().map_err(Failure::Input)?;
            let song = audio::load_source(s.song.as_deref()).map_err(Failure::Input)?;
            check_time(&timeline, s.time, "--time")?;
            let json = serde_json::to_string_pretty(&scene_json::scene_at(&timeline, &song, s.time)).expect("JSON of plain values");
            print_out(&json)
        }
        Command::Bench(b) if b.shown => {
            let out = b.out.unwrap_or_else(|| if b.quick { "target/bench-shown-quick" } else { "target/bench-shown" }.into());
            let square = b.square.unwrap_or(raytro::engine::subdivision::DEFAULT_SQUARE);
            let governed = shown::Config { mode: shown::Mode::Governed(b.governor.unwrap_or(Steps::Ladder)), square };
            let configs = match b.scale {
                Some(cli::Scale::Fixed(s)) => vec![shown::Config { mode: shown::Mode::Fixed(s), square }],
                Some(cli::Scale::Auto) => vec![governed],
                None if b.square.is_some() || b.governor.is_some() => vec![governed],
                None => vec![governed, shown::Config { mode: shown::Mode::Fixed(1.0), square }],
            };
            let sizes = b.size.map_or(shown::SIZES.to_vec(), |s| vec![s]);
            shown::run(&shown::Options { quick: b.quick, sizes, rate: b.rate.unwrap_or(60.0), configs, out }).map_err(Failure::Runtime)
        }
        Command::Bench(b) => {
            // The committed report in docs/bench changes only on an explicit `--out docs/bench`.
            let default = if b.quick { "target/bench-quick" } else { "target/bench" };
            let out = b.out.unwrap_or_else(|| default.into());
            bench::run(&bench::Options { quick: b.quick, out }).map_err(Failure::Runtime)
        }
    }
}

/// Prints to stdout; a closed pipe (`raytro scene | head`) is not an error.
fn print_out(text: &str) -> Result<(), Failure> {
    use std::io::Write;
    match writeln!(std::io::stdout(), "{text}") {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(Failure::Runtime(format!("cannot write to stdout: {e}"))),
        _ => Ok(()),
    }
}

fn check_time(timeline: &Timeline, t: f32, flag: &str) -> Result<(), Failure> {
    let end = timeline.duration();
    if t > end {
        // Shortest form: `1e30`, not thirty-one digits.
        let t = if t < 1e6 { t.to_string() } else { format!("{t:e}") };
        return Err(Failure::Input(format!("{flag} {t}: past the end of the intro ({end} s)")));
    }
    Ok(())
}

fn render_command(r: &cli::Render) -> Result<(), Failure> {
    let timeline = intro::Source::new(r.timeline.clone()).load().map_err(Failure::Input)?;
    let song = audio::load_source(r.song.as_deref()).map_err(Failure::Input)?;
    if let Some(path) = &r.audio {
        let pcm = audio::soundtrack(&song, audio::intro_frames(timeline.duration()));
        std::fs::write(path, audio::wav(&pcm)).map_err(|e| Failure::Runtime(format!("{}: cannot write: {e}", path.display())))?;
    }
    let Some(out) = &r.out else { return Ok(()) };
    let mut settings = Settings { square: r.square, rule: r.rule, show_points: r.points, ..Settings::default() };
    if let Some(q) = r.quality {
        settings = LADDER[q as usize].apply(&settings);
    }
    let (w, h) = r.size;
    let frame_at = |t: f32, path: &Path| -> Result<(), Failure> {
        let moment = intro::moment(&timeline, &song, t);
        let frame = Frame::new(&moment.scene, &moment.texts, w, h);
        let mut pixels = vec![0; (w * h) as usize];
        if r.reference {
            render::render_reference(&frame, &settings, &mut pixels);
        } else {
            render::render(&frame, &settings, &mut pixels);
        }
        image::write_png(path, &pixels, w, h).map_err(Failure::Runtime)
    };
    match r.times {
        Times::One(t) => {
            check_time(&timeline, t, "--time")?;
            frame_at(t, out)
        }
        Times::Range(from, to, rate) => {
            check_time(&timeline, to, "--to")?;
            std::fs::create_dir_all(out).map_err(|e| Failure::Runtime(format!("{}: cannot create the directory: {e}", out.display())))?;
            let frames = ((to - from) * rate).floor() as u64 + 1;
            let bar = indicatif::ProgressBar::new(frames).with_style(
                indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} frames, {elapsed} elapsed, {eta} left")
                    .expect("valid template"),
            );
            for i in 0..frames {
                let t = from + i as f32 / rate;
                frame_at(t, &out.join(format!("frame_{i:05}.png")))?;
                bar.inc(1);
            }
            bar.finish();
            Ok(())
        }
    }
}
