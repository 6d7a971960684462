//! The number of joints as a type.
//!
//! Every per-joint buffer of the 1 kHz path is a `D::Vector` and every loop over the joints runs
//! to `dim.n()`. With [`Fixed<N>`] the vector is an `[f64; N]` stored inline and `n()` is the
//! constant `N`, so the compiler unrolls the loops, keeps the short vectors in registers and drops
//! the bounds checks; with [`Dynamic`] the same source works on heap vectors of any length. The
//! sizes that get a [`Fixed`] specialisation are listed once, in `specialise.rs`.
//!
//! Kernels take slices and re-slice them to `dim.n()` first (`&x[..n]`), so that a fixed `n`
//! reaches the optimiser as a constant length and one length check covers the whole loop.

use std::fmt::Debug;

/// A number of joints known at compile time ([`Fixed`]) or at run time ([`Dynamic`]).
pub(crate) trait Dim: Copy + Debug + PartialEq + Send + Sync + 'static {
    /// `n` values (N·m, rad, ... per joint).
    type Vector: AsRef<[f64]> + AsMut<[f64]> + Clone + Debug + PartialEq + Send + Sync;
    /// `n` planar points (m).
    type Points: AsRef<[[f64; 2]]> + AsMut<[[f64; 2]]> + Clone + Debug + PartialEq + Send + Sync;
    /// An `n × n` matrix, row-major.
    type Matrix: AsRef<[f64]> + AsMut<[f64]> + Clone + Debug + PartialEq + Send + Sync;

    /// The number of joints.
    fn n(self) -> usize;
    /// A vector of zeros.
    fn vector(self) -> Self::Vector;
    /// `n` points at the origin.
    fn points(self) -> Self::Points;
    /// A matrix of zeros.
    fn matrix(self) -> Self::Matrix;

    /// Runs `f` on two n-vectors of scratch that live for the call only: local arrays for a
    /// fixed size, which the optimiser keeps in registers (an intermediate written element by
    /// element and read back as a whole never goes through memory), or `bufs` for a dynamic
    /// size (no allocation).
    fn with_scratch<R>(
        self,
        bufs: (&mut Self::Vector, &mut Self::Vector),
        f: impl FnOnce(&mut [f64], &mut [f64]) -> R,
    ) -> R;

    /// A vector holding `values` (of length `n`).
    fn vector_from(self, values: &[f64]) -> Self::Vector {
        let mut v = self.vector();
        v.as_mut().copy_from_slice(values);
        v
    }
}

/// `N` joints, fixed at compile time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct Fixed<const N: usize>;

/// An `N × N` row-major matrix stored inline.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(bound = "[[f64; N]; N]: crate::model::Persist")
)]
pub(crate) struct SquareMatrix<const N: usize>([[f64; N]; N]);

impl<const N: usize> AsRef<[f64]> for SquareMatrix<N> {
    #[inline(always)]
    fn as_ref(&self) -> &[f64] {
        self.0.as_flattened()
    }
}

impl<const N: usize> AsMut<[f64]> for SquareMatrix<N> {
    #[inline(always)]
    fn as_mut(&mut self) -> &mut [f64] {
        self.0.as_flattened_mut()
    }
}

impl<const N: usize> Dim for Fixed<N> {
    type Vector = [f64; N];
    type Points = [[f64; 2]; N];
    type Matrix = SquareMatrix<N>;

    #[inline(always)]
    fn n(self) -> usize {
        N
    }
    #[inline(always)]
    fn vector(self) -> [f64; N] {
        [0.0; N]
    }
    #[inline(always)]
    fn points(self) -> [[f64; 2]; N] {
        [[0.0; 2]; N]
    }
    #[inline(always)]
    fn matrix(self) -> SquareMatrix<N> {
        SquareMatrix([[0.0; N]; N])
    }
    #[inline(always)]
    fn with_scratch<R>(
        self,
        _bufs: (&mut [f64; N], &mut [f64; N]),
        f: impl FnOnce(&mut [f64], &mut [f64]) -> R,
    ) -> R {
        let (mut a, mut b) = ([0.0; N], [0.0; N]);
        f(&mut a, &mut b)
    }
}

/// Any number of joints, chosen at run time (heap vectors).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct Dynamic(pub(crate) usize);

impl Dim for Dynamic {
    type Vector = Vec<f64>;
    type Points = Vec<[f64; 2]>;
    type Matrix = Vec<f64>;

    #[inline(always)]
    fn n(self) -> usize {
        self.0
    }
    fn vector(self) -> Vec<f64> {
        vec![0.0; self.0]
    }
    fn points(self) -> Vec<[f64; 2]> {
        vec![[0.0; 2]; self.0]
    }
    fn matrix(self) -> Vec<f64> {
        vec![0.0; self.0 * self.0]
    }
    #[inline(always)]
    fn with_scratch<R>(
        self,
        bufs: (&mut Vec<f64>, &mut Vec<f64>),
        f: impl FnOnce(&mut [f64], &mut [f64]) -> R,
    ) -> R {
        f(bufs.0, bufs.1)
    }
}
