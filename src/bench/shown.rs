//! `raytro bench --shown`: the error of the frames a viewer is shown. Replays
//! the intro as the player does at a window size and refresh rate, on this
//! machine, with real timings: the intro clock is the wall clock, frames are
//! paced at the refresh rate, each one's rung and internal scale come from the
//! same governor, and it is rendered and up-scaled by the same code (at full
//! resolution straight into the window's buffer). A fixed
//! sample of the shown frames (the first after each sample time) is compared,
//! after the timed replay, with the per-pixel reference of the same moment.
//! The sampled frames are rendered again for that: a frame is a pure function
//! of its time and settings, so the copy is the frame that was shown.

use crate::engine::frame::Frame;
use crate::engine::governor::{internal_size, Governor, Step, Steps};
use crate::engine::present::{Presenter, Shown, Workers};
use crate::engine::subdivision::{Settings, LADDER};
use crate::engine::timeline::{Moment, Timeline};
use crate::headless::image;
use crate::present::{now_ns, Cores};
use crate::{audio, bench, intro, player, render};
use raytro_synth::Song;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Duration;

/// How the internal resolution is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mode {
    /// As the player: the governor walking `Steps` (the player's is the ladder).
    Governed(Steps),
    /// A fixed scale, as `raytro --scale S`.
    Fixed(f32),
}

/// One replayed configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Config {
    pub mode: Mode,
    pub square: u32,
}

pub struct Options {
    pub quick: bool,
    pub sizes: Vec<(u32, u32)>,
    pub rate: f32,
    pub configs: Vec<Config>,
    pub out: PathBuf,
}

/// Default window sizes.
pub const SIZES: [(u32, u32); 2] = [(1920, 1080), (1280, 720)];
/// Intro spans of the quick run: three seconds in each shot (two in "In
/// motion"), and the heaviest frames: the whole glass approach (33 to
/// 43.5 s) and the ball's inside, and two spans of the mirrors.
const QUICK_SPANS: [(f32, f32); 11] = [
    (4.0, 7.0), (16.0, 19.0), (30.0, 33.0), (33.0, 36.0), (36.0, 39.5), (39.5, 43.5), (44.0, 47.0),
    (51.0, 54.0), (57.0, 60.0), (72.0, 75.0), (86.0, 89.0),
];
/// The last rung of the ladder, for the chart's rung line.
const RUNGS: f32 = (LADDER.len() - 1) as f32;
/// Seconds between sampled frames.
const SAMPLE_STEP: f32 = 0.5;
const QUICK_SAMPLE_STEP: f32 = 0.5;

/// A shown frame kept for comparison.
#[derive(Clone, Copy, Debug)]
struct Kept {
    t: f32,
    step: Step,
    square: u32,
    psnr: f64,
    flip: f64,
}

/// What one replay measured.
struct Replay {
    size: (u32, u32),
    config: Config,
    seconds: f64,
    frames: usize,
    over_budget: usize,
    scale_sum: f64,
    rung_sum: f64,
    render_s: f64,
    upscale_s: f64,
    samples: Vec<Kept>,
}

impl Replay {
    fn fps(&self) -> f64 {
        self.frames as f64 / self.seconds
    }
    fn psnr(&self) -> (f64, f64, f64) {
        let mut p: Vec<f64> = self.samples.iter().map(|s| s.psnr.min(99.0)).collect();
        p.sort_by(f64::total_cmp);
        let mean = p.iter().sum::<f64>() / p.len().max(1) as f64;
        (mean, p.first().copied().unwrap_or(f64::NAN), p.get((p.len().saturating_sub(1)) / 20).copied().unwrap_or(f64::NAN))
    }
    fn flip(&self) -> Option<f64> {
        let f: Vec<f64> = self.samples.iter().map(|s| s.flip).filter(|f| f.is_finite()).collect();
        (!f.is_empty()).then(|| f.iter().sum::<f64>() / f.len() as f64)
    }
    fn name(&self) -> String {
        config_name(self.config)
    }
    /// Counts a shown frame; over budget is more than `period_ns` of work.
    fn count(&mut self, shown: &Shown, period_ns: f64) {
        self.frames += 1;
        self.scale_sum += shown.plan.step.scale as f64;
        self.rung_sum += shown.plan.step.rung as f64;
        self.render_s += shown.render_ns as f64 * 1e-9;
        self.upscale_s += shown.upscale_ns as f64 * 1e-9;
        self.over_budget += (shown.work_ns() as f64 > period_ns) as usize;
    }
}

fn config_name(c: Config) -> String {
    match c.mode {
        Mode::Governed(Steps::Ladder) => format!("player (governed: ladder), square {}", c.square),
        Mode::Governed(Steps::Scales) => format!("governed by scale only, square {}", c.square),
        Mode::Fixed(s) => format!("scale {s}, square {}", c.square),
    }
}

/// Replays `spans` of the intro at `size` and `rate` with `config`; the
/// frames shown, and the sample kept every `step` seconds.
fn replay(timeline: &Timeline, song: &Song, spans: &[(f32, f32)], step: f32, size: (u32, u32), rate: f32, config: Config) -> Replay {
    let (w, h) = size;
    let settings = Settings { square: config.square, ..Settings::default() };
    let period = 1e9 / rate as f64;
    // The player's buffers: the internal frame, sized for the window, and the
    // window's own.
    let mut inner = vec![0u32; (w * h) as usize];
    let mut window = vec![0u32; (w * h) as usize];
    let mut r = Replay { size, config, seconds: 0.0, frames: 0, over_budget: 0, scale_sum: 0.0, rung_sum: 0.0, render_s: 0.0, upscale_s: 0.0, samples: Vec::new() };
    for &(from, to) in spans {
        // Each span is a fresh `raytro --start FROM`.
        let governor = match config.mode {
            Mode::Governed(steps) => Governor::walking(steps, rate),
            Mode::Fixed(s) => Governor::fixed(s),
        };
        let mut presenter = Presenter::new(governor, rate, now_ns);
        let origin = presenter.now();
        let mut next_sample = from;
        loop {
            // The player sleeps until the next frame is due.
            let now = presenter.now();
            if now < presenter.due() {
                std::thread::sleep(Duration::from_nanos(presenter.due() - now));
            }
            let now = presenter.now();
            let t = from + ((now - origin) as f64 * 1e-9) as f32;
            if t >= to {
                r.seconds += (now - origin) as f64 * 1e-9;
                break;
            }
            let moment = intro::moment(timeline, song, t);
            let shown = replay_frame(&mut presenter, &moment, size, &settings, &mut window, &mut inner, &mut Cores);
            r.count(&shown, period);
            if t >= next_sample {
                r.samples.push(Kept { t, step: shown.plan.step, square: settings.square, psnr: f64::NAN, flip: f64::NAN });
                while next_sample <= t {
                    next_sample += step;
                }
            }
        }
    }
    r
}

/// One frame of the replay, as the player shows it: paced, then `moment`
/// through the player's frame step into `window` (`size`), through `inner`
/// below full resolution.
pub(crate) fn replay_frame<'a, W: Workers<'a>>(presenter: &mut Presenter, moment: &Moment<'a>, size: (u32, u32), settings: &Settings, window: &mut [u32], inner: &mut [u32], workers: &mut W) -> Shown {
    presenter.pace();
    let plan = presenter.plan(size.0, size.1);
    player::show(presenter, plan, moment, settings, window, inner, workers)
}

/// The frame shown at `sample`, rendered again, against the reference.
fn measure(timeline: &Timeline, song: &Song, size: (u32, u32), sample: &mut Kept, reference: &[u32], with_flip: bool) {
    let (w, h) = size;
    let settings = sample.step.settings(&Settings { square: sample.square, ..Settings::default() });
    let (iw, ih) = internal_size(w, h, sample.step.scale);
    let (inner, _) = render::render_at(timeline, song, sample.t, iw, ih, &settings);
    let mut shown = vec![0; (w * h) as usize];
    render::upscale(&inner, iw, ih, &mut shown, w, h);
    sample.psnr = image::compare(&shown, reference).psnr;
    if with_flip {
        sample.flip = bench::flip(&shown, reference, w, h);
    }
}

/// Runs every configuration at every size, prints a line per size and
/// writes the table, the CSV and the chart.
pub fn run(options: &Options) -> Result<(), String> {
    let timeline = intro::builtin();
    let song = audio::builtin();
    let duration = timeline.duration();
    let (spans, step): (Vec<(f32, f32)>, f32) =
        if options.quick { (QUICK_SPANS.to_vec(), QUICK_SAMPLE_STEP) } else { (vec![(0.0, duration)], SAMPLE_STEP) };
    let with_flip = !options.quick && cfg!(feature = "flip");
    println!("raytro bench --shown{}: {}", if options.quick { " --quick" } else { "" }, bench::machine());
    let mut replays = Vec::new();
    for &size in &options.sizes {
        for &config in &options.configs {
            let mut r = replay(&timeline, &song, &spans, step, size, options.rate, config);
            let mut reference = vec![0; (size.0 * size.1) as usize];
            for s in &mut r.samples {
                let moment = intro::moment(&timeline, &song, s.t);
                render::render_reference(&Frame::new(&moment.scene, &moment.texts, size.0, size.1), &Settings::default(), &mut reference);
                measure(&timeline, &song, size, s, &reference, with_flip);
            }
            let (mean, worst, p5) = r.psnr();
            println!("shown {}x{} @{} Hz: {:.1} fps, PSNR mean {:.1} dB, worst {:.1} dB  [{}: 5th percentile {:.1} dB, mean rung {:.1}, mean scale {:.2}, {:.1}% over budget]",
                size.0, size.1, options.rate, r.fps(), mean, worst, r.name(), p5, r.rung_sum / r.frames.max(1) as f64, r.scale_sum / r.frames.max(1) as f64,
                100.0 * r.over_budget as f64 / r.frames.max(1) as f64);
            replays.push(r);
        }
    }
    std::fs::create_dir_all(&options.out).map_err(|e| format!("{}: {e}", options.out.display()))?;
    let write = |name: &str, text: String| {
        let path = options.out.join(name);
        std::fs::write(&path, text).map_err(|e| format!("{}: cannot write: {e}", path.display()))
    };
    write("shown.md", markdown(&replays, options))?;
    write("shown.csv", csv(&replays))?;
    write("shown.svg", svg(&replays, duration))?;
    println!("wrote {}", ["shown.md", "shown.csv", "shown.svg"].map(|f| options.out.join(f).display().to_string()).join(", "));
    Ok(())
}

fn command(options: &Options) -> String {
    let mut c = String::from("raytro bench --shown");
    if options.quick {
        c += " --quick";
    }
    c
}

fn markdown(replays: &[Replay], options: &Options) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# raytro bench --shown{}\n", if options.quick { " (quick)" } else { "" });
    let _ = writeln!(s, "Machine: {}.  ", bench::machine());
    let _ = writeln!(s, "Command: `{}`. The intro replayed as the player plays it, in real time at", command(options));
    let _ = writeln!(s, "{} Hz{}: the wall clock drives the intro, the governor picks each frame's rung and internal", options.rate,
        if options.quick { format!(" over {} spans of 3 to 4 s (every shot, the whole glass approach)", QUICK_SPANS.len()) } else { " from start to end".into() });
    let _ = writeln!(s, "scale, frames are rendered and up-scaled by the player's code (at full resolution straight");
    let _ = writeln!(s, "into the window's buffer). A frame's time is its render plus up-scaling, and it is what the");
    let _ = writeln!(s, "governor budgets; over budget means more than one refresh period. The first");
    let _ = writeln!(s, "frame shown after every {} s is compared with the per-pixel reference of its t.\n",
        if options.quick { QUICK_SAMPLE_STEP } else { SAMPLE_STEP });
    let _ = writeln!(s, "| size | configuration | frames shown/s | PSNR mean dB | PSNR worst dB | PSNR 5th pct dB | ꟻLIP mean | mean rung | mean scale | over budget | mean render ms | mean up-scale ms | samples |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in replays {
        let (mean, worst, p5) = r.psnr();
        let n = r.frames.max(1) as f64;
        let _ = writeln!(s, "| {}x{} | {} | {:.1} | {:.2} | {:.2} | {:.2} | {} | {:.2} | {:.3} | {:.1}% | {:.2} | {:.2} | {} |",
            r.size.0, r.size.1, r.name(), r.fps(), mean, worst, p5, r.flip().map_or("–".into(), |f| format!("{f:.4}")),
            r.rung_sum / n, r.scale_sum / n, 100.0 * r.over_budget as f64 / n, r.render_s * 1e3 / n, r.upscale_s * 1e3 / n, r.samples.len());
    }
    let _ = writeln!(s, "\nThe chart: shown PSNR (top) and, below, the internal scale (solid) and the rung (dashed: rung 0 at 1, rung {} at 0) against t.", LADDER.len() - 1);
    let _ = writeln!(s, "\n![shown PSNR, internal scale and rung against t](shown.svg)");
    s
}

fn csv(replays: &[Replay]) -> String {
    let mut s = String::from("width,height,configuration,t,rung,scale,square,psnr_db,flip\n");
    for r in replays {
        for x in &r.samples {
            // The square the frame was rendered at: the rung's, from the replay's.
            let square = x.step.settings(&Settings { square: x.square, ..Settings::default() }).square;
            let _ = writeln!(s, "{},{},{},{:.4},{},{:.3},{},{:.3},{}", r.size.0, r.size.1, r.name().replace(',', ";"), x.t, x.step.rung, x.step.scale, square,
                x.psnr.min(99.0), if x.flip.is_finite() { format!("{:.5}", x.flip) } else { String::new() });
        }
    }
    s
}

/// One panel per size: shown PSNR (top), internal scale (bottom, solid) and
/// rung (bottom, dashed, rung 0 at the top) against t, a line per configuration.
fn svg(replays: &[Replay], duration: f32) -> String {
    let mut sizes: Vec<(u32, u32)> = replays.iter().map(|r| r.size).collect();
    sizes.dedup();
    let (pw, ph, sh, margin) = (560.0, 220.0, 90.0, 50.0);
    let height = sizes.len() as f64 * (ph + sh + 3.0 * margin) + margin;
    let width = pw + 2.0 * margin + 300.0;
    let colours = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e"];
    let mut s = format!("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width:.0}\" height=\"{height:.0}\" font-family=\"sans-serif\" font-size=\"11\">\n");
    s += "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
    for (i, &(w, h)) in sizes.iter().enumerate() {
        let x0 = margin;
        let y0 = margin + i as f64 * (ph + sh + 3.0 * margin);
        let ys = y0 + ph + margin * 0.6;
        let these: Vec<&Replay> = replays.iter().filter(|r| r.size == (w, h)).collect();
        let p_min = (these.iter().flat_map(|r| r.samples.iter().map(|x| x.psnr)).fold(60.0, f64::min) / 5.0).floor() * 5.0;
        let p_max = 60.0;
        let x = |t: f32| x0 + t as f64 / duration as f64 * pw;
        let y = |p: f64| y0 + ph - (p.min(p_max) - p_min) / (p_max - p_min) * ph;
        let yscale = |v: f32| ys + sh - v as f64 * sh;
        let _ = writeln!(s, "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" font-weight=\"bold\">shown frames, {w}x{h}</text>", x0 + pw / 2.0, y0 - 16.0);
        let _ = writeln!(s, "<rect x=\"{x0}\" y=\"{y0}\" width=\"{pw}\" height=\"{ph}\" fill=\"none\" stroke=\"#888\"/>");
        let _ = writeln!(s, "<rect x=\"{x0}\" y=\"{ys}\" width=\"{pw}\" height=\"{sh}\" fill=\"none\" stroke=\"#888\"/>");
        let mut p = p_min;
        while p <= p_max {
            let _ = writeln!(s, "<line x1=\"{x0}\" y1=\"{0:.1}\" x2=\"{1}\" y2=\"{0:.1}\" stroke=\"#eee\"/><text x=\"{2}\" y=\"{3:.1}\" text-anchor=\"end\">{p}</text>", y(p), x0 + pw, x0 - 4.0, y(p) + 4.0);
            p += 5.0;
        }
        for v in [0.25f32, 0.5, 0.75, 1.0] {
            let _ = writeln!(s, "<line x1=\"{x0}\" y1=\"{0:.1}\" x2=\"{1}\" y2=\"{0:.1}\" stroke=\"#eee\"/><text x=\"{2}\" y=\"{3:.1}\" text-anchor=\"end\">{v}</text>", yscale(v), x0 + pw, x0 - 4.0, yscale(v) + 4.0);
        }
        let mut t = 0.0;
        while t <= duration {
            let _ = writeln!(s, "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{t}</text>", x(t), ys + sh + 14.0);
            t += 10.0;
        }
        let _ = writeln!(s, "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">intro time t, s</text>", x0 + pw / 2.0, ys + sh + 30.0);
        let _ = writeln!(s, "<text x=\"{0}\" y=\"{1}\" transform=\"rotate(-90 {0} {1})\" text-anchor=\"middle\">PSNR dB</text>", x0 - 34.0, y0 + ph / 2.0);
        let _ = writeln!(s, "<text x=\"{0}\" y=\"{1}\" transform=\"rotate(-90 {0} {1})\" text-anchor=\"middle\">scale, rung</text>", x0 - 34.0, ys + sh / 2.0);
        for (k, r) in these.iter().enumerate() {
            let c = colours[k % colours.len()];
            lines(&mut s, r, c, x, y, yscale);
            let (mean, _, _) = r.psnr();
            let _ = writeln!(s, "<text x=\"{}\" y=\"{}\" fill=\"{c}\">{} ({:.1} fps, {:.1} dB)</text>", x0 + pw + 8.0, y0 + 14.0 + 28.0 * k as f64, r.name(), r.fps(), mean);
        }
    }
    s += "</svg>\n";
    s
}

/// The PSNR, scale and rung lines of one replay in colour `c`, broken
/// between spans (gaps of more than two sample steps).
fn lines(s: &mut String, r: &Replay, c: &str, x: impl Fn(f32) -> f64, y: impl Fn(f64) -> f64, yscale: impl Fn(f32) -> f64) {
    let mut path = String::new();
    let mut scale_path = String::new();
    let mut rung_path = String::new();
    let mut last = f32::NEG_INFINITY;
    for x_ in &r.samples {
        let cmd = if x_.t - last > 2.0 { " M" } else { " L" };
        last = x_.t;
        let _ = write!(path, "{cmd}{:.1},{:.1}", x(x_.t), y(x_.psnr));
        let _ = write!(scale_path, "{cmd}{:.1},{:.1}", x(x_.t), yscale(x_.step.scale));
        let _ = write!(rung_path, "{cmd}{:.1},{:.1}", x(x_.t), yscale(1.0 - x_.step.rung as f32 / RUNGS));
    }
    let _ = writeln!(s, "<path d=\"{}\" fill=\"none\" stroke=\"{c}\" stroke-width=\"1.5\"/>", path.trim_start());
    let _ = writeln!(s, "<path d=\"{}\" fill=\"none\" stroke=\"{c}\" stroke-width=\"1.5\"/>", scale_path.trim_start());
    let _ = writeln!(s, "<path d=\"{}\" fill=\"none\" stroke=\"{c}\" stroke-width=\"1\" stroke-dasharray=\"4 3\"/>", rung_path.trim_start());
}
