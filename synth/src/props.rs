//! The properties of a patch, one row each: the name a song gives it, the
//! word it may take first (a waveform, a filter type, a note), how many
//! numbers follow, and where the values go, clamped to what the voice can
//! play. The parser reads this table, so a new property is one new row
//! (`docs/song.md`, "Patches"), as the timeline's `props.rs` does.

use crate::RATE;
use crate::model::{Filter, MAX_UNISON, NOTE, Patch, Wave};

/// The word a property takes before its numbers, if any.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(crate) enum Lead {
    None,
    Wave,
    Filter,
    Note,
}

/// One patch property.
pub(crate) struct PatchProp {
    pub name: &'static str,
    pub lead: Lead,
    /// Numbers after the name (and the leading word).
    pub numbers: usize,
    /// Puts the values into the patch: the leading word's code (a `Wave`,
    /// `Filter` or step code as `u8`) and the numbers.
    pub apply: fn(&mut Patch, u8, &[f32; 4]),
}

const fn row(name: &'static str, lead: Lead, numbers: usize, apply: fn(&mut Patch, u8, &[f32; 4])) -> PatchProp {
    PatchProp { name, lead, numbers, apply }
}

fn time(x: f32) -> f32 {
    x.clamp(0.0, 60.0)
}

/// Every patch property, in the order `docs/song.md` lists them.
pub(crate) const PATCH: &[PatchProp] = &[
    row("wave", Lead::Wave, 0, |p, w, _| p.wave = wave_of(w)),
    row("wave2", Lead::Wave, 2, |p, w, v| {
        p.wave2 = wave_of(w);
        p.detune2 = v[0].clamp(-48.0, 48.0);
        p.level2 = v[1].clamp(0.0, 4.0);
    }),
    row("width", Lead::None, 1, |p, _, v| p.width = v[0].clamp(0.01, 0.99)),
    row("noise", Lead::None, 1, |p, _, v| p.noise = v[0].clamp(0.0, 4.0)),
    row("sweep", Lead::None, 2, |p, _, v| (p.sweep, p.sweep_time) = (v[0].clamp(-8.0, 8.0), time(v[1]).max(1e-4))),
    row("env", Lead::None, 4, |p, _, v| {
        (p.attack, p.decay, p.sustain, p.release) = (time(v[0]), time(v[1]), v[2].clamp(0.0, 1.0), time(v[3]))
    }),
    row("filter", Lead::Filter, 2, |p, w, v| {
        p.filter = FILTERS[w as usize].1;
        p.cutoff = v[0].clamp(10.0, 0.45 * RATE as f32);
        p.resonance = v[1].clamp(0.0, 0.97);
    }),
    row("fenv", Lead::None, 2, |p, _, v| (p.fenv, p.fenv_time) = (v[0].clamp(-10.0, 10.0), time(v[1]).max(1e-4))),
    row("gain", Lead::None, 1, |p, _, v| p.gain = v[0].clamp(0.0, 4.0)),
    row("pan", Lead::None, 1, |p, _, v| p.pan = v[0].clamp(-1.0, 1.0)),
    row("delay", Lead::None, 1, |p, _, v| p.delay = v[0].clamp(0.0, 2.0)),
    row("reverb", Lead::None, 1, |p, _, v| p.reverb = v[0].clamp(0.0, 2.0)),
    row("vibrato", Lead::None, 2, |p, _, v| (p.vibrato, p.vibrato_rate) = (v[0].clamp(0.0, 12.0), v[1].clamp(0.0, 50.0))),
    row("key", Lead::Note, 0, |p, code, _| p.key = code - NOTE),
    row("drive", Lead::None, 1, |p, _, v| p.drive = v[0].clamp(0.0, 8.0)),
    row("unison", Lead::None, 3, |p, _, v| {
        p.unison = libm::roundf(v[0].clamp(1.0, MAX_UNISON as f32)) as u8;
        p.detune = v[1].clamp(0.0, 2.0);
        p.spread = v[2].clamp(0.0, 1.0);
    }),
];

/// The waveforms by name; a `Lead::Wave` word's code is its index.
pub(crate) const WAVES: [(&str, Wave); 6] = [
    ("sine", Wave::Sine),
    ("triangle", Wave::Triangle),
    ("saw", Wave::Saw),
    ("square", Wave::Square),
    ("noise", Wave::Noise),
    ("off", Wave::Off),
];

/// The filter types by name; a `Lead::Filter` word's code is its index.
pub(crate) const FILTERS: [(&str, Filter); 4] =
    [("off", Filter::Off), ("low", Filter::Low), ("high", Filter::High), ("band", Filter::Band)];

fn wave_of(code: u8) -> Wave {
    WAVES[code as usize].1
}

/// The property `name`.
pub(crate) fn find(name: &str) -> Option<&'static PatchProp> {
    PATCH.iter().find(|r| r.name == name)
}
