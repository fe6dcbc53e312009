//! One node of a packet's ray tree (thesis ch. 2): the sky or a light where
//! the rays hit no surface; else the surface point and its texture, Phong
//! shading with a shadow ray per light, the features the subdivision
//! compares, and the reflected and refracted child rays.

use super::prepare::Surface;
use super::{Node, Stats, Tracer};
use crate::features::{checker_cell, checker_color, LightBits, RayKind, Trail, TEXTURED_WEIGHT};
use crate::scene::{light_id, MAX_OBJECTS};
use crate::features::MISS_ID;
use crate::shapes::{offset_origin, onto_plane, onto_sphere, onto_sphere_wide, sphere_point_error, WIDE_RADIUS};
use crate::simd::{pow01, Mask, Real, LANES};
use crate::vec::{Ray, V3};
use glam::Vec3;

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

/// Where the surface lanes of a node meet their surface.
struct Hit<'a, R: Real> {
    lanes: Lanes<'a>,
    /// The lanes on a surface (not the sky, not a light).
    surface: R::M,
    /// The point, re-projected onto its surface.
    p: V3<R>,
    /// The normal, facing against the ray.
    n: V3<R>,
    /// Bound of the point's distance from its surface along the normal (0 on
    /// planes: offsets in ulps of the point).
    error: R,
    /// Lanes leaving a sphere from inside.
    inside: R::M,
    is_sphere: R::M,
    /// Texture coordinates: plane coordinates, or sphere-local space.
    local_p: V3<R>,
    /// The texture colour, and on the textured lanes the checker cells.
    base: V3<R>,
    textured: R::M,
    cells: Option<[R; 3]>,
}

/// What the lights give a surface point: its colour is `base ∘ base_factor
/// + specular`.
struct Lighting<R: Real> {
    base_factor: V3<R>,
    specular: V3<R>,
    bits: LightBits<R>,
}

impl Tracer {
    /// Shades one ray-tree node into `color` (the part of it from the weak
    /// layer also into `weak`; and, when `SIG`, `trail`) and returns its
    /// refracted and reflected children (only strong ones when `strong_only`).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn shade<R: Real, const SIG: bool>(&self, node: &Node<R>, pixels: &[f32; 4], strong_only: bool, [color, weak_color]: [&mut V3<R>; 2], trail: &mut Trail<R>, stats: &mut Stats) -> [Option<Node<R>>; 2] {
        let ray = &node.ray;
        let (t, id) = self.closest_hit(ray, (node.kind == RayKind::Primary).then_some(pixels), self.container(ray, node.active));
        // Ids are small integers held in float lanes; converted in the vector.
        let id_lanes: [u32; LANES] = id.value_as_bits().to_array().map(f32::to_bits);
        let weight = R::select(node.active, node.weight, R::splat(0.0));
        let none = R::splat(1.0).lt(R::splat(0.0));
        let below = |limit: f32| if limit > 0.0 { node.active & weight.lt(R::splat(limit)) } else { none };
        // Paths weaker than `soft_below` keep their features soft (a cheaper
        // rung); those of the weak layer go into no signature, not even the
        // soft one (where a square is larger than the soft span, it splits).
        let layered = below(self.limits.weak_below);
        let signed = node.active & !layered;
        let weak = below(self.limits.soft_below) & signed;
        if SIG {
            trail.visit(signed, weak, id, node.kind);
        }
        let surface = node.active & id.lt(R::splat(light_id(0) as f32));
        let local = self.sky_and_lights(ray, id, &id_lanes);
        if !surface.any() {
            add_color(color, weak_color, local * weight, layered);
            return [None, None];
        }
        let hit = self.surface_at(ray, t, id, id_lanes, surface);
        // Shadow and reflected rays leave from the same point off the surface.
        let outward = offset_origin(hit.p, hit.n, hit.error);
        let lit = self.lighting::<R, SIG>(ray, &hit, outward, stats);
        let local = V3::select(surface, hit.base.mul_v(lit.base_factor) + lit.specular, local);
        add_color(color, weak_color, local * weight, layered);
        if SIG {
            // The first textured plane this heavy is the lane's textured node.
            let heavy = signed & !weak & weight.gt(R::splat(TEXTURED_WEIGHT));
            let kept = trail.unkept(hit.textured & !hit.is_sphere & heavy);
            if node.kind == RayKind::Primary {
                trail.keep_camera(ray.dir.dot(V3::splat(self.camera.basis.forward)));
            }
            if kept.any() {
                let inv_scale = hit.lanes.scalar::<R>(|s| s.inv_scale);
                let cells = [hit.local_p.x * inv_scale, hit.local_p.y * inv_scale];
                // The path unfolded into one line, as seen from a virtual eye.
                let eye = ray.origin - ray.dir * node.travelled;
                trail.keep_textured(kept, &Ray { origin: eye, dir: ray.dir }, hit.base, lit.base_factor * weight, cells, node.curved, id_lanes);
            }
            trail.add_features(surface & signed, weak & surface, node.kind, hit.cells, hit.textured, kept, &lit.bits);
        }
        if node.depth >= self.limits.max_depth {
            return [None, None];
        }
        let min_weight = if strong_only { self.limits.min_weight.max(self.limits.weak_below) } else { self.limits.min_weight };
        self.children(node, &hit, id, weight, min_weight, outward, t, stats)
    }

    /// The colour of lanes that hit no surface: the sky, from `background`
    /// at the horizon to `zenith` overhead, or the colour of the light hit;
    /// 0 on the others.
    #[inline(always)]
    fn sky_and_lights<R: Real>(&self, ray: &Ray<R>, id: R, id_lanes: &[u32; LANES]) -> V3<R> {
        let zero = R::splat(0.0);
        let missed = id.eq(R::splat(MISS_ID as f32));
        let is_light = id.ge(R::splat(light_id(0) as f32)) & !missed;
        let up = ray.dir.y.max(zero);
        let sky = V3::splat(self.background) + V3::splat(self.zenith - self.background) * up;
        let local = V3::select(missed, sky, V3::zero());
        if !is_light.any() {
            return local;
        }
        let light_color = V3::gather(|i| {
            let l = id_lanes[i].wrapping_sub(light_id(0)) as usize;
            self.lights.get(l).map_or(Vec3::ZERO, |l| l.color)
        });
        V3::select(is_light, light_color, local)
    }

    /// The surface lanes' hit points at distances `t`, their normals and
    /// their texture.
    #[inline(always)]
    fn surface_at<R: Real>(&self, ray: &Ray<R>, t: R, id: R, id_lanes: [u32; LANES], surface: R::M) -> Hit<'_, R> {
        let zero = R::splat(0.0);
        // Gather the surface of every lane; most packets hit one object.
        let lanes = Lanes::new(&self.surfaces, id, id_lanes, surface);
        let center = lanes.vector::<R>(|s| s.center);
        let inv_radius = lanes.scalar::<R>(|s| s.inv_radius);
        let is_sphere = inv_radius.gt(zero);
        let plane_n = lanes.vector::<R>(|s| s.normal);
        // Hit points re-projected onto their surface, with the bound of their
        // distance from it that the offset of secondary rays follows (0 on
        // planes: offsets in ulps of the point). Huge spheres are projected
        // in f64: their centre is too far away to project from in f32.
        let hit = ray.at(t);
        let radius = inv_radius.recip();
        let (on_sphere, sphere_n) = onto_sphere(hit, center, radius);
        let p = V3::select(is_sphere, on_sphere, onto_plane(hit, center, plane_n));
        let from_center = p - center;
        let (u, v) = (lanes.vector::<R>(|s| s.u), lanes.vector::<R>(|s| s.v));
        let geometric_n = V3::select(is_sphere, sphere_n, plane_n);
        let error = R::select(is_sphere, sphere_point_error(center, radius, sphere_n), zero);
        // Texture: a checker in plane coordinates or in sphere-local space.
        let local_p = V3::select(is_sphere, from_center, V3::new(from_center.dot(u), from_center.dot(v), zero));
        let wide = is_sphere & !inv_radius.gt(R::splat(1.0 / WIDE_RADIUS));
        let (p, geometric_n, local_p, error) = if wide.any() { self.onto_wide(hit, id_lanes, wide, (p, geometric_n, local_p, error)) } else { (p, geometric_n, local_p, error) };
        // Face the normal against the ray; for spheres, facing away = inside.
        let inside = geometric_n.dot(ray.dir).gt(zero);
        let n = V3::select(inside, -geometric_n, geometric_n);

        let inv_scale = lanes.scalar::<R>(|s| s.inv_scale);
        let textured = surface & inv_scale.gt(zero);
        let base_a = lanes.vector::<R>(|s| s.color);
        // Most packets hit no textured surface: no checker, and no cells to hash.
        let (base, cells) = if textured.any() {
            let (second, cells) = checker_cell(local_p, inv_scale);
            (checker_color(second, base_a, lanes.vector::<R>(|s| s.color2)), Some(cells))
        } else {
            (base_a, None)
        };
        Hit { lanes, surface, p, n, error, inside, is_sphere, local_p, base, textured, cells }
    }

    /// The hit point, normal, texture coordinates and error bound of the f32
    /// path with those of [`onto_sphere_wide`] in the `wide` lanes, lane by
    /// lane in f64, the texture coordinates taken from the texture origin.
    #[inline(always)]
    #[allow(clippy::type_complexity)]
    fn onto_wide<R: Real>(&self, hit: V3<R>, id_lanes: [u32; LANES], wide: R::M, f32_path: (V3<R>, V3<R>, V3<R>, R)) -> (V3<R>, V3<R>, V3<R>, R) {
        let (mut p, mut n, mut local) = ([Vec3::ZERO; LANES], [Vec3::ZERO; LANES], [Vec3::ZERO; LANES]);
        let mut error = [0.0; LANES];
        for i in 0..LANES {
            let Some(s) = self.wide_spheres.iter().find(|s| s.id == id_lanes[i]) else { continue };
            let (q, normal, e) = onto_sphere_wide(hit.lane(i), s.center, s.radius);
            (p[i], n[i], local[i], error[i]) = (q.as_vec3(), normal, (q - s.texture_origin).as_vec3(), e);
        }
        let (fp, fn_, fl, fe) = f32_path;
        let lanes = |v: [Vec3; LANES]| V3::gather(|i| v[i]);
        (V3::select(wide, lanes(p), fp), V3::select(wide, lanes(n), fn_), V3::select(wide, lanes(local), fl), R::select(wide, R::from_array(error), fe))
    }

    /// Phong shading of `hit` by every light, with a shadow ray from
    /// `outward` where the light can show, and (when `SIG`) the light bits.
    #[inline(always)]
    fn lighting<R: Real, const SIG: bool>(&self, ray: &Ray<R>, hit: &Hit<'_, R>, outward: V3<R>, stats: &mut Stats) -> Lighting<R> {
        let zero = R::splat(0.0);
        let lanes = &hit.lanes;
        let (diffuse, specular) = (lanes.scalar::<R>(|s| s.diffuse), lanes.scalar::<R>(|s| s.specular));
        let (shininess, cos_specular) = (lanes.scalar::<R>(|s| s.shininess), lanes.scalar::<R>(|s| s.cos_specular));
        let (surface, p, n) = (hit.surface, hit.p, hit.n);
        let mut lit_by = Lighting { base_factor: V3::splat(self.ambient) * lanes.scalar::<R>(|s| s.ambient), specular: V3::zero(), bits: LightBits::new() };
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
                self.transmittance(&Ray { origin: outward, dir: l }, light.position, dist, seen)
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
            lit_by.base_factor = lit_by.base_factor + V3::select(lit, light_color * (diffuse * n_dot_l * tr), V3::zero());
            lit_by.specular = lit_by.specular + V3::select(lit, light_color * spec, V3::zero());
            if SIG {
                lit_by.bits.add(j, facing, lit, tr, v_dot_r, lanes.scalar::<R>(|s| s.cos_highlight), lanes.scalar::<R>(|s| s.cos_near));
            }
        }
        lit_by
    }

    /// The refracted and reflected children of `node` at `hit`, while their
    /// path weight stays above `min_weight` ([`MIN_RAY_WEIGHT`](super::MIN_RAY_WEIGHT) by default).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn children<R: Real>(&self, node: &Node<R>, hit: &Hit<'_, R>, id: R, weight: R, min_weight: f32, outward: V3<R>, t: R, stats: &mut Stats) -> [Option<Node<R>>; 2] {
        let zero = R::splat(0.0);
        let (ray, surface, n) = (&node.ray, hit.surface, hit.n);
        let reflection = hit.lanes.scalar::<R>(|s| s.reflection);
        let refraction = hit.lanes.scalar::<R>(|s| s.refraction);
        // Snell: n1 on the ray's side, n2 beyond. Planes are thin sheets.
        let ior = hit.lanes.scalar::<R>(|s| s.ior);
        let refracts = surface & refraction.gt(zero);
        let outside = if refracts.any() { self.medium_at(hit.p, id) } else { R::splat(1.0) };
        let n1 = R::select(hit.inside, ior, outside);
        let n2 = R::select(hit.inside, outside, ior);
        let (refracted, total_internal) = super::refract(ray.dir, n, n1 / n2);
        let total_internal = total_internal & hit.is_sphere;
        let mirror_weight = reflection + R::select(refracts & total_internal, refraction, zero);
        let min_weight = R::splat(min_weight);
        let mut children = [None, None];
        let (curved, travelled) = (node.curved | hit.is_sphere, node.travelled + t);

        let w_t = weight * refraction;
        let m_t = refracts & !total_internal & w_t.gt(min_weight);
        if m_t.any() {
            stats.refracted += m_t.bits().count_ones() as u64;
            let dir = V3::select(hit.is_sphere, refracted, ray.dir);
            let ray = Ray { origin: offset_origin(hit.p, -n, hit.error), dir };
            children[0] = Some(Node { ray, active: m_t, weight: w_t, depth: node.depth + 1, kind: RayKind::Refracted, curved, travelled });
        }
        let w_r = weight * mirror_weight;
        let m_r = surface & w_r.gt(min_weight);
        if m_r.any() {
            stats.reflected += m_r.bits().count_ones() as u64;
            let ray = Ray { origin: outward, dir: ray.dir.reflect(n) };
            children[1] = Some(Node { ray, active: m_r, weight: w_r, depth: node.depth + 1, kind: RayKind::Reflected, curved, travelled });
        }
        children
    }
}

/// Adds a node's weighted colour `c` to the point's `color`, and on the
/// `layered` lanes (its weak layer) to `weak` too.
#[inline(always)]
fn add_color<R: Real>(color: &mut V3<R>, weak: &mut V3<R>, c: V3<R>, layered: R::M) {
    *color = *color + c;
    if layered.any() {
        *weak = *weak + V3::select(layered, c, V3::zero());
    }
}
