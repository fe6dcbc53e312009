//! Whitted ray tracer for packets of eight rays (thesis ch. 2 and 3.3):
//! closest hit, a shadow ray per light, Phong shading, reflection, refraction
//! by Snell's law with total internal reflection, and adaptive recursion depth.
//!
//! The ray tree of a packet is walked with a small explicit stack instead of
//! recursion, so that the whole trace inlines into one function per
//! instruction set. Every node adds `weight × local colour` to its lanes;
//! lane `i` of every node belongs to point `i` of the packet, so a lane's
//! result never depends on the other lanes it was traced with.

use crate::camera::{overlap, CameraRays, EVERYWHERE};
use crate::color::{encode, pack};
use crate::fixed::List;
use crate::scene::{plane_axes, Scene, Shape, Texture, MAX_LIGHTS, MAX_OBJECTS};
use crate::shapes::{bounding_ball, Ball, crosses_sphere, hit_rect, hit_sphere, hit_sphere_wide, meets_ball, offset_origin, onto_plane, onto_sphere, Rect, WIDE_RADIUS};
use crate::simd::{pow01, powf, Mask, Portable, Real, LANES};
use crate::vec::{Ray, V3};
use crate::{InLanes, Isa};
use glam::{DVec3, Vec3};

/// Deepest ray-tree level traced (the primary ray is level 0).
pub const MAX_DEPTH: u32 = 6;
/// A secondary ray is traced only while the product of the reflection and
/// refraction coefficients along its path stays above this.
pub const MIN_RAY_WEIGHT: f32 = 0.02;
/// A lit point has light state 2 when that light's specular term adds more
/// than this to a colour channel (one 8-bit step).
pub const HIGHLIGHT_MIN: f32 = 1.0 / 255.0;
/// A point is "near" a highlight (for the improved rule) within three times
/// the angular radius of the visible highlight (see [`highlight_cosines`]).
pub const HIGHLIGHT_NEAR: u32 = 3;
/// Specular terms below this (linear, per light) are not computed: it is the
/// step of the 12-bit quantisation before sRGB encoding, so they never show.
pub const SPECULAR_CUTOFF: f32 = 1.0 / 4096.0;

/// Id of rays that hit nothing; objects are `0..MAX_OBJECTS`, light `i` is
/// `LIGHT_ID + i`.
pub const MISS_ID: u32 = 63;
pub const LIGHT_ID: u32 = MAX_OBJECTS as u32;

/// Light states of a point, 2 bits per light (thesis `light_state`).
pub const LIGHT_SHADOW: u32 = 0;
pub const LIGHT_LIT: u32 = 1;
pub const LIGHT_HIGHLIGHT: u32 = 2;

/// What the subdivision keeps of a traced point (thesis `SquarePoint`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sample {
    /// Encoded colour, `0x00RRGGBB`.
    pub rgb: u32,
    /// Hash of the objects hit along the whole ray tree, in visiting order.
    pub ids: u32,
    /// State of each light at the primary hit, 2 bits per light.
    pub lights: u32,
    /// Hash of the texture cell of the primary hit (0 on plain surfaces).
    pub cell: u32,
    /// Hash of the hard features along the path that the thesis rule does
    /// not see: shadows of opaque objects at every hit and texture cells of
    /// secondary hits. The improved rule compares it instead of `lights`.
    pub detail: u32,
    /// Hash of the soft features along the path: facing each light,
    /// highlights and nearness to them, faint shadows cast through glass
    /// only, at every hit. Diffuse and specular terms fade smoothly across
    /// them, or change little, so the improved rule resolves them only to a
    /// few pixels.
    pub soft: u32,
    /// Id of the primary hit ([`MISS_ID`] for the sky).
    pub object: u32,
    /// The linear colour is `base ∘ base_factor + rest`, where `base` is the
    /// primary hit's texture colour: the improved rule interpolates the two
    /// smooth parts and re-evaluates the texture per pixel.
    pub base_factor: [f32; 3],
    pub rest: [f32; 3],
    /// The primary hit's texture coordinates over its depth, and 1 / depth:
    /// interpolated in screen space they are exact for planes.
    pub texture_q: [f32; 3],
    pub texture_w: f32,
}

/// The checker of a surface, for re-evaluating it per pixel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Checker {
    pub color: Vec3,
    pub color2: Vec3,
    pub inv_scale: f32,
}

/// What a packet's ray tree leaves for the subdivision: signatures to
/// compare, and the primary hit's texture and its light.
/// Signatures are `u32` bit patterns held in the lanes (see [`Real::mix_bits`]).
struct Trail<R: Real> {
    ids: R,
    lights: R,
    cell: R,
    detail: R,
    soft: R,
    object: [u32; LANES],
    base: V3<R>,
    base_factor: V3<R>,
    texture_q: V3<R>,
    texture_w: R,
}

impl<R: Real> Trail<R> {
    #[inline(always)]
    fn new() -> Self {
        let zero = V3::zero();
        // The float 0.0 is the bit pattern 0.
        let none = R::splat(0.0);
        Trail { ids: none, lights: none, cell: none, detail: none, soft: none, object: [MISS_ID; LANES], base: zero, base_factor: zero, texture_q: zero, texture_w: R::splat(0.0) }
    }

    /// The samples of the first `out.len()` lanes; `color` is their total
    /// linear colour, `rgb` its encoding.
    #[inline(always)]
    fn samples(&self, rgb: &[u32; LANES], color: V3<R>, out: &mut [Sample]) {
        let rest = color - self.base.mul_v(self.base_factor);
        let arrays = |v: V3<R>| [v.x.to_array(), v.y.to_array(), v.z.to_array()];
        let (factor, rest, q, w) = (arrays(self.base_factor), arrays(rest), arrays(self.texture_q), self.texture_w.to_array());
        let bits = |v: R| v.to_array().map(f32::to_bits);
        let (ids, lights, cell, detail, soft) = (bits(self.ids), bits(self.lights), bits(self.cell), bits(self.detail), bits(self.soft));
        for (i, s) in out.iter_mut().enumerate() {
            *s = Sample {
                rgb: rgb[i],
                ids: ids[i],
                lights: lights[i],
                cell: cell[i],
                detail: detail[i],
                soft: soft[i],
                object: self.object[i],
                base_factor: [factor[0][i], factor[1][i], factor[2][i]],
                rest: [rest[0][i], rest[1][i], rest[2][i]],
                texture_q: [q[0][i], q[1][i], q[2][i]],
                texture_w: w[i],
            };
        }
    }
}

/// Parity of the checker cell at texture coordinates `local` (0 or 1), and
/// the cell indices. Shared by the tracer and the textured fill, so both
/// agree on every cell.
#[inline(always)]
pub fn checker<R: Real>(local: V3<R>, inv_scale: R) -> (R, [R; 3]) {
    let cell = |x: R| (x * inv_scale).max(R::splat(-1e6)).min(R::splat(1e6)).floor();
    let cells = [cell(local.x), cell(local.y), cell(local.z)];
    let sum = cells[0] + cells[1] + cells[2];
    (sum - (sum * R::splat(0.5)).floor() * R::splat(2.0), cells)
}

/// Rays traced, by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Points traced (one primary ray each).
    pub points: u64,
    pub shadow: u64,
    pub reflected: u64,
    pub refracted: u64,
    /// Points whose linear colour was NaN or infinite before encoding (the
    /// encoding maps them to valid pixels; this must stay 0).
    pub non_finite: u64,
}

impl Stats {
    pub fn add(&mut self, o: &Stats) {
        self.points += o.points;
        self.shadow += o.shadow;
        self.reflected += o.reflected;
        self.refracted += o.refracted;
        self.non_finite += o.non_finite;
    }
    /// All rays of all kinds.
    pub fn rays(&self) -> u64 {
        self.points + self.shadow + self.reflected + self.refracted
    }
}

#[derive(Clone, Copy, Debug, Default)]
struct SphereData {
    center: Vec3,
    radius_sq: f32,
    /// Pixel rectangle of its projection, for culling primary packets.
    screen: [f32; 4],
    /// Object id.
    id: u32,
    /// Fraction of light passing through (material refraction), for shadows.
    transmit: f32,
}

/// A sphere of at least [`WIDE_RADIUS`], intersected in f64.
#[derive(Clone, Copy, Debug, Default)]
struct WideSphereData {
    center: DVec3,
    radius: f64,
    id: u32,
    transmit: f32,
}

#[derive(Clone, Copy, Debug)]
struct RectData {
    rect: Rect,
    screen: [f32; 4],
    id: u32,
    transmit: f32,
}

impl Default for RectData {
    fn default() -> Self {
        let rect = Rect { center: Vec3::ZERO, normal: Vec3::Y, u: Vec3::X, v: Vec3::Z, half_u: 0.0, half_v: 0.0 };
        RectData { rect, screen: EVERYWHERE, id: 0, transmit: 0.0 }
    }
}

#[derive(Clone, Copy, Debug, Default)]
struct LightData {
    position: Vec3,
    color: Vec3,
    radius_sq: f32,
    screen: [f32; 4],
}

/// Per-object data the shading gathers by id.
#[derive(Clone, Copy, Debug, Default)]
struct Surface {
    /// Sphere or plane centre.
    center: Vec3,
    /// 1/radius for spheres; 0 marks a plane.
    inv_radius: f32,
    /// Plane normal and in-plane axes.
    normal: Vec3,
    u: Vec3,
    v: Vec3,
    color: Vec3,
    color2: Vec3,
    /// 1/checker scale; 0 for plain surfaces.
    inv_scale: f32,
    ambient: f32,
    diffuse: f32,
    specular: f32,
    shininess: f32,
    reflection: f32,
    refraction: f32,
    ior: f32,
    /// `v·r` above which the highlight is visible (light state 2), and above
    /// which a point is near it; both > 1 when there is no highlight.
    cos_highlight: f32,
    cos_near: f32,
    /// `v·r` under which the specular term is below [`SPECULAR_CUTOFF`].
    cos_specular: f32,
}

/// Corners of the cube around a sphere.
fn cube(center: Vec3, radius: f32) -> [Vec3; 8] {
    core::array::from_fn(|i| center + Vec3::new([-1.0, 1.0][i & 1], [-1.0, 1.0][i >> 1 & 1], [-1.0, 1.0][i >> 2]) * radius)
}

/// Thresholds of `v·r` for a visible highlight and for nearness to one, for a
/// material with specular coefficient `ks` and exponent `h`: visible where
/// `ks (v·r)^h > HIGHLIGHT_MIN`.
fn highlight_cosines(ks: f32, h: f32) -> (f32, f32) {
    if ks <= HIGHLIGHT_MIN {
        return (2.0, 2.0);
    }
    let c = powf(HIGHLIGHT_MIN / ks, 1.0 / h);
    // cos 3θ = 4 cos³θ - 3 cos θ while 3θ ≤ π (cos θ ≥ 1/2); beyond, -1.
    let near = if c >= 0.5 { 4.0 * c * c * c - 3.0 * c } else { -1.0 };
    (c, near)
}

/// A scene prepared for tracing at one image size: everything per-frame is
/// computed here once, so the per-ray code only reads.
#[derive(Clone, Debug)]
pub struct Tracer {
    pub width: u32,
    pub height: u32,
    pub camera: CameraRays,
    spheres: List<SphereData, MAX_OBJECTS>,
    wide_spheres: List<WideSphereData, MAX_OBJECTS>,
    rects: List<RectData, MAX_OBJECTS>,
    lights: List<LightData, MAX_LIGHTS>,
    /// Indexed by object id.
    surfaces: [Surface; MAX_OBJECTS],
    /// Refractive spheres, for the medium a refracted ray travels in.
    glass: List<(SphereData, f32), MAX_OBJECTS>,
    /// A ball around all of `spheres`: a packet whose rays all miss it skips
    /// every sphere test.
    bound: Ball,
    background: Vec3,
    zenith: Vec3,
    ambient: Vec3,
    fade: f32,
}

/// Ray-tree node kinds, mixed into the id hash.
const KIND_PRIMARY: u32 = 0;
const KIND_REFLECT: u32 = 1;
const KIND_REFRACT: u32 = 2;

/// One pending node of a packet's ray tree.
#[derive(Clone, Copy)]
struct Node<R: Real> {
    ray: Ray<R>,
    active: R::M,
    /// Product of coefficients from the primary ray down to this node.
    weight: R,
    depth: u32,
    kind: u32,
}

/// Largest stack a depth-first walk needs: each level leaves at most one
/// sibling waiting.
const STACK: usize = MAX_DEPTH as usize + 2;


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
            bound: bounding_ball(core::iter::empty()),
            background: scene.background,
            zenith: scene.zenith,
            ambient: scene.ambient,
            fade: scene.fade.clamp(0.0, 1.0),
        };
        let default_material = Default::default();
        for (id, o) in scene.objects.iter().enumerate() {
            let m = scene.materials.get(o.material as usize).unwrap_or(&default_material);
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
            let id = id as u32;
            match o.shape {
                Shape::Sphere { center, radius } => {
                    let radius = radius.abs().max(1e-6);
                    s.center = center;
                    s.inv_radius = 1.0 / radius;
                    let screen = t.camera.screen_bounds(cube(center, radius));
                    let d = SphereData { center, radius_sq: radius * radius, screen, id, transmit: s.refraction };
                    if radius >= WIDE_RADIUS {
                        let wide = WideSphereData { center: center.as_dvec3(), radius: radius as f64, id, transmit: s.refraction };
                        let _ = t.wide_spheres.push(wide);
                    } else {
                        let _ = t.spheres.push(d);
                    }
                    if s.refraction > 0.0 {
                        let _ = t.glass.push((d, s.ior));
                    }
                }
                Shape::Plane { center, normal, size } => {
                    let normal = normal.try_normalize().unwrap_or(Vec3::Y);
                    let (u, v) = plane_axes(normal);
                    (s.center, s.normal, s.u, s.v) = (center, normal, u, v);
                    let rect = Rect { center, normal, u, v, half_u: size.x.abs() * 0.5, half_v: size.y.abs() * 0.5 };
                    let (du, dv) = (u * rect.half_u, v * rect.half_v);
                    let screen = t.camera.screen_bounds([center - du - dv, center + du - dv, center - du + dv, center + du + dv]);
                    let _ = t.rects.push(RectData { rect, screen, id, transmit: s.refraction });
                }
            }
            t.surfaces[id as usize] = s;
        }
        t.bound = bounding_ball(t.spheres.iter().map(|s| (s.center, libm::sqrtf(s.radius_sq))));
        for l in scene.lights.iter() {
            let r = l.radius.abs();
            let screen = t.camera.screen_bounds(cube(l.position, r));
            let _ = t.lights.push(LightData { position: l.position, color: l.color, radius_sq: r * r, screen });
        }
        t
    }

    /// Traces one packet through the centres of pixels `(px[i], py[i])`: the
    /// encoded and the linear colour of every lane, and its trail. The first
    /// `n` lanes count as points; callers repeat a valid point in the rest.
    #[inline(always)]
    fn trace_lanes<R: Real, const SIG: bool>(&self, px: [f32; LANES], py: [f32; LANES], n: usize, stats: &mut Stats) -> ([u32; LANES], V3<R>, Trail<R>) {
        debug_assert!(n <= LANES);
        stats.points += n as u64;
        let ray = self.camera.rays(R::from_array(px), R::from_array(py));
        let pixels = [min_lane(px), min_lane(py), max_lane(px), max_lane(py)];
        let (color, trail) = self.trace_tree::<R, SIG>(ray, pixels, stats);
        let inf = R::splat(f32::INFINITY);
        let finite = color.x.abs().lt(inf) & color.y.abs().lt(inf) & color.z.abs().lt(inf);
        stats.non_finite += ((!finite).bits() & ((1 << n) - 1)).count_ones() as u64;
        let (r, g, b) = (self.encode(color.x), self.encode(color.y), self.encode(color.z));
        (core::array::from_fn(|i| pack(r[i], g[i], b[i])), color, trail)
    }

    /// The checker of object `id`, if it is a textured surface.
    pub fn checker(&self, id: u32) -> Option<Checker> {
        let s = self.surfaces.get(id as usize)?;
        (s.inv_scale > 0.0).then_some(Checker { color: s.color, color2: s.color2, inv_scale: s.inv_scale })
    }

    /// The brightness of the frame (its fade), applied before encoding.
    pub fn fade(&self) -> f32 {
        self.fade
    }

    /// One ray from anywhere, for tests and tools: its linear colour (before
    /// the fade), its sample and the rays it took.
    pub fn trace_ray(&self, origin: Vec3, dir: Vec3) -> (Vec3, Sample, Stats) {
        let mut stats = Stats { points: 1, ..Stats::default() };
        let ray = Ray { origin: V3::<Portable>::splat(origin), dir: V3::splat(dir.normalize_or_zero()) };
        let (color, trail) = self.trace_tree::<Portable, true>(ray, EVERYWHERE, &mut stats);
        let c = color.lane(0);
        let rgb = [pack(self.encode(color.x)[0], self.encode(color.y)[0], self.encode(color.z)[0]); LANES];
        let mut sample = [Sample::default()];
        trail.samples(&rgb, color, &mut sample);
        // All eight lanes traced the same ray: keep one lane's counts.
        let per_lane = |n: u64| n / LANES as u64;
        let stats = Stats { shadow: per_lane(stats.shadow), reflected: per_lane(stats.reflected), refracted: per_lane(stats.refracted), ..stats };
        (c, sample[0], stats)
    }

    /// Walks the ray tree of a packet depth first: linear colour, and (when
    /// `SIG`, for the subdivision) the id, light and detail signatures of each
    /// lane.
    #[inline(always)]
    #[allow(clippy::type_complexity)]
    fn trace_tree<R: Real, const SIG: bool>(&self, ray: Ray<R>, pixels: [f32; 4], stats: &mut Stats) -> (V3<R>, Trail<R>) {
        let all = R::splat(0.0).eq(R::splat(0.0));
        let mut color = V3::<R>::zero();
        let mut trail = Trail::new();
        // Refracted children wait on the stack; the reflected one, visited
        // first, is walked straight away without the round trip through it.
        let mut stack: [Option<Node<R>>; STACK] = [None; STACK];
        let mut top = 0;
        let mut next = Some(Node { ray, active: all, weight: R::splat(1.0), depth: 0, kind: KIND_PRIMARY });
        while let Some(node) = next {
            let [refracted, reflected] = self.shade::<R, SIG>(&node, &pixels, &mut color, &mut trail, stats);
            next = match (refracted, reflected) {
                (Some(refracted), Some(reflected)) => {
                    debug_assert!(top < STACK);
                    stack[top] = Some(refracted);
                    top += 1;
                    Some(reflected)
                }
                (Some(child), None) | (None, Some(child)) => Some(child),
                (None, None) if top > 0 => {
                    top -= 1;
                    stack[top].take()
                }
                (None, None) => None,
            };
        }
        (color, trail)
    }

    #[inline(always)]
    fn encode<R: Real>(&self, c: R) -> [u32; LANES] {
        encode(c * R::splat(self.fade))
    }

    /// Closest hit among objects and visible lights: distance and id per lane.
    /// Primary packets pass the pixel rectangle they cover: objects whose
    /// projection lies elsewhere are skipped. Other packets skip the spheres
    /// when they miss the ball around them all.
    #[inline(always)]
    fn closest_hit<R: Real>(&self, ray: &Ray<R>, pixels: Option<&[f32; 4]>) -> (R, R) {
        let mut t = R::splat(f32::INFINITY);
        let mut id = R::splat(MISS_ID as f32);
        let mut take = |ts: R, m: R::M, object: u32, t: &mut R| {
            let closer = m & ts.lt(*t);
            *t = R::select(closer, ts, *t);
            id = R::select(closer, R::splat(object as f32), id);
        };
        let on_screen = |screen: &[f32; 4]| pixels.is_none_or(|p| overlap(screen, p));
        if pixels.is_some() || meets_ball(ray, &self.bound, R::splat(f32::INFINITY)).any() {
            for s in self.spheres.iter().filter(|s| on_screen(&s.screen)) {
                let (ts, m) = hit_sphere(ray, s.center, s.radius_sq);
                take(ts, m, s.id, &mut t);
            }
        }
        for s in self.wide_spheres.iter() {
            let (ts, m) = hit_sphere_wide(ray, s.center, s.radius);
            take(ts, m, s.id, &mut t);
        }
        for r in self.rects.iter().filter(|r| on_screen(&r.screen)) {
            let (ts, m) = hit_rect(ray, &r.rect);
            take(ts, m, r.id, &mut t);
        }
        for (i, l) in self.lights.iter().enumerate().filter(|(_, l)| on_screen(&l.screen)) {
            let (ts, m) = hit_sphere(ray, l.position, l.radius_sq);
            take(ts, m, LIGHT_ID + i as u32, &mut t);
        }
        (t, id)
    }

    /// Fraction of light reaching the end of each shadow ray (lights do not
    /// occlude; glass lets its refraction coefficient through).
    #[inline(always)]
    fn transmittance<R: Real>(&self, ray: &Ray<R>, t_max: R, active: R::M) -> R {
        let zero = R::splat(0.0);
        let mut tr = R::select(active, R::splat(1.0), zero);
        if (meets_ball(ray, &self.bound, t_max) & active).any() {
            for s in self.spheres.iter() {
                tr = R::select(crosses_sphere(ray, s.center, s.radius_sq, t_max), tr * R::splat(s.transmit), tr);
                if !tr.gt(zero).any() {
                    return tr;
                }
            }
        }
        for s in self.wide_spheres.iter() {
            let (ts, m) = hit_sphere_wide(ray, s.center, s.radius);
            tr = R::select(m & ts.lt(t_max), tr * R::splat(s.transmit), tr);
        }
        for r in self.rects.iter() {
            let (ts, m) = hit_rect(ray, &r.rect);
            tr = R::select(m & ts.lt(t_max), tr * R::splat(r.transmit), tr);
            if !tr.gt(zero).any() {
                return tr;
            }
        }
        tr
    }

    /// Index of refraction of the medium at `p` outside sphere `exclude`: that
    /// of the smallest other glass sphere containing `p`, else air. Stateless,
    /// so nested glass needs no medium stack.
    #[inline(always)]
    fn medium_at<R: Real>(&self, p: V3<R>, exclude: R) -> R {
        let mut ior = R::splat(1.0);
        let mut best = R::splat(f32::INFINITY);
        for (s, s_ior) in self.glass.iter() {
            let d2 = (p - V3::splat(s.center)).length_squared();
            let r2 = R::splat(s.radius_sq);
            let inside = d2.lt(r2) & r2.lt(best) & !exclude.eq(R::splat(s.id as f32));
            ior = R::select(inside, R::splat(*s_ior), ior);
            best = R::select(inside, r2, best);
        }
        ior
    }

    /// Shades one ray-tree node into `color` and returns its reflected and
    /// refracted children.
    #[inline(always)]
    fn shade<R: Real, const SIG: bool>(
        &self,
        node: &Node<R>,
        pixels: &[f32; 4],
        color: &mut V3<R>,
        trail: &mut Trail<R>,
        stats: &mut Stats,
    ) -> [Option<Node<R>>; 2] {
        let zero = R::splat(0.0);
        let ray = &node.ray;
        let (t, id) = self.closest_hit(ray, (node.kind == KIND_PRIMARY).then_some(pixels));
        // Ids are small integers held in float lanes; converted in the vector.
        let id_lanes: [u32; LANES] = id.value_as_bits().to_array().map(f32::to_bits);
        if SIG {
            let step = (id * R::splat(4.0) + R::splat(node.kind as f32)).value_as_bits();
            trail.ids = R::select(node.active, trail.ids.mix_bits(step), trail.ids);
        }
        let weight = R::select(node.active, node.weight, zero);
        let missed = id.eq(R::splat(MISS_ID as f32));
        let is_light = id.ge(R::splat(LIGHT_ID as f32)) & !missed;
        let surface = node.active & id.lt(R::splat(LIGHT_ID as f32));

        // Misses: the sky, from `background` at the horizon to `zenith` overhead.
        let up = ray.dir.y.max(zero);
        let sky = V3::splat(self.background) + V3::splat(self.zenith - self.background) * up;
        let mut local = V3::select(missed, sky, V3::zero());
        if is_light.any() {
            let light_color = V3::gather(|i| {
                let l = id_lanes[i].wrapping_sub(LIGHT_ID) as usize;
                self.lights.get(l).map_or(Vec3::ZERO, |l| l.color)
            });
            local = V3::select(is_light, light_color, local);
        }
        if !surface.any() {
            *color = *color + local * weight;
            return [None, None];
        }

        // Gather the surface of every lane; most packets hit one object.
        let lanes = Lanes::new(&self.surfaces, id, id_lanes, surface);
        let pick = |f: fn(&Surface) -> f32| lanes.scalar::<R>(f);
        let pick3 = |f: fn(&Surface) -> Vec3| lanes.vector::<R>(f);

        let center = pick3(|s| s.center);
        let inv_radius = pick(|s| s.inv_radius);
        let is_sphere = inv_radius.gt(zero);
        let plane_n = pick3(|s| s.normal);
        // Hit points re-projected onto their surface, so that the offset of
        // secondary rays can be in ulps of the point. Huge spheres keep
        // `o + t·d`: their centre is too far away to project from in f32.
        let hit = ray.at(t);
        let (on_sphere, sphere_n) = onto_sphere(hit, center, inv_radius.recip());
        let projectable = inv_radius.gt(R::splat(1.0 / WIDE_RADIUS));
        let p = V3::select(is_sphere, V3::select(projectable, on_sphere, hit), onto_plane(hit, center, plane_n));
        let from_center = p - center;
        let (u, v) = (pick3(|s| s.u), pick3(|s| s.v));
        let geometric_n = V3::select(is_sphere, V3::select(projectable, sphere_n, from_center * inv_radius), plane_n);
        // Face the normal against the ray; for spheres, facing away = inside.
        let inside = geometric_n.dot(ray.dir).gt(zero);
        let n = V3::select(inside, -geometric_n, geometric_n);

        // Texture: a checker in plane coordinates or in sphere-local space.
        let local_p = V3::select(is_sphere, from_center, V3::new(from_center.dot(u), from_center.dot(v), zero));
        let inv_scale = pick(|s| s.inv_scale);
        let textured = surface & inv_scale.gt(zero);
        let base_a = pick3(|s| s.color);
        // Most packets hit no textured surface: no checker, and no cells to hash.
        let (base, cells) = if textured.any() {
            let (parity, cells) = checker(local_p, inv_scale);
            (base_a + (pick3(|s| s.color2) - base_a) * parity, Some(cells))
        } else {
            (base_a, None)
        };

        let diffuse = pick(|s| s.diffuse);
        let specular = pick(|s| s.specular);
        let shininess = pick(|s| s.shininess);
        let cos_specular = pick(|s| s.cos_specular);
        // Local colour = base ∘ base_factor + specular.
        let mut base_factor = V3::splat(self.ambient) * pick(|s| s.ambient);
        let mut specular_sum = V3::zero();
        // Per light, for the signatures: the thesis light state (2 bits), and
        // for the improved rule the hard feature (opaque shadow) apart from
        // the soft ones (facing the light, highlight, near one, shadow through
        // glass), 1 bit each. The bits are summed as exact small integers in
        // float lanes.
        let mut states = zero;
        let mut occluded = zero;
        let mut soft = zero;
        // Shadow and reflected rays leave from the same point off the surface.
        let outward = offset_origin(p, n);
        for (j, light) in self.lights.iter().enumerate() {
            let to_light = V3::splat(light.position) - p;
            let dist = to_light.length_squared().sqrt();
            let l = to_light * dist.recip();
            let n_dot_l = n.dot(l);
            let facing = surface & n_dot_l.gt(zero);
            if !facing.any() {
                continue;
            }
            // Phong: r is l mirrored about n; v·r = -d·r.
            let v_dot_r = -ray.dir.dot(n * (n_dot_l * R::splat(2.0)) - l);
            // Without a diffuse term, the light shows only inside the cone of
            // its specular term: elsewhere its shadow is invisible, so no
            // shadow ray is traced and the lane counts as lit (glass).
            let seen = facing & (!diffuse.eq(zero) | v_dot_r.gt(cos_specular));
            let tr = if seen.any() {
                stats.shadow += seen.bits().count_ones() as u64;
                self.transmittance(&Ray { origin: outward, dir: l }, dist, seen)
            } else {
                zero
            };
            let tr = R::select(seen, tr, R::select(facing, R::splat(1.0), zero));
            let lit = facing & tr.gt(zero);
            let specular_lanes = lit & v_dot_r.gt(cos_specular);
            let spec = if specular_lanes.any() {
                R::select(specular_lanes, pow01(v_dot_r.min(R::splat(1.0)), shininess) * specular * tr, zero)
            } else {
                zero
            };
            let light_color = V3::splat(light.color);
            base_factor = base_factor + V3::select(lit, light_color * (diffuse * n_dot_l * tr), V3::zero());
            specular_sum = specular_sum + V3::select(lit, light_color * spec, V3::zero());
            if SIG {
                // Fully lit (tr = 1) or highlighted. An opaque occluder's
                // shadow is hard; one seen through glass only (0 < tr < 1) is
                // faint, and soft.
                let unshadowed = lit & tr.ge(R::splat(1.0));
                let faint = lit & !unshadowed;
                let highlight = unshadowed & v_dot_r.gt(pick(|s| s.cos_highlight));
                let near_highlight = unshadowed & v_dot_r.gt(pick(|s| s.cos_near));
                let bit = |m: R::M, value: u32| R::select(m, R::splat(value as f32), zero);
                let state = R::select(highlight, R::splat(LIGHT_HIGHLIGHT as f32), bit(unshadowed, LIGHT_LIT));
                states = states + state * R::splat((1u32 << (2 * j)) as f32);
                occluded = occluded + bit(facing & !lit, 1 << j);
                soft = soft + (bit(facing, 1) + bit(highlight, 2) + bit(near_highlight, 4) + bit(faint, 8)) * R::splat((1u32 << (4 * j)) as f32);
            }
        }
        local = V3::select(surface, base.mul_v(base_factor) + specular_sum, local);
        *color = *color + local * weight;
        if SIG && node.kind == KIND_PRIMARY {
            // For the textured fill: the texture coordinates over the depth
            // along the view axis, which interpolate exactly on planes.
            let depth = t * ray.dir.dot(V3::splat(self.camera.basis.forward));
            let w = depth.recip();
            trail.base = V3::select(surface, base, V3::zero());
            trail.base_factor = V3::select(surface, base_factor, V3::zero());
            trail.texture_q = V3::select(surface, local_p * w, V3::zero());
            trail.texture_w = R::select(surface, w, R::splat(0.0));
            trail.object = id_lanes;
        }

        // Thesis: light states of the primary hit. Improved rule: the texture
        // cell of every hit and opaque shadows (hard), terminators,
        // highlights, nearness to them and shadows through glass (soft).
        if SIG {
            // The hash of each lane's texture cell; 0 on plain surfaces.
            // Cells are integral floats (clamped to ±1e6): converted in the vector.
            let cell = match cells {
                Some([x, y, z]) => {
                    let seed = R::splat(f32::from_bits(0x811c_9dc5));
                    let hash = seed.mix_bits(x.value_as_bits()).mix_bits(y.value_as_bits()).mix_bits(z.value_as_bits());
                    R::select(textured, hash, zero)
                }
                None => zero,
            };
            if node.kind == KIND_PRIMARY {
                trail.lights = R::select(surface, states.value_as_bits(), trail.lights);
                trail.cell = R::select(surface, cell, trail.cell);
            } else {
                trail.detail = R::select(surface, trail.detail.mix_bits(cell), trail.detail);
            }
            let shadows = (occluded + R::splat((node.kind << 16) as f32)).value_as_bits();
            trail.detail = R::select(surface, trail.detail.mix_bits(shadows), trail.detail);
            trail.soft = R::select(surface, trail.soft.mix_bits(soft.value_as_bits()), trail.soft);
        }

        // Secondary rays, while their path weight stays above MIN_RAY_WEIGHT.
        if node.depth >= MAX_DEPTH {
            return [None, None];
        }
        let reflection = pick(|s| s.reflection);
        let refraction = pick(|s| s.refraction);
        // Snell: n1 on the ray's side, n2 beyond. Planes are thin sheets.
        let ior = pick(|s| s.ior);
        let refracts = surface & refraction.gt(zero);
        let outside = if refracts.any() { self.medium_at(p, id) } else { R::splat(1.0) };
        let n1 = R::select(inside, ior, outside);
        let n2 = R::select(inside, outside, ior);
        let (refracted, total_internal) = refract(ray.dir, n, n1 / n2);
        let total_internal = total_internal & is_sphere;
        let mirror_weight = reflection + R::select(refracts & total_internal, refraction, zero);
        let min_weight = R::splat(MIN_RAY_WEIGHT);
        let mut children = [None, None];

        let w_t = weight * refraction;
        let m_t = refracts & !total_internal & w_t.gt(min_weight);
        if m_t.any() {
            stats.refracted += m_t.bits().count_ones() as u64;
            let dir = V3::select(is_sphere, refracted, ray.dir);
            let ray = Ray { origin: offset_origin(p, -n), dir };
            children[0] = Some(Node { ray, active: m_t, weight: w_t, depth: node.depth + 1, kind: KIND_REFRACT });
        }
        let w_r = weight * mirror_weight;
        let m_r = surface & w_r.gt(min_weight);
        if m_r.any() {
            stats.reflected += m_r.bits().count_ones() as u64;
            let ray = Ray { origin: outward, dir: ray.dir.reflect(n) };
            children[1] = Some(Node { ray, active: m_r, weight: w_r, depth: node.depth + 1, kind: KIND_REFLECT });
        }
        children
    }
}

#[inline(always)]
fn min_lane(a: [f32; LANES]) -> f32 {
    a.into_iter().fold(f32::INFINITY, f32::min)
}

#[inline(always)]
fn max_lane(a: [f32; LANES]) -> f32 {
    a.into_iter().fold(f32::NEG_INFINITY, f32::max)
}

/// Snell's law for unit `d` through a surface with unit normal `n` facing
/// against `d`, with `eta = n1 / n2`: the refracted unit direction, and the
/// lanes with total internal reflection (where the direction is meaningless).
#[inline(always)]
pub fn refract<R: Real>(d: V3<R>, n: V3<R>, eta: R) -> (V3<R>, R::M) {
    let one = R::splat(1.0);
    let cos_i = -d.dot(n);
    let k = one - eta * eta * (one - cos_i * cos_i);
    let dir = d * eta + n * (eta * cos_i - k.max(R::splat(0.0)).sqrt());
    (dir.normalize(), k.lt(R::splat(0.0)))
}

/// The surfaces hit by the lanes of a packet, for gathering their properties.
struct Lanes<'a> {
    surfaces: [&'a Surface; LANES],
    /// All surface lanes hit the same object: gather by splatting.
    uniform: bool,
}

impl<'a> Lanes<'a> {
    #[inline(always)]
    fn new<R: Real>(surfaces: &'a [Surface; MAX_OBJECTS], id: R, id_lanes: [u32; LANES], surface: R::M) -> Self {
        let first = (surface.bits().trailing_zeros() as usize).min(LANES - 1);
        let uniform = id.eq(R::splat(id_lanes[first] as f32)).all();
        let of = |i: usize| &surfaces[(id_lanes[if uniform { first } else { i }] as usize).min(MAX_OBJECTS - 1)];
        Lanes { surfaces: core::array::from_fn(of), uniform }
    }
    #[inline(always)]
    fn scalar<R: Real>(&self, f: impl Fn(&Surface) -> f32) -> R {
        if self.uniform { R::splat(f(self.surfaces[0])) } else { R::gather(|i| f(self.surfaces[i])) }
    }
    #[inline(always)]
    fn vector<R: Real>(&self, f: impl Fn(&Surface) -> Vec3) -> V3<R> {
        if self.uniform { V3::splat(f(self.surfaces[0])) } else { V3::gather(|i| f(self.surfaces[i])) }
    }
}

impl Tracer {
    /// Traces the centres of pixels `points` into `out` (same length), using
    /// the instruction set `isa`, with the id, light and detail signatures the
    /// subdivision compares. The result is the same for every `isa`.
    pub fn trace(&self, isa: Isa, points: &[(u16, u16)], out: &mut [Sample], stats: &mut Stats) {
        debug_assert_eq!(points.len(), out.len());
        /// A list of points to trace, in whichever lanes [`Isa::run`] picks.
        struct Job<'a>(&'a Tracer, &'a [(u16, u16)], &'a mut [Sample], &'a mut Stats);
        impl InLanes for Job<'_> {
            type Output = ();
            #[inline(always)]
            fn run<R: Real>(self) {
                let Job(tracer, points, out, stats) = self;
                for (p, o) in points.chunks(LANES).zip(out.chunks_mut(LANES)) {
                    // A short last packet repeats its last point in the spare lanes.
                    let lane = |i: usize| p[i.min(p.len() - 1)];
                    let px = core::array::from_fn(|i| lane(i).0 as f32);
                    let py = core::array::from_fn(|i| lane(i).1 as f32);
                    let (rgb, color, trail) = tracer.trace_lanes::<R, true>(px, py, o.len(), stats);
                    trail.samples(&rgb, color, o);
                }
            }
        }
        isa.run(Job(self, points, out, stats))
    }

    /// The per-pixel reference's trace: the encoded colours of pixels
    /// `(x0 + i, y)` into `out[i]`, without the signatures, which only the
    /// subdivision compares.
    pub fn trace_row(&self, isa: Isa, x0: u32, y: u32, out: &mut [u32], stats: &mut Stats) {
        /// A run of pixels of one row, in whichever lanes [`Isa::run`] picks.
        struct Row<'a>(&'a Tracer, u32, u32, &'a mut [u32], &'a mut Stats);
        impl InLanes for Row<'_> {
            type Output = ();
            #[inline(always)]
            fn run<R: Real>(self) {
                let Row(tracer, x0, y, out, stats) = self;
                let py = [y as f32; LANES];
                for (k, o) in out.chunks_mut(LANES).enumerate() {
                    let x = x0 as usize + k * LANES;
                    let px = core::array::from_fn(|i| (x + i.min(o.len() - 1)) as f32);
                    let (rgb, _, _) = tracer.trace_lanes::<R, false>(px, py, o.len(), stats);
                    match <&mut [u32; LANES]>::try_from(&mut *o) {
                        Ok(full) => *full = rgb,
                        Err(_) => o.copy_from_slice(&rgb[..o.len()]),
                    }
                }
            }
        }
        isa.run(Row(self, x0, y, out, stats))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Camera, Light, Material, Object};
    use crate::test_support::{assert_approx_eq, assert_vec_approx};
    use crate::simd::mix_u32;
    use glam::Vec2;

    fn scene(objects: &[(Shape, Material)], lights: &[Light]) -> Scene {
        let mut s = Scene {
            background: Vec3::new(0.1, 0.2, 0.3),
            zenith: Vec3::new(0.0, 0.0, 0.5),
            ambient: Vec3::splat(0.2),
            camera: Camera { eye: Vec3::new(0.0, 0.0, -5.0), target: Vec3::ZERO, ..Camera::default() },
            ..Scene::default()
        };
        for (i, (shape, m)) in objects.iter().enumerate() {
            s.materials.push(*m).unwrap();
            s.objects.push(Object { shape: *shape, material: i as u8 }).unwrap();
        }
        for l in lights {
            s.lights.push(*l).unwrap();
        }
        s
    }

    fn sphere(center: Vec3, radius: f32) -> Shape {
        Shape::Sphere { center, radius }
    }

    fn matte() -> Material {
        Material { color: Vec3::new(0.5, 0.25, 1.0), ambient: 1.0, diffuse: 0.7, specular: 0.5, shininess: 10.0, ..Material::default() }
    }

    fn light(position: Vec3) -> Light {
        Light { position, color: Vec3::ONE, radius: 0.1 }
    }

    /// Phong in f64 for one light: ambient + diffuse + specular (thesis ch. 2).
    fn phong(m: &Material, ambient: Vec3, p: Vec3, n: Vec3, eye: Vec3, light: Vec3) -> Vec3 {
        let l = (light - p).normalize();
        let v = (eye - p).normalize();
        let n_dot_l = n.dot(l).max(0.0);
        let r = n * 2.0 * n.dot(l) - l;
        let spec = if n_dot_l > 0.0 { m.specular * v.dot(r).max(0.0).powf(m.shininess) } else { 0.0 };
        ambient * m.color * m.ambient + m.color * m.diffuse * n_dot_l + Vec3::splat(spec)
    }

    #[test]
    fn phong_terms_head_on_and_oblique() {
        let lights = [light(Vec3::new(0.0, 0.0, -10.0))];
        let s = scene(&[(sphere(Vec3::ZERO, 1.0), matte())], &lights);
        let t = Tracer::new(&s, 8, 8);
        let eye = Vec3::new(0.0, 0.0, -5.0);
        // Head on: n·l = 1 and v·r = 1.
        let (c, sample, _) = t.trace_ray(eye, Vec3::Z);
        assert_vec_approx(c, phong(&matte(), s.ambient, -Vec3::Z, -Vec3::Z, eye, lights[0].position), 1e-4);
        assert_eq!(sample.lights, LIGHT_HIGHLIGHT, "head-on point is lit with a highlight");
        // Oblique points: diffuse falls with n·l, the highlight with v·r.
        for target in [Vec3::new(0.5, 0.2, -0.8), Vec3::new(-0.7, 0.6, -0.3), Vec3::new(0.1, -0.9, -0.4)] {
            let p = target.normalize();
            let (c, _, _) = t.trace_ray(eye, p - eye);
            // The pow approximation is within 3e-5·h relative.
            assert_vec_approx(c, phong(&matte(), s.ambient, p, p, eye, lights[0].position), 1e-3);
        }
    }

    #[test]
    fn misses_see_the_sky_and_lights_are_visible() {
        let s = scene(&[], &[Light { position: Vec3::new(0.0, 0.0, 5.0), color: Vec3::new(1.0, 0.5, 0.25), radius: 0.5 }]);
        let t = Tracer::new(&s, 8, 8);
        let (c, sample, _) = t.trace_ray(Vec3::ZERO, Vec3::new(1.0, 0.0, 0.0));
        assert_vec_approx(c, s.background, 1e-6);
        assert_eq!(sample.ids, mix_u32(0, MISS_ID * 4));
        let (c, _, _) = t.trace_ray(Vec3::ZERO, Vec3::Y);
        assert_vec_approx(c, s.zenith, 1e-6);
        let (c, _, _) = t.trace_ray(Vec3::ZERO, Vec3::Z);
        assert_vec_approx(c, Vec3::new(1.0, 0.5, 0.25), 1e-6);
    }

    #[test]
    fn shadows_and_lights_that_do_not_shadow() {
        let floor = Shape::Plane { center: Vec3::ZERO, normal: Vec3::Y, size: Vec2::splat(20.0) };
        let plain = Material { specular: 0.0, ..matte() };
        // A big light right above the point: its own sphere must not shadow it,
        // nor may the second light's sphere, which sits on the first one's path.
        let lights = [Light { position: Vec3::new(0.0, 4.0, 0.0), color: Vec3::ONE, radius: 0.5 }, Light { position: Vec3::new(0.0, 2.0, 0.0), color: Vec3::ZERO, radius: 0.5 }];
        let blocker = (sphere(Vec3::new(3.0, 2.0, 0.0), 0.5), plain);
        let s = scene(&[(floor, plain), blocker], &lights);
        let t = Tracer::new(&s, 8, 8);
        let eye = Vec3::new(0.0, 1.0, -3.0);
        let (c, sample, stats) = t.trace_ray(eye, Vec3::new(0.0, 0.0, 0.0) - eye);
        assert_eq!(sample.lights & 3, LIGHT_LIT, "light 0 reaches the floor under it");
        assert_eq!(stats.shadow, 2, "one shadow ray per light");
        assert_approx_eq!(c.x, plain.color.x * (s.ambient.x + plain.diffuse), 1e-5);
        // Under the blocker, straight below it from light 0: in shadow, ambient only.
        let p = Vec3::new(6.0, 0.0, 0.0);
        let (c, sample, _) = t.trace_ray(eye, p - eye);
        assert_eq!(sample.lights & 3, LIGHT_SHADOW, "blocked point is in shadow");
        assert_vec_approx(c, plain.color * s.ambient, 1e-5);
    }

    #[test]
    fn opaque_shadows_are_hard_and_shadows_through_glass_soft() {
        let floor = Shape::Plane { center: Vec3::ZERO, normal: Vec3::Y, size: Vec2::splat(20.0) };
        let plain = Material { specular: 0.0, ..matte() };
        let lights = [light(Vec3::new(0.0, 4.0, 0.0))];
        // Straight below the light's path: an opaque ball over x = -3, glass over x = 3.
        let opaque = (sphere(Vec3::new(-1.5, 2.0, 0.0), 0.5), plain);
        let s = scene(&[(floor, plain), opaque, (sphere(Vec3::new(1.5, 2.0, 0.0), 0.5), glass(1.5))], &lights);
        let t = Tracer::new(&s, 8, 8);
        let eye = Vec3::new(0.0, 1.0, -3.0);
        let at = |x: f32| t.trace_ray(eye, Vec3::new(x, 0.0, 0.0) - eye).1;
        let (dark, faint, open) = (at(-3.0), at(3.0), at(1.0));
        assert_eq!((dark.lights & 3, faint.lights & 3, open.lights & 3), (LIGHT_SHADOW, LIGHT_SHADOW, LIGHT_LIT), "thesis light states");
        assert_ne!(dark.detail, faint.detail, "opaque against glass shadow is a hard edge");
        assert_eq!(faint.detail, open.detail, "a shadow through glass is no hard edge");
        assert_ne!(faint.soft, open.soft, "but a soft one");
    }

    #[test]
    fn no_shadow_ray_where_a_light_cannot_show() {
        // A plane without a diffuse term shows a light only in its highlight.
        let floor = Shape::Plane { center: Vec3::ZERO, normal: Vec3::Y, size: Vec2::splat(20.0) };
        let shiny = Material { diffuse: 0.0, specular: 0.9, shininess: 120.0, ..matte() };
        let lights = [light(Vec3::new(0.0, 4.0, 0.0))];
        let blocker = (sphere(Vec3::new(3.0, 2.0, 0.0), 0.5), matte());
        let eye = Vec3::new(0.0, 1.0, -3.0);
        let open = Tracer::new(&scene(&[(floor, shiny)], &lights), 8, 8);
        let blocked = Tracer::new(&scene(&[(floor, shiny), blocker], &lights), 8, 8);
        // Far from the highlight and under the blocker: no shadow ray, and the
        // colour of the unblocked scene.
        let p = Vec3::new(6.0, 0.0, 0.0);
        let (c, sample, stats) = blocked.trace_ray(eye, p - eye);
        assert_eq!(stats.shadow, 0, "no shadow ray outside the specular cone");
        assert_eq!(sample.lights & 3, LIGHT_LIT, "an invisible shadow is no feature");
        assert_vec_approx(c, open.trace_ray(eye, p - eye).0, 1e-6);
        // In the highlight (the mirror direction of the eye), the ray is traced.
        let (_, sample, stats) = open.trace_ray(eye, Vec3::new(0.0, 0.0, -2.4) - eye);
        assert_eq!(stats.shadow, 1);
        assert_eq!(sample.lights & 3, LIGHT_HIGHLIGHT);
    }

    #[test]
    fn snell_law_and_index_one() {
        let n = V3::<Portable>::splat(Vec3::Y);
        for (i, eta) in [0.6f32, 1.0 / 1.5, 1.0, 1.33, 1.5, 2.4].into_iter().enumerate() {
            for k in 0..40 {
                let theta = k as f32 / 40.0 * 1.55;
                let d = Vec3::new(theta.sin(), -theta.cos(), 0.0);
                let (t, tir) = refract(V3::splat(d), n, Portable::splat(eta));
                let sin_t = eta * theta.sin();
                if sin_t < 0.999 {
                    assert_eq!(tir.bits() & 1, 0, "case {i}: eta {eta}, theta {theta}: no TIR expected");
                    let t = t.lane(0);
                    assert_approx_eq!(t.x, sin_t, 1e-5);
                    assert!(t.y < 0.0 && (t.length() - 1.0).abs() < 1e-5, "goes through, unit: {t}");
                    if eta == 1.0 {
                        assert_vec_approx(t, d, 2e-6);
                    }
                } else if sin_t > 1.001 {
                    assert_eq!(tir.bits() & 1, 1, "eta {eta}, theta {theta}: total internal reflection");
                }
            }
        }
    }

    #[test]
    fn critical_angle_is_the_boundary() {
        // Glass to air: sin(theta_c) = 1 / 1.5.
        let eta = 1.5f32;
        let theta_c = (1.0 / eta).asin();
        let n = V3::<Portable>::splat(Vec3::Y);
        let at = |theta: f32| refract(V3::splat(Vec3::new(theta.sin(), -theta.cos(), 0.0)), n, Portable::splat(eta));
        assert_eq!(at(theta_c - 1e-3).1.bits() & 1, 0, "just under the critical angle refracts");
        assert_eq!(at(theta_c + 1e-3).1.bits() & 1, 1, "just over it reflects totally");
        // At the angle itself the refracted ray runs along the surface.
        let (t, tir) = at(theta_c);
        if tir.bits() & 1 == 0 {
            assert!(t.lane(0).y.abs() < 2e-3, "grazing exit: {}", t.lane(0));
        }
    }

    fn glass(ior: f32) -> Material {
        Material { color: Vec3::ONE, ambient: 0.0, diffuse: 0.0, specular: 0.0, reflection: 0.0, refraction: 0.9, ior, ..Material::default() }
    }

    #[test]
    fn total_internal_reflection_inside_glass_until_the_depth_cap() {
        let s = scene(&[(sphere(Vec3::ZERO, 1.0), glass(1.5))], &[]);
        let t = Tracer::new(&s, 8, 8);
        // From inside at height 0.9: every bounce meets the surface at 64 degrees
        // from the normal, over the critical 41.8: it never leaves the sphere.
        let (_, _, stats) = t.trace_ray(Vec3::new(0.0, 0.9, 0.0), Vec3::X);
        assert_eq!(stats.refracted, 0, "no ray escapes");
        assert_eq!(stats.reflected, MAX_DEPTH as u64, "one reflection per level down to MAX_DEPTH");
        // Straight out from the centre: it leaves.
        let (_, _, stats) = t.trace_ray(Vec3::ZERO, Vec3::X);
        assert_eq!(stats.refracted, 1);
    }

    #[test]
    fn weight_threshold_stops_recursion_before_the_cap() {
        // Mirror with reflection 0.3: 0.3^4 = 0.008 < MIN_RAY_WEIGHT, so at most
        // 3 reflections, between two parallel mirrors that would bounce forever.
        let mirror = Material { reflection: 0.3, ..matte() };
        let wall = |x: f32| Shape::Plane { center: Vec3::new(x, 0.0, 0.0), normal: Vec3::X, size: Vec2::splat(100.0) };
        let t = Tracer::new(&scene(&[(wall(-1.0), mirror), (wall(1.0), mirror)], &[]), 8, 8);
        let (_, _, stats) = t.trace_ray(Vec3::ZERO, Vec3::new(1.0, 0.0, 0.01));
        let expected = (1..).take_while(|&k| 0.3f32.powi(k) > MIN_RAY_WEIGHT).count() as u64;
        assert_eq!((stats.reflected, expected), (3, 3));
    }

    #[test]
    fn nested_glass_uses_the_enclosing_medium() {
        let s = scene(&[(sphere(Vec3::ZERO, 2.0), glass(1.5)), (sphere(Vec3::ZERO, 1.0), glass(1.33))], &[]);
        let t = Tracer::new(&s, 8, 8);
        let on_inner = V3::<Portable>::splat(Vec3::new(1.0, 0.0, 0.0));
        let on_outer = V3::<Portable>::splat(Vec3::new(0.0, 2.0, 0.0));
        let medium = |p, exclude: u32| t.medium_at(p, Portable::splat(exclude as f32)).to_array()[0];
        assert_eq!(medium(on_inner, 1), 1.5, "outside the inner sphere is the outer glass");
        assert_eq!(medium(on_outer, 0), 1.0, "outside the outer sphere is air");
        assert_eq!(medium(V3::splat(Vec3::new(0.0, 0.5, 0.0)), 0), 1.33, "innermost sphere wins");
        // A ray crossing into a sphere of the same index does not bend: same
        // index inside and out gives eta = 1.
        let same = scene(&[(sphere(Vec3::ZERO, 2.0), glass(1.5)), (sphere(Vec3::ZERO, 1.0), glass(1.5))], &[]);
        let t = Tracer::new(&same, 8, 8);
        assert_eq!(t.medium_at(on_inner, Portable::splat(1.0)).to_array()[0], 1.5);
    }

    #[test]
    fn degenerate_rays_give_finite_colours() {
        let floor = Shape::Plane { center: Vec3::ZERO, normal: Vec3::Y, size: Vec2::splat(20.0) };
        let s = scene(&[(sphere(Vec3::ZERO, 1.0), glass(1.5)), (floor, matte())], &[light(Vec3::new(1.0, 3.0, -1.0))]);
        let t = Tracer::new(&s, 8, 8);
        for (o, d) in [
            (Vec3::new(0.0, 0.5, -5.0), Vec3::ZERO),
            (Vec3::new(0.0, 0.5, -5.0), Vec3::NAN),
            (Vec3::NAN, Vec3::Z),
            (Vec3::INFINITY, Vec3::Z),
            (Vec3::new(0.0, 1.0, -5.0), Vec3::new(0.0, -1e-30, 1.0)),
            (Vec3::new(0.0, 0.0, 0.0), Vec3::Y),
        ] {
            let (c, _, _) = t.trace_ray(o, d);
            assert!(c.is_finite(), "origin {o}, dir {d}: colour {c}");
        }
    }

    #[test]
    fn highlight_cosines_match_the_threshold() {
        let (c, near) = highlight_cosines(0.5, 30.0);
        // The engine's powf is within 1e-4 relative.
        assert_approx_eq!(0.5 * c.powf(30.0), HIGHLIGHT_MIN, HIGHLIGHT_MIN * 1e-4);
        let angle = c.acos() * HIGHLIGHT_NEAR as f32;
        assert_approx_eq!(near, angle.cos(), 1e-5);
        assert_eq!(highlight_cosines(0.0, 30.0), (2.0, 2.0), "no specular, no highlight");
    }
}
