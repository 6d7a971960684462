//! The small dense linear algebra of the planar model: prefix and suffix sums (products with
//! the lower-triangular matrix of ones and its transpose) and an in-place Cholesky solve.

/// In-place prefix sum: `x_a ← Σ_{i≤a} x_i` (multiplication by T).
#[inline(always)]
pub(crate) fn prefix_sum(x: &mut [f64]) {
    let mut acc = 0.0;
    for v in x.iter_mut() {
        acc += *v;
        *v = acc;
    }
}

/// In-place suffix sum: `x_i ← Σ_{a≥i} x_a` (multiplication by Tᵀ).
#[inline(always)]
pub(crate) fn suffix_sum(x: &mut [f64]) {
    let mut acc = 0.0;
    for v in x.iter_mut().rev() {
        acc += *v;
        *v = acc;
    }
}

/// 2-D suffix sum of a row-major n×n matrix: `X_ij ← Σ_{a≥i} Σ_{b≥j} X_ab` (`Tᵀ X T`).
#[inline]
pub(crate) fn suffix_sum_2d(x: &mut [f64], n: usize) {
    let x = &mut x[..n * n];
    for row in x.chunks_exact_mut(n) {
        suffix_sum(row);
    }
    for i in (0..n.saturating_sub(1)).rev() {
        for j in 0..n {
            x[i * n + j] += x[(i + 1) * n + j];
        }
    }
}

/// Copies the upper triangle onto the lower one, so that M is symmetric to the last bit.
#[inline]
pub(crate) fn symmetrize_upper(x: &mut [f64], n: usize) {
    for i in 0..n {
        for j in i + 1..n {
            x[j * n + i] = x[i * n + j];
        }
    }
}

/// In-place Cholesky factorization and solve of an SPD row-major matrix; `a` is overwritten
/// with the factor. Written out (rather than nalgebra's `Cholesky`, which takes its matrix by
/// value) so that the plant's step allocates nothing. `Err` if `a` is not positive definite.
#[inline]
pub(crate) fn cholesky_solve_in_place(
    a: &mut [f64],
    n: usize,
    b: &mut [f64],
) -> std::result::Result<(), ()> {
    let (a, b) = (&mut a[..n * n], &mut b[..n]);
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if !(d > 0.0) {
            return Err(());
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
    }
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= a[i * n + k] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[k * n + i] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    Ok(())
}
