//! The refinement rules on hand-made corners, and whole frames of the thesis
//! scene against the per-pixel reference, at odd sizes and square sizes.

use super::*;
use crate::frame::Frame;
use crate::test_support::psnr;
use crate::scene::Scene;

/// The rule at the default spans.
fn classify(rule: Rule, c: [&Sample; 4], span: u32) -> Fill {
    super::classify(rule, Spans::default(), c, span)
}

fn sample(rgb: u32, ids: u32, lights: u32, detail: u32) -> Sample {
    Sample { rgb, ids, lights, detail, ..Sample::default() }
}

#[test]
fn thesis_rule() {
    let a = sample(0x102030, 1, 1, 7);
    // Equal colours fill flat even across different objects.
    assert_eq!(classify(Rule::Thesis, [a, a, a, sample(0x102030, 2, 0, 0)].each_ref(), 8), Fill::Flat);
    // Same path and lights: bilinear; detail is ignored by the thesis rule.
    assert_eq!(classify(Rule::Thesis, [a, a, a, sample(0x405060, 1, 1, 9)].each_ref(), 8), Fill::Bilinear);
    assert_eq!(classify(Rule::Thesis, [a, a, a, sample(0x405060, 2, 1, 7)].each_ref(), 8), Fill::Split, "ids differ");
    assert_eq!(classify(Rule::Thesis, [a, a, a, sample(0x405060, 1, 2, 7)].each_ref(), 8), Fill::Split, "light states differ");
    assert_eq!(classify(Rule::Thesis, [a, a, a, sample(0x405060, 1, 2, 7)].each_ref(), 2), Fill::Split, "at any size");
}

#[test]
fn improved_rule_also_needs_equal_detail() {
    let a = sample(0x102030, 1, 1, 7);
    assert_eq!(classify(Rule::Improved, [a, a, a, a].each_ref(), 8), Fill::Flat);
    assert_eq!(classify(Rule::Improved, [a, a, a, sample(0x405060, 1, 1, 7)].each_ref(), 8), Fill::Bilinear);
    assert_eq!(classify(Rule::Improved, [a, a, a, sample(0x102030, 1, 1, 8)].each_ref(), 8), Fill::Split, "equal colours, other hard detail");
    assert_eq!(classify(Rule::Improved, [a, a, a, sample(0x102030, 1, 1, 8)].each_ref(), 2), Fill::Split, "hard detail down to pixels");
    assert_eq!(classify(Rule::Improved, [a, a, a, sample(0x102030, 2, 1, 7)].each_ref(), 8), Fill::Split, "equal colours, other object");
    let other_cell = Sample { cell: 5, ..a };
    assert_eq!(classify(Rule::Improved, [a, a, other_cell, a].each_ref(), 8), Fill::Textured, "same object, other texture cell");
    assert_eq!(classify(Rule::Thesis, [a, a, other_cell, a].each_ref(), 8), Fill::Flat, "the thesis rule sees equal colours");
}

#[test]
fn the_textured_fill_follows_bent_rays_only_where_the_spans_and_the_guard_let_it() {
    let a = Sample { texture_cells: [10.0, 3.0], ..sample(0x102030, 1, 1, 7) };
    let other_cell = |dx: f32, curved: bool| Sample { cell: 5, texture_cells: [10.0 + dx, 3.0], texture_curved: curved, ..a };
    let follow = |curved: u32, c: [&Sample; 4], span: u32| super::classify(Rule::Improved, Spans { curved, ..Spans::default() }, c, span);
    // Paths through planes only are always followed, however far apart the
    // corners' cells (the fill is exact there).
    assert_eq!(follow(0, [&a, &a, &other_cell(40.0, false), &a], 8), Fill::Textured);
    // Bent paths: not with a curved span of 0, nor past it.
    assert_eq!(follow(0, [&a, &a, &other_cell(1.0, true), &a], 8), Fill::Split, "curved span 0");
    assert_eq!(follow(4, [&a, &a, &other_cell(1.0, true), &a], 8), Fill::Split, "past the curved span");
    assert_eq!(follow(4, [&a, &a, &other_cell(0.5, true), &a], 4), Fill::Textured, "within it");
    // The guard: at most CURVED_CELLS_PER_PIXEL cells a pixel over the square.
    let limit = CURVED_CELLS_PER_PIXEL * 8.0;
    assert_eq!(follow(8, [&a, &a, &other_cell(limit, true), &a], 8), Fill::Textured, "at the guard");
    assert_eq!(follow(8, [&a, &a, &other_cell(limit * 1.01, true), &a], 8), Fill::Split, "past the guard");
    // Past the guard, a square no longer than the hard span is filled all
    // the same, with the texture (the bet the hard span makes).
    let hard = super::classify(Rule::Improved, Spans { hard: 8, ..Spans::default() }, [&a, &a, &other_cell(limit * 2.0, true), &a], 8);
    assert_eq!(hard, Fill::Textured, "within the hard span");
}

#[test]
fn improved_rule_resolves_soft_features_to_soft_span() {
    let a = sample(0x102030, 1, 1, 7);
    let highlight = Sample { rgb: 0x405060, soft: 2, ..a };
    let near = Sample { soft: 4, ..a };
    for span in [SOFT_SPAN + 1, 8, 64] {
        assert_eq!(classify(Rule::Improved, [a, a, a, highlight].each_ref(), span), Fill::Split, "highlight edge, span {span}");
        assert_eq!(classify(Rule::Improved, [a, near, a, a].each_ref(), span), Fill::Split, "equal colours, span {span}");
    }
    for span in 1..=SOFT_SPAN {
        assert_eq!(classify(Rule::Improved, [a, a, a, highlight].each_ref(), span), Fill::Bilinear, "highlight edge, span {span}");
        assert_eq!(classify(Rule::Improved, [a, near, a, a].each_ref(), span), Fill::Flat, "equal colours, span {span}");
        let shadowed = Sample { detail: 9, ..highlight };
        let expected = if span > HARD_SPAN { Fill::Split } else { Fill::Bilinear };
        assert_eq!(classify(Rule::Improved, [a, a, shadowed, a].each_ref(), span), expected, "hard and soft, span {span}");
    }
}

#[test]
fn edge_midpoints_between_agreeing_corners_are_their_mean() {
    let a = sample(0x102030, 1, 1, 7);
    // Colours and soft features may differ (below SOFT_SPAN they fade smoothly).
    assert!(edge_agrees(Rule::Improved, &a, &Sample { rgb: 0x405060, soft: 3, lights: 2, ..a }));
    assert!(!edge_agrees(Rule::Improved, &a, &Sample { ids: 2, ..a }), "other objects");
    assert!(!edge_agrees(Rule::Improved, &a, &Sample { detail: 8, ..a }), "a shadow or a secondary cell between");
    assert!(!edge_agrees(Rule::Improved, &a, &Sample { cell: 5, ..a }), "another texture cell");
    assert!(!edge_agrees(Rule::Thesis, &a, &a), "the thesis rule traces every pixel of a split square");
    assert_eq!(mean_rgb(0x000000, 0x010203), 0x010102, "rounded up per channel");
    assert_eq!(mean_rgb(0xffffff, 0x000000), 0x808080);
    assert_eq!(mean_rgb(0xff00ff, 0x00ff00), 0x808080, "no carry between channels");
    assert_eq!(mean_rgb(0x123456, 0x123456), 0x123456);
}

#[test]
fn the_weak_layer_splits_where_its_colour_spreads_beyond_the_tolerance() {
    let with_weak = |weak: [f32; 3]| Sample { weak, ..sample(0x102030, 1, 1, 7) };
    let (a, b) = (with_weak([0.1, 0.2, 0.3]), with_weak([0.1, 0.25, 0.3]));
    // A spread of 0.05 in green, with an identical strong layer.
    assert!(weak_varies(0.04, [a, a, b, a].each_ref(), 8));
    assert!(!weak_varies(0.06, [a, a, b, a].each_ref(), 8), "within the tolerance");
    assert!(!weak_varies(0.04, [a, a, a, a].each_ref(), 8), "no spread");
    assert!(weak_varies(0.04, [a, a, b, a].each_ref(), WEAK_SPAN + 1));
    assert!(!weak_varies(0.04, [a, a, b, a].each_ref(), WEAK_SPAN), "squares of WEAK_SPAN interpolate it");
    assert!(!weak_varies(f32::INFINITY, [a, with_weak([1e30; 3]), b, a].each_ref(), 8), "an infinite tolerance never splits");
}

fn thesis_frame(w: u32, h: u32) -> Frame<'static> {
    Frame::new(&Scene::thesis(), &[], w, h)
}

fn render(frame: &Frame, square: u32, rule: Rule) -> (std::vec::Vec<u32>, Stats) {
    let settings = Settings { square, rule, ..Settings::default() };
    let mut out = std::vec![0xff00_0000; (frame.width() * frame.height()) as usize];
    let stats = frame.render(&settings, &mut out, &mut std::boxed::Box::new(Scratch::new()));
    (out, stats)
}

fn reference(frame: &Frame) -> std::vec::Vec<u32> {
    let mut out = std::vec![0xff00_0000; (frame.width() * frame.height()) as usize];
    frame.render_reference(&Settings::default(), &mut out);
    out
}

fn render_with(frame: &Frame, settings: Settings) -> (std::vec::Vec<u32>, Stats) {
    let mut out = std::vec![0xff00_0000; (frame.width() * frame.height()) as usize];
    let stats = frame.render(&settings, &mut out, &mut std::boxed::Box::new(Scratch::new()));
    (out, stats)
}

#[test]
fn defaults_are_the_first_rung() {
    let d = Settings::default();
    assert_eq!(LADDER[0].apply(&d), d);
    assert_eq!((d.spans, d.limits), (Spans::default(), Limits::default()));
    let frame = thesis_frame(130, 70);
    assert!(render_with(&frame, LADDER[0].apply(&d)).0 == render(&frame, DEFAULT_SQUARE, Rule::Improved).0);
}

#[test]
fn each_knob_trades_work_for_bounded_error() {
    let frame = thesis_frame(320, 240);
    let truth = reference(&frame);
    let d = Settings::default();
    let (image, stats) = render_with(&frame, d);
    let base = psnr(&image, &truth);
    let limits = |l: Limits| Settings { limits: l, ..d };
    // Knob, the error floor it keeps on this scene (dB).
    let cases = [
        ("hard span 2", Settings { spans: Spans { hard: 2, ..d.spans }, ..d }, 28.0),
        ("soft span 8", Settings { spans: Spans { soft: 8, ..d.spans }, ..d }, 40.0),
        ("ray weight 0.05", limits(Limits { min_weight: 0.05, ..d.limits }), 35.0),
        ("depth 3", limits(Limits { max_depth: 3, ..d.limits }), 25.0),
        ("weak paths soft", limits(Limits { soft_below: 0.3, ..d.limits }), 40.0),
        ("weak layer 0.5", limits(Limits { weak_below: 0.5, ..d.limits }), 35.0),
    ];
    for (name, settings, floor) in cases {
        let (image, s) = render_with(&frame, settings);
        let db = psnr(&image, &truth);
        std::println!("{name}: {} points, {} rays, {db:.2} dB (default {} points, {} rays, {base:.2} dB)", s.points, s.rays(), stats.points, stats.rays());
        assert!(s.rays() < stats.rays(), "{name}: {} rays, no fewer than the default's {}", s.rays(), stats.rays());
        assert!(db < base, "{name}: {db:.2} dB, no more error than the default's {base:.2}: the knob does nothing");
        assert!(db >= floor, "{name}: {db:.2} dB, under its floor of {floor} dB");
    }
}

#[test]
fn every_rung_is_cheaper_than_the_default_and_the_last_cheapest() {
    let frame = thesis_frame(320, 240);
    let truth = reference(&frame);
    let measured: std::vec::Vec<(u64, f64)> = LADDER.iter().map(|q| {
        let (image, s) = render_with(&frame, q.apply(&Settings::default()));
        (s.rays(), psnr(&image, &truth))
    }).collect();
    std::println!("{measured:?}");
    let (rays_0, db_0) = measured[0];
    for (i, &(rays, db)) in measured.iter().enumerate().skip(1) {
        assert!(rays < rays_0 && db < db_0, "rung {i}: {rays} rays at {db:.2} dB against the default's {rays_0} at {db_0:.2}");
        // A small frame, where edges are many: the intro's worst frames
        // at 1080p stay above 24 dB on every rung (docs/performance.md).
        assert!(db >= 24.0, "rung {i}: {db:.2} dB");
        assert!(measured[LADDER.len() - 1].0 <= rays, "the last rung is not the cheapest: rung {i} has {rays} rays");
    }
}

#[test]
fn square_one_is_exactly_the_reference_at_any_size() {
    for (w, h) in [(1, 1), (1, 9), (9, 1), (37, 23), (64, 64), (65, 66), (130, 70)] {
        let frame = thesis_frame(w, h);
        let (image, stats) = render(&frame, 1, Rule::Improved);
        assert!(image == reference(&frame), "{w}x{h}: square 1 differs from the reference");
        assert_eq!(stats.points, (w * h) as u64, "{w}x{h}: every pixel traced once");
    }
}

#[test]
fn shown_points_are_the_traced_corners_over_the_same_fills() {
    let frame = thesis_frame(130, 70);
    let (image, stats) = render(&frame, 8, Rule::Improved);
    let settings = Settings { square: 8, show_points: true, ..Settings::default() };
    let mut marked = std::vec![0; image.len()];
    let marked_stats = frame.render(&settings, &mut marked, &mut std::boxed::Box::new(Scratch::new()));
    assert_eq!(marked_stats, stats, "the same points are traced");
    let n = marked.iter().filter(|&&p| p == POINT_MARK).count();
    assert!(n > 0 && n as u64 <= stats.points, "{n} marked pixels for {} traced points", stats.points);
    for (i, (&a, &b)) in marked.iter().zip(&image).enumerate() {
        assert!(a == b || a == POINT_MARK, "pixel {i}: {a:06x}, neither the image's {b:06x} nor the mark");
    }
    // Every square corner is traced.
    for y in (0..70).step_by(8) {
        for x in (0..130).step_by(8) {
            assert_eq!(marked[y * 130 + x], POINT_MARK, "corner ({x}, {y}) not marked");
        }
    }
}

#[test]
fn every_pixel_is_written_at_odd_sizes() {
    for square in [2, 3, 8, 16, 64] {
        for (w, h) in [(1, 1), (2, 2), (1, 17), (17, 1), (37, 23), (65, 65), (129, 67)] {
            let (image, _) = render(&thesis_frame(w, h), square, Rule::Improved);
            let unwritten = image.iter().filter(|&&p| p >> 24 != 0).count();
            assert_eq!(unwritten, 0, "square {square}, {w}x{h}: {unwritten} pixels left unwritten");
        }
    }
}

#[test]
fn corners_are_traced_once_within_a_band() {
    // One band (up to 32 rows): each corner once, plus any refinement; a
    // flat background frame needs no refinement at all.
    let empty = Scene::default();
    let frame = Frame::new(&empty, &[], 17, 9);
    let (_, stats) = render(&frame, 8, Rule::Improved);
    // Corners at x = 0, 8, 16 and y = 0, 8: 3 x 2 points.
    assert_eq!(stats.points, 6);
    let frame = Frame::new(&empty, &[], 200, 32);
    let (_, stats) = render(&frame, 8, Rule::Thesis);
    // One band. x: 0, 8, ..., 192, 199 (26 columns), y: 0, 8, 16, 24, 31
    // (5 rows); the column shared by neighbouring blocks is carried, not
    // retraced.
    assert_eq!(stats.points, 26 * 5);
    // Two bands: each traces the row they share (y = 32).
    let frame = Frame::new(&empty, &[], 200, 64);
    let (_, stats) = render(&frame, 8, Rule::Thesis);
    assert_eq!(stats.points, 26 * (5 + 5));
}

#[test]
fn a_weak_layer_no_traced_path_falls_into_changes_no_pixel_at_odd_sizes() {
    // Paths at or under `min_weight` are never traced: the layered fill's
    // strong-only points and interpolated weak colour must then give the
    // frame of the whole trees, at every square size and frame edge.
    for square in [2, 3, 8, 16, 64] {
        for (w, h) in [(1, 17), (17, 1), (37, 23), (65, 65), (129, 67)] {
            let frame = thesis_frame(w, h);
            let d = Settings { square, ..Settings::default() };
            let layered = Settings { limits: Limits { weak_below: d.limits.min_weight, ..d.limits }, ..d };
            let ((a, sa), (b, sb)) = (render_with(&frame, d), render_with(&frame, layered));
            assert!(a == b && sa == sb, "square {square}, {w}x{h}: the layered path changed the frame");
        }
    }
}
