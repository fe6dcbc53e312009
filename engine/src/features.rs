//! The contract between the tracer and the subdivision (thesis ch. 3.4,
//! `SquarePoint`): what a traced point leaves behind ([`Sample`]), what its
//! signature bits mean, and how a linear colour becomes a pixel. The tracer
//! writes these through [`Trail`]; the refinement rule compares them and the
//! fills rebuild colours with [`compose`] and [`resolve`], so a change of the
//! encoding, of the texture or of a signature is made here, once.

use crate::color::{encode, pack};
use crate::simd::{Mask, Real, LANES};
use crate::vec::{Ray, V3};
use glam::Vec3;

/// Id of rays that hit nothing; objects and lights have the ids of the
/// scene (see [`crate::scene::light_id`]).
pub const MISS_ID: u32 = 63;

/// Light states of a point, 2 bits per light (thesis `light_state`).
pub const LIGHT_SHADOW: u32 = 0;
pub const LIGHT_LIT: u32 = 1;
pub const LIGHT_HIGHLIGHT: u32 = 2;

/// Soft-feature bits of one light, 4 per light in [`Sample::soft`].
const SOFT_FACING: u32 = 1;
const SOFT_HIGHLIGHT: u32 = 2;
const SOFT_NEAR_HIGHLIGHT: u32 = 4;
const SOFT_FAINT_SHADOW: u32 = 8;

/// Seed of the texture-cell hash.
const CELL_SEED: u32 = 0x811c_9dc5;
/// What the detail hash takes at the textured node instead of its cell.
const TEXTURED_NODE: u32 = 0x5eed_ce11;

/// Path weight above which a textured plane can be a point's textured node.
/// Where reflection and refraction add up to at most 1 (every material of
/// the intro), at most one node of each level is this heavy: they form one
/// chain from the primary ray, and its first textured plane is the heaviest.
pub const TEXTURED_WEIGHT: f32 = 0.5;

/// What the subdivision keeps of a traced point (thesis `SquarePoint`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sample {
    /// Encoded colour, `0x00RRGGBB`.
    pub rgb: u32,
    /// Hash of the objects hit along the whole ray tree, in visiting order.
    pub ids: u32,
    /// State of each light at the primary hit, 2 bits per light.
    pub lights: u32,
    /// Hash of the texture cell of the point's textured node (0 where it has
    /// none): the primary hit on a textured plane, or else the first plane
    /// further down the tree that its path reaches with a weight above
    /// [`TEXTURED_WEIGHT`] (the floor in a mirror or through glass).
    pub cell: u32,
    /// Hash of the hard features along the path that the thesis rule does
    /// not see: shadows of opaque objects and texture cells at every hit but
    /// the textured node's, whose place in the tree it marks. The improved
    /// rule compares it instead of `lights`.
    pub detail: u32,
    /// Hash of the soft features along the path: facing each light,
    /// highlights and nearness to them, faint shadows cast through glass
    /// only, at every hit. Diffuse and specular terms fade smoothly across
    /// them, or change little, so the improved rule resolves them only to a
    /// few pixels.
    pub soft: u32,
    /// Id of the textured node's plane ([`MISS_ID`] where there is none).
    pub object: u32,
    /// The linear colour is `base ∘ base_factor + rest` ([`compose`]), where
    /// `base` is the textured node's checker colour and `base_factor` its
    /// light times its path weight: the improved rule interpolates the two
    /// smooth parts and re-evaluates the texture per pixel.
    pub base_factor: [f32; 3],
    pub rest: [f32; 3],
    /// The ray that reaches the textured node, unfolded: from the virtual eye
    /// that sees the node straight (the eye, or its mirror image), in the
    /// camera's direction through the pixel at depth 1, turned as the path
    /// turned. Where the path meets only planes the eye is the same for all
    /// pixels and the direction linear across the screen, so interpolated
    /// between a square's corners and met with the plane per pixel it is
    /// exact.
    pub texture_origin: [f32; 3],
    pub texture_dir: [f32; 3],
    /// The textured node's point in checker cells, for the guard against
    /// minification where the path bends ([`Sample::texture_curved`]).
    pub texture_cells: [f32; 2],
    /// The path to the textured node passed a sphere: the rays between a
    /// square's corners are then not those of a pinhole camera.
    pub texture_curved: bool,
    /// The part of the linear colour (included in `rest`) from the weak
    /// layer of the ray tree (see [`crate::tracer::Limits::weak_below`]):
    /// traced at a square's level-0 corners, interpolated between them.
    pub weak: [f32; 3],
}

/// Kind of a ray-tree node, mixed into the id hash.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum RayKind {
    Primary = 0,
    Reflected = 1,
    Refracted = 2,
}

/// The checker texture of a plane, for re-evaluating it per pixel: its
/// colours, its cells per unit, and the plane's centre, normal and axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CheckerTexture {
    pub color: Vec3,
    pub color2: Vec3,
    pub inv_scale: f32,
    pub center: Vec3,
    pub normal: Vec3,
    pub u: Vec3,
    pub v: Vec3,
}

/// Whether the checker cell at texture coordinates `local` shows the second
/// colour (its parity is odd), and the cell indices. The tracer and the
/// textured fill both call it, so both agree on every cell.
#[inline(always)]
pub fn checker_cell<R: Real>(local: V3<R>, inv_scale: R) -> (R::M, [R; 3]) {
    let cells = [cell_index(local.x, inv_scale), cell_index(local.y, inv_scale), cell_index(local.z, inv_scale)];
    let sum = cells[0] + cells[1] + cells[2];
    let parity = sum - (sum * R::splat(0.5)).floor() * R::splat(2.0);
    (parity.gt(R::splat(0.5)), cells)
}

/// What a checker shows: `color2` where `second`, else `color`. A select,
/// not a blend, so it is exactly one of the two, in the tracer (on texture
/// colours) and in the textured fill (on encoded ones) alike.
#[inline(always)]
pub fn checker_color<R: Real>(second: R::M, color: V3<R>, color2: V3<R>) -> V3<R> {
    V3::select(second, color2, color)
}

/// The checker cell along one axis, clamped to ±1e6. A function, not a
/// closure: a closure the compiler leaves out of line loses the caller's
/// instruction set, and its intrinsics become calls.
#[inline(always)]
fn cell_index<R: Real>(x: R, inv_scale: R) -> R {
    (x * inv_scale).max(R::splat(-1e6)).min(R::splat(1e6)).floor()
}

/// The linear colour of a point from its texture colour and the two smooth
/// parts of its [`Sample`].
#[inline(always)]
pub fn compose<R: Real>(base: V3<R>, base_factor: V3<R>, rest: V3<R>) -> V3<R> {
    base.mul_v(base_factor) + rest
}

/// The pixel channels of a linear colour: scaled by the frame's fade and
/// encoded to 8-bit sRGB, red, green and blue lane by lane.
#[inline(always)]
pub fn resolve<R: Real>(color: V3<R>, fade: f32) -> [[u32; LANES]; 3] {
    let fade = R::splat(fade);
    [encode(color.x * fade), encode(color.y * fade), encode(color.z * fade)]
}

/// [`resolve`], packed as `0x00RRGGBB`.
#[inline(always)]
pub fn resolve_packed<R: Real>(color: V3<R>, fade: f32) -> [u32; LANES] {
    let [r, g, b] = resolve(color, fade);
    core::array::from_fn(|i| pack(r[i], g[i], b[i]))
}

/// The per-light signature bits of one hit, summed as exact small integers
/// in float lanes.
pub(crate) struct LightBits<R: Real> {
    /// Thesis light states, 2 bits per light.
    states: R,
    /// Lights an opaque object hides (hard), 1 bit per light.
    occluded: R,
    /// Soft features, 4 bits per light.
    soft: R,
}

impl<R: Real> LightBits<R> {
    #[inline(always)]
    pub(crate) fn new() -> Self {
        let zero = R::splat(0.0);
        LightBits { states: zero, occluded: zero, soft: zero }
    }

    /// Adds light `j`: the lanes `facing` it, those it reaches (`lit`), with
    /// transmittance `tr` and `v·r` against the material's highlight and
    /// nearness thresholds. Fully lit (tr = 1) or highlighted; an opaque
    /// occluder's shadow is hard, one seen through glass only (0 < tr < 1)
    /// is faint, and soft.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn add(&mut self, j: usize, facing: R::M, lit: R::M, tr: R, v_dot_r: R, cos_highlight: R, cos_near: R) {
        let unshadowed = lit & tr.ge(R::splat(1.0));
        let faint = lit & !unshadowed;
        let highlight = unshadowed & v_dot_r.gt(cos_highlight);
        let near_highlight = unshadowed & v_dot_r.gt(cos_near);
        let state = R::select(highlight, R::splat(LIGHT_HIGHLIGHT as f32), bit::<R>(unshadowed, LIGHT_LIT));
        self.states = self.states + state * R::splat((1u32 << (2 * j)) as f32);
        self.occluded = self.occluded + bit::<R>(facing & !lit, 1 << j);
        let soft = bit::<R>(facing, SOFT_FACING) + bit::<R>(highlight, SOFT_HIGHLIGHT) + bit::<R>(near_highlight, SOFT_NEAR_HIGHLIGHT) + bit::<R>(faint, SOFT_FAINT_SHADOW);
        self.soft = self.soft + soft * R::splat((1u32 << (4 * j)) as f32);
    }
}

/// `value` on the lanes of `m`, 0 elsewhere.
#[inline(always)]
fn bit<R: Real>(m: R::M, value: u32) -> R {
    R::select(m, R::splat(value as f32), R::splat(0.0))
}

/// What a packet's ray tree leaves for the subdivision: signatures to
/// compare, and each lane's textured node with its light.
/// Signatures are `u32` bit patterns held in the lanes (see [`Real::mix_bits`]).
pub(crate) struct Trail<R: Real> {
    ids: R,
    lights: R,
    cell: R,
    detail: R,
    soft: R,
    /// The lanes whose textured node is found.
    kept: R::M,
    object: [u32; LANES],
    base: V3<R>,
    base_factor: V3<R>,
    origin: V3<R>,
    dir: V3<R>,
    cells: [R; 2],
    curved: R::M,
    /// Length of the primary ray's direction at depth 1 from the eye.
    camera_scale: R,
}

impl<R: Real> Trail<R> {
    #[inline(always)]
    pub(crate) fn new() -> Self {
        let zero = V3::zero();
        // The float 0.0 is the bit pattern 0.
        let none = R::splat(0.0);
        let no_lanes = none.lt(none);
        Trail { ids: none, lights: none, cell: none, detail: none, soft: none, kept: no_lanes, object: [MISS_ID; LANES], base: zero, base_factor: zero, origin: zero, dir: zero, cells: [none; 2], curved: no_lanes, camera_scale: none }
    }

    /// Mixes the object (or light, or [`MISS_ID`]) `id` that the `active`
    /// lanes of a node of `kind` hit into the id hash; on the `weak` lanes
    /// (see `Limits::soft_below`) into the soft hash instead.
    #[inline(always)]
    pub(crate) fn visit(&mut self, active: R::M, weak: R::M, id: R, kind: RayKind) {
        // Ids are small integers held in float lanes; converted in the vector.
        let step = (id * R::splat(4.0) + R::splat(kind as u32 as f32)).value_as_bits();
        let strong = active & !weak;
        self.ids = R::select(strong, self.ids.mix_bits(step), self.ids);
        if weak.any() {
            self.soft = R::select(weak, self.soft.mix_bits(step), self.soft);
        }
    }

    /// The lanes of `candidates` (textured planes reached with a weight
    /// above [`TEXTURED_WEIGHT`]) that have no textured node yet.
    #[inline(always)]
    pub(crate) fn unkept(&self, candidates: R::M) -> R::M {
        candidates & !self.kept
    }

    /// Keeps the primary rays' `forward_dot` (their direction along the
    /// view axis): scaled by its inverse, a direction is the camera's
    /// direction through its pixel at depth 1, which is linear across the
    /// screen, and stays so through plane mirrors.
    #[inline(always)]
    pub(crate) fn keep_camera(&mut self, forward_dot: R) {
        self.camera_scale = forward_dot.recip();
    }

    /// Keeps the node that `ray` (unfolded) reaches on the `kept` lanes as
    /// their textured node: its checker colour `base`, its light
    /// `base_factor` (times the path weight), its point in checker cells,
    /// whether the path bent on the way (`curved`), and its plane `id`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn keep_textured(&mut self, kept: R::M, ray: &Ray<R>, base: V3<R>, base_factor: V3<R>, cells: [R; 2], curved: R::M, id: [u32; LANES]) {
        self.kept = self.kept | kept;
        self.base = V3::select(kept, base, self.base);
        self.base_factor = V3::select(kept, base_factor, self.base_factor);
        self.origin = V3::select(kept, ray.origin, self.origin);
        self.dir = V3::select(kept, ray.dir * self.camera_scale, self.dir);
        self.cells = [0, 1].map(|k| R::select(kept, cells[k], self.cells[k]));
        self.curved = (kept & curved) | (!kept & self.curved);
        let bits = kept.bits();
        self.object = core::array::from_fn(|i| if bits >> i & 1 != 0 { id[i] } else { self.object[i] });
    }

    /// Adds the features of a hit on the `surface` lanes. Thesis: light
    /// states of the primary hit. Improved rule: the texture cell of every
    /// hit (`cells` on the `textured` lanes; on the `kept` ones, where this is
    /// the textured node, into `cell` and only its place into the detail)
    /// and opaque shadows (hard), terminators, highlights, nearness to them
    /// and shadows through glass (soft).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn add_features(&mut self, surface: R::M, weak: R::M, kind: RayKind, cells: Option<[R; 3]>, textured: R::M, kept: R::M, lights: &LightBits<R>) {
        let zero = R::splat(0.0);
        // Weak lanes (see `Limits::soft_below`) keep their hard features soft.
        let hard = surface & !weak;
        // The hash of each lane's texture cell; 0 on plain surfaces.
        // Cells are integral floats (clamped to ±1e6): converted in the vector.
        let cell = match cells {
            Some([x, y, z]) => {
                let seed = R::splat(f32::from_bits(CELL_SEED));
                let hash = seed.mix_bits(x.value_as_bits()).mix_bits(y.value_as_bits()).mix_bits(z.value_as_bits());
                R::select(textured, hash, zero)
            }
            None => zero,
        };
        if kind == RayKind::Primary {
            self.lights = R::select(surface, lights.states.value_as_bits(), self.lights);
        }
        self.cell = R::select(kept, cell, self.cell);
        let cell_or_place = R::select(kept, R::splat(f32::from_bits(TEXTURED_NODE)), cell);
        self.detail = R::select(hard, self.detail.mix_bits(cell_or_place), self.detail);
        let shadows = (lights.occluded + R::splat(((kind as u32) << 16) as f32)).value_as_bits();
        self.detail = R::select(hard, self.detail.mix_bits(shadows), self.detail);
        if weak.any() {
            let cell = if kind == RayKind::Primary { zero } else { cell };
            self.soft = R::select(weak, self.soft.mix_bits(cell).mix_bits(shadows), self.soft);
        }
        self.soft = R::select(surface, self.soft.mix_bits(lights.soft.value_as_bits()), self.soft);
    }

    /// The samples of the first `at.len()` lanes, lane `i` into
    /// `out[at[i]]`; `color` is their total linear colour, `rgb` its
    /// encoding, `weak` the weak layer's part of it.
    #[inline(always)]
    pub(crate) fn samples(&self, rgb: &[u32; LANES], color: V3<R>, weak: V3<R>, out: &mut [Sample], at: &[u16]) {
        // The inverse of `compose`.
        let rest = color - self.base.mul_v(self.base_factor);
        let arrays = |v: V3<R>| [v.x.to_array(), v.y.to_array(), v.z.to_array()];
        let (factor, rest, origin, dir) = (arrays(self.base_factor), arrays(rest), arrays(self.origin), arrays(self.dir));
        let (cells, curved) = (self.cells.map(|c| c.to_array()), self.curved.bits());
        let weak = arrays(weak);
        let bits = |v: R| v.to_array().map(f32::to_bits);
        let (ids, lights, cell, detail, soft) = (bits(self.ids), bits(self.lights), bits(self.cell), bits(self.detail), bits(self.soft));
        for (i, &to) in at.iter().enumerate() {
            out[to as usize] = Sample {
                rgb: rgb[i],
                ids: ids[i],
                lights: lights[i],
                cell: cell[i],
                detail: detail[i],
                soft: soft[i],
                object: self.object[i],
                base_factor: [factor[0][i], factor[1][i], factor[2][i]],
                rest: [rest[0][i], rest[1][i], rest[2][i]],
                texture_origin: [origin[0][i], origin[1][i], origin[2][i]],
                texture_dir: [dir[0][i], dir[1][i], dir[2][i]],
                texture_cells: [cells[0][i], cells[1][i]],
                texture_curved: curved >> i & 1 != 0,
                weak: [weak[0][i], weak[1][i], weak[2][i]],
            };
        }
    }
}
