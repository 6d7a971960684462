//! Structured errors. Every fallible public function returns [`Result`]; the messages name the
//! argument and say what was expected, e.g. `q: expected 2 values, got 3` or
//! `masses[1]: must be > 0, got -1.0`. The Python binding maps each variant to `phri.PhriError`
//! (or a subclass) with the same message.

use std::fmt;

/// The name of an argument, optionally with the index of the offending element.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Arg {
    pub name: &'static str,
    pub index: Option<usize>,
}

impl Arg {
    pub const fn new(name: &'static str) -> Self {
        Self { name, index: None }
    }
    pub const fn at(name: &'static str, index: usize) -> Self {
        Self {
            name,
            index: Some(index),
        }
    }
}

impl fmt::Display for Arg {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.index {
            Some(i) => write!(f, "{}[{}]", self.name, i),
            None => f.write_str(self.name),
        }
    }
}

/// What can go wrong. `#[non_exhaustive]` so that new checks do not break matches downstream.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A vector or matrix argument has the wrong number of elements.
    #[error("{arg}: expected {expected} values, got {got}")]
    Length {
        arg: &'static str,
        expected: usize,
        got: usize,
    },
    /// A per-joint setting that is neither one value nor one per joint.
    #[error("{arg}: expected 1 value (every joint) or {n} values (one per joint), got {got}")]
    PerJointLength {
        arg: &'static str,
        n: usize,
        got: usize,
    },
    /// An arm (or a per-link list) with no links.
    #[error("{arg}: expected at least 1 link, got 0")]
    Empty { arg: &'static str },
    /// NaN or infinity where a finite number is required.
    #[error("{arg}: must be finite, got {value:?}")]
    NotFinite { arg: Arg, value: f64 },
    /// A value that must be strictly positive (mass, length, gain, dt, ...).
    #[error("{arg}: must be > 0, got {value:?}")]
    NotPositive { arg: Arg, value: f64 },
    /// A value outside a closed interval.
    #[error("{arg}: must be in [{min:?}, {max:?}], got {value:?}")]
    OutOfRange {
        arg: Arg,
        value: f64,
        min: f64,
        max: f64,
    },
    /// A link (or joint) index outside `0..n`.
    #[error("{arg}: expected a link index in 0..={max}, got {got}")]
    LinkOutOfRange {
        arg: &'static str,
        got: i64,
        max: usize,
    },
    /// An argument that is well-formed but inconsistent with another one or with the model.
    #[error("{arg}: {reason}")]
    Invalid { arg: &'static str, reason: String },
    /// The momentum-residual reaction strategy would make the discrete loop unstable
    /// (`docs/reaction.md`: `K_I dt (1 + a λ_max(M K_C) / (2 − a)) < 2` over the workspace, a
    /// the reaction filter's coefficient, 1 without a filter).
    #[error(
        "kc: the reaction strategy with the momentum residual is unstable: \
         max(K_I) dt (1 + a max_q λ_max(M(q) K_C) / (2 − a)) = {value:.4} must be < 2 \
         (a: the reaction filter's coefficient, 1 without a filter); \
         the largest stable uniform K_C is {max_stable_kc:.4} (80 % of it: {recommended_kc:.4})"
    )]
    UnstableReaction {
        value: f64,
        max_stable_kc: f64,
        recommended_kc: f64,
    },
    /// A matrix that must be invertible (e.g. the mass matrix in forward dynamics) is not.
    #[error("{what}: matrix is singular or not positive definite")]
    Singular { what: &'static str },
    /// A finite input so large that the result is not finite: `arg` is the input of largest
    /// magnitude among those the result depends on.
    #[error("{arg}: too large: {what} overflows (|{arg}| up to {magnitude:e})")]
    Overflow {
        arg: &'static str,
        what: &'static str,
        magnitude: f64,
    },
    /// A run whose state became non-finite over one period although every input was finite:
    /// `arg` is what was applied over it (the force, the controller's torque).
    #[error("{arg}: {reason}")]
    Diverged { arg: &'static str, reason: String },
    /// One row of a T×m argument (a torque or force log) is refused: `reason` says why.
    #[error("{arg}[{row}]: {reason}")]
    Row {
        arg: &'static str,
        row: usize,
        reason: String,
    },
    /// NaN or infinity in a T×m argument, at (row, column).
    #[error("{arg}[{row}, {col}]: must be finite, got {value:?}")]
    NotFiniteAt {
        arg: &'static str,
        row: usize,
        col: usize,
        value: f64,
    },
    /// A long run stopped by its caller (a signal) after `completed` ticks: the state is that
    /// of the last completed tick.
    #[error("interrupted after {completed} ticks")]
    Interrupted { completed: usize },
    /// A size above its documented cap, or a buffer that cannot be allocated: `reason` states
    /// the size asked and the limit.
    #[error("{arg}: {reason}")]
    TooLarge { arg: &'static str, reason: String },
}

impl Error {
    /// The argument the error blames (`"q"`, `"masses"`, `"kc"`), without an index; None when
    /// it blames no argument (a singular matrix, an interruption).
    pub fn arg(&self) -> Option<&'static str> {
        match self {
            Self::Length { arg, .. }
            | Self::PerJointLength { arg, .. }
            | Self::Empty { arg }
            | Self::LinkOutOfRange { arg, .. }
            | Self::Invalid { arg, .. }
            | Self::Overflow { arg, .. }
            | Self::Diverged { arg, .. }
            | Self::Row { arg, .. }
            | Self::NotFiniteAt { arg, .. }
            | Self::TooLarge { arg, .. } => Some(arg),
            Self::NotFinite { arg, .. }
            | Self::NotPositive { arg, .. }
            | Self::OutOfRange { arg, .. } => Some(arg.name),
            Self::UnstableReaction { .. } => Some("kc"),
            Self::Singular { .. } | Self::Interrupted { .. } => None,
        }
    }

    /// The element of [`Error::arg`] at fault: the index of a vector's entry, or the row of a
    /// T×m log.
    pub fn index(&self) -> Option<usize> {
        match self {
            Self::NotFinite { arg, .. }
            | Self::NotPositive { arg, .. }
            | Self::OutOfRange { arg, .. } => arg.index,
            Self::Row { row, .. } | Self::NotFiniteAt { row, .. } => Some(*row),
            _ => None,
        }
    }

    /// The offending value, when the error has one (a link index as a float).
    pub fn value(&self) -> Option<f64> {
        match self {
            Self::NotFinite { value, .. }
            | Self::NotPositive { value, .. }
            | Self::OutOfRange { value, .. }
            | Self::NotFiniteAt { value, .. } => Some(*value),
            Self::LinkOutOfRange { got, .. } => Some(*got as f64),
            _ => None,
        }
    }
}

/// Result alias used across the crate.
pub type Result<T> = std::result::Result<T, Error>;

/// The most links an arm may have (`docs/errors.md`): the explicit mass matrix and its
/// Cholesky factor (n² values) live in every workspace, and the reaction's stability bound is
/// an n×n eigenvalue problem; 1000 links keep both at 8 MB and about a second.
pub const MAX_LINKS: usize = 1000;

/// The largest buffer (bytes) the core allocates for a count given by the caller (the log of a
/// closed-loop run or of `Plant::run`, a sampled trajectory): 4 GiB. Larger requests are
/// refused before anything is allocated; a request below it that the allocator cannot serve is
/// refused too (fallible allocation), never an abort.
pub const MAX_BUFFER_BYTES: usize = if (usize::MAX as u64) < (1u64 << 32) {
    usize::MAX
} else {
    (1u64 << 32) as usize
};

/// Whether every element is finite: one branch-free pass (`x − x` is 0 for a finite x and NaN
/// otherwise, and NaN survives the sum).
#[inline(always)]
#[allow(clippy::eq_op)] // `x - x` is the test itself
pub fn all_finite(values: &[f64]) -> bool {
    values.iter().fold(0.0, |acc, &x| acc + (x - x)) == 0.0
}

/// `Ok` when `out` is finite; otherwise [`Error::Overflow`] blaming the input of largest
/// magnitude among `inputs` (what a finite but absurd argument makes overflow).
pub fn check_overflow(
    what: &'static str,
    out: &[f64],
    inputs: &[(&'static str, &[f64])],
) -> Result<()> {
    check_overflow_of_state(what, out, &[], inputs)
}

/// [`check_overflow`] for a result that also depends on joint angles `angles` (q, q_d, ...):
/// an angle enters only through sines and cosines of the absolute link angles, so it is blamed
/// only when the sum of the angles itself overflows; otherwise the largest of `inputs` is.
pub fn check_overflow_of_state(
    what: &'static str,
    out: &[f64],
    angles: &[(&'static str, &[f64])],
    inputs: &[(&'static str, &[f64])],
) -> Result<()> {
    if all_finite(out) {
        return Ok(());
    }
    let magnitude = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let overflowing_angles = angles
        .iter()
        .find(|(_, v)| !v.iter().map(|x| x.abs()).sum::<f64>().is_finite());
    let largest = |list: &[(&'static str, &[f64])]| {
        list.iter().map(|(name, v)| (*name, magnitude(v))).fold(
            None,
            |best: Option<(&'static str, f64)>, cur| match best {
                Some(b) if b.1 >= cur.1 => Some(b),
                _ => Some(cur),
            },
        )
    };
    let (arg, mag) = overflowing_angles
        .map(|(name, v)| (*name, magnitude(v)))
        .or_else(|| largest(inputs))
        .or_else(|| largest(angles))
        .unwrap_or(("input", 0.0));
    Err(Error::Overflow {
        arg,
        what,
        magnitude: mag,
    })
}

/// Checks a number of links (or joints) against [`MAX_LINKS`].
pub fn check_links(arg: &'static str, n: usize) -> Result<()> {
    if n <= MAX_LINKS {
        Ok(())
    } else {
        Err(Error::TooLarge {
            arg,
            reason: format!("{n} links asked, the limit is {MAX_LINKS}"),
        })
    }
}

/// A zeroed buffer of `len` values of `T`, refused (not aborted) when it is larger than
/// [`MAX_BUFFER_BYTES`] or the allocator cannot serve it. `what` says what it is for.
pub fn try_buffer<T: Clone + Default>(arg: &'static str, what: &str, len: usize) -> Result<Vec<T>> {
    let mut v = try_capacity(arg, what, len)?;
    v.resize(len, T::default());
    Ok(v)
}

/// An empty vector with room for `len` values of `T` (see [`try_buffer`]).
pub fn try_capacity<T>(arg: &'static str, what: &str, len: usize) -> Result<Vec<T>> {
    let bytes = len.checked_mul(std::mem::size_of::<T>().max(1));
    match bytes {
        Some(b) if b <= MAX_BUFFER_BYTES => {
            let mut v = Vec::new();
            v.try_reserve_exact(len).map_err(|_| Error::TooLarge {
                arg,
                reason: format!("{what}: {b} bytes asked, which cannot be allocated"),
            })?;
            Ok(v)
        }
        _ => Err(Error::TooLarge {
            arg,
            reason: format!(
                "{what}: {} bytes asked, the limit is {MAX_BUFFER_BYTES} bytes",
                bytes.map_or_else(|| format!("more than {}", usize::MAX), |b| b.to_string())
            ),
        }),
    }
}

/// Checks that `values` has exactly `expected` elements.
pub fn check_len(arg: &'static str, values: &[f64], expected: usize) -> Result<()> {
    if values.len() == expected {
        Ok(())
    } else {
        Err(Error::Length {
            arg,
            expected,
            got: values.len(),
        })
    }
}

/// Checks that every element is finite.
pub fn check_finite(arg: &'static str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(Error::NotFinite {
            arg: if values.len() == 1 {
                Arg::new(arg)
            } else {
                Arg::at(arg, i)
            },
            value: values[i],
        }),
    }
}

/// Checks that every element of a row-major T×`cols` array is finite, naming (row, column).
pub fn check_finite_rows(arg: &'static str, values: &[f64], cols: usize) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(Error::NotFiniteAt {
            arg,
            row: i / cols.max(1),
            col: i % cols.max(1),
            value: values[i],
        }),
    }
}

/// Checks length and finiteness: the usual validation of a state vector.
pub fn check_vec(arg: &'static str, values: &[f64], expected: usize) -> Result<()> {
    check_len(arg, values, expected)?;
    check_finite(arg, values)
}

/// Checks that a scalar is finite and strictly positive.
pub fn check_positive_scalar(arg: &'static str, value: f64) -> Result<()> {
    if !value.is_finite() {
        return Err(Error::NotFinite {
            arg: Arg::new(arg),
            value,
        });
    }
    if value > 0.0 {
        Ok(())
    } else {
        Err(Error::NotPositive {
            arg: Arg::new(arg),
            value,
        })
    }
}

/// Checks that every element is finite and strictly positive.
pub fn check_positive(arg: &'static str, values: &[f64]) -> Result<()> {
    check_finite(arg, values)?;
    match values.iter().position(|&v| v <= 0.0) {
        None => Ok(()),
        Some(i) => Err(Error::NotPositive {
            arg: if values.len() == 1 {
                Arg::new(arg)
            } else {
                Arg::at(arg, i)
            },
            value: values[i],
        }),
    }
}

/// Checks that every element is `> 0`, allowing `+inf` (a limit that never binds). NaN and
/// `−inf` are refused.
pub fn check_positive_limit(arg: &'static str, values: &[f64]) -> Result<()> {
    let at = |i: usize| {
        if values.len() == 1 {
            Arg::new(arg)
        } else {
            Arg::at(arg, i)
        }
    };
    if let Some(i) = values.iter().position(|v| v.is_nan()) {
        return Err(Error::NotFinite {
            arg: at(i),
            value: values[i],
        });
    }
    match values.iter().position(|&v| !(v > 0.0)) {
        None => Ok(()),
        Some(i) => Err(Error::NotPositive {
            arg: at(i),
            value: values[i],
        }),
    }
}

/// Checks that every element is finite and `>= 0`.
pub fn check_non_negative(arg: &'static str, values: &[f64]) -> Result<()> {
    check_finite(arg, values)?;
    match values.iter().position(|&v| v < 0.0) {
        None => Ok(()),
        Some(i) => Err(Error::OutOfRange {
            arg: if values.len() == 1 {
                Arg::new(arg)
            } else {
                Arg::at(arg, i)
            },
            value: values[i],
            min: 0.0,
            max: f64::INFINITY,
        }),
    }
}

/// A gain or threshold given as one value for every joint or one value per joint.
/// Expands it to `n` values after checking it.
pub fn expand_per_joint(arg: &'static str, values: &[f64], n: usize) -> Result<Vec<f64>> {
    match values.len() {
        1 => Ok(vec![values[0]; n]),
        len if len == n => Ok(values.to_vec()),
        got => Err(Error::PerJointLength { arg, n, got }),
    }
}

/// Checks a link index against an arm of `n` links.
pub fn check_link(arg: &'static str, link: i64, n: usize) -> Result<usize> {
    if link >= 0 && (link as usize) < n {
        Ok(link as usize)
    } else {
        Err(Error::LinkOutOfRange {
            arg,
            got: link,
            max: n - 1,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_the_argument() {
        assert_eq!(
            check_len("q", &[0.0; 3], 2).unwrap_err().to_string(),
            "q: expected 2 values, got 3"
        );
        assert_eq!(
            check_positive("masses", &[1.0, -1.0])
                .unwrap_err()
                .to_string(),
            "masses[1]: must be > 0, got -1.0"
        );
        assert_eq!(
            check_finite("qd", &[0.0, f64::NAN])
                .unwrap_err()
                .to_string(),
            "qd[1]: must be finite, got NaN"
        );
        assert_eq!(
            check_link("link", 2, 2).unwrap_err().to_string(),
            "link: expected a link index in 0..=1, got 2"
        );
    }

    #[test]
    fn structure_names_the_argument_the_element_and_the_value() {
        let e = check_positive("masses", &[1.0, -1.0]).unwrap_err();
        assert_eq!(
            (e.arg(), e.index(), e.value()),
            (Some("masses"), Some(1), Some(-1.0))
        );
        let e = check_len("q", &[0.0; 3], 2).unwrap_err();
        assert_eq!((e.arg(), e.index(), e.value()), (Some("q"), None, None));
        let e = check_finite_rows("tau", &[0.0, 0.0, 0.0, f64::NAN], 2).unwrap_err();
        assert_eq!((e.arg(), e.index()), (Some("tau"), Some(1)));
        let e = check_link("link", 5, 2).unwrap_err();
        assert_eq!((e.arg(), e.value()), (Some("link"), Some(5.0)));
        let e = Error::Singular {
            what: "mass matrix",
        };
        assert_eq!((e.arg(), e.index(), e.value()), (None, None, None));
    }
}
