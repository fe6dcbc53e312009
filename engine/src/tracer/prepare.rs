//! The scene made ready for tracing at one image size: per-object data in
//! the layout the packet code reads, screen rectangles for culling primary
//! packets, and each material's highlight and specular thresholds.

use super::{Tracer, HIGHLIGHT_MIN, SPECULAR_CUTOFF};
use crate::camera::{CameraRays, EVERYWHERE};
use crate::fixed::List;
use crate::scene::{plane_axes, Material, Scene, Shape, Texture, MAX_OBJECTS};
use crate::shapes::{bounding_ball, Rect, WIDE_RADIUS};
use crate::simd::powf;
use glam::{DVec3, Vec3};

#[derive(Clone, Copy, Debug, Default)]
pub(super) struct SphereData {
    pub(super) center: Vec3,
    pub(super) radius_sq: f32,
    /// Pixel rectangle of its projection, for culling primary packets.
    pub(super) screen: [f32; 4],
    /// Object id.
    pub(super) id: u32,
    /// Fraction of light passing through (material refraction), for shadows.
    pub(super) transmit: f32,
}

/// A sphere of at least [`WIDE_RADIUS`], intersected in f64.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct WideSphereData {
    pub(super) center: DVec3,
    pub(super) radius: f64,
    /// Where its texture coordinates are taken from: the centre moved by
    /// whole pairs of checker cells to near the eye, so that they stay small
    /// and precise in f32 where the sphere is seen up close.
    pub(super) texture_origin: DVec3,
    pub(super) id: u32,
    pub(super) transmit: f32,
}

#[derive(Clone, Copy, Debug)]
pub(super) struct RectData {
    pub(super) rect: Rect,
    pub(super) screen: [f32; 4],
    pub(super) id: u32,
    pub(super) transmit: f32,
}

impl Default for RectData {
    fn default() -> Self {
        let rect = Rect { center: Vec3::ZERO, normal: Vec3::Y, u: Vec3::X, v: Vec3::Z, half_u: 0.0, half_v: 0.0 };
        RectData { rect, screen: EVERYWHERE, id: 0, transmit: 0.0 }
    }
}

#[derive(Clone, Copy, Debug, Default)]
pub(super) struct LightData {
    pub(super) position: Vec3,
    pub(super) color: Vec3,
    pub(super) radius_sq: f32,
    pub(super) screen: [f32; 4],
}

/// Per-object data the shading gathers by id.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Surface {
    /// Sphere or plane centre.
    pub(super) center: Vec3,
    /// 1/radius for spheres; 0 marks a plane.
    pub(super) inv_radius: f32,
    /// Plane normal and in-plane axes.
    pub(super) normal: Vec3,
    pub(super) u: Vec3,
    pub(super) v: Vec3,
    pub(super) color: Vec3,
    pub(super) color2: Vec3,
    /// 1/checker scale; 0 for plain surfaces.
    pub(super) inv_scale: f32,
    pub(super) ambient: f32,
    pub(super) diffuse: f32,
    pub(super) specular: f32,
    pub(super) shininess: f32,
    pub(super) reflection: f32,
    pub(super) refraction: f32,
    pub(super) ior: f32,
    /// `v·r` above which the highlight is visible (light state 2), and above
    /// which a point is near it; both > 1 when there is no highlight.
    pub(super) cos_highlight: f32,
    pub(super) cos_near: f32,
    /// `v·r` under which the specular term is below [`SPECULAR_CUTOFF`].
    pub(super) cos_specular: f32,
}

impl Surface {
    /// The material part of a surface (the shape part is filled in by
    /// [`Tracer::add_object`]).
    fn of(m: &Material) -> Surface {
        let inv_scale = match m.texture {
            Texture::Plain => 0.0,
            Texture::Checker { scale } => 1.0 / scale.max(1e-3),
        };
        let mut s = Surface {
            color: m.color,
            color2: m.color2,
            inv_scale,
            ambient: m.ambient,
            diffuse: m.diffuse,
            specular: m.specular,
            shininess: m.shininess.max(1.0),
            reflection: m.reflection.clamp(0.0, 1.0),
            refraction: m.refraction.clamp(0.0, 1.0),
            ior: m.ior.max(0.05),
            ..Surface::default()
        };
        (s.cos_highlight, s.cos_near) = highlight_cosines(s.specular, s.shininess);
        s.cos_specular = if s.specular > SPECULAR_CUTOFF { powf(SPECULAR_CUTOFF / s.specular, 1.0 / s.shininess) } else { 2.0 };
        s
    }
}

/// Corners of the cube around a sphere.
fn cube(center: Vec3, radius: f32) -> [Vec3; 8] {
    core::array::from_fn(|i| center + Vec3::new([-1.0, 1.0][i & 1], [-1.0, 1.0][i >> 1 & 1], [-1.0, 1.0][i >> 2]) * radius)
}

/// Thresholds of `v·r` for a visible highlight and for nearness to one, for a
/// material with specular coefficient `ks` and exponent `h`: visible where
/// `ks (v·r)^h > HIGHLIGHT_MIN`, near within [`super::HIGHLIGHT_NEAR`] times
/// its angular radius.
pub(super) fn highlight_cosines(ks: f32, h: f32) -> (f32, f32) {
    if ks <= HIGHLIGHT_MIN {
        return (2.0, 2.0);
    }
    let c = powf(HIGHLIGHT_MIN / ks, 1.0 / h);
    // cos 3θ = 4 cos³θ - 3 cos θ while 3θ ≤ π (cos θ ≥ 1/2); beyond, -1.
    let near = if c >= 0.5 { 4.0 * c * c * c - 3.0 * c } else { -1.0 };
    (c, near)
}

impl Tracer {
    pub fn new(scene: &Scene, width: u32, height: u32) -> Tracer {
        let mut t = Tracer {
            width,
            height,
            camera: CameraRays::new(&scene.camera, width, height),
            spheres: List::new(),
            wide_spheres: List::new(),
            rects: List::new(),
            lights: List::new(),
            surfaces: [Surface::default(); MAX_OBJECTS],
            glass: List::new(),
            containers: List::new(),
            bound: bounding_ball(core::iter::empty()),
            background: scene.background,
            zenith: scene.zenith,
            ambient: scene.ambient,
            fade: scene.fade.clamp(0.0, 1.0),
            limits: super::Limits::default(),
        };
        let default_material = Default::default();
        for (id, o) in scene.objects.iter().enumerate() {
            let m = scene.materials.get(o.material as usize).unwrap_or(&default_material);
            t.surfaces[id] = t.add_object(id as u32, &o.shape, Surface::of(m));
        }
        t.bound = bounding_ball(t.spheres.iter().map(|s| (s.center, libm::sqrtf(s.radius_sq))));
        for l in scene.lights.iter() {
            let r = l.radius.abs();
            let screen = t.camera.screen_bounds(cube(l.position, r));
            let _ = t.lights.push(LightData { position: l.position, color: l.color, radius_sq: r * r, screen });
        }
        t.prepare_containers();
        t
    }

    /// Files object `id` of `shape` under its kind; its surface `s`
    /// completed with the shape's centre, radius or axes.
    fn add_object(&mut self, id: u32, shape: &Shape, mut s: Surface) -> Surface {
        match *shape {
            Shape::Sphere { center, radius } => {
                let radius = radius.abs().max(1e-6);
                s.center = center;
                s.inv_radius = 1.0 / radius;
                let screen = self.camera.screen_bounds(cube(center, radius));
                let d = SphereData { center, radius_sq: radius * radius, screen, id, transmit: s.refraction };
                if radius >= WIDE_RADIUS {
                    let texture_origin = checker_origin(center.as_dvec3(), self.camera.eye.as_dvec3(), s.inv_scale);
                    let wide = WideSphereData { center: center.as_dvec3(), radius: radius as f64, texture_origin, id, transmit: s.refraction };
                    let _ = self.wide_spheres.push(wide);
                } else {
                    let _ = self.spheres.push(d);
                }
                if s.refraction > 0.0 {
                    let _ = self.glass.push((d, s.ior));
                }
            }
            Shape::Plane { center, normal, size } => {
                let normal = normal.try_normalize().unwrap_or(Vec3::Y);
                let (u, v) = plane_axes(normal);
                (s.center, s.normal, s.u, s.v) = (center, normal, u, v);
                let rect = Rect { center, normal, u, v, half_u: size.x.abs() * 0.5, half_v: size.y.abs() * 0.5 };
                let (du, dv) = (u * rect.half_u, v * rect.half_v);
                let screen = self.camera.screen_bounds([center - du - dv, center + du - dv, center - du + dv, center + du + dv]);
                let _ = self.rects.push(RectData { rect, screen, id, transmit: s.refraction });
            }
        }
        s
    }
}

/// The centre of a sphere moved by whole pairs of checker cells (of
/// `1 / inv_scale` along each axis) to the nearest such point to `eye`: the
/// checker's parity is the same from there, and its coordinates are small
/// where the sphere is seen up close.
fn checker_origin(center: DVec3, eye: DVec3, inv_scale: f32) -> DVec3 {
    if inv_scale <= 0.0 {
        return center;
    }
    let pair = 2.0 / inv_scale as f64;
    let k = ((eye - center) / pair).round();
    center + k * pair
}
