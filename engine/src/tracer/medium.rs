//! Refraction (thesis ch. 2): Snell's law with total internal reflection,
//! and the medium a refracted ray travels in, found without a medium stack.

use super::Tracer;
use crate::simd::Real;
use crate::vec::V3;

impl Tracer {
    /// Index of refraction of the medium at `p` outside sphere `exclude`: that
    /// of the smallest other glass sphere containing `p`, else air. Stateless,
    /// so nested glass needs no medium stack.
    #[inline(always)]
    pub(super) fn medium_at<R: Real>(&self, p: V3<R>, exclude: R) -> R {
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
