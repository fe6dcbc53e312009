//! `raytro bench`: speed beside error. Every configuration (scene, size,
//! square size, refinement rule) is timed on all cores over fixed moments and
//! compared, frame by frame, with the per-pixel reference of the same moment,
//! in the same run; the configurations take turns render by render. Writes
//! `docs/bench/`: a Markdown table, a CSV and an SVG chart of time against
//! error. Besides the rules at every square size, square 8 is measured at
//! the rungs of the quality ladder listed in [`RUNGS`], each a row of its
//! own. The goals are ratios measured in the same run. First, the
//! synthesiser's real-time factor: the whole built-in song rendered on one core.


pub mod shown;

use crate::engine::fixed::List;
use crate::engine::frame::Frame;
use crate::engine::scene::Scene;
use crate::engine::subdivision::{Rule, Settings, DEFAULT_SQUARE, LADDER};
use crate::engine::timeline::{Text, Timeline, MAX_TEXTS};
use crate::engine::tracer::Stats;
use crate::engine::Isa;
use crate::headless::image;
use crate::{audio, intro, render};
use raytro_synth::Song;
use std::fmt::Write as _;
use std::time::Instant;

/// What is rendered: moments of the intro, or the thesis scene.
#[derive(Clone)]
struct Config {
    name: &'static str,
    width: u32,
    height: u32,
    /// Intro times; the thesis preset has one still moment.
    times: Vec<f32>,
    thesis: bool,
}

/// One measured line of the report.
#[derive(Clone, Debug)]
pub struct Row {
    pub config: &'static str,
    pub width: u32,
    pub height: u32,
    pub square: u32,
    /// None for the per-pixel reference.
    pub rule: Option<Rule>,
    /// The rung of the quality ladder, for the rows of [`RUNGS`].
    pub rung: Option<u32>,
    pub frames: usize,
    pub median_ms: f64,
    pub p95_ms: f64,
    pub points_per_pixel: f64,
    /// Rays per second: primary, shadow, reflected, refracted, total.
    pub rays_per_s: [f64; 5],
    pub psnr_mean: f64,
    pub psnr_worst: f64,
    pub max_abs: u32,
    pub off_by_2: f64,
    pub flip_mean: f64,
}

pub struct Options {
    pub quick: bool,
    pub out: std::path::PathBuf,
}

/// Square sizes measured; 1 is the per-pixel reference.
const SQUARES: [u32; 6] = [1, 2, 4, 8, 16, 32];
const QUICK_SQUARES: [u32; 3] = [1, 8, 16];
const RULES: [Rule; 2] = [Rule::Thesis, Rule::Improved];
/// Rungs of the ladder also measured (rung 0 is the improved rule's row):
/// the last without a weak layer, three of the layered ones of hard span
/// 1 (rung 5 lies between rungs 4 and 6), the cheapest at square 8 and the
/// one at square 16.
const RUNGS: [u32; 6] = [4, 6, 7, 8, 10, 11];

/// The scene and texts of `config` at `t`.
type SceneTexts<'a> = (Scene, List<Text<'a>, MAX_TEXTS>);

fn shown_at<'a>(timeline: &'a Timeline, song: &Song, config: &Config, t: f32) -> SceneTexts<'a> {
    if config.thesis {
        (Scene::thesis(), List::new())
    } else {
        let m = intro::moment(timeline, song, t);
        (m.scene, m.texts)
    }
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i]
}

/// ꟻLIP mean error of `image` against `reference` (NVIDIA's perceptual metric).
#[cfg(feature = "flip")]
pub fn flip(image: &[u32], reference: &[u32], w: u32, h: u32) -> f64 {
    let a = nv_flip::FlipImageRgb8::with_data(w, h, &image::to_rgb(reference));
    let b = nv_flip::FlipImageRgb8::with_data(w, h, &image::to_rgb(image));
    let error = nv_flip::flip(a, b, nv_flip::DEFAULT_PIXELS_PER_DEGREE);
    nv_flip::FlipPool::from_image(&error).mean() as f64
}

/// Without the `flip` feature there is no ꟻLIP: 0, shown as `–`.
#[cfg(not(feature = "flip"))]
pub fn flip(_: &[u32], _: &[u32], _: u32, _: u32) -> f64 {
    0.0
}

/// The figures of one configuration (`settings`, or the per-pixel reference
/// when None) as its moments are rendered.
struct Tally {
    settings: Option<Settings>,
    rung: Option<u32>,
    times: Vec<f64>,
    stats: Stats,
    total_s: f64,
    psnr_sum: f64,
    psnr_worst: f64,
    max_abs: u32,
    off: f64,
    flip_sum: f64,
    /// The configuration's last render, for [`Tally::measure`].
    image: Vec<u32>,
}

impl Tally {
    fn new(settings: Option<Settings>) -> Tally {
        Tally { settings, rung: None, times: Vec::new(), stats: Stats::default(), total_s: 0.0, psnr_sum: 0.0, psnr_worst: f64::INFINITY, max_abs: 0, off: 0.0, flip_sum: 0.0, image: Vec::new() }
    }

    /// Times one render of `(scene, texts)` (from `Frame::new` on) into
    /// the tally's image.
    fn render(&mut self, (scene, texts): &SceneTexts, config: &Config) {
        let (w, h) = (config.width, config.height);
        self.image.resize((w * h) as usize, 0);
        let start = Instant::now();
        let frame = Frame::new(scene, texts, w, h);
        let s = match self.settings {
            Some(s) => render::render(&frame, &s, &mut self.image),
            None => render::render_reference(&frame, &Settings::default(), &mut self.image),
        };
        let dt = start.elapsed().as_secs_f64();
        self.times.push(dt * 1e3);
        self.total_s += dt;
        self.stats.add(&s);
    }

    /// The error of the last render against `reference`.
    fn measure(&mut self, config: &Config, reference: &[u32], with_flip: bool) {
        let e = image::compare(&self.image, reference);
        self.psnr_sum += e.psnr.min(99.0);
        self.psnr_worst = self.psnr_worst.min(e.psnr);
        self.max_abs = self.max_abs.max(e.max_abs);
        self.off += e.off_by_more_than_2;
        if with_flip && self.settings.is_some() {
            self.flip_sum += flip(&self.image, reference, config.width, config.height);
        }
    }

    fn row(mut self, config: &Config) -> Row {
        let (w, h) = (config.width, config.height);
        self.times.sort_by(|a, b| a.total_cmp(b));
        let n = config.times.len() as f64;
        let per_s = |x: u64| x as f64 / self.total_s;
        Row {
            config: config.name,
            width: w,
            height: h,
            square: self.settings.map_or(1, |s| s.square),
            rule: self.settings.map(|s| s.rule),
            rung: self.rung,
            frames: self.times.len(),
            median_ms: percentile(&self.times, 0.5),
            p95_ms: percentile(&self.times, 0.95),
            points_per_pixel: self.stats.points as f64 / (self.times.len() as f64 * (w * h) as f64),
            rays_per_s: [per_s(self.stats.points), per_s(self.stats.shadow), per_s(self.stats.reflected), per_s(self.stats.refracted), per_s(self.stats.rays())],
            psnr_mean: self.psnr_sum / n,
            psnr_worst: self.psnr_worst,
            max_abs: self.max_abs,
            off_by_2: self.off / n,
            flip_mean: self.flip_sum / n,
        }
    }
}

/// CPU model, cores and the instruction set the tracer uses.
pub fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| s.lines().find(|l| l.starts_with("model name")).and_then(|l| l.split(':').nth(1)).map(|s| s.trim().to_string()))
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    format!("{cpu}, {cores} cores ({} threads used), tracer ISA {}", rayon::current_num_threads(), Isa::detect().name())
}

/// The synthesiser on one core (the calling thread): seconds of sound in the
/// whole built-in song and the best time of `repeats` renders of it.
pub struct SynthSpeed {
    pub seconds: f64,
    pub best_s: f64,
}

impl SynthSpeed {
    pub fn measure(repeats: usize) -> SynthSpeed {
        let song = audio::builtin();
        let frames = song.frames() as u64;
        let mut best_s = f64::INFINITY;
        for _ in 0..repeats {
            let start = Instant::now();
            let pcm = audio::soundtrack(&song, frames);
            best_s = best_s.min(start.elapsed().as_secs_f64());
            std::hint::black_box(pcm);
        }
        SynthSpeed { seconds: frames as f64 / raytro_synth::RATE as f64, best_s }
    }

    pub fn line(&self) -> String {
        format!(
            "synth: the whole song ({:.1} s of sound) in {:.3} s on one core, {:.0}x real time (best of 3)",
            self.seconds,
            self.best_s,
            self.seconds / self.best_s
        )
    }
}

/// What is measured on `config`: the reference (square 1), both rules at
/// the other square sizes, and on the intro the rungs of [`RUNGS`].
fn tallies(config: &Config, squares: &[u32]) -> Vec<Tally> {
    let mut tallies = Vec::new();
    for &square in squares {
        if square == 1 {
            tallies.push(Tally::new(None));
        } else {
            tallies.extend(RULES.iter().map(|&rule| Tally::new(Some(Settings { square, rule, ..Settings::default() }))));
        }
        if square == DEFAULT_SQUARE && !config.thesis {
            for rung in RUNGS {
                let settings = LADDER[rung as usize].apply(&Settings::default());
                tallies.push(Tally { rung: Some(rung), ..Tally::new(Some(settings)) });
            }
        }
    }
    tallies
}

/// Runs the bench, prints the table and writes the files.
pub fn run(options: &Options) -> Result<(), String> {
    let timeline = intro::builtin();
    let song = audio::builtin();
    let with_flip = !options.quick && cfg!(feature = "flip");
    if !options.quick && !with_flip {
        println!("(no ꟻLIP column: build with `--features flip`, which needs a C++ compiler)");
    }
    println!("raytro bench{}: {}", if options.quick { " --quick" } else { "" }, machine());
    let synth = SynthSpeed::measure(3);
    println!("{}\n", synth.line());
    println!("{}", header_line());
    let squares: &[u32] = if options.quick { &QUICK_SQUARES } else { &SQUARES };
    let mut rows = Vec::new();
    for config in &configs(timeline.duration(), options.quick) {
        rows.extend(measure(&timeline, &song, config, squares, options.quick, with_flip));
    }
    println!();
    for line in verdicts(&rows) {
        println!("{line}");
    }
    write_reports(options, &rows, &synth)
}

/// The presets measured: the thesis's still frame, and the intro at one
/// moment per second (every 11th in the quick run).
fn configs(duration: f32, quick: bool) -> Vec<Config> {
    let step = if quick { 11 } else { 1 };
    let seconds: Vec<f32> = (0..duration.floor() as u32).step_by(step).map(|s| s as f32 + 0.5).collect();
    let mut configs = vec![Config { name: "thesis", width: 1024, height: 768, times: vec![0.0], thesis: true }];
    if !quick {
        configs.push(Config { name: "intro", width: 1280, height: 720, times: seconds.clone(), thesis: false });
    }
    configs.push(Config { name: "intro", width: 1920, height: 1080, times: seconds, thesis: false });
    configs
}

/// Every square size and rule of `squares` on `config`, and the rungs: a
/// row each, printed as it is done.
fn measure(timeline: &Timeline, song: &Song, config: &Config, squares: &[u32], quick: bool, with_flip: bool) -> Vec<Row> {
    // The thesis preset is one still frame: repeat it so the median means something.
    let repeats = match (config.thesis, quick) {
        (true, true) => 10,
        (true, false) => 30,
        (false, true) => 1,
        (false, false) => 3,
    };
    let mut tallies = tallies(config, squares);
    // Render by render, every configuration in turn: the machine's speed
    // drifts over a run, and this way each configuration sees the same
    // drift, so their ratios hold. Errors are measured after a moment's
    // renders: on this project's machine a render right after the
    // comparison took 1.5 to 4.7 ms longer at 1080p, one after as long
    // asleep did not (docs/performance.md, "The bench's renders back to
    // back").
    let mut reference = vec![0; (config.width * config.height) as usize];
    for &t in &config.times {
        let m = shown_at(timeline, song, config, t);
        render::render_reference(&Frame::new(&m.0, &m.1, config.width, config.height), &Settings::default(), &mut reference);
        for _ in 0..repeats {
            for tally in &mut tallies {
                tally.render(&m, config);
            }
        }
        for tally in &mut tallies {
            tally.measure(config, &reference, with_flip);
        }
    }
    tallies
        .into_iter()
        .map(|tally| {
            let row = tally.row(config);
            println!("{}", row_line(&row));
            row
        })
        .collect()
}

/// Writes the table, the CSV and the chart into `options.out`.
fn write_reports(options: &Options, rows: &[Row], synth: &SynthSpeed) -> Result<(), String> {
    std::fs::create_dir_all(&options.out).map_err(|e| format!("{}: {e}", options.out.display()))?;
    let write = |name: &str, text: String| {
        let path = options.out.join(name);
        std::fs::write(&path, text).map_err(|e| format!("{}: cannot write: {e}", path.display()))
    };
    let command = format!(
        "cargo run --release{} -- bench{} --out {}",
        if cfg!(feature = "flip") { " --features flip" } else { "" },
        if options.quick { " --quick" } else { "" },
        options.out.display()
    );
    write("bench.md", markdown(rows, synth, options.quick, &command))?;
    write("bench.csv", csv(rows))?;
    write("speed-error.svg", svg(rows))?;
    println!("wrote {}", ["bench.md", "bench.csv", "speed-error.svg"].map(|f| options.out.join(f).display().to_string()).join(", "));
    Ok(())
}

/// The rule column: the rule, or the ladder rung (one word, for scripts).
fn rule_name(r: &Row) -> String {
    match (r.rung, r.rule) {
        (Some(rung), _) => format!("rung{rung}"),
        (None, None) => "reference".into(),
        (None, Some(Rule::Thesis)) => "thesis".into(),
        (None, Some(Rule::Improved)) => "improved".into(),
    }
}

fn header_line() -> String {
    format!("{:<7} {:>9} {:>3} {:<9} {:>9} {:>8} {:>7} {:>9} {:>9} {:>9} {:>6} {:>7} {:>6}",
        "scene", "size", "sq", "rule", "median ms", "p95 ms", "pts/px", "Mrays/s", "PSNR dB", "worst dB", "max", ">2/255", "FLIP")
}

fn row_line(r: &Row) -> String {
    format!("{:<7} {:>9} {:>3} {:<9} {:>9.2} {:>8.2} {:>7.3} {:>9.1} {:>9} {:>9} {:>6} {:>6.2}% {:>6}",
        r.config, format!("{}x{}", r.width, r.height), r.square, rule_name(r), r.median_ms, r.p95_ms,
        r.points_per_pixel, r.rays_per_s[4] / 1e6, db(r.psnr_mean), db(r.psnr_worst), r.max_abs, r.off_by_2 * 100.0,
        if r.flip_mean > 0.0 { format!("{:.4}", r.flip_mean) } else { "-".into() })
}

fn db(x: f64) -> String {
    if x >= 99.0 { "exact".into() } else { format!("{x:.2}") }
}

fn find<'a>(rows: &'a [Row], config: &str, w: u32, square: u32, rule: Option<Rule>) -> Option<&'a Row> {
    rows.iter().find(|r| r.config == config && r.width == w && r.square == square && r.rule == rule && r.rung.is_none())
}

/// The goals of the project, ratios checked against this run's figures.
pub fn verdicts(rows: &[Row]) -> Vec<String> {
    let mut out = vec!["The goals (all cores, this machine, against the per-pixel reference of this run):".to_string()];
    let mut check = |ok: bool, text: String| out.push(format!("  [{}] {text}", if ok { "met" } else { "MISSED" }));
    let improved = Some(Rule::Improved);
    if let (Some(r1), Some(r8)) = (find(rows, "thesis", 1024, 1, None), find(rows, "thesis", 1024, 8, improved)) {
        let speedup = r1.median_ms / r8.median_ms;
        check(speedup >= 9.0 && r8.psnr_mean >= 40.0, format!(
            "thesis preset 1024x768, square 8: {speedup:.1}x faster than square 1 (the thesis: 9x) at {} dB (goal 40 dB)", db(r8.psnr_mean)));
    }
    // Square 8 at 1080p, the default and each rung: 5x the reference at the
    // median, p95 at most twice the median, PSNR mean 40 and worst 32 dB.
    if let Some(r1) = find(rows, "intro", 1920, 1, None) {
        for r in rows.iter().filter(|r| r.config == "intro" && r.width == 1920 && r.square == DEFAULT_SQUARE && r.rule == improved) {
            let (speedup, spread) = (r1.median_ms / r.median_ms, r.p95_ms / r.median_ms);
            check(speedup >= 5.0 && spread <= 2.0 && r.psnr_mean >= 40.0 && r.psnr_worst >= 32.0, format!(
                "intro 1920x1080, square 8 {}: {speedup:.2}x the reference at the median (goal 5x), p95/median {spread:.2} (goal 2), PSNR mean {} dB (goal 40), worst {} dB (goal 32)",
                rule_name(r), db(r.psnr_mean), db(r.psnr_worst)));
        }
    }
    // Dominance: at every square size the improved rule has less error for no
    // more than 1.25x the time, or equal error for less time.
    for config in ["thesis", "intro"] {
        for r in rows.iter().filter(|r| r.config == config && r.rule == improved && r.rung.is_none()) {
            if let Some(t) = find(rows, config, r.width, r.square, Some(Rule::Thesis)) {
                let better = r.psnr_mean >= t.psnr_mean;
                out.push(format!("  {config} {}x{} square {}: improved {} dB in {:.2} ms, thesis {} dB in {:.2} ms{}",
                    r.width, r.height, r.square, db(r.psnr_mean), r.median_ms, db(t.psnr_mean), t.median_ms,
                    if better { "" } else { " (thesis rule has less error)" }));
            }
        }
    }
    out
}

fn markdown(rows: &[Row], synth: &SynthSpeed, quick: bool, command: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# raytro bench{}\n", if quick { " (quick)" } else { "" });
    let _ = writeln!(s, "Machine: {}.  ", machine());
    let _ = writeln!(s, "Command: `{command}`. Times are whole frames on all cores");
    let _ = writeln!(s, "(timeline evaluation, tracing, filling, text), median and 95th percentile over");
    let _ = writeln!(s, "every moment and repeat; errors are against the per-pixel reference of the same");
    let _ = writeln!(s, "moment, rendered in the same run. The configurations of a scene and size take");
    let _ = writeln!(s, "turns render by render, so that the machine's drift over the run touches them");
    let _ = writeln!(s, "alike; the errors of a moment's last renders are measured after them, so that");
    let _ = writeln!(s, "renders run back to back. Intro moments: one per second (t = 0.5, 1.5, ...).\n");
    let _ = writeln!(s, "The soundtrack: {}, its 16-bit PCM included.\n", synth.line().trim_start_matches("synth: "));
    let _ = writeln!(s, "| scene | size | square | rule | frames | median ms | p95 ms | points/pixel | primary Mrays/s | shadow Mrays/s | reflected Mrays/s | refracted Mrays/s | total Mrays/s | PSNR mean dB | PSNR worst dB | max abs err | pixels off > 2/255 | ꟻLIP mean |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        let _ = writeln!(s, "| {} | {}x{} | {} | {} | {} | {:.2} | {:.2} | {:.3} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {} | {} | {} | {:.2}% | {} |",
            r.config, r.width, r.height, r.square, rule_name(r), r.frames, r.median_ms, r.p95_ms, r.points_per_pixel,
            r.rays_per_s[0] / 1e6, r.rays_per_s[1] / 1e6, r.rays_per_s[2] / 1e6, r.rays_per_s[3] / 1e6, r.rays_per_s[4] / 1e6,
            db(r.psnr_mean), db(r.psnr_worst), r.max_abs, r.off_by_2 * 100.0,
            if r.flip_mean > 0.0 { format!("{:.4}", r.flip_mean) } else { "–".into() });
    }
    let _ = writeln!(s, "\n![time against error](speed-error.svg)\n");
    for line in verdicts(rows) {
        let _ = writeln!(s, "{}", line.replacen("  ", "- ", 1));
    }
    s
}

fn csv(rows: &[Row]) -> String {
    let mut s = String::from("scene,width,height,square,rule,frames,median_ms,p95_ms,points_per_pixel,primary_rays_per_s,shadow_rays_per_s,reflected_rays_per_s,refracted_rays_per_s,total_rays_per_s,psnr_mean_db,psnr_worst_db,max_abs_error,share_off_by_more_than_2,flip_mean\n");
    for r in rows {
        let _ = writeln!(s, "{},{},{},{},{},{},{:.4},{:.4},{:.5},{:.0},{:.0},{:.0},{:.0},{:.0},{:.3},{:.3},{},{:.6},{:.6}",
            r.config, r.width, r.height, r.square, rule_name(r), r.frames, r.median_ms, r.p95_ms, r.points_per_pixel,
            r.rays_per_s[0], r.rays_per_s[1], r.rays_per_s[2], r.rays_per_s[3], r.rays_per_s[4],
            r.psnr_mean.min(99.0), r.psnr_worst.min(99.0), r.max_abs, r.off_by_2, r.flip_mean);
    }
    s
}

/// One panel per scene and size: median time (x, log scale) against mean PSNR
/// (y), a line per rule through its square sizes, the reference as a mark.
fn svg(rows: &[Row]) -> String {
    let mut panels: Vec<(&str, u32, u32)> = rows.iter().map(|r| (r.config, r.width, r.height)).collect();
    panels.dedup();
    let (pw, ph, margin) = (360.0, 260.0, 48.0);
    let width = panels.len() as f64 * (pw + margin) + margin;
    let mut s = format!("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width:.0}\" height=\"{:.0}\" font-family=\"sans-serif\" font-size=\"11\">\n", ph + 2.0 * margin + 20.0);
    s += "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
    for (i, &(config, w, h)) in panels.iter().enumerate() {
        let x0 = margin + i as f64 * (pw + margin);
        let y0 = margin;
        let these: Vec<&Row> = rows.iter().filter(|r| r.config == config && r.width == w).collect();
        let t_min = these.iter().map(|r| r.median_ms).fold(f64::INFINITY, f64::min).max(0.01) * 0.8;
        let t_max = these.iter().map(|r| r.median_ms).fold(0.0, f64::max) * 1.25;
        let p_min = these.iter().map(|r| r.psnr_mean.min(60.0)).fold(f64::INFINITY, f64::min).floor() - 1.0;
        let p_max = 60.0;
        let x = |t: f64| x0 + (t.ln() - t_min.ln()) / (t_max.ln() - t_min.ln()) * pw;
        let y = |p: f64| y0 + ph - (p.min(p_max) - p_min) / (p_max - p_min) * ph;
        let _ = writeln!(s, "<rect x=\"{x0}\" y=\"{y0}\" width=\"{pw}\" height=\"{ph}\" fill=\"none\" stroke=\"#888\"/>");
        let _ = writeln!(s, "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" font-weight=\"bold\">{config} {w}x{h}</text>", x0 + pw / 2.0, y0 - 18.0);
        let _ = writeln!(s, "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">median ms per frame (log)</text>", x0 + pw / 2.0, y0 + ph + 30.0);
        let _ = writeln!(s, "<text x=\"{}\" y=\"{}\" transform=\"rotate(-90 {} {})\" text-anchor=\"middle\">PSNR mean dB (60 = capped)</text>", x0 - 32.0, y0 + ph / 2.0, x0 - 32.0, y0 + ph / 2.0);
        // Ticks: a few times and every 5 dB.
        let mut tick = 10f64.powf(t_min.log10().floor());
        while tick <= t_max {
            for m in [1.0, 2.0, 5.0] {
                let t = tick * m;
                if t >= t_min && t <= t_max {
                    let _ = writeln!(s, "<line x1=\"{0:.1}\" y1=\"{1}\" x2=\"{0:.1}\" y2=\"{2}\" stroke=\"#eee\"/><text x=\"{0:.1}\" y=\"{3}\" text-anchor=\"middle\">{t}</text>", x(t), y0, y0 + ph, y0 + ph + 14.0);
                }
            }
            tick *= 10.0;
        }
        let mut p = (p_min / 5.0).ceil() * 5.0;
        while p <= p_max {
            let _ = writeln!(s, "<line x1=\"{x0}\" y1=\"{0:.1}\" x2=\"{1}\" y2=\"{0:.1}\" stroke=\"#eee\"/><text x=\"{2}\" y=\"{3:.1}\" text-anchor=\"end\">{p}</text>", y(p), x0 + pw, x0 - 4.0, y(p) + 4.0);
            p += 5.0;
        }
        for (rule, colour) in [(Some(Rule::Thesis), "#d62728"), (Some(Rule::Improved), "#1f77b4")] {
            let pts: Vec<&&Row> = these.iter().filter(|r| r.rule == rule && r.rung.is_none()).collect();
            let path: Vec<String> = pts.iter().map(|r| format!("{:.1},{:.1}", x(r.median_ms), y(r.psnr_mean))).collect();
            let _ = writeln!(s, "<polyline points=\"{}\" fill=\"none\" stroke=\"{colour}\" stroke-width=\"2\"/>", path.join(" "));
            for r in pts {
                let (cx, cy) = (x(r.median_ms), y(r.psnr_mean));
                let _ = writeln!(s, "<circle cx=\"{cx:.1}\" cy=\"{cy:.1}\" r=\"3\" fill=\"{colour}\"/><text x=\"{:.1}\" y=\"{:.1}\" fill=\"{colour}\">{}</text>", cx + 5.0, cy - 5.0, r.square);
            }
        }
        for r in these.iter().filter(|r| r.rung.is_some()) {
            let (cx, cy) = (x(r.median_ms), y(r.psnr_mean));
            let _ = writeln!(s, "<circle cx=\"{cx:.1}\" cy=\"{cy:.1}\" r=\"3\" fill=\"#2ca02c\"/><text x=\"{:.1}\" y=\"{:.1}\" fill=\"#2ca02c\">{}</text>", cx + 5.0, cy + 12.0, rule_name(r));
        }
        if let Some(r) = these.iter().find(|r| r.rule.is_none()) {
            let (cx, cy) = (x(r.median_ms), y(60.0));
            let _ = writeln!(s, "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"7\" height=\"7\" fill=\"black\"/><text x=\"{:.1}\" y=\"{:.1}\">reference</text>", cx - 3.5, cy - 3.5, cx - 20.0, cy + 16.0);
        }
        // The legend in the middle band, between the two rules' curves.
        let _ = writeln!(s, "<text x=\"{}\" y=\"{}\" fill=\"#1f77b4\">— improved rule</text><text x=\"{}\" y=\"{}\" fill=\"#d62728\">— thesis rule</text>", x0 + 8.0, y0 + ph * 0.5, x0 + 8.0, y0 + ph * 0.5 + 14.0);
    }
    s += "</svg>\n";
    s
}

