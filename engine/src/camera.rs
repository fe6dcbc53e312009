//! Primary rays of a pinhole camera (thesis `Camera`: eye, image plane, sky
//! vector). The basis is built once per frame; a ray costs two multiply-adds
//! and a normalisation.

use crate::scene::Camera;
use crate::simd::Real;
use crate::vec::{Ray, V3};
use glam::Vec3;

/// Orthonormal camera basis, in world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Basis {
    pub right: Vec3,
    pub up: Vec3,
    pub forward: Vec3,
}

impl Basis {
    /// The basis looking from `eye` to `target` with `sky` as up. Degenerate
    /// input still gives a valid basis: `eye == target` looks along +z, and a
    /// view along the sky vector takes world z (or x) as a substitute sky.
    pub fn look_at(eye: Vec3, target: Vec3, sky: Vec3) -> Basis {
        let forward = (target - eye).try_normalize().unwrap_or(Vec3::Z);
        let sky = sky.try_normalize().unwrap_or(Vec3::Y);
        let right = [sky, Vec3::Z, Vec3::X]
            .into_iter()
            .map(|s| s.cross(forward))
            .find(|r| r.length_squared() > 1e-8)
            .unwrap_or(Vec3::X)
            .normalize();
        Basis { right, up: forward.cross(right), forward }
    }
}

/// Precomputed primary-ray generator for one image size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraRays {
    pub eye: Vec3,
    pub basis: Basis,
    /// Direction (unnormalised) through the centre of pixel (0, 0).
    corner: Vec3,
    /// Step of the direction per pixel to the right and per pixel down.
    du: Vec3,
    dv: Vec3,
}

impl CameraRays {
    pub fn new(camera: &Camera, width: u32, height: u32) -> CameraRays {
        let basis = Basis::look_at(camera.eye, camera.target, camera.sky);
        let fov = camera.fov.clamp(1.0, 179.0).to_radians();
        // The image plane at distance 1: `half_h` is half its height.
        let half_h = libm::tanf(fov * 0.5);
        let pixel = 2.0 * half_h / height.max(1) as f32;
        let du = basis.right * pixel;
        let dv = -basis.up * pixel;
        let corner = basis.forward - du * (width as f32 * 0.5 - 0.5) - dv * (height as f32 * 0.5 - 0.5);
        CameraRays { eye: camera.eye, basis, corner, du, dv }
    }

    /// Rays through the centres of pixels `(px, py)`.
    #[inline(always)]
    pub fn rays<R: Real>(&self, px: R, py: R) -> Ray<R> {
        let dir = V3::splat(self.corner) + V3::splat(self.du) * px + V3::splat(self.dv) * py;
        Ray { origin: V3::splat(self.eye), dir: dir.normalize() }
    }

    /// The pixel coordinates (centre of pixel (0, 0) at (0, 0)) of world point
    /// `p`, or None if it is not in front of the eye.
    pub fn project(&self, p: Vec3) -> Option<(f32, f32)> {
        let v = p - self.eye;
        let z = v.dot(self.basis.forward);
        if z <= 1e-4 {
            return None;
        }
        // corner + du·x + dv·y is the direction through pixel (x, y) at depth 1.
        let d = v / z - self.corner;
        Some((d.dot(self.du) / self.du.length_squared(), d.dot(self.dv) / self.dv.length_squared()))
    }

    /// Pixel rectangle `[x0, y0, x1, y1]` covering the projection of the
    /// convex hull of `corners`, one pixel wider on each side; everything when
    /// a corner is behind the eye.
    pub fn screen_bounds(&self, corners: impl IntoIterator<Item = Vec3>) -> [f32; 4] {
        let mut b = [f32::INFINITY, f32::INFINITY, f32::NEG_INFINITY, f32::NEG_INFINITY];
        for p in corners {
            let Some((x, y)) = self.project(p) else { return EVERYWHERE };
            b = [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)];
        }
        [b[0] - 1.0, b[1] - 1.0, b[2] + 1.0, b[3] + 1.0]
    }
}

/// Screen bounds that overlap every packet.
pub const EVERYWHERE: [f32; 4] = [f32::NEG_INFINITY, f32::NEG_INFINITY, f32::INFINITY, f32::INFINITY];

/// Whether two pixel rectangles `[x0, y0, x1, y1]` overlap.
#[inline(always)]
pub fn overlap(a: &[f32; 4], b: &[f32; 4]) -> bool {
    a[0] <= b[2] && b[0] <= a[2] && a[1] <= b[3] && b[1] <= a[3]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simd::Portable;
    use crate::test_support::assert_vec_approx;

    #[test]
    fn basis_is_orthonormal_and_right_handed_for_z_view() {
        let b = Basis::look_at(Vec3::ZERO, Vec3::Z, Vec3::Y);
        assert_vec_approx(b.forward, Vec3::Z, 1e-6);
        assert_vec_approx(b.up, Vec3::Y, 1e-6);
        assert_vec_approx(b.right, Vec3::X, 1e-6);
    }

    #[test]
    fn sky_not_perpendicular_is_fine() {
        let b = Basis::look_at(Vec3::ZERO, Vec3::new(0.0, -1.0, 1.0), Vec3::Y);
        assert!(b.up.y > 0.0, "up {:?} should point up", b.up);
        for (a, c) in [(b.right, b.up), (b.up, b.forward), (b.forward, b.right)] {
            assert!(a.dot(c).abs() < 1e-6, "not orthogonal: {a:?} . {c:?} = {}", a.dot(c));
        }
    }

    #[test]
    fn looking_along_sky_gives_a_valid_basis() {
        for (eye, target) in [(Vec3::ZERO, Vec3::Y), (Vec3::ZERO, -Vec3::Y), (Vec3::ONE, Vec3::ONE)] {
            let b = Basis::look_at(eye, target, Vec3::Y);
            for v in [b.right, b.up, b.forward] {
                assert!(v.is_finite() && (v.length() - 1.0).abs() < 1e-5, "{eye} -> {target}: {v:?}");
            }
            assert!(b.right.dot(b.forward).abs() < 1e-6);
        }
    }

    #[test]
    fn project_inverts_the_primary_rays() {
        let cam = Camera { eye: Vec3::new(1.0, 2.0, -6.0), target: Vec3::new(0.5, 0.0, 1.0), sky: Vec3::Y, fov: 55.0 };
        let rays = CameraRays::new(&cam, 640, 360);
        for (x, y) in [(0.0, 0.0), (639.0, 359.0), (123.5, 300.25), (320.0, 180.0)] {
            let dir = rays.rays(Portable::splat(x), Portable::splat(y)).dir.lane(0);
            let (px, py) = rays.project(rays.eye + dir * 7.5).unwrap();
            assert!((px - x).abs() < 1e-3 && (py - y).abs() < 1e-3, "({x}, {y}) -> ({px}, {py})");
        }
        assert_eq!(rays.project(rays.eye - rays.basis.forward), None, "behind the eye");
        assert_eq!(rays.screen_bounds([rays.eye - rays.basis.forward, rays.eye + rays.basis.forward]), EVERYWHERE);
    }

    #[test]
    fn centre_ray_is_forward_and_fov_spans_the_height() {
        let cam = Camera { eye: Vec3::ZERO, target: Vec3::Z, sky: Vec3::Y, fov: 90.0 };
        // Odd size: the centre pixel exists.
        let rays = CameraRays::new(&cam, 101, 101);
        let r = rays.rays(Portable::splat(50.0), Portable::splat(50.0));
        assert_vec_approx(r.dir.lane(0), Vec3::Z, 1e-6);
        // The top edge of the image (pixel row -0.5) is 45 degrees up.
        let top = rays.rays(Portable::splat(50.0), Portable::splat(-0.5)).dir.lane(0);
        let angle = top.y.atan2(top.z).to_degrees();
        assert!((angle - 45.0).abs() < 1e-3, "top edge at {angle} degrees");
    }
}
