//! Speed against error of quality settings at full resolution, measured side
//! by side: every configuration renders each moment in turn (the first one,
//! the default, is the base of every time ratio), and each frame is compared
//! with the per-pixel reference of the same moment. Configurations with a
//! scale below 1 render smaller and are scaled up with the player's
//! up-scaler, as the player shows them.
//!
//!     cargo run --release --example ladder -- [--size WxH] [--step N] [--from A --to B] [--repeats N] [--timeline FILE] [--each] [CONFIG ...]
//!
//! A configuration is a comma-separated list of `sN` (square), `hN` (hard
//! span), `fN` (soft span), `tN` (textured fill through curved glass
//! up to N pixels), `wX` (ray weight), `dN` (depth cap), `kX` (hard
//! features of paths weaker than X soft), `lX` (paths weaker than X in the
//! weak layer of the layered fill), `eX` (split where the weak layer spreads
//! more than X), `c0` (no containment culling: the same
//! pixels), `xS`
//! (scale), `qN` (rung N of the engine's ladder) or `default`.
//! `--timeline FILE` measures another timeline (each against its own
//! reference); `--each` prints every moment's times and errors, the
//! reference's time first, instead of a dot.

use raytro::engine::frame::Frame;
use raytro::engine::governor::internal_size;
use raytro::engine::subdivision::{Settings, LADDER};
use raytro::headless::image;
use raytro::{intro, render};
use std::time::Instant;

#[derive(Clone)]
struct Config {
    name: String,
    settings: Settings,
    scale: f32,
    contain: bool,
}

fn parse(spec: &str) -> Result<Config, String> {
    let mut c = Config { name: spec.to_string(), settings: Settings::default(), scale: 1.0, contain: true };
    for part in spec.split(',').filter(|p| !p.is_empty() && *p != "default") {
        let (key, value) = part.split_at(1);
        let bad = || format!("bad part `{part}` in `{spec}`");
        let int = || value.parse::<u32>().map_err(|_| bad());
        let real = || value.parse::<f32>().map_err(|_| bad());
        match key {
            "s" => c.settings.square = int()?,
            "h" => c.settings.spans.hard = int()?,
            "f" => c.settings.spans.soft = int()?,
            "t" => c.settings.spans.curved = int()?,
            "w" => c.settings.limits.min_weight = real()?,
            "d" => c.settings.limits.max_depth = int()?,
            "k" => c.settings.limits.soft_below = real()?,
            "l" => c.settings.limits.weak_below = real()?,
            "e" => c.settings.limits.weak_spread = real()?,
            "x" => c.scale = real()?,
            "c" => c.contain = int()? != 0,
            "q" => {
                let q = LADDER.get(int()? as usize).ok_or_else(bad)?;
                c.settings = q.apply(&c.settings);
            }
            _ => return Err(bad()),
        }
    }
    Ok(c)
}

struct Meter {
    ms: Vec<f64>,
    ratio: Vec<f64>,
    psnr: Vec<f64>,
    points: u64,
    rays: u64,
    glass: Vec<bool>,
}

fn percentile(v: &[f64], p: f64) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[((s.len() - 1) as f64 * p).round() as usize]
}

fn main() -> Result<(), String> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let (mut size, mut step, mut repeats) = ((1920, 1080), 1, 2);
    let (mut from, mut to) = (0.0f32, f32::INFINITY);
    let mut specs = vec!["default".to_string()];
    let mut timeline = intro::builtin();
    let mut each = false;
    while !args.is_empty() {
        let a = args.remove(0);
        let mut value = || if args.is_empty() { Err(format!("{a} needs a value")) } else { Ok(args.remove(0)) };
        match a.as_str() {
            "--size" => {
                let v = value()?;
                let (w, h) = v.split_once('x').ok_or("--size WxH")?;
                size = (w.parse().map_err(|_| "--size WxH")?, h.parse().map_err(|_| "--size WxH")?);
            }
            "--step" => step = value()?.parse().map_err(|_| "--step N")?,
            "--from" => from = value()?.parse().map_err(|_| "--from T")?,
            "--to" => to = value()?.parse().map_err(|_| "--to T")?,
            "--repeats" => repeats = value()?.parse().map_err(|_| "--repeats N")?,
            "--each" => each = true,
            "--timeline" => timeline = intro::load(std::path::Path::new(&value()?))?,
            _ => specs.push(a),
        }
    }
    let configs: Vec<Config> = specs.iter().map(|s| parse(s)).collect::<Result<_, _>>()?;
    let (w, h) = size;
    let song = raytro::audio::builtin();
    let times: Vec<f32> = (0..timeline.duration().floor() as u32).step_by(step).map(|s| s as f32 + 0.5).filter(|t| (from..=to).contains(t)).collect();
    let mut meters: Vec<Meter> = configs.iter().map(|_| Meter { ms: vec![], ratio: vec![], psnr: vec![], points: 0, rays: 0, glass: vec![] }).collect();
    let mut reference = vec![0u32; (w * h) as usize];
    let mut shown = reference.clone();
    let mut inner = reference.clone();
    for &t in &times {
        let m = intro::moment(&timeline, &song, t);
        let mut reference_ms = f64::INFINITY;
        for _ in 0..repeats {
            let start = Instant::now();
            render::render_reference(&Frame::new(&m.scene, &m.texts, w, h), &Settings::default(), &mut reference);
            reference_ms = reference_ms.min(start.elapsed().as_secs_f64() * 1e3);
        }
        let mut best = vec![f64::INFINITY; configs.len()];
        for _ in 0..repeats {
            for (i, c) in configs.iter().enumerate() {
                let (iw, ih) = internal_size(w, h, c.scale);
                let start = Instant::now();
                let mut frame = Frame::new(&m.scene, &m.texts, iw, ih);
                if !c.contain {
                    frame.tracer = frame.tracer.without_containment();
                }
                let stats = render::render(&frame, &c.settings, &mut inner[..(iw * ih) as usize]);
                render::upscale(&inner[..(iw * ih) as usize], iw, ih, &mut shown, w, h);
                best[i] = best[i].min(start.elapsed().as_secs_f64() * 1e3);
                meters[i].points += stats.points;
                meters[i].rays += stats.rays();
            }
        }
        // The error outside the timed loop: a frame is a pure function of t.
        for (i, c) in configs.iter().enumerate() {
            let (iw, ih) = internal_size(w, h, c.scale);
            let mut frame = Frame::new(&m.scene, &m.texts, iw, ih);
            if !c.contain {
                frame.tracer = frame.tracer.without_containment();
            }
            render::render(&frame, &c.settings, &mut inner[..(iw * ih) as usize]);
            render::upscale(&inner[..(iw * ih) as usize], iw, ih, &mut shown, w, h);
            let e = image::compare(&shown, &reference);
            let mt = &mut meters[i];
            mt.ms.push(best[i]);
            mt.ratio.push(best[i] / best[0]);
            mt.psnr.push(e.psnr.min(99.0));
            mt.glass.push((26.0..54.0).contains(&t));
        }
        if each {
            let row: Vec<String> = meters.iter().map(|m| format!("{:7.2} ms {:5.2} dB", m.ms.last().unwrap(), m.psnr.last().unwrap())).collect();
            eprintln!("{t:6.1} reference {reference_ms:7.2} ms  {}", row.join("  "));
        } else {
            eprint!(".");
        }
    }
    eprintln!();
    println!("{w}x{h}, {} moments (every {step} s from 0.5), best of {repeats} side by side", times.len());
    println!("{:<24} {:>7} {:>7} {:>7} {:>7} {:>7} {:>7} {:>7} {:>7} {:>7} {:>7} {:>7}",
        "config", "mean ms", "med ms", "p95 ms", "A/B mn", "A/B md", "glassAB", "pts/px", "rays/px", "PSNR mn", "worst", "glassdB");
    let base_mean: f64 = meters[0].ms.iter().sum::<f64>();
    let base_glass: f64 = meters[0].ms.iter().zip(&meters[0].glass).filter(|(_, g)| **g).map(|(m, _)| m).sum();
    for (c, m) in configs.iter().zip(&meters) {
        let n = m.ms.len() as f64;
        let glass: f64 = m.ms.iter().zip(&m.glass).filter(|(_, g)| **g).map(|(x, _)| x).sum();
        let glass_psnr: Vec<f64> = m.psnr.iter().zip(&m.glass).filter(|(_, g)| **g).map(|(x, _)| *x).collect();
        let (iw, ih) = internal_size(w, h, c.scale);
        let per_px = |k: u64| k as f64 / (n * repeats as f64 * (iw * ih) as f64);
        println!("{:<24} {:>7.2} {:>7.2} {:>7.2} {:>7.3} {:>7.3} {:>7.3} {:>7.3} {:>7.3} {:>7.2} {:>7.2} {:>7.2}",
            c.name, m.ms.iter().sum::<f64>() / n, percentile(&m.ms, 0.5), percentile(&m.ms, 0.95),
            m.ms.iter().sum::<f64>() / base_mean, percentile(&m.ratio, 0.5), glass / base_glass,
            per_px(m.points), per_px(m.rays),
            m.psnr.iter().sum::<f64>() / n, m.psnr.iter().cloned().fold(f64::INFINITY, f64::min),
            glass_psnr.iter().sum::<f64>() / glass_psnr.len().max(1) as f64);
    }
    Ok(())
}
