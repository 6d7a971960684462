//! Non-causal signal conditioning for identification: a zero-phase Butterworth low-pass, the
//! central difference, and resampling of irregular logs onto a uniform grid.
//!
//! The low-pass runs forward then backward over the signal (so its phase cancels and the
//! magnitude response is the Butterworth one squared, −6 dB at the cut-off), with the ends
//! extended by odd reflection and the filter started in its steady state: a constant or a ramp
//! passes through unchanged up to the ends.

/// One second-order section, direct form II transposed: `y = b0 x + s1`,
/// `s1 ← b1 x − a1 y + s2`, `s2 ← b2 x − a2 y`.
#[derive(Debug, Clone, Copy)]
struct Biquad {
    b0: f64,
    b1: f64,
    b2: f64,
    a1: f64,
    a2: f64,
}

impl Biquad {
    /// Runs the section over `x` in place, starting in the steady state of the input `x[0]`.
    fn run(&self, x: &mut [f64]) {
        let Some(&x0) = x.first() else { return };
        let dc = (self.b0 + self.b1 + self.b2) / (1.0 + self.a1 + self.a2);
        let y0 = dc * x0;
        let mut s2 = self.b2 * x0 - self.a2 * y0;
        let mut s1 = self.b1 * x0 - self.a1 * y0 + s2;
        for v in x.iter_mut() {
            let xi = *v;
            let yi = self.b0 * xi + s1;
            s1 = self.b1 * xi - self.a1 * yi + s2;
            s2 = self.b2 * xi - self.a2 * yi;
            *v = yi;
        }
    }
}

/// A Butterworth low-pass of even `order` with cut-off `cutoff_hz` at sampling rate
/// `rate_hz` (bilinear transform with the cut-off pre-warped), as second-order sections.
/// Callers check `0 < cutoff_hz < rate_hz / 2` and `order` even ≥ 2.
#[derive(Debug, Clone)]
pub(crate) struct LowPass {
    sections: Vec<Biquad>,
    /// Samples of odd-reflection padding at each end: long enough for the start-up transient of
    /// the slowest pole pair to decay by 1e-8 before the signal begins.
    pad: usize,
}

impl LowPass {
    pub(crate) fn butterworth(order: usize, cutoff_hz: f64, rate_hz: f64) -> Self {
        debug_assert!(order >= 2 && order % 2 == 0);
        debug_assert!(cutoff_hz > 0.0 && cutoff_hz < 0.5 * rate_hz);
        let k = (std::f64::consts::PI * cutoff_hz / rate_hz).tan();
        let sections = (0..order / 2)
            .map(|j| {
                // Pole pair j of the analogue prototype: quality factor 1 / (2 cos((2j+1)π/2N)).
                let angle = (2 * j + 1) as f64 * std::f64::consts::PI / (2 * order) as f64;
                let q = 1.0 / (2.0 * angle.cos());
                let norm = 1.0 / (1.0 + k / q + k * k);
                let b0 = k * k * norm;
                Biquad {
                    b0,
                    b1: 2.0 * b0,
                    b2: b0,
                    a1: 2.0 * (k * k - 1.0) * norm,
                    a2: (1.0 - k / q + k * k) * norm,
                }
            })
            .collect();
        // The slowest pole pair decays at ω_c sin(π / 2N).
        let decay = 2.0
            * std::f64::consts::PI
            * cutoff_hz
            * (std::f64::consts::PI / (2 * order) as f64).sin();
        Self {
            sections,
            pad: (1e8f64.ln() / decay * rate_hz).ceil() as usize,
        }
    }

    /// Zero-phase filtering of one signal (`x`, length ≥ 1), returned as a new vector.
    pub(crate) fn filtfilt(&self, x: &[f64]) -> Vec<f64> {
        let len = x.len();
        if len < 2 {
            return x.to_vec();
        }
        let pad = self.pad.min(len - 1);
        let (first, last) = (x[0], x[len - 1]);
        let mut ext = Vec::with_capacity(len + 2 * pad);
        ext.extend((1..=pad).rev().map(|j| 2.0 * first - x[j]));
        ext.extend_from_slice(x);
        ext.extend((1..=pad).map(|j| 2.0 * last - x[len - 1 - j]));
        for s in &self.sections {
            s.run(&mut ext);
        }
        ext.reverse();
        for s in &self.sections {
            s.run(&mut ext);
        }
        ext.reverse();
        ext[pad..pad + len].to_vec()
    }

    /// Zero-phase filtering of every column of a T×`cols` row-major matrix.
    pub(crate) fn filtfilt_columns(&self, x: &[f64], cols: usize) -> Vec<f64> {
        let rows = x.len() / cols;
        let mut out = vec![0.0; x.len()];
        let mut column = vec![0.0; rows];
        for c in 0..cols {
            for (r, v) in column.iter_mut().enumerate() {
                *v = x[r * cols + c];
            }
            for (r, v) in self.filtfilt(&column).into_iter().enumerate() {
                out[r * cols + c] = v;
            }
        }
        out
    }
}

/// The derivative of every column of a T×`cols` row-major matrix sampled every `h` seconds:
/// central differences inside, one-sided at the two ends.
pub(crate) fn derivative_columns(x: &[f64], cols: usize, h: f64) -> Vec<f64> {
    let rows = x.len() / cols;
    let mut out = vec![0.0; x.len()];
    if rows < 2 {
        return out;
    }
    for c in 0..cols {
        let at = |r: usize| x[r * cols + c];
        out[c] = (at(1) - at(0)) / h;
        for r in 1..rows - 1 {
            out[r * cols + c] = (at(r + 1) - at(r - 1)) / (2.0 * h);
        }
        out[(rows - 1) * cols + c] = (at(rows - 1) - at(rows - 2)) / h;
    }
    out
}

/// A uniform time grid `t0 + j h`, `j = 0..len`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Grid {
    pub t0: f64,
    pub h: f64,
    pub len: usize,
}

impl Grid {
    fn at(&self, j: usize) -> f64 {
        self.t0 + j as f64 * self.h
    }
}

/// Linear interpolation of a T×`cols` row-major signal sampled at `t` (strictly increasing)
/// onto `grid` (inside `[t_0, t_end]`).
pub(crate) fn interpolate(t: &[f64], x: &[f64], cols: usize, grid: Grid) -> Vec<f64> {
    let at: Vec<f64> = (0..grid.len).map(|j| grid.at(j)).collect();
    interpolate_at(t, x, cols, &at)
}

/// Linear interpolation of a T×`cols` signal sampled at `t` (strictly increasing) at the
/// times `at` (clamped to `[t_0, t_end]`).
pub(crate) fn interpolate_at(t: &[f64], x: &[f64], cols: usize, at: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; at.len() * cols];
    let mut k = 0;
    for (j, &s) in at.iter().enumerate() {
        let s = s.clamp(t[0], t[t.len() - 1]);
        while k + 2 < t.len() && t[k + 1] <= s {
            k += 1;
        }
        let (ta, tb) = (t[k], t[k + 1]);
        let w = ((s - ta) / (tb - ta)).clamp(0.0, 1.0);
        for c in 0..cols {
            out[j * cols + c] = (1.0 - w) * x[k * cols + c] + w * x[(k + 1) * cols + c];
        }
    }
    out
}

/// The mean of a held (zero-order-hold) signal over `[t_j − h/2, t_j + h/2]` at every point of
/// `grid`: `x[k]` holds from `t[k]` to `t[k+1]`, `x[0]` before `t[0]` and the last sample after
/// `t_end`. On the samples' own uniform grid this is `(x[j−1] + x[j]) / 2` (`x[0]` at j = 0): the
/// torque a held command exerts on average around each sample time.
pub(crate) fn held_cell_means(t: &[f64], x: &[f64], cols: usize, grid: Grid) -> Vec<f64> {
    let len = t.len();
    // Cumulative integral at the sample times, per column.
    let mut cum = vec![0.0; len * cols];
    for k in 1..len {
        let dt = t[k] - t[k - 1];
        for c in 0..cols {
            cum[k * cols + c] = cum[(k - 1) * cols + c] + x[(k - 1) * cols + c] * dt;
        }
    }
    // ∫ from t[0] to `s` of column c (extrapolating with the first and last held values).
    let integral = |s: f64, k: usize, c: usize| -> f64 {
        if s <= t[0] {
            x[c] * (s - t[0])
        } else {
            cum[k * cols + c] + x[k * cols + c] * (s - t[k])
        }
    };
    let mut out = vec![0.0; grid.len * cols];
    let (mut ka, mut kb) = (0usize, 0usize);
    for j in 0..grid.len {
        let a = grid.at(j) - 0.5 * grid.h;
        let b = grid.at(j) + 0.5 * grid.h;
        while ka + 1 < len && t[ka + 1] <= a {
            ka += 1;
        }
        while kb + 1 < len && t[kb + 1] <= b {
            kb += 1;
        }
        for c in 0..cols {
            out[j * cols + c] = (integral(b, kb, c) - integral(a, ka, c)) / grid.h;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn low_pass_keeps_dc_and_ramps_and_halves_power_at_the_cutoff() {
        let lp = LowPass::butterworth(4, 10.0, 1000.0);
        let ramp: Vec<f64> = (0..3000).map(|i| 0.3 + 0.01 * i as f64).collect();
        let y = lp.filtfilt(&ramp);
        let err = y
            .iter()
            .zip(&ramp)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        // The start-up lag (slope × group delay ≈ 0.4 here) decays by 1e-8 over the padding.
        assert!(err < 1e-8, "ramp error {err}");
        // A sine at the cut-off: the zero-phase filter has |H|² = 1/2 there, no phase shift.
        let w = 2.0 * std::f64::consts::PI * 10.0;
        let x: Vec<f64> = (0..4000).map(|i| (w * i as f64 * 1e-3).sin()).collect();
        let y = lp.filtfilt(&x);
        let (mut dot, mut xx) = (0.0, 0.0);
        for i in 1000..3000 {
            dot += y[i] * x[i];
            xx += x[i] * x[i];
        }
        assert!((dot / xx - 0.5).abs() < 2e-3, "gain {}", dot / xx);
    }

    #[test]
    fn held_means_on_the_own_grid_are_neighbour_averages() {
        let t: Vec<f64> = (0..5).map(|k| 0.1 * k as f64).collect();
        let x = [1.0, 3.0, -2.0, 5.0, 4.0];
        let grid = Grid {
            t0: 0.0,
            h: 0.1,
            len: 5,
        };
        let m = held_cell_means(&t, &x, 1, grid);
        let want = [1.0, 2.0, 0.5, 1.5, 4.5];
        for (a, b) in m.iter().zip(want) {
            assert!((a - b).abs() < 1e-12, "{m:?}");
        }
    }

    #[test]
    fn interpolation_is_exact_on_lines() {
        let t = [0.0, 0.13, 0.2, 0.41, 0.5];
        let x: Vec<f64> = t.iter().flat_map(|&s| [2.0 * s, 1.0 - s]).collect();
        let grid = Grid {
            t0: 0.0,
            h: 0.05,
            len: 11,
        };
        let y = interpolate(&t, &x, 2, grid);
        for j in 0..11 {
            let s = 0.05 * j as f64;
            assert!((y[2 * j] - 2.0 * s).abs() < 1e-12 && (y[2 * j + 1] - 1.0 + s).abs() < 1e-12);
        }
    }
}
