//! Copies and fills of the short per-joint vectors of the 1 kHz path.
//!
//! `copy_from_slice` and `fill` on a runtime length compile to calls of `memmove`/`memset`,
//! which for two or three `f64` cost more than the work around them (measured: ~10 % of a
//! closed-loop step for n = 2). These inline the short cases and fall back for long arms.

/// `dst ← src` (equal lengths).
#[inline(always)]
pub(crate) fn copy_into(dst: &mut [f64], src: &[f64]) {
    debug_assert_eq!(dst.len(), src.len());
    match (dst, src) {
        ([d0], [s0]) => *d0 = *s0,
        ([d0, d1], [s0, s1]) => {
            *d0 = *s0;
            *d1 = *s1;
        }
        ([d0, d1, d2], [s0, s1, s2]) => {
            *d0 = *s0;
            *d1 = *s1;
            *d2 = *s2;
        }
        (d, s) => d.copy_from_slice(s),
    }
}

/// `dst ← 0`.
#[inline(always)]
pub(crate) fn zero(dst: &mut [f64]) {
    match dst {
        [d0] => *d0 = 0.0,
        [d0, d1] => {
            *d0 = 0.0;
            *d1 = 0.0;
        }
        [d0, d1, d2] => {
            *d0 = 0.0;
            *d1 = 0.0;
            *d2 = 0.0;
        }
        d => d.fill(0.0),
    }
}
