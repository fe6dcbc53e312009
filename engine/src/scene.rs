//! The scene at one moment: only what the intro needs (thesis ch. 3: spheres,
//! bounded planes, visible point lights, a `Surface` material per object).
//! The timeline produces a [`Scene`]; the tracer precomputes from it per frame.

use crate::fixed::List;
use glam::{Vec2, Vec3};

/// Objects (spheres and planes) in one scene.
pub const MAX_OBJECTS: usize = 16;
/// Point lights in one scene.
pub const MAX_LIGHTS: usize = 4;
/// Materials in one timeline.
pub const MAX_MATERIALS: usize = 16;

/// Id of light `index`. Objects are identified by their index,
/// `0..MAX_OBJECTS`; lights follow them.
#[inline(always)]
pub const fn light_id(index: usize) -> u32 {
    (MAX_OBJECTS + index) as u32
}

/// Geometry of an object: a closed set, matched directly by the tracer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    Sphere { center: Vec3, radius: f32 },
    /// A rectangle: `size` is its full width along `u` and height along `v`,
    /// the in-plane axes derived from `normal` by [`plane_axes`].
    Plane { center: Vec3, normal: Vec3, size: Vec2 },
}

impl Default for Shape {
    fn default() -> Self {
        Shape::Sphere { center: Vec3::ZERO, radius: 1.0 }
    }
}

/// In-plane unit axes `(u, v)` of a plane with unit `normal`: `u` is horizontal
/// (perpendicular to world up) unless the plane faces straight up or down, where
/// `u` is world x; `v = normal × u`.
pub fn plane_axes(normal: Vec3) -> (Vec3, Vec3) {
    let u = Vec3::Y.cross(normal);
    let u = if u.length_squared() < 1e-6 { Vec3::X } else { u.normalize() };
    (u, normal.cross(u))
}

/// A scene object: a shape with a material.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Object {
    pub shape: Shape,
    /// Index into [`Scene::materials`].
    pub material: u8,
}

/// A procedural texture: a closed set.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Texture {
    #[default]
    Plain,
    /// Alternates `color` and `color2` in cells of `scale` world units
    /// (in-plane on planes, a solid 3-D checker on spheres).
    Checker { scale: f32 },
}

/// Surface properties, the thesis `Surface` plus a texture and Phong exponent.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    pub color: Vec3,
    /// The texture's second colour.
    pub color2: Vec3,
    pub texture: Texture,
    pub ambient: f32,
    pub diffuse: f32,
    pub specular: f32,
    pub shininess: f32,
    pub reflection: f32,
    pub refraction: f32,
    /// Index of refraction of the material (1 = air).
    pub ior: f32,
}

impl Default for Material {
    fn default() -> Self {
        Material {
            color: Vec3::splat(0.8),
            color2: Vec3::splat(0.2),
            texture: Texture::Plain,
            ambient: 1.0,
            diffuse: 0.8,
            specular: 0.3,
            shininess: 30.0,
            reflection: 0.0,
            refraction: 0.0,
            ior: 1.0,
        }
    }
}

/// A point light, drawn as a glowing sphere of `radius`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Light {
    pub position: Vec3,
    pub color: Vec3,
    pub radius: f32,
}

impl Default for Light {
    fn default() -> Self {
        Light { position: Vec3::new(0.0, 5.0, 0.0), color: Vec3::ONE, radius: 0.1 }
    }
}

/// A pinhole camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub eye: Vec3,
    pub target: Vec3,
    /// Which way is up on screen; need not be perpendicular to the view.
    pub sky: Vec3,
    /// Vertical field of view in degrees.
    pub fov: f32,
}

impl Default for Camera {
    fn default() -> Self {
        Camera { eye: Vec3::new(0.0, 1.0, -5.0), target: Vec3::ZERO, sky: Vec3::Y, fov: 60.0 }
    }
}

/// Everything visible at one moment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scene {
    pub camera: Camera,
    /// Colour of rays that hit nothing, at the horizon.
    pub background: Vec3,
    /// Colour of rays that hit nothing, looking straight up.
    pub zenith: Vec3,
    /// Ambient light intensity.
    pub ambient: Vec3,
    pub objects: List<Object, MAX_OBJECTS>,
    pub lights: List<Light, MAX_LIGHTS>,
    pub materials: List<Material, MAX_MATERIALS>,
    /// Brightness multiplier of the frame, 0 (black) to 1 (fades).
    pub fade: f32,
}

impl Default for Scene {
    fn default() -> Self {
        Scene {
            camera: Camera::default(),
            background: Vec3::splat(0.05),
            zenith: Vec3::splat(0.05),
            ambient: Vec3::splat(0.1),
            objects: List::new(),
            lights: List::new(),
            materials: List::new(),
            fade: 1.0,
        }
    }
}

impl Scene {
    /// The thesis test scene: 4 spheres, 1 plane, 2 lights (thesis ch. 4 table).
    pub fn thesis() -> Scene {
        let mut s = Scene {
            camera: Camera { eye: Vec3::new(0.0, 2.5, -9.0), target: Vec3::new(0.0, 1.0, 0.0), ..Camera::default() },
            background: Vec3::new(0.05, 0.05, 0.12),
            zenith: Vec3::new(0.02, 0.02, 0.06),
            ..Scene::default()
        };
        let m = |s: &mut Scene, m: Material| s.materials.push(m).unwrap() as u8;
        let red = m(&mut s, Material { color: Vec3::new(0.9, 0.15, 0.1), specular: 0.6, shininess: 40.0, ..Material::default() });
        let mirror = m(&mut s, Material { color: Vec3::splat(0.9), diffuse: 0.1, specular: 0.8, shininess: 80.0, reflection: 0.8, ..Material::default() });
        let glass = m(&mut s, Material { color: Vec3::ONE, diffuse: 0.0, ambient: 0.0, specular: 0.9, shininess: 120.0, reflection: 0.1, refraction: 0.9, ior: 1.5, ..Material::default() });
        let blue = m(&mut s, Material { color: Vec3::new(0.15, 0.3, 0.9), specular: 0.5, shininess: 20.0, reflection: 0.2, ..Material::default() });
        let floor = m(&mut s, Material {
            color: Vec3::splat(0.85),
            color2: Vec3::splat(0.15),
            texture: Texture::Checker { scale: 1.0 },
            specular: 0.0,
            reflection: 0.25,
            ..Material::default()
        });
        let sphere = |c: Vec3, r: f32, material: u8| Object { shape: Shape::Sphere { center: c, radius: r }, material };
        for o in [
            sphere(Vec3::new(-2.4, 1.0, 0.5), 1.0, red),
            sphere(Vec3::new(0.0, 1.3, 1.5), 1.3, mirror),
            sphere(Vec3::new(2.3, 1.0, -0.5), 1.0, glass),
            sphere(Vec3::new(0.6, 0.5, -2.2), 0.5, blue),
            Object { shape: Shape::Plane { center: Vec3::ZERO, normal: Vec3::Y, size: Vec2::new(14.0, 14.0) }, material: floor },
        ] {
            s.objects.push(o).unwrap();
        }
        s.lights.push(Light { position: Vec3::new(-4.0, 6.0, -4.0), color: Vec3::splat(0.9), radius: 0.15 }).unwrap();
        s.lights.push(Light { position: Vec3::new(5.0, 4.0, -2.0), color: Vec3::new(0.6, 0.55, 0.5), radius: 0.15 }).unwrap();
        s
    }
}
