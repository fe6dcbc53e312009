//! Parser of the timeline text format (`docs/timeline.md`): one command per
//! line, `#` comments, blocks opened by a keyword and continued by property
//! lines, optionally keyed with `at TIME` and eased with `ease NAME`. Every
//! value is checked against its property's range (`props`) where it is read,
//! and the path between keys once the file is read (`check`), unless the
//! `checks` feature is off (the 64 KiB build, whose timeline is checked when
//! raytro is built).

#[cfg(feature = "checks")]
use super::check::segment_in_range;
#[cfg(feature = "checks")]
use super::props::SECONDS;
use super::props::{self, Info, Range, MIN_DIRECTION};
use super::*;
use crate::scene::{MAX_LIGHTS, MAX_OBJECTS};
pub use raytro_lex::decimal;
use raytro_lex::line_column;

/// Longest timeline source, bytes.
pub const MAX_SOURCE_BYTES: usize = 1 << 20;

/// A parse error: where, and why. `found` is the offending token, if any.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TimelineError {
    /// 1-based line and column (in characters).
    pub line: u32,
    pub column: u32,
    pub message: &'static str,
    pub found: Span,
}

impl TimelineError {
    /// The offending token's text, empty when the error is about a missing one.
    pub fn found<'a>(&self, src: &'a str) -> &'a str {
        src.get(self.found.start as usize..(self.found.start + self.found.len) as usize).unwrap_or("")
    }

    /// An error at byte `at` of `src`, which need not be valid UTF-8: the
    /// column counts the characters (the bytes that start one) before it.
    fn at(src: &[u8], at: usize, len: usize, message: &'static str) -> TimelineError {
        let (line, column) = line_column(src, at);
        TimelineError { line, column, message, found: Span { start: at as u32, len: len as u32 } }
    }
}

/// Tokens on one line, at most.
const MAX_TOKENS: usize = 64;

#[derive(Clone, Copy, Debug, Default)]
struct Token<'a> {
    text: &'a str,
    quoted: bool,
    /// Byte offset in the source.
    start: usize,
}

/// The block property lines apply to.
#[derive(Clone, Copy, PartialEq)]
enum Block {
    /// Before any block.
    Top,
    /// A top-level material definition (static properties).
    Definition(usize),
    /// A block of the current shot (its index in `entities`).
    Entity(usize),
}

#[derive(Clone, Copy, Default)]
struct RawTrack {
    entity: u16,
    prop: Info,
    /// Time of the latest key, to reject keys out of order.
    last_t: f32,
}

#[derive(Clone, Copy, Default)]
struct RawKey {
    track: u16,
    key: Key,
    /// The property's name on the key's line, where errors about it point.
    #[cfg_attr(not(feature = "checks"), allow(dead_code))]
    at: Span,
}

struct Parser<'a> {
    src: &'a str,
    tl: Timeline,
    block: Block,
    /// Entity holding the current shot's own properties.
    shot_entity: Option<usize>,
    tracks: List<RawTrack, MAX_TRACKS>,
    keys: List<RawKey, MAX_KEYS>,
    line_start: usize,
}

/// [`parse`] of a file's bytes: its length and encoding checked first.
pub fn parse_bytes(src: &[u8]) -> Result<Timeline, TimelineError> {
    if src.len() > MAX_SOURCE_BYTES {
        return Err(TimelineError::at(src, MAX_SOURCE_BYTES, 0, "the timeline is longer than 1 MiB (1048576 bytes)"));
    }
    match core::str::from_utf8(src) {
        Ok(s) => parse(s),
        Err(e) => Err(TimelineError::at(src, e.valid_up_to(), 0, "invalid UTF-8: a timeline is UTF-8 text")),
    }
}

pub fn parse(src: &str) -> Result<Timeline, TimelineError> {
    if src.len() > MAX_SOURCE_BYTES {
        return Err(TimelineError::at(src.as_bytes(), MAX_SOURCE_BYTES, 0, "the timeline is longer than 1 MiB (1048576 bytes)"));
    }
    let tl = Timeline {
        tempo: None,
        strings: List::new(),
        materials: List::new(),
        shots: List::new(),
        entities: List::new(),
        tracks: List::new(),
        keys: List::new(),
    };
    let mut p = Parser { src, tl, block: Block::Top, shot_entity: None, tracks: List::new(), keys: List::new(), line_start: 0 };
    let mut offset = 0;
    for line in src.split('\n') {
        p.line_start = offset;
        offset += line.len() + 1;
        let tokens = p.tokenize(line)?;
        if !tokens.is_empty() {
            p.command(&tokens)?;
        }
    }
    if p.tl.shots.is_empty() {
        return Err(p.error_at(src.len(), "the timeline has no shots", ""));
    }
    p.finish()?;
    Ok(p.tl)
}

impl<'a> Parser<'a> {
    fn error_at(&self, start: usize, message: &'static str, found: &str) -> TimelineError {
        TimelineError::at(self.src.as_bytes(), start, found.len(), message)
    }

    fn error(&self, t: &Token, message: &'static str) -> TimelineError {
        self.error_at(t.start, message, t.text)
    }

    /// An error about something missing after token `t`.
    fn missing(&self, t: &Token, message: &'static str) -> TimelineError {
        self.error_at(t.start + t.text.len() + t.quoted as usize * 2, message, "")
    }

    fn tokenize(&self, line: &'a str) -> Result<List<Token<'a>, MAX_TOKENS>, TimelineError> {
        let mut out = List::new();
        let bytes = line.as_bytes();
        let mut i = 0;
        while i < bytes.len() {
            let c = bytes[i];
            if c == b'#' {
                break;
            }
            if c.is_ascii_whitespace() {
                i += 1;
                continue;
            }
            let start = i;
            let token = if c == b'"' {
                let Some(len) = line[i + 1..].find('"') else {
                    return Err(self.error_at(self.line_start + start, "unterminated string", &line[start..]));
                };
                i += len + 2;
                Token { text: &line[start + 1..start + 1 + len], quoted: true, start: self.line_start + start + 1 }
            } else {
                while i < bytes.len() && !bytes[i].is_ascii_whitespace() && bytes[i] != b'#' {
                    i += 1;
                }
                Token { text: &line[start..i], quoted: false, start: self.line_start + start }
            };
            if out.push(token).is_err() {
                return Err(self.error(&token, "too many words on one line (64 at most)"));
            }
        }
        Ok(out)
    }

    fn number(&self, t: &Token) -> Result<f32, TimelineError> {
        match decimal(t.text) {
            Some(v) if !t.quoted => Ok(v),
            _ => Err(self.error(t, "expected a number")),
        }
    }

    /// A number in `range`.
    fn number_in(&self, t: &Token, range: &Range) -> Result<f32, TimelineError> {
        let v = self.number(t)?;
        #[cfg(feature = "checks")]
        if !range.contains(v) {
            return Err(self.error(t, range.message));
        }
        let _ = range;
        Ok(v)
    }

    /// A time: seconds (`2.5` or `2.5s`), or with a tempo beats (`16b`) or bars (`4bar`).
    fn time(&self, t: &Token) -> Result<f32, TimelineError> {
        // Beats per unit: 0 for seconds, 1 for beats, -1 for bars (of the tempo's length).
        let (digits, unit) = match (t.text.strip_suffix("bar"), t.text.strip_suffix('b'), t.text.strip_suffix('s')) {
            (Some(d), _, _) => (d, -1.0),
            (_, Some(d), _) => (d, 1.0),
            (_, _, Some(d)) => (d, 0.0),
            _ => (t.text, 0.0),
        };
        let v = match decimal(digits) {
            Some(v) if !t.quoted => v,
            _ => return Err(self.error(t, "expected a time: seconds, or beats (`16b`) or bars (`4bar`) after a `bpm` line")),
        };
        let seconds = match self.tl.tempo {
            _ if unit == 0.0 => v,
            None => return Err(self.error(t, "beats and bars need a `bpm` line before the first shot")),
            Some(tempo) if unit < 0.0 => tempo.seconds(v * tempo.beats_per_bar),
            Some(tempo) => tempo.seconds(v),
        };
        if seconds < 0.0 {
            return Err(self.error(t, "times cannot be negative"));
        }
        #[cfg(feature = "checks")]
        if !SECONDS.contains(seconds) {
            return Err(self.error(t, SECONDS.message));
        }
        Ok(seconds)
    }

    /// The token after `i`, or an error about it missing.
    fn next<'t>(&self, tokens: &'t [Token<'a>], i: usize, what: &'static str) -> Result<&'t Token<'a>, TimelineError> {
        tokens.get(i + 1).ok_or_else(|| self.missing(&tokens[i], what))
    }

    /// An error if the line goes on after `n` tokens.
    fn end(&self, tokens: &[Token<'a>], n: usize) -> Result<(), TimelineError> {
        match tokens.get(n) {
            Some(t) => Err(self.error(t, "unexpected extra word")),
            None => Ok(()),
        }
    }

    fn command(&mut self, tokens: &[Token<'a>]) -> Result<(), TimelineError> {
        let head = &tokens[0];
        let in_shot = self.shot_entity.is_some();
        match head.text {
            _ if head.quoted => Err(self.error(head, "expected a command, not a string")),
            "bpm" => self.bpm(tokens),
            "material" if in_shot => self.animate_material(tokens),
            "material" => self.define_material(tokens),
            "shot" => self.shot(tokens),
            "fade" if !in_shot => Err(self.error(head, "fades belong inside a shot")),
            "camera" | "light" | "sphere" | "plane" | "text" if !in_shot => Err(self.error(head, "this block belongs inside a shot")),
            "camera" => self.camera(tokens),
            "light" => self.light(tokens),
            "sphere" | "plane" => self.object(tokens),
            "text" => self.text(tokens),
            "fade" => self.fade(tokens),
            _ => self.properties(tokens),
        }
    }

    /// `bpm BEATS_PER_MINUTE [BEATS_PER_BAR]`, once, before the first shot.
    fn bpm(&mut self, tokens: &[Token<'a>]) -> Result<(), TimelineError> {
        let head = &tokens[0];
        if !self.tl.shots.is_empty() || self.tl.tempo.is_some() {
            return Err(self.error(head, "one `bpm` line, before the first shot"));
        }
        let bpm = self.number_in(self.next(tokens, 0, "expected beats per minute")?, &props::BPM)?;
        let beats_per_bar = match tokens.get(2) {
            Some(t) => {
                let n = self.number_in(t, &props::BEATS_PER_BAR)?;
                if n != (n as u32) as f32 {
                    return Err(self.error(t, "expected a whole number of beats per bar, 1 to 64"));
                }
                n
            }
            None => 4.0,
        };
        self.end(tokens, 3)?;
        self.tl.tempo = Some(Tempo { bpm, beats_per_bar });
        self.block = Block::Top;
        Ok(())
    }

    /// `material NAME` before the shots: a definition.
    fn define_material(&mut self, tokens: &[Token<'a>]) -> Result<(), TimelineError> {
        let name = self.next(tokens, 0, "expected a material name")?;
        self.end(tokens, 2)?;
        if self.tl.materials.iter().any(|m| self.tl.str(m.name) == name.text) {
            return Err(self.error(name, "a material of this name is already defined"));
        }
        let def = MaterialDef { name: self.intern(name)?, material: props::MATERIAL.defaults() };
        let i = self.tl.materials.push(def).map_err(|_| self.error(name, "too many materials (16 at most)"))?;
        self.block = Block::Definition(i);
        Ok(())
    }

    /// `material NAME` inside a shot: animates a definition.
    fn animate_material(&mut self, tokens: &[Token<'a>]) -> Result<(), TimelineError> {
        let name = self.next(tokens, 0, "expected a material name")?;
        self.end(tokens, 2)?;
        let material = self.material(name)?;
        self.entity(&tokens[0], Kind::Material { material })
    }

    /// `shot "NAME" START END`
    fn shot(&mut self, tokens: &[Token<'a>]) -> Result<(), TimelineError> {
        let head = &tokens[0];
        let name = self.next(tokens, 0, "expected a shot name")?;
        let start = self.time(self.next(tokens, 1, "expected the shot's start time")?)?;
        let end_token = self.next(tokens, 2, "expected the shot's end time")?;
        let end = self.time(end_token)?;
        self.end(tokens, 4)?;
        if end <= start {
            return Err(self.error(end_token, "a shot must end after it starts"));
        }
        if let Some(prev) = self.tl.shots.last()
            && start < prev.end
        {
            return Err(self.error(&tokens[2], "a shot cannot start before the previous shot ends"));
        }
        let first_entity = self.tl.entities.len() as u16;
        let shot = Shot { name: self.intern(name)?, start, end, fade_in: 0.0, fade_out: 0.0, first_entity, entities: 0 };
        self.tl.shots.push(shot).map_err(|_| self.error(head, "too many shots (32 at most)"))?;
        let e = self.push_entity(head, Kind::Shot)?;
        self.shot_entity = Some(e);
        self.block = Block::Entity(e);
        Ok(())
    }

    fn camera(&mut self, tokens: &[Token<'a>]) -> Result<(), TimelineError> {
        self.end(tokens, 1)?;
        if self.shot_entities().iter().any(|e| e.kind == Kind::Camera) {
            return Err(self.error(&tokens[0], "a shot has only one camera"));
        }
        self.entity(&tokens[0], Kind::Camera)
    }

    fn light(&mut self, tokens: &[Token<'a>]) -> Result<(), TimelineError> {
        self.end(tokens, 1)?;
        if self.shot_entities().iter().filter(|e| e.kind == Kind::Light).count() >= MAX_LIGHTS {
            return Err(self.error(&tokens[0], "too many lights in this shot (4 at most)"));
        }
        self.entity(&tokens[0], Kind::Light)
    }

    /// `sphere MATERIAL` or `plane MATERIAL`
    fn object(&mut self, tokens: &[Token<'a>]) -> Result<(), TimelineError> {
        let head = &tokens[0];
        let material = self.material(self.next(tokens, 0, "expected a material name")?)?;
        self.end(tokens, 2)?;
        let objects = self.shot_entities().iter().filter(|e| matches!(e.kind, Kind::Sphere { .. } | Kind::Plane { .. }));
        if objects.count() >= MAX_OBJECTS {
            return Err(self.error(head, "too many objects in this shot (16 at most)"));
        }
        let kind = if head.text == "sphere" { Kind::Sphere { material } } else { Kind::Plane { material } };
        self.entity(head, kind)
    }

    /// `text "STRING" FROM TO`
    fn text(&mut self, tokens: &[Token<'a>]) -> Result<(), TimelineError> {
        let text = self.next(tokens, 0, "expected the text in quotes")?;
        if !text.quoted {
            return Err(self.error(text, "expected the text in quotes"));
        }
        let from = self.time(self.next(tokens, 1, "expected the time the text appears")?)?;
        let to_token = self.next(tokens, 2, "expected the time the text disappears")?;
        let to = self.time(to_token)?;
        self.end(tokens, 4)?;
        if to <= from {
            return Err(self.error(to_token, "text must disappear after it appears"));
        }
        let text = self.intern(text)?;
        self.entity(&tokens[0], Kind::Text { text, from, to })
    }

    /// `fade in SECONDS` or `fade out SECONDS`
    fn fade(&mut self, tokens: &[Token<'a>]) -> Result<(), TimelineError> {
        let which = self.next(tokens, 0, "expected `in` or `out`")?;
        let seconds = self.time(self.next(tokens, 1, "expected the fade's length in seconds")?)?;
        self.end(tokens, 3)?;
        let fade_in = match which.text {
            "in" => true,
            "out" => false,
            _ => return Err(self.error(which, "expected `in` or `out`")),
        };
        if let Some(shot) = self.tl.shots.last_mut() {
            *(if fade_in { &mut shot.fade_in } else { &mut shot.fade_out }) = seconds;
        }
        Ok(())
    }

    fn shot_entities(&self) -> &[Entity] {
        let first = self.tl.shots.last().map_or(0, |s| s.first_entity as usize);
        &self.tl.entities[first..]
    }

    /// Copies a name or text into the timeline's strings.
    fn intern(&mut self, t: &Token) -> Result<Span, TimelineError> {
        let start = self.tl.strings.len() as u32;
        for &b in t.text.as_bytes() {
            self.tl.strings.push(b).map_err(|_| self.error(t, "too much text in names and strings (4096 bytes at most)"))?;
        }
        Ok(Span { start, len: t.text.len() as u32 })
    }

    fn material(&self, name: &Token) -> Result<u8, TimelineError> {
        self.tl.materials.iter().position(|m| self.tl.str(m.name) == name.text).map(|i| i as u8).ok_or_else(|| self.error(name, "unknown material"))
    }

    fn push_entity(&mut self, at: &Token, kind: Kind) -> Result<usize, TimelineError> {
        let e = self.tl.entities.push(Entity { kind, first_track: 0, tracks: 0 }).map_err(|_| self.error(at, "too many blocks (256 at most)"))?;
        if let Some(shot) = self.tl.shots.last_mut() {
            shot.entities += 1;
        }
        Ok(e)
    }

    fn entity(&mut self, at: &Token, kind: Kind) -> Result<(), TimelineError> {
        let e = self.push_entity(at, kind)?;
        self.block = Block::Entity(e);
        Ok(())
    }

    /// `[at TIME] (NAME VALUES...)+ [ease NAME]`
    fn properties(&mut self, tokens: &[Token<'a>]) -> Result<(), TimelineError> {
        let mut i = 0;
        let mut t = 0.0;
        if tokens[0].text == "at" {
            t = self.time(self.next(tokens, 0, "expected a time after `at`")?)?;
            i = 2;
        }
        let mut ease = Ease::Linear;
        let mut end = tokens.len();
        if end >= 2 && tokens[end - 2].text == "ease" {
            let name = &tokens[end - 1];
            ease = Ease::from_name(name.text).ok_or_else(|| self.error(name, "unknown ease (linear, in, out, inout, hold, spline)"))?;
            end -= 2;
        } else if tokens[end - 1].text == "ease" {
            return Err(self.missing(&tokens[end - 1], "expected an ease name"));
        }
        if i >= end {
            return Err(self.missing(&tokens[end.max(1) - 1], "expected a property"));
        }
        let keyed = i == 2 || ease != Ease::Linear;
        while i < end {
            let name = &tokens[i];
            let (target, prop) = self.lookup(name)?;
            let value = self.values(&tokens[..end], i, &prop)?;
            match target {
                Block::Definition(m) => {
                    if keyed {
                        return Err(self.error(&tokens[0], "material definitions are static: animate one with `material NAME` inside a shot"));
                    }
                    (props::MATERIAL.rows[prop.index as usize].apply)(&mut self.tl.materials[m].material, value);
                }
                Block::Entity(e) => self.key(e, prop, Key { t, value, ease }, name)?,
                Block::Top => unreachable!("lookup never resolves to Top"),
            }
            i += 1 + prop.arity as usize;
        }
        Ok(())
    }

    /// The values of property `prop` named at `tokens[i]`, each in its range.
    fn values(&self, tokens: &[Token<'a>], i: usize, prop: &Info) -> Result<[f32; 3], TimelineError> {
        let mut value = [0.0; 3];
        for k in 0..prop.arity as usize {
            let tok = tokens.get(i + 1 + k).ok_or_else(|| self.missing(&tokens[i + k], "expected a number"))?;
            value[k] = self.number_in(tok, &prop.range)?;
        }
        if prop.arity == 1 {
            value = [value[0]; 3];
        }
        if cfg!(feature = "checks") && prop.range.direction && Vec3::from(value).length() < MIN_DIRECTION {
            return Err(self.error(&tokens[i], "a direction must be at least 0.01 long"));
        }
        Ok(value)
    }

    /// The block and definition of property `name`: the current block's, else
    /// the current shot's own.
    fn lookup(&self, name: &Token) -> Result<(Block, Info), TimelineError> {
        let find = |b: Block| {
            match b {
                Block::Top => None,
                Block::Definition(_) => props::find_material(name.text),
                Block::Entity(e) => props::find(&self.tl.entities[e].kind, name.text),
            }
            .map(|info| (b, info))
        };
        find(self.block).or_else(|| self.shot_entity.and_then(|e| find(Block::Entity(e)))).ok_or_else(|| self.error(name, self.unknown()))
    }

    /// The error for a property the current block does not have.
    fn unknown(&self) -> &'static str {
        match self.block {
            Block::Top => "unknown command",
            Block::Definition(_) => "unknown material property",
            Block::Entity(e) => match self.tl.entities[e].kind {
                Kind::Shot => "unknown command or shot property",
                Kind::Camera => "unknown camera property",
                Kind::Sphere { .. } => "unknown sphere property",
                Kind::Plane { .. } => "unknown plane property",
                Kind::Light => "unknown light property",
                Kind::Material { .. } => "unknown material property",
                Kind::Text { .. } => "unknown text property",
            },
        }
    }

    fn key(&mut self, entity: usize, prop: Info, key: Key, at: &Token) -> Result<(), TimelineError> {
        let e = entity as u16;
        let track = match self.tracks.iter().position(|t| t.entity == e && t.prop.index == prop.index) {
            Some(i) => i,
            None => self.tracks.push(RawTrack { entity: e, prop, last_t: key.t }).map_err(|_| self.error(at, "too many properties (1024 at most)"))?,
        };
        if key.t < self.tracks[track].last_t {
            return Err(self.error(at, "keyframe is earlier than the previous key of this property"));
        }
        self.tracks[track].last_t = key.t;
        let at = Span { start: at.start as u32, len: at.text.len() as u32 };
        self.keys.push(RawKey { track: track as u16, key, at }).map_err(|_| self.error_at(at.start as usize, "too many keyframes (2048 at most)", ""))?;
        Ok(())
    }

    /// Groups tracks by entity and keys by track, in file order, and checks
    /// the path between every two keys. Gathered by scans rather than sorted:
    /// a sort's code is several KB of the 64 KiB build, and the scans are at
    /// most tracks x keys at parse time.
    fn finish(&mut self) -> Result<(), TimelineError> {
        for entity in 0..self.tl.entities.len() {
            for old in 0..self.tracks.len() {
                let raw = self.tracks[old];
                if raw.entity as usize != entity {
                    continue;
                }
                // Its keys as (track, index among the raw keys), for the checks.
                let mut keys: List<(u16, u16), MAX_KEYS> = List::new();
                let first_key = self.tl.keys.len();
                for (i, k) in self.keys.iter().enumerate().filter(|(_, k)| k.track as usize == old) {
                    let _ = self.tl.keys.push(k.key);
                    let _ = keys.push((old as u16, i as u16));
                }
                self.check_path(&keys, &raw.prop)?;
                let new = self.tl.tracks.len();
                let count = keys.len() as u16;
                let _ = self.tl.tracks.push(Track { prop: raw.prop.index, first_key: first_key as u16, keys: count });
                let entity = &mut self.tl.entities[entity];
                if entity.tracks == 0 {
                    entity.first_track = new as u16;
                }
                entity.tracks += 1;
            }
        }
        Ok(())
    }

    #[cfg(not(feature = "checks"))]
    fn check_path(&self, _: &[(u16, u16)], _: &Info) -> Result<(), TimelineError> {
        Ok(())
    }

    /// Checks the path of one track, whose keys are the latest `order.len()`
    /// of the timeline (`order` holds their indices among the raw keys).
    #[cfg(feature = "checks")]
    fn check_path(&self, order: &[(u16, u16)], prop: &Info) -> Result<(), TimelineError> {
        let keys = &self.tl.keys[self.tl.keys.len() - order.len()..];
        for (n, &(_, raw)) in order.iter().enumerate().skip(1) {
            if !segment_in_range(keys, n, &prop.range, prop.arity as usize) {
                let at = self.keys[raw as usize].at;
                let message = if prop.range.direction {
                    "this direction comes too close to zero on the way to this key (add a key between)"
                } else {
                    "the spline overshoots the range of this property on the way to this key (add a key or ease it otherwise)"
                };
                return Err(TimelineError::at(self.src.as_bytes(), at.start as usize, at.len as usize, message));
            }
        }
        Ok(())
    }
}
