//! The block passes of [`Running`](super::running::Running) written for AVX2 (x86-64 only):
//! the same IEEE operations in the same order as the portable code beside them, so the same
//! bits, on four-lane registers.
//!
//! Why by hand: `wide`'s four-lane vectors pick their instructions when the crate is compiled
//! (two-lane SSE2 on the baseline x86-64 target), not per function, so inside the AVX2 build of
//! the accumulator they still run as pairs of two-lane operations, and the compiler turned the
//! portable four-lane reductions into two-lane code with shuffles. Here each pass is a few
//! four-lane instructions per four samples.
//!
//! Every function requires AVX2, which its callers check.

use std::arch::x86_64::*;

use super::sums::Neumaier;

/// The in-order sums of samples `0, 1, ..., 4 m - 1` of the slices (`m` the whole quads in
/// the shortest): `(|e|, e², d², u²)` into four compensated sums given by their `[totals,
/// compensations]` (each as [`Neumaier::add`], one sample after the other), `|u_k - u_(k-1)|`
/// into `variation`, with `previous` the `u` before the first. Returns the samples added
/// (`4 m`) and the last `u` (`previous` if none).
///
/// The terms are formed as the portable loop forms them (`e = r - y`, then `|e|`, `|e| |e|`,
/// `|d| |d|`, `|u| |u|`), four samples at a time, and transposed so that each sample's four
/// terms are one register: the four sums then see the samples in order.
///
/// # Safety
/// The processor must support AVX2.
#[inline]
#[target_feature(enable = "avx2")]
pub(super) unsafe fn in_order_sums(
    [totals, compensations]: [&mut [f64; 4]; 2],
    variation: &mut Neumaier,
    previous: f64,
    [r, y, d, u]: [&[f64]; 4],
) -> (usize, f64) {
    let n = r.len().min(y.len()).min(d.len()).min(u.len()) / 4 * 4;
    let magnitude = _mm256_castsi256_pd(_mm256_set1_epi64x(i64::MAX));
    // SAFETY: `totals` and `compensations` are four doubles each.
    let (mut total, mut compensation) = unsafe {
        (
            _mm256_loadu_pd(totals.as_ptr()),
            _mm256_loadu_pd(compensations.as_ptr()),
        )
    };
    let mut previous = _mm256_set1_pd(previous);
    let mut last = [0.0; 4];
    let mut steps = [0.0; 4];
    let mut i = 0;
    while i < n {
        // SAFETY: `i + 4 <= n` is within every slice.
        let (rv, yv, dv, uv) = unsafe {
            (
                _mm256_loadu_pd(r.as_ptr().add(i)),
                _mm256_loadu_pd(y.as_ptr().add(i)),
                _mm256_loadu_pd(d.as_ptr().add(i)),
                _mm256_loadu_pd(u.as_ptr().add(i)),
            )
        };
        let abs_e = _mm256_and_pd(_mm256_sub_pd(rv, yv), magnitude);
        let square_e = _mm256_mul_pd(abs_e, abs_e);
        let abs_d = _mm256_and_pd(dv, magnitude);
        let square_d = _mm256_mul_pd(abs_d, abs_d);
        let abs_u = _mm256_and_pd(uv, magnitude);
        let square_u = _mm256_mul_pd(abs_u, abs_u);
        // [u_(k-1), u_k, u_(k+1), u_(k+2)]: u moved up a lane, the previous sample below.
        let before = _mm256_blend_pd(_mm256_permute4x64_pd(uv, 0b10_01_00_00), previous, 0b0001);
        let step = _mm256_and_pd(_mm256_sub_pd(uv, before), magnitude);
        previous = _mm256_permute4x64_pd(uv, 0b11_11_11_11);

        // The 4 x 4 transpose: sample j's (|e|, e², d², u²) in one register.
        let lo_e = _mm256_unpacklo_pd(abs_e, square_e);
        let hi_e = _mm256_unpackhi_pd(abs_e, square_e);
        let lo_du = _mm256_unpacklo_pd(square_d, square_u);
        let hi_du = _mm256_unpackhi_pd(square_d, square_u);
        let samples = [
            _mm256_permute2f128_pd(lo_e, lo_du, 0x20),
            _mm256_permute2f128_pd(hi_e, hi_du, 0x20),
            _mm256_permute2f128_pd(lo_e, lo_du, 0x31),
            _mm256_permute2f128_pd(hi_e, hi_du, 0x31),
        ];
        for v in samples {
            add_compensated(&mut total, &mut compensation, v);
        }
        // SAFETY: `steps` holds four doubles.
        unsafe { _mm256_storeu_pd(steps.as_mut_ptr(), step) };
        for s in steps {
            variation.add(s);
        }
        i += 4;
    }
    // SAFETY: `totals`, `compensations` and `last` hold four doubles each.
    unsafe {
        _mm256_storeu_pd(totals.as_mut_ptr(), total);
        _mm256_storeu_pd(compensations.as_mut_ptr(), compensation);
        _mm256_storeu_pd(last.as_mut_ptr(), previous);
    }
    (n, last[0])
}

/// [`Neumaier::add`] of the four lanes of `v` to four compensated sums at once.
///
/// # Safety
/// The processor must support AVX2.
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn add_compensated(total: &mut __m256d, compensation: &mut __m256d, v: __m256d) {
    let t = _mm256_add_pd(*total, v);
    let virtual_v = _mm256_sub_pd(t, *total);
    let error = _mm256_add_pd(
        _mm256_sub_pd(*total, _mm256_sub_pd(t, virtual_v)),
        _mm256_sub_pd(v, virtual_v),
    );
    *compensation = _mm256_add_pd(*compensation, error);
    *total = t;
}

/// Whether every `x_k` is finite, and `max_k |x_k|` (0 for none; NaN passed over): as the
/// portable pass of `running::finite_max_abs`, whose results do not depend on the order.
///
/// # Safety
/// The processor must support AVX2.
#[target_feature(enable = "avx2")]
pub(super) unsafe fn finite_max_abs(x: &[f64]) -> (bool, f64) {
    finite_max_abs_of(
        x.len(),
        |i| {
            // SAFETY: the caller reads within `x.len()`.
            unsafe { _mm256_loadu_pd(x.as_ptr().add(i)) }
        },
        |i| x[i],
    )
}

/// Whether every `a_k - b_k` is finite, and `max_k |a_k - b_k|` (0 for none), over the
/// shorter slice's length.
///
/// # Safety
/// The processor must support AVX2.
#[target_feature(enable = "avx2")]
pub(super) unsafe fn finite_max_abs_difference(a: &[f64], b: &[f64]) -> (bool, f64) {
    let n = a.len().min(b.len());
    finite_max_abs_of(
        n,
        |i| {
            // SAFETY: the caller reads within `n`, the length of both.
            unsafe {
                _mm256_sub_pd(
                    _mm256_loadu_pd(a.as_ptr().add(i)),
                    _mm256_loadu_pd(b.as_ptr().add(i)),
                )
            }
        },
        |i| a[i] - b[i],
    )
}

/// The pass behind both: `quad(i)` loads samples `i..i + 4` (`i + 4 <= n`), `one(i)` sample
/// `i`.
///
/// # Safety
/// The processor must support AVX2.
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn finite_max_abs_of(
    n: usize,
    quad: impl Fn(usize) -> __m256d,
    one: impl Fn(usize) -> f64,
) -> (bool, f64) {
    let magnitude = _mm256_castsi256_pd(_mm256_set1_epi64x(i64::MAX));
    let zero = _mm256_setzero_pd();
    let (mut probe, mut largest) = (zero, zero);
    let whole = n / 4 * 4;
    let mut i = 0;
    while i < whole {
        let v = quad(i);
        // 0 x is NaN exactly for a non-finite x; max_pd(a, b) is b unless a > b, so a NaN
        // sample leaves the maximum as it was.
        probe = _mm256_add_pd(probe, _mm256_mul_pd(zero, v));
        largest = _mm256_max_pd(_mm256_and_pd(v, magnitude), largest);
        i += 4;
    }
    let (mut p, mut m) = ([0.0; 4], [0.0; 4]);
    // SAFETY: `p` and `m` hold four doubles each.
    unsafe {
        _mm256_storeu_pd(p.as_mut_ptr(), probe);
        _mm256_storeu_pd(m.as_mut_ptr(), largest);
    }
    let mut finite = !p.iter().any(|v| v.is_nan());
    let mut out = m.into_iter().fold(0.0, super::running::max);
    for k in whole..n {
        let v = one(k);
        finite &= v.is_finite();
        out = super::running::max(out, v.abs());
    }
    (finite, out)
}

/// The eight lanes of a compensated sum over the whole octets of `x` (lane `l` taking `x_j`
/// for `j % 8 == l`, each as [`Neumaier::add`]): `(totals, compensations, samples added)`.
///
/// # Safety
/// The processor must support AVX2.
#[target_feature(enable = "avx2")]
pub(super) unsafe fn compensated_lanes(x: &[f64]) -> ([f64; 8], [f64; 8], usize) {
    let n = x.len() / 8 * 8;
    let zero = _mm256_setzero_pd();
    let (mut total, mut compensation) = ([zero; 2], [zero; 2]);
    let mut i = 0;
    while i < n {
        for h in 0..2 {
            // SAFETY: `i + 8 <= n <= x.len()`.
            let v = unsafe { _mm256_loadu_pd(x.as_ptr().add(i + 4 * h)) };
            add_compensated(&mut total[h], &mut compensation[h], v);
        }
        i += 8;
    }
    let (mut t, mut c) = ([0.0; 8], [0.0; 8]);
    // SAFETY: `t` and `c` hold eight doubles each.
    unsafe {
        for h in 0..2 {
            _mm256_storeu_pd(t.as_mut_ptr().add(4 * h), total[h]);
            _mm256_storeu_pd(c.as_mut_ptr().add(4 * h), compensation[h]);
        }
    }
    (t, c, n)
}

/// The four lanes of `Σ |X_m|²` over the whole quads of `bins` (lane `l` taking bin `m` for
/// `m % 4 == l`, each term `re² + im²`, plainly summed): `(lanes, bins added)`.
///
/// # Safety
/// The processor must support AVX2.
#[target_feature(enable = "avx2")]
pub(super) unsafe fn power_lanes(bins: &[realfft::num_complex::Complex<f64>]) -> ([f64; 4], usize) {
    let n = bins.len() / 4 * 4;
    // `Complex<f64>` is `#[repr(C)]` { re, im }: the bins are 2 n doubles in a row.
    let x = bins.as_ptr().cast::<f64>();
    // Lanes of bins 4j, 4j + 2, 4j + 1, 4j + 3: the order `hadd` leaves them in.
    let mut acc = _mm256_setzero_pd();
    let mut i = 0;
    while i < n {
        // SAFETY: bins `i..i + 4` are within `bins`, 8 doubles from `x + 2 i`.
        let (a, b) = unsafe {
            (
                _mm256_loadu_pd(x.add(2 * i)),
                _mm256_loadu_pd(x.add(2 * i + 4)),
            )
        };
        // [re0² + im0², re2² + im2², re1² + im1², re3² + im3²]
        acc = _mm256_add_pd(
            acc,
            _mm256_hadd_pd(_mm256_mul_pd(a, a), _mm256_mul_pd(b, b)),
        );
        i += 4;
    }
    let mut lanes = [0.0; 4];
    // SAFETY: `lanes` holds four doubles.
    unsafe { _mm256_storeu_pd(lanes.as_mut_ptr(), acc) };
    ([lanes[0], lanes[2], lanes[1], lanes[3]], n)
}
