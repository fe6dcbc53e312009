//! What the engine's tests share, unit and integration tests alike (the
//! latter through the `testing` feature): assertions with explicit
//! tolerances that print the difference on failure, and a seeded generator.

/// Asserts `|a - b| <= tol`, printing both values and the difference.
#[macro_export]
macro_rules! assert_approx_eq {
    ($a:expr, $b:expr, $tol:expr) => {{
        let (a, b, tol): (f32, f32, f32) = ($a, $b, $tol);
        assert!((a - b).abs() <= tol, "{} = {a} vs {} = {b}: difference {} > tolerance {tol}", stringify!($a), stringify!($b), (a - b).abs());
    }};
}

/// The macro's home in this module's path, as `test_support::assert_approx_eq`.
pub use crate::assert_approx_eq;

/// Asserts every component of `a` within `tol` of `b`.
pub fn assert_vec_approx(a: glam::Vec3, b: glam::Vec3, tol: f32) {
    let d = (a - b).abs().max_element();
    assert!(d <= tol, "{a} vs {b}: largest difference {d} > tolerance {tol}");
}

/// Both roots of `|o + t d - c| = r` for unit `d`, nearer first, in f64:
/// the reference the f32 intersection and the ground-truth tracer test against.
pub fn sphere_roots(o: glam::DVec3, d: glam::DVec3, c: glam::DVec3, r: f64) -> Option<(f64, f64)> {
    let f = o - c;
    let b = -f.dot(d);
    let disc = r * r - (f + d * b).length_squared();
    if disc < 0.0 {
        return None;
    }
    let root = libm::sqrt(disc);
    Some((b - root, b + root))
}

/// A small seeded generator (xorshift64*), so failures reproduce.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    /// Uniform on the unit sphere.
    pub fn direction(&mut self) -> glam::DVec3 {
        loop {
            let v = glam::DVec3::new(self.range(-1.0, 1.0), self.range(-1.0, 1.0), self.range(-1.0, 1.0));
            let l = v.length_squared();
            if l > 1e-6 && l <= 1.0 {
                return v / libm::sqrt(l);
            }
        }
    }
}
