//! The properties of every block kind, one row each: the name a timeline
//! gives it, how many numbers it takes, the range its values must stay in,
//! its default and where its value goes. The parser, the range checks and
//! the evaluation all read these tables, so a new property is one new row
//! (`docs/timeline.md`, "Adding a property").

use super::Kind;
use crate::scene::{Camera, Light, Material, Shape, Texture};
use glam::{Vec2, Vec3};

/// The values a property accepts, per component. Keys are checked when they
/// are read and the path between them when the file is parsed, so every
/// evaluated value is one the renderer can use.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Range {
    pub lo: f32,
    pub hi: f32,
    /// A direction (sky, plane normal): it stays at least [`MIN_DIRECTION`] long.
    pub direction: bool,
    /// The error for a value outside.
    #[cfg(feature = "checks")]
    pub message: &'static str,
}

/// Shortest direction vector, at a key or between keys.
pub const MIN_DIRECTION: f32 = 0.01;
/// Smallest checker cell; a smaller `checker` means none.
pub const MIN_CHECKER: f32 = 1e-3;
/// Latest time of a timeline, seconds (about 11.6 days).
pub const MAX_TIME: f32 = 1e6;

impl Range {
    const fn new(lo: f32, hi: f32, message: &'static str) -> Range {
        let _ = message;
        Range {
            lo,
            hi,
            direction: false,
            #[cfg(feature = "checks")]
            message,
        }
    }

    pub fn contains(&self, x: f32) -> bool {
        x >= self.lo && x <= self.hi
    }

    /// `v` with its components inside the range. Keys and spline control
    /// points are checked, so only rounding can put a value outside.
    #[inline]
    pub fn clamp(&self, v: [f32; 3]) -> [f32; 3] {
        v.map(|x| x.max(self.lo).min(self.hi))
    }
}

pub const COORDINATE: Range = Range::new(-1e7, 1e7, "out of range: coordinates are -1e7 to 1e7");
pub const DIRECTION: Range = Range { direction: true, ..Range::new(-1e3, 1e3, "out of range: direction components are -1000 to 1000") };
pub const LENGTH: Range = Range::new(1e-3, 1e7, "out of range: lengths are 0.001 to 1e7");
pub const COLOR: Range = Range::new(0.0, 1e3, "out of range: colours are 0 to 1000");
pub const FOV: Range = Range::new(1.0, 179.0, "out of range: the field of view is 1 to 179 degrees");
pub const FACTOR: Range = Range::new(0.0, 1e3, "out of range: factors are 0 to 1000");
pub const FRACTION: Range = Range::new(0.0, 1.0, "out of range: fractions are 0 to 1");
pub const SHININESS: Range = Range::new(1.0, 1e4, "out of range: the Phong exponent is 1 to 10000");
pub const IOR: Range = Range::new(0.05, 100.0, "out of range: the index of refraction is 0.05 to 100");
pub const CHECKER: Range = Range::new(0.0, 1e6, "out of range: a checker cell is 0 (none) to 1e6");
pub const LIGHT_RADIUS: Range = Range::new(0.0, 1e7, "out of range: a light's radius is 0 to 1e7");
pub const PULSE: Range = Range::new(0.0, 100.0, "out of range: a pulse is 0 to 100");
pub const FRAME_POSITION: Range = Range::new(-10.0, 10.0, "out of range: text positions are -10 to 10 frames");
pub const TEXT_SIZE: Range = Range::new(1e-3, 10.0, "out of range: text sizes are 0.001 to 10 frame heights");
pub const BPM: Range = Range::new(1.0, 1000.0, "out of range: the tempo is 1 to 1000 beats per minute");
pub const BEATS_PER_BAR: Range = Range::new(1.0, 64.0, "expected a whole number of beats per bar, 1 to 64");
pub const SECONDS: Range = Range::new(0.0, MAX_TIME, "out of range: times are 0 to 1e6 seconds");

/// One property of a block kind.
pub struct PropDef<T> {
    pub name: &'static str,
    /// Numbers after the name (1 to 3); one number sets all three components.
    pub arity: u8,
    pub range: Range,
    /// The value where the block does not set it; `None` where another row
    /// stands in (a shot's zenith is its background).
    pub default: Option<[f32; 3]>,
    /// Puts the value into what the block describes.
    pub apply: fn(&mut T, [f32; 3]),
}

const fn row<T>(name: &'static str, arity: u8, range: Range, default: [f32; 3], apply: fn(&mut T, [f32; 3])) -> PropDef<T> {
    PropDef { name, arity, range, default: Some(default), apply }
}

/// The rows of one block kind, and what they start from.
pub struct Table<T: 'static> {
    /// Overwritten by the defaults: only its variant matters.
    pub base: T,
    pub rows: &'static [PropDef<T>],
}

impl<T: Copy> Table<T> {
    /// What the block describes when it sets nothing.
    pub fn defaults(&self) -> T {
        let mut item = self.base;
        for r in self.rows {
            if let Some(d) = r.default {
                (r.apply)(&mut item, d);
            }
        }
        item
    }

    fn find(&self, name: &str) -> Option<Info> {
        let i = self.rows.iter().position(|r| r.name == name)?;
        let r = &self.rows[i];
        Some(Info { index: i as u8, arity: r.arity, range: r.range })
    }
}

/// What the parser needs of a row, whatever its kind.
#[derive(Clone, Copy, Debug, Default)]
pub struct Info {
    /// The row's index in its table, stored in [`super::Track::prop`].
    pub index: u8,
    pub arity: u8,
    pub range: Range,
}

/// The property `name` of blocks of `kind`.
pub fn find(kind: &Kind, name: &str) -> Option<Info> {
    match kind {
        Kind::Shot => SHOT.find(name),
        Kind::Camera => CAMERA.find(name),
        Kind::Sphere { .. } => SPHERE.find(name),
        Kind::Plane { .. } => PLANE.find(name),
        Kind::Light => LIGHT.find(name),
        Kind::Material { .. } => MATERIAL.find(name),
        Kind::Text { .. } => TEXT.find(name),
    }
}

/// The property `name` of a material definition.
pub fn find_material(name: &str) -> Option<Info> {
    MATERIAL.find(name)
}

fn v3(v: [f32; 3]) -> Vec3 {
    Vec3::from(v)
}

/// A shot's own properties.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ShotLook {
    pub background: Vec3,
    /// The background where it is not set.
    pub zenith: Option<Vec3>,
    pub ambient: Vec3,
}

/// A light and how strongly it follows the music.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lamp {
    pub light: Light,
    /// Its colour is scaled by `1 + pulse · level` (see `Timeline::eval_synced`).
    pub pulse: f32,
}

/// How a line of text is shown.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextStyle {
    pub position: Vec2,
    pub size: f32,
    pub color: Vec3,
    /// Seconds of fade in and out.
    pub fade: f32,
}

pub const SHOT: Table<ShotLook> = Table {
    base: ShotLook { background: Vec3::ZERO, zenith: None, ambient: Vec3::ZERO },
    rows: &[
        row("background", 3, COLOR, [0.0; 3], |s, v| s.background = v3(v)),
        PropDef { name: "zenith", arity: 3, range: COLOR, default: None, apply: |s, v| s.zenith = Some(v3(v)) },
        row("ambient", 3, COLOR, [0.1; 3], |s, v| s.ambient = v3(v)),
    ],
};

pub const CAMERA: Table<Camera> = Table {
    base: Camera { eye: Vec3::ZERO, target: Vec3::ZERO, sky: Vec3::Y, fov: 60.0 },
    rows: &[
        row("eye", 3, COORDINATE, [0.0, 1.0, -5.0], |c, v| c.eye = v3(v)),
        row("target", 3, COORDINATE, [0.0; 3], |c, v| c.target = v3(v)),
        row("sky", 3, DIRECTION, [0.0, 1.0, 0.0], |c, v| c.sky = v3(v)),
        row("fov", 1, FOV, [60.0; 3], |c, v| c.fov = v[0]),
    ],
};

pub const SPHERE: Table<Shape> = Table {
    base: Shape::Sphere { center: Vec3::ZERO, radius: 1.0 },
    rows: &[
        row("center", 3, COORDINATE, [0.0; 3], |s, v| {
            if let Shape::Sphere { center, .. } = s {
                *center = v3(v);
            }
        }),
        row("radius", 1, LENGTH, [1.0; 3], |s, v| {
            if let Shape::Sphere { radius, .. } = s {
                *radius = v[0];
            }
        }),
    ],
};

pub const PLANE: Table<Shape> = Table {
    base: Shape::Plane { center: Vec3::ZERO, normal: Vec3::Y, size: Vec2::ONE },
    rows: &[
        row("center", 3, COORDINATE, [0.0; 3], |s, v| {
            if let Shape::Plane { center, .. } = s {
                *center = v3(v);
            }
        }),
        row("normal", 3, DIRECTION, [0.0, 1.0, 0.0], |s, v| {
            if let Shape::Plane { normal, .. } = s {
                *normal = v3(v);
            }
        }),
        row("size", 2, LENGTH, [10.0; 3], |s, v| {
            if let Shape::Plane { size, .. } = s {
                *size = Vec2::new(v[0], v[1]);
            }
        }),
    ],
};

pub const LIGHT: Table<Lamp> = Table {
    base: Lamp { light: Light { position: Vec3::ZERO, color: Vec3::ONE, radius: 0.1 }, pulse: 0.0 },
    rows: &[
        row("position", 3, COORDINATE, [0.0, 5.0, 0.0], |l, v| l.light.position = v3(v)),
        row("color", 3, COLOR, [1.0; 3], |l, v| l.light.color = v3(v)),
        row("radius", 1, LIGHT_RADIUS, [0.1; 3], |l, v| l.light.radius = v[0]),
        row("pulse", 1, PULSE, [0.0; 3], |l, v| l.pulse = v[0]),
    ],
};

pub const MATERIAL: Table<Material> = Table {
    base: Material {
        color: Vec3::ZERO,
        color2: Vec3::ZERO,
        texture: Texture::Plain,
        ambient: 0.0,
        diffuse: 0.0,
        specular: 0.0,
        shininess: 1.0,
        reflection: 0.0,
        refraction: 0.0,
        ior: 1.0,
    },
    rows: &[
        row("color", 3, COLOR, [0.8; 3], |m, v| m.color = v3(v)),
        row("color2", 3, COLOR, [0.2; 3], |m, v| m.color2 = v3(v)),
        row("checker", 1, CHECKER, [0.0; 3], |m, v| {
            m.texture = if v[0] >= MIN_CHECKER { Texture::Checker { scale: v[0] } } else { Texture::Plain };
        }),
        row("ambient", 1, FACTOR, [1.0; 3], |m, v| m.ambient = v[0]),
        row("diffuse", 1, FACTOR, [0.8; 3], |m, v| m.diffuse = v[0]),
        row("specular", 1, FACTOR, [0.3; 3], |m, v| m.specular = v[0]),
        row("shininess", 1, SHININESS, [30.0; 3], |m, v| m.shininess = v[0]),
        row("reflect", 1, FRACTION, [0.0; 3], |m, v| m.reflection = v[0]),
        row("refract", 1, FRACTION, [0.0; 3], |m, v| m.refraction = v[0]),
        row("ior", 1, IOR, [1.0; 3], |m, v| m.ior = v[0]),
    ],
};

pub const TEXT: Table<TextStyle> = Table {
    base: TextStyle { position: Vec2::ZERO, size: 0.0, color: Vec3::ZERO, fade: 0.0 },
    rows: &[
        row("position", 2, FRAME_POSITION, [0.5; 3], |t, v| t.position = Vec2::new(v[0], v[1])),
        row("size", 1, TEXT_SIZE, [0.08; 3], |t, v| t.size = v[0]),
        row("color", 3, COLOR, [1.0; 3], |t, v| t.color = v3(v)),
        row("fade", 1, SECONDS, [0.5; 3], |t, v| t.fade = v[0]),
    ],
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_defaults_are_the_scene_defaults() {
        assert_eq!(MATERIAL.defaults(), Material::default());
        assert_eq!(CAMERA.defaults(), Camera::default());
        assert_eq!(LIGHT.defaults(), Lamp { light: Light::default(), pulse: 0.0 });
        assert_eq!(SPHERE.defaults(), Shape::default());
    }

    #[test]
    fn every_default_is_in_its_range() {
        fn check<T>(t: &Table<T>) {
            for r in t.rows {
                let d = r.default.unwrap_or([r.range.lo; 3]);
                assert!(d[..r.arity as usize].iter().all(|&x| r.range.contains(x)), "`{}` default {d:?}", r.name);
            }
        }
        check(&SHOT);
        check(&CAMERA);
        check(&SPHERE);
        check(&PLANE);
        check(&LIGHT);
        check(&MATERIAL);
        check(&TEXT);
    }

    #[test]
    fn clamp_repairs_rounding_and_nan() {
        assert_eq!(LENGTH.clamp([0.0, 2.0, f32::NAN]), [1e-3, 2.0, 1e-3]);
        assert_eq!(FOV.clamp([179.00002, 1.0, 90.0]), [179.0, 1.0, 90.0]);
    }
}
