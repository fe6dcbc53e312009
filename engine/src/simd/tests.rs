//! Every instruction set agrees with [`Portable`] bit for bit; the scalar
//! approximations are within their stated error of libm.

use super::*;
#[cfg(all(target_arch = "x86_64", feature = "avx2"))]
use super::avx::Avx;

fn lanes() -> [f32; LANES] {
    [-2.5, -1.0, -0.0, 0.0, 0.25, 1.0, 3.75, 1e6]
}

/// Every ISA must agree with `Portable` bit for bit on every operation.
fn agree<R: Real>() {
    let a = lanes();
    let b = [1.0, -1.0, 2.0, -0.0, 0.5, 1.0, -3.0, 7.0];
    let (pa, pb) = (Portable(a), Portable(b));
    let (ra, rb) = (R::from_array(a), R::from_array(b));
    let same = |p: Portable, r: R, what: &str| {
        let (p, r) = (p.to_array(), r.to_array());
        for i in 0..LANES {
            // NaN payloads may differ (x86 makes negative NaNs); NaN is NaN.
            let same = p[i].to_bits() == r[i].to_bits() || (p[i].is_nan() && r[i].is_nan());
            assert!(same, "{what} lane {i}: {} ({:#x}) vs {} ({:#x})", p[i], p[i].to_bits(), r[i], r[i].to_bits());
        }
    };
    same(pa + pb, ra + rb, "add");
    same(pa - pb, ra - rb, "sub");
    same(pa * pb, ra * rb, "mul");
    same(pa / pb, ra / rb, "div");
    same(-pa, -ra, "neg");
    same(pa.abs().sqrt(), ra.abs().sqrt(), "sqrt");
    same(pa.min(pb), ra.min(rb), "min");
    same(pa.max(pb), ra.max(rb), "max");
    same(pa.floor(), ra.floor(), "floor");
    same(pa.add_ulps(Portable::splat(3.0)), ra.add_ulps(R::splat(3.0)), "ulps");
    same(pa.bits_as_value(), ra.bits_as_value(), "bits_as_value");
    same(pa.floor().value_as_bits(), ra.floor().value_as_bits(), "value_as_bits");
    let (pb01, rb01) = (Portable(b.map(|x| x.abs() / 7.0)), R::from_array(b.map(|x| x.abs() / 7.0)));
    same(pow01(pb01, Portable::splat(37.5)), pow01(rb01, R::splat(37.5)), "pow01");
    assert_eq!(pa.lt(pb).bits(), ra.lt(rb).bits());
    assert_eq!(pa.le(pb).bits(), ra.le(rb).bits());
    assert_eq!(pa.eq(pb).bits(), ra.eq(rb).bits());
    assert_eq!((!pa.lt(pb)).bits(), (!ra.lt(rb)).bits());
    same(Portable::select(pa.lt(pb), pa, pb), R::select(ra.lt(rb), ra, rb), "select");
    // Hashing works on bit patterns, NaNs included: compared bit for bit.
    let h = [0, 1, 0x811c_9dc5, u32::MAX, 0x8000_0000, 12345, 0x7fc0_0001, 0xdead_beef];
    let v = [7, 0, 0xffff_0000, 1, 0x7f80_0000, 54321, 2, 0x0bad_f00d];
    let expected: [u32; LANES] = core::array::from_fn(|i| mix_u32(h[i], v[i]));
    let (ph, pv) = (Portable(h.map(f32::from_bits)), Portable(v.map(f32::from_bits)));
    let (rh, rv) = (R::from_array(h.map(f32::from_bits)), R::from_array(v.map(f32::from_bits)));
    assert_eq!(ph.mix_bits(pv).to_array().map(f32::to_bits), expected, "portable mix_bits");
    assert_eq!(rh.mix_bits(rv).to_array().map(f32::to_bits), expected, "mix_bits");
}

#[test]
fn floor_matches_libm_in_range() {
    let f = Portable(lanes()).floor().to_array();
    for (x, y) in lanes().iter().zip(f) {
        assert_eq!(libm::floorf(*x), y, "floor({x})");
    }
}

#[test]
fn pow_log_exp_accuracy() {
    for i in 1..=2000 {
        let x = i as f32 / 2000.0;
        let l = log2(Portable::splat(x)).0[0];
        assert!((l - libm::log2f(x)).abs() < 3e-5, "log2({x}) = {l}, libm {}", libm::log2f(x));
        for h in [1.0, 7.0, 30.0, 120.0, 255.0] {
            let p = pow01(Portable::splat(x), Portable::splat(h)).0[0];
            let want = libm::powf(x, h);
            // Relative error grows with the exponent: |h · Δlog2| · ln 2.
            assert!((p - want).abs() <= want * 3e-5 * h + 1e-30, "{x}^{h} = {p}, libm {want}");
        }
    }
    for y in [-130.0, -126.5, -20.25, -1.0, 0.0, 0.5, 3.75, 20.0] {
        let e = exp2(Portable::splat(y)).0[0];
        let want = if y <= -126.0 { 0.0 } else { libm::exp2f(y) };
        assert!((e - want).abs() <= want * 2e-5, "2^{y} = {e}, libm {want}");
    }
    assert_eq!(pow01(Portable::splat(0.0), Portable::splat(10.0)).0[0], 0.0);
    assert_eq!(pow01(Portable::splat(1.0), Portable::splat(10.0)).0[0], 1.0);
}

#[test]
fn portable_masks() {
    let m = Portable([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]).lt(Portable::splat(3.0));
    assert_eq!(m.bits(), 0b111);
    assert!(m.any() && !m.all() && (!m).bits() == 0b1111_1000);
}

#[cfg(target_arch = "x86_64")]
#[test]
fn sse_agrees_with_portable() {
    agree::<Sse>();
}

#[cfg(all(target_arch = "x86_64", feature = "avx2"))]
#[test]
fn avx_agrees_with_portable() {
    if crate::Isa::Avx2.supported() {
        #[target_feature(enable = "avx2")]
        unsafe fn run() {
            agree::<Avx>();
        }
        // SAFETY: the CPU was just checked for AVX2.
        unsafe { run() }
    } else {
        crate::test_support::skip("this CPU has no AVX2");
    }
    // The same code compiled for AVX-512 (other registers, mask compares).
    if crate::Isa::Avx512.supported() {
        #[target_feature(enable = "avx2,avx512f,avx512dq,avx512bw,avx512vl")]
        unsafe fn run512() {
            agree::<Avx>();
        }
        // SAFETY: the CPU was just checked for AVX-512.
        unsafe { run512() }
    } else {
        crate::test_support::skip("this CPU has no AVX-512");
    }
}
