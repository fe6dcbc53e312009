//! What the workspace's tests share, unit and integration tests alike (the
//! latter, and the other crates' tests, through the `testing` feature):
//! assertions with explicit tolerances that print the difference on
//! failure, the one seeded generator, the one PSNR of the test helpers, and
//! skips that show.

extern crate std;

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

/// Peak signal-to-noise ratio of `image` against `reference` (packed
/// `0x00RRGGBB`, the same length) over the three channels, in dB; infinite
/// for equal images.
pub fn psnr(image: &[u32], reference: &[u32]) -> f64 {
    assert_eq!(image.len(), reference.len(), "images of different sizes");
    let mut sum = 0.0f64;
    for (&a, &b) in image.iter().zip(reference) {
        for shift in [0, 8, 16] {
            let d = ((a >> shift) & 0xff) as f64 - ((b >> shift) & 0xff) as f64;
            sum += d * d;
        }
    }
    let mse = sum / (3 * image.len().max(1)) as f64;
    if mse == 0.0 { f64::INFINITY } else { 10.0 * libm::log10(255.0 * 255.0 / mse) }
}

/// The variable that lets a test pass when what it needs is missing on this
/// machine (an instruction set, Xvfb, libasound, `unshare`). Without it such
/// a test fails, so that a skip always shows in the test summary.
pub const ALLOW_SKIP: &str = "RAYTRO_ALLOW_SKIP";

/// Whether [`ALLOW_SKIP`] is set to anything but empty or `0`.
pub fn skips_allowed() -> bool {
    std::env::var_os(ALLOW_SKIP).is_some_and(|v| !v.is_empty() && v != "0")
}

/// A test, or part of one, that cannot run here because of `reason`: under
/// [`ALLOW_SKIP`] it says `SKIPPED: reason` straight to stderr (past the
/// harness's capture, which hides `eprintln!` of a passing test) and
/// returns; otherwise the test fails with the reason.
pub fn skip(reason: &str) {
    use std::io::Write;
    assert!(skips_allowed(), "SKIPPED: {reason} (set {ALLOW_SKIP}=1 to let the test pass without it)");
    let _ = writeln!(std::io::stderr(), "SKIPPED: {reason}");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn psnr_of_equal_images_is_infinite_and_of_a_known_error_is_exact() {
        let a = [0x102030u32; 4];
        assert_eq!(psnr(&a, &a), f64::INFINITY);
        // One channel of one pixel off by 12: MSE 144 / 12.
        let mut b = a;
        b[0] = 0x10203c;
        let want = 10.0 * (255.0f64 * 255.0 / 12.0).log10();
        assert!((psnr(&b, &a) - want).abs() < 1e-9, "{} vs {want}", psnr(&b, &a));
    }
}
