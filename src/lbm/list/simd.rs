//! The fused list sweep's lane-group loads and stores and its sub-run
//! copies, by instruction set. `X` is one of GENERIC, AVX2, AVX512, a const
//! parameter, so each build of `fused_chunks` (sweep.rs) compiles only its
//! own branch. Every path does the IEEE operations of `Storage::load` /
//! `Storage::store` and moves stored values bit for bit, so the results do
//! not depend on the build.
use super::sweep::copy_run;
use super::store::Storage;
use crate::lbm::lanes::{LANES, Lane, V, V4};

/// Build codes of `fused_chunks`: no vector intrinsics, AVX2 + FMA
/// (multiplies and adds are never fused), AVX-512F + VL.
pub(super) const GENERIC: u8 = 0;
pub(super) const AVX2: u8 = 1;
pub(super) const AVX512: u8 = 2;

/// A lane group the fused sweep loads, collides and stores: `V` (8 f64)
/// in the generic and AVX-512 builds, `V4` (4 f64) in the AVX2 build.
pub(super) trait Group: Lane {
    /// lanes
    const N: usize;
    /// N populations of weight w at p (stored values) as f64.
    ///
    /// SAFETY: p valid for N values; X = AVX2 / AVX512 only where the CPU has it.
    unsafe fn load<T: Storage, const X: u8>(p: *const T, w: f64) -> Self;
    /// Stores N populations of weight w at p, the inverse of `load`
    /// (f32: v - w rounded to nearest, as `as f32`).
    ///
    /// SAFETY: as `load`.
    unsafe fn store<T: Storage, const X: u8>(self, p: *mut T, w: f64);
}

impl Group for V {
    const N: usize = LANES;

    /// With AVX512 one vector load (and one conversion for f32): element by
    /// element, the compiler vectorised the 19 loads of a lane across
    /// populations instead (gathers).
    #[inline(always)]
    unsafe fn load<T: Storage, const X: u8>(p: *const T, w: f64) -> V {
        #[cfg(target_arch = "x86_64")]
        if X == AVX512 {
            use std::arch::x86_64::*;
            // SAFETY: T is f64 or f32 (size 8 or 4), p valid for LANES values
            unsafe {
                let v = if std::mem::size_of::<T>() == 8 {
                    _mm512_loadu_pd(p as *const f64)
                } else {
                    _mm512_add_pd(_mm512_cvtps_pd(_mm256_loadu_ps(p as *const f32)), _mm512_set1_pd(w))
                };
                return std::mem::transmute::<__m512d, V>(v);
            }
        }
        let mut v = V::splat(0.0);
        for l in 0..LANES {
            // SAFETY: l < LANES
            v.0[l] = unsafe { *p.add(l) }.load(w);
        }
        v
    }

    #[inline(always)]
    unsafe fn store<T: Storage, const X: u8>(self, p: *mut T, w: f64) {
        #[cfg(target_arch = "x86_64")]
        if X == AVX512 {
            use std::arch::x86_64::*;
            // SAFETY: as in load
            unsafe {
                let x = std::mem::transmute::<V, __m512d>(self);
                if std::mem::size_of::<T>() == 8 {
                    _mm512_storeu_pd(p as *mut f64, x);
                } else {
                    _mm256_storeu_ps(p as *mut f32, _mm512_cvtpd_ps(_mm512_sub_pd(x, _mm512_set1_pd(w))));
                }
                return;
            }
        }
        for l in 0..LANES {
            // SAFETY: l < LANES
            unsafe { *p.add(l) = T::store(self.0[l], w) };
        }
    }
}

impl Group for V4 {
    const N: usize = 4;

    /// With AVX2 one 256-bit load (f32: a 128-bit load and one conversion).
    #[inline(always)]
    unsafe fn load<T: Storage, const X: u8>(p: *const T, w: f64) -> V4 {
        #[cfg(target_arch = "x86_64")]
        if X == AVX2 || X == AVX512 {
            use std::arch::x86_64::*;
            // SAFETY: T is f64 or f32, p valid for 4 values
            unsafe {
                let v = if std::mem::size_of::<T>() == 8 {
                    _mm256_loadu_pd(p as *const f64)
                } else {
                    _mm256_add_pd(_mm256_cvtps_pd(_mm_loadu_ps(p as *const f32)), _mm256_set1_pd(w))
                };
                return std::mem::transmute::<__m256d, V4>(v);
            }
        }
        let mut v = V4::splat(0.0);
        for l in 0..4 {
            // SAFETY: l < 4
            v.0[l] = unsafe { *p.add(l) }.load(w);
        }
        v
    }

    #[inline(always)]
    unsafe fn store<T: Storage, const X: u8>(self, p: *mut T, w: f64) {
        #[cfg(target_arch = "x86_64")]
        if X == AVX2 || X == AVX512 {
            use std::arch::x86_64::*;
            // SAFETY: as in load
            unsafe {
                let x = std::mem::transmute::<V4, __m256d>(self);
                if std::mem::size_of::<T>() == 8 {
                    _mm256_storeu_pd(p as *mut f64, x);
                } else {
                    _mm_storeu_ps(p as *mut f32, _mm256_cvtpd_ps(_mm256_sub_pd(x, _mm256_set1_pd(w))));
                }
                return;
            }
        }
        for l in 0..4 {
            // SAFETY: l < 4
            unsafe { *p.add(l) = T::store(self.0[l], w) };
        }
    }
}

/// d[k] = s[k] for k < len (stored values, moved bit for bit): with `X`
/// = AVX512 and `masked` by `copy_masked`, else as `sweep::copy_run`.
///
/// SAFETY: s and d valid for len > 0 values, not overlapping; X only where
/// the CPU has AVX-512F and VL.
#[inline(always)]
pub(super) unsafe fn copy_sub<T: Storage, const X: u8>(s: *const T, d: *mut T, len: usize, masked: bool) {
    #[cfg(target_arch = "x86_64")]
    if X == AVX512 && masked {
        return unsafe { copy_masked(s, d, len) };
    }
    let _ = masked;
    unsafe { copy_run(s, d, len, |v: T| v) }
}

/// d[k] = s[k] for k < len by masked 8-value moves (one 512-bit vector of
/// f64 or 256-bit of f32): the first 16 values always as two moves whose
/// masks cover min(len, 8) and min(len - 8, 8) values (a move with an empty
/// mask touches no memory), a loop only beyond 16. The sub-runs of a random
/// array are ~9 values of varying length: `copy_run`'s branches on the
/// length (three copies below 4, a loop of 4-groups) were mispredicted on
/// most runs. No value outside the run is read or written.
///
/// SAFETY: as `copy_sub`.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn copy_masked<T: Storage>(s: *const T, d: *mut T, len: usize) {
    use std::arch::x86_64::*;
    #[inline(always)]
    unsafe fn mv<T>(s: *const T, d: *mut T, n: usize) {
        let m = (((1u32 << n.min(8)) - 1) & 0xff) as __mmask8;
        // SAFETY: the masked-out lanes are neither read nor written
        unsafe {
            if std::mem::size_of::<T>() == 8 {
                _mm512_mask_storeu_pd(d as *mut f64, m, _mm512_maskz_loadu_pd(m, s as *const f64));
            } else {
                _mm256_mask_storeu_ps(d as *mut f32, m, _mm256_maskz_loadu_ps(m, s as *const f32));
            }
        }
    }
    unsafe {
        mv(s, d, len);
        mv(s.wrapping_add(8), d.wrapping_add(8), len.saturating_sub(8));
        let mut k = 16;
        while k < len {
            mv(s.add(k), d.add(k), len - k);
            k += 8;
        }
    }
}
