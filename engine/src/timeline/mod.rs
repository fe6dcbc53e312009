//! The timeline: shots, keyframed properties with easing, fades and text,
//! parsed from the text format of `docs/timeline.md`. Evaluating it at a time
//! `t` (and a music level that is itself a function of `t`) is a pure
//! function: nothing is stepped from frame to frame, so any moment can be
//! rendered, seeked or tested on its own. Every value it yields lies in its
//! property's range (`props`), so every scene is finite and drawable.

#[cfg(feature = "checks")]
mod check;
mod ease;
mod parse;
pub mod props;

pub use ease::Ease;
pub use parse::{decimal, TimelineError, MAX_SOURCE_BYTES};

use crate::fixed::List;
use crate::scene::{Material, Object, Scene};
use glam::{Vec2, Vec3};
use props::Table;

/// Limits of one timeline.
pub const MAX_SHOTS: usize = 32;
pub const MAX_ENTITIES: usize = 256;
pub const MAX_TRACKS: usize = 1024;
pub const MAX_KEYS: usize = 2048;
/// Lines of text visible at one moment.
pub const MAX_TEXTS: usize = 8;

/// Bytes of names and texts in one timeline.
pub const MAX_STRING_BYTES: usize = 4096;

/// A byte range: of [`Timeline`]'s strings, or of the source in an [`TimelineError`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Span {
    pub start: u32,
    pub len: u32,
}

/// What a block of a shot describes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Kind {
    /// The shot's own properties (background, zenith, ambient).
    #[default]
    Shot,
    Camera,
    Sphere { material: u8 },
    Plane { material: u8 },
    Light,
    /// Animates a material defined at the top of the file.
    Material { material: u8 },
    /// A line of text shown from `from` to `to` (shot time).
    Text { text: Span, from: f32, to: f32 },
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Entity {
    pub kind: Kind,
    /// Range of `Timeline::tracks`.
    pub first_track: u16,
    pub tracks: u16,
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Track {
    /// Index of the property's row in its kind's table (`props`).
    pub prop: u8,
    /// Range of `Timeline::keys`, sorted by time.
    pub first_key: u16,
    pub keys: u16,
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Key {
    /// Shot time, seconds.
    pub t: f32,
    pub value: [f32; 3],
    /// Easing of the segment that ends at this key.
    pub ease: Ease,
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Shot {
    pub name: Span,
    /// Intro time, seconds; the shot covers `start .. end`.
    pub start: f32,
    pub end: f32,
    /// Seconds of fade from black at the start and to black at the end.
    pub fade_in: f32,
    pub fade_out: f32,
    /// Range of `Timeline::entities`.
    pub first_entity: u16,
    pub entities: u16,
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MaterialDef {
    pub name: Span,
    pub material: Material,
}

/// The music's tempo, for times in beats and bars.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tempo {
    pub bpm: f32,
    pub beats_per_bar: f32,
}

impl Tempo {
    /// Seconds of `beats` beats.
    pub fn seconds(&self, beats: f32) -> f32 {
        (beats as f64 * 60.0 / self.bpm as f64) as f32
    }
}

/// A parsed timeline. It owns its names and texts, so it outlives its source.
#[derive(Clone, Debug)]
pub struct Timeline {
    /// Set by a `bpm` line.
    pub tempo: Option<Tempo>,
    /// Names and texts, UTF-8, addressed by [`Span`]s.
    strings: List<u8, MAX_STRING_BYTES>,
    pub materials: List<MaterialDef, { crate::scene::MAX_MATERIALS }>,
    pub shots: List<Shot, MAX_SHOTS>,
    pub entities: List<Entity, MAX_ENTITIES>,
    pub tracks: List<Track, MAX_TRACKS>,
    pub keys: List<Key, MAX_KEYS>,
}

/// A line of text at one moment; positions are fractions of the frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Text<'a> {
    pub text: &'a str,
    /// Centre of the line: 0 is the left/top edge, 1 the right/bottom.
    pub position: Vec2,
    /// Glyph height as a fraction of the frame height.
    pub size: f32,
    /// Linear colour.
    pub color: Vec3,
    pub alpha: f32,
}

/// Everything shown at one moment.
#[derive(Clone, Debug)]
pub struct Moment<'a> {
    pub t: f32,
    /// Index of the shot at `t` and the time into it (None between shots).
    pub shot: Option<usize>,
    pub shot_time: f32,
    pub scene: Scene,
    pub texts: List<Text<'a>, MAX_TEXTS>,
}

impl Timeline {
    /// Parses a timeline; on error, the line, column and reason.
    pub fn parse(src: &str) -> Result<Timeline, TimelineError> {
        parse::parse(src)
    }

    /// Parses a timeline file's bytes: too long a file or invalid UTF-8 is an
    /// error at its line and column too.
    pub fn parse_bytes(src: &[u8]) -> Result<Timeline, TimelineError> {
        parse::parse_bytes(src)
    }

    /// The name or text at `span`.
    pub fn str(&self, span: Span) -> &str {
        let bytes = &self.strings[span.start as usize..][..span.len as usize];
        // Spans are made from whole `&str` tokens, so they are valid UTF-8.
        core::str::from_utf8(bytes).unwrap_or("")
    }

    /// Seconds from the start to the end of the last shot.
    pub fn duration(&self) -> f32 {
        self.shots.iter().map(|s| s.end).fold(0.0, f32::max)
    }

    pub fn shot_name(&self, shot: usize) -> &str {
        self.str(self.shots[shot].name)
    }

    /// The shot showing at `t`: the one with `start <= t < end`, the last one
    /// at or after its end, the first one before its start.
    pub fn shot_at(&self, t: f32) -> Option<usize> {
        if let Some(i) = self.shots.iter().position(|s| s.start <= t && t < s.end) {
            return Some(i);
        }
        let last = self.shots.len().checked_sub(1)?;
        if t >= self.shots[last].end {
            Some(last)
        } else if t < self.shots[0].start {
            Some(0)
        } else {
            None
        }
    }

    /// The moment at intro time `t`, without music (level 0).
    pub fn eval(&self, t: f32) -> Moment<'_> {
        self.eval_synced(t, 0.0)
    }

    /// The moment at intro time `t` while the music's sync signal is at
    /// `level` (0 to 1, say the kick drum's envelope at `t`; outside is
    /// taken as the nearest end, NaN as 0). Lights with a `pulse` follow it.
    pub fn eval_synced(&self, t: f32, level: f32) -> Moment<'_> {
        let level = if level > 0.0 { level.min(1.0) } else { 0.0 };
        let mut scene = Scene { background: Vec3::ZERO, zenith: Vec3::ZERO, ..Scene::default() };
        for m in self.materials.iter() {
            let _ = scene.materials.push(m.material);
        }
        let mut moment = Moment { t, shot: None, shot_time: 0.0, scene, texts: List::new() };
        let Some(shot_index) = self.shot_at(t) else {
            // Between shots: black.
            moment.scene.fade = 0.0;
            return moment;
        };
        let shot = &self.shots[shot_index];
        let duration = shot.end - shot.start;
        let local = (t - shot.start).clamp(0.0, duration);
        moment.shot = Some(shot_index);
        moment.shot_time = local;
        moment.scene.fade = fade(local, duration, shot.fade_in, shot.fade_out);
        for e in &self.entities[shot.first_entity as usize..][..shot.entities as usize] {
            self.add(&mut moment, e, local, level);
        }
        moment
    }

    /// Adds what block `e` shows at shot time `local` to `moment`.
    fn add<'a>(&'a self, moment: &mut Moment<'a>, e: &Entity, local: f32, level: f32) {
        let s = &mut moment.scene;
        match e.kind {
            Kind::Shot => {
                let look = self.build(&props::SHOT, e, local);
                s.background = look.background;
                s.zenith = look.zenith.unwrap_or(look.background);
                s.ambient = look.ambient;
            }
            Kind::Camera => s.camera = self.build(&props::CAMERA, e, local),
            Kind::Sphere { material } => {
                let _ = s.objects.push(Object { shape: self.build(&props::SPHERE, e, local), material });
            }
            Kind::Plane { material } => {
                let _ = s.objects.push(Object { shape: self.build(&props::PLANE, e, local), material });
            }
            Kind::Light => {
                let lamp = self.build(&props::LIGHT, e, local);
                let mut light = lamp.light;
                light.color *= 1.0 + lamp.pulse * level;
                let _ = s.lights.push(light);
            }
            Kind::Material { material } => {
                let m = &mut s.materials[material as usize];
                *m = self.animate(&props::MATERIAL, e, *m, local);
            }
            Kind::Text { text, from, to } => {
                if local < from || local >= to {
                    return;
                }
                let style = self.build(&props::TEXT, e, local);
                let ramp = style.fade;
                let alpha = if ramp > 0.0 { ((local - from) / ramp).min((to - local) / ramp).clamp(0.0, 1.0) } else { 1.0 };
                let text = self.str(text);
                let _ = moment.texts.push(Text { text, position: style.position, size: style.size, color: style.color, alpha });
            }
        }
    }

    /// What block `e` describes at shot time `t`: its kind's defaults, then its tracks.
    fn build<T: Copy>(&self, table: &Table<T>, e: &Entity, t: f32) -> T {
        self.animate(table, e, table.defaults(), t)
    }

    /// `item` with the tracks of block `e` at shot time `t` applied.
    fn animate<T>(&self, table: &Table<T>, e: &Entity, mut item: T, t: f32) -> T {
        for track in &self.tracks[e.first_track as usize..][..e.tracks as usize] {
            let row = &table.rows[track.prop as usize];
            let keys = &self.keys[track.first_key as usize..][..track.keys as usize];
            (row.apply)(&mut item, row.range.clamp(sample(keys, t)));
        }
        item
    }
}

/// A track's value at `t`: held before the first and after the last key,
/// eased between keys.
pub fn sample(keys: &[Key], t: f32) -> [f32; 3] {
    let next = keys.partition_point(|k| k.t <= t);
    if next == 0 {
        return keys[0].value;
    }
    if next == keys.len() {
        return keys[next - 1].value;
    }
    let (a, b) = (&keys[next - 1], &keys[next]);
    let f = b.ease.apply((t - a.t) / (b.t - a.t));
    if b.ease == Ease::Spline {
        // Uniform Catmull-Rom: the end keys stand in for missing neighbours.
        let p0 = keys[next.saturating_sub(2)].value;
        let p3 = keys[(next + 1).min(keys.len() - 1)].value;
        let (p1, p2) = (a.value, b.value);
        let (f2, f3) = (f * f, f * f * f);
        return core::array::from_fn(|i| {
            0.5 * (2.0 * p1[i]
                + (p2[i] - p0[i]) * f
                + (2.0 * p0[i] - 5.0 * p1[i] + 4.0 * p2[i] - p3[i]) * f2
                + (3.0 * p1[i] - p0[i] - 3.0 * p2[i] + p3[i]) * f3)
        });
    }
    core::array::from_fn(|i| a.value[i] + (b.value[i] - a.value[i]) * f)
}

/// Brightness of a shot at time `local` of `duration` with its fades.
fn fade(local: f32, duration: f32, fade_in: f32, fade_out: f32) -> f32 {
    let ramp = |x: f32, len: f32| if len > 0.0 { (x / len).clamp(0.0, 1.0) } else { 1.0 };
    ramp(local, fade_in) * ramp(duration - local, fade_out)
}
