//! The planar arm model: validated parameters and the constants the dynamics are built from.
//!
//! In absolute link angles `theta_a = q_0 + ... + q_a` the kinetic energy of a planar chain is
//! `T = ½ Σ_ab θ̇_a θ̇_b [δ_ab I_a + D_ab cos(θ_a − θ_b)]` with a **constant** symmetric matrix
//! `D_ab = Σ_{k ≥ max(a,b)} m_k λ_ka λ_kb` (`λ_ka = l_a` for a < k, `c_k` for a = k). It has the
//! structure `D_ab = l_min(a,b) G_max(a,b)` off the diagonal, with `G_a = m_a c_a + l_a Σ_{k>a} m_k`
//! (the same `G` as in the gravity torque), which is what makes every product with `M` or `C`
//! O(n) and the explicit matrices O(n²) (see `model/planar.rs` and `docs/dynamics.md`).
//!
//! The drives (optional, [`PlanarArm::with_drives`]) add a constant term: the motor of joint j,
//! of rotor inertia `I_r,j` behind a gear ratio `N_j` and mounted on link j − 1 (joint 0's on
//! the base), has the kinetic energy `½ I_r,j (θ̇_{j−1} + N_j q̇_j)²`, a constant quadratic form
//! in θ̇ that adds to `M^θ` only (`docs/dynamics.md#the-drives`).
//!
//! The arm picks, once, the compiled specialisation for its number of links (`specialise.rs`);
//! everything built from an arm (workspace, controller, plant, observer) takes the same one.

use crate::error::{Error, Result, check_len, check_positive};
use crate::model::planar::PlanarModel;
use crate::model::specialise::{for_size, specialised_enum};

type PlanarModelOf<D> = PlanarModel<D>;
specialised_enum! {
    /// The arm's model, compiled for its number of links.
    #[derive(Debug, Clone, PartialEq)]
    #[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
    pub(crate) enum SizedModel of PlanarModelOf
}

/// The motors of an arm, one per joint: the rotor inertia `I_r,j` (kg·m², about the rotor's
/// axis, parallel to the joint's) and the signed gear ratio `N_j` (the rotor turns `N_j q̇_j`
/// relative to its stator; negative for a gear that reverses the direction, such as one
/// external spur stage). The motor of joint j ≥ 1 rides on link j − 1, that of joint 0 on the
/// base.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Drives {
    pub rotor_inertia: Vec<f64>,
    pub gear_ratio: Vec<f64>,
}

impl Drives {
    /// The joint-space mass matrix of the rotors alone (row-major n×n, constant):
    /// `Σ_j I_r,j u_j u_jᵀ` with `u_j = N_j e_j + Σ_{k<j} e_k`.
    pub fn mass_matrix(&self) -> Vec<f64> {
        let n = self.rotor_inertia.len();
        let mut out = vec![0.0; n * n];
        for j in 0..n {
            let (ir, g) = (self.rotor_inertia[j], self.gear_ratio[j]);
            let u = |k: usize| {
                if k == j {
                    g
                } else if k < j {
                    1.0
                } else {
                    0.0
                }
            };
            for a in 0..=j {
                for b in 0..=j {
                    out[a * n + b] += ir * u(a) * u(b);
                }
            }
        }
        out
    }
}

/// A planar serial chain of `n` revolute joints (`docs/dynamics.md`). Immutable once built.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PlanarArm {
    lengths: Vec<f64>,
    masses: Vec<f64>,
    com: Vec<f64>,
    inertias: Vec<f64>,
    gravity: f64,
    /// The motors' rotor inertias and gear ratios; `None`: a rigid chain without drives.
    drives: Option<Drives>,
    /// The same parameters in the specialisation for `n` links, with the derived constants.
    pub(crate) model: SizedModel,
}

impl PlanarArm {
    /// Builds an arm from per-link parameters, all of length `n ≥ 1`:
    /// `lengths` (m, > 0), `masses` (kg, > 0), `com` (m, distance of the centre of mass from the
    /// joint along the link, in `[0, l]`), `inertias` (kg·m² about the centre of mass, > 0), and
    /// `gravity` (m/s², finite, acting along −y of the base frame; 0 for a horizontal arm).
    pub fn try_new(
        lengths: &[f64],
        masses: &[f64],
        com: &[f64],
        inertias: &[f64],
        gravity: f64,
    ) -> Result<Self> {
        let n = lengths.len();
        if n == 0 {
            return Err(Error::Empty { arg: "lengths" });
        }
        crate::error::check_links("lengths", n)?;
        check_positive("lengths", lengths)?;
        check_len("masses", masses, n)?;
        check_positive("masses", masses)?;
        check_len("com", com, n)?;
        crate::error::check_finite("com", com)?;
        for (i, (&c, &l)) in com.iter().zip(lengths).enumerate() {
            if !(0.0..=l).contains(&c) {
                return Err(Error::OutOfRange {
                    arg: crate::error::Arg::at("com", i),
                    value: c,
                    min: 0.0,
                    max: l,
                });
            }
        }
        check_len("inertias", inertias, n)?;
        check_positive("inertias", inertias)?;
        if !gravity.is_finite() {
            return Err(Error::NotFinite {
                arg: crate::error::Arg::new("gravity"),
                value: gravity,
            });
        }
        check_model_finite(lengths, masses, com, inertias, gravity)?;
        let model = for_size!(n, SizedModel, dim => {
            PlanarModel::new(dim, lengths, masses, com, inertias, gravity, None)
        });
        Ok(Self {
            lengths: lengths.to_vec(),
            masses: masses.to_vec(),
            com: com.to_vec(),
            inertias: inertias.to_vec(),
            gravity,
            drives: None,
            model,
        })
    }

    /// The same arm with motors: `rotor_inertia` (kg·m², ≥ 0, finite; `None`: zeros) and
    /// `gear_ratio` (signed, non-zero, finite; `None`: ones), each of length n (see
    /// [`Drives`]). Both `None` gives the arm without drives, whose every result is that of
    /// [`PlanarArm::try_new`] bit for bit.
    pub fn with_drives(
        mut self,
        rotor_inertia: Option<&[f64]>,
        gear_ratio: Option<&[f64]>,
    ) -> Result<Self> {
        let n = self.n();
        let drives = match (rotor_inertia, gear_ratio) {
            (None, None) => None,
            (ri, gr) => {
                let ri = match ri {
                    Some(v) => {
                        check_len("rotor_inertia", v, n)?;
                        crate::error::check_non_negative("rotor_inertia", v)?;
                        v.to_vec()
                    }
                    None => vec![0.0; n],
                };
                let gr = match gr {
                    Some(v) => {
                        check_len("gear_ratio", v, n)?;
                        crate::error::check_finite("gear_ratio", v)?;
                        if let Some(i) = v.iter().position(|&g| g == 0.0) {
                            return Err(Error::Invalid {
                                arg: "gear_ratio",
                                reason: format!(
                                    "gear_ratio[{i}] is 0: a gear ratio is non-zero (negative \
                                     for a gear that reverses the direction)"
                                ),
                            });
                        }
                        v.to_vec()
                    }
                    None => vec![1.0; n],
                };
                let bound: Vec<f64> = ri
                    .iter()
                    .zip(&gr)
                    .map(|(i, g)| i * (g.abs() + 1.0) * (g.abs() + 1.0))
                    .collect();
                crate::error::check_overflow(
                    "the rotors' mass matrix",
                    &[bound.iter().sum::<f64>()],
                    &[("rotor_inertia", &ri), ("gear_ratio", &gr)],
                )?;
                Some(Drives {
                    rotor_inertia: ri,
                    gear_ratio: gr,
                })
            }
        };
        self.model = for_size!(n, SizedModel, dim => {
            PlanarModel::new(dim, &self.lengths, &self.masses, &self.com, &self.inertias,
                self.gravity, drives.as_ref())
        });
        self.drives = drives;
        Ok(self)
    }

    /// The same arm without its drives (the rigid chain alone).
    pub fn without_drives(&self) -> Self {
        self.clone()
            .with_drives(None, None)
            .expect("an arm without drives is valid")
    }

    /// An arm of uniform rods: `com = l/2`, `I = m l²/12`.
    pub fn uniform_rods(lengths: &[f64], masses: &[f64], gravity: f64) -> Result<Self> {
        if lengths.is_empty() {
            return Err(Error::Empty { arg: "lengths" });
        }
        crate::error::check_links("lengths", lengths.len())?;
        check_positive("lengths", lengths)?;
        check_len("masses", masses, lengths.len())?;
        check_positive("masses", masses)?;
        let com: Vec<f64> = lengths.iter().map(|l| l / 2.0).collect();
        let inertias: Vec<f64> = lengths
            .iter()
            .zip(masses)
            .map(|(l, m)| m * l * l / 12.0)
            .collect();
        // A rod's inertia is derived: say which given value makes it overflow or vanish.
        if let Some(i) = inertias.iter().position(|&v| !(v.is_finite() && v > 0.0)) {
            let (l, m) = (lengths[i], masses[i]);
            let arg = if (l * l).is_finite() && l * l > 0.0 {
                "masses"
            } else {
                "lengths"
            };
            return Err(Error::Invalid {
                arg,
                reason: format!(
                    "the uniform rod {i} (l = {l:?} m, m = {m:?} kg) has the inertia m l²/12 = \
                     {:?} kg·m², not a positive finite number",
                    inertias[i]
                ),
            });
        }
        Self::try_new(lengths, masses, &com, &inertias, gravity)
    }

    /// The paper's robot (`docs/simulation.md`): two uniform rods, l = (0.5, 0.4) m, m = (8, 3) kg, horizontal plane.
    pub fn default_robot() -> Self {
        Self::uniform_rods(&[0.5, 0.4], &[8.0, 3.0], 0.0).expect("the default robot is valid")
    }

    /// Number of links (and joints).
    #[inline]
    pub fn n(&self) -> usize {
        self.lengths.len()
    }
    /// Link lengths (m).
    pub fn lengths(&self) -> &[f64] {
        &self.lengths
    }
    /// Link masses (kg).
    pub fn masses(&self) -> &[f64] {
        &self.masses
    }
    /// Centre-of-mass distances along each link from its joint (m).
    pub fn com(&self) -> &[f64] {
        &self.com
    }
    /// Link inertias about their centres of mass (kg·m²).
    pub fn inertias(&self) -> &[f64] {
        &self.inertias
    }
    /// Gravity along −y of the base frame (m/s²).
    pub fn gravity(&self) -> f64 {
        self.gravity
    }

    /// The motors, if the arm has any ([`PlanarArm::with_drives`]).
    pub fn drives(&self) -> Option<&Drives> {
        self.drives.as_ref()
    }
    /// Rotor inertias (kg·m²), `None` without drives.
    pub fn rotor_inertia(&self) -> Option<&[f64]> {
        self.drives.as_ref().map(|d| d.rotor_inertia.as_slice())
    }
    /// Gear ratios (signed), `None` without drives.
    pub fn gear_ratio(&self) -> Option<&[f64]> {
        self.drives.as_ref().map(|d| d.gear_ratio.as_slice())
    }

    /// Checks a state vector against this arm (length n, finite).
    pub fn check_state(&self, arg: &'static str, v: &[f64]) -> Result<()> {
        crate::error::check_vec(arg, v, self.n())
    }

    /// Checks a link index and a distance along that link (`0 ≤ d ≤ l_k`).
    pub fn check_point(&self, link: i64, distance: f64) -> Result<usize> {
        let k = crate::error::check_link("link", link, self.n())?;
        let l = self.lengths[k];
        if !distance.is_finite() {
            return Err(Error::NotFinite {
                arg: crate::error::Arg::new("distance"),
                value: distance,
            });
        }
        if !(0.0..=l).contains(&distance) {
            return Err(Error::OutOfRange {
                arg: crate::error::Arg::new("distance"),
                value: distance,
                min: 0.0,
                max: l,
            });
        }
        Ok(k)
    }
}

/// Refuses parameters that are finite but so large that the model's constants overflow: a
/// bound on every entry of M(q) (`Σ_a M^θ_aa + 2 Σ_{a<b} l_a G_b`, `docs/dynamics.md`) and the
/// largest gravity torque (`g Σ_a G_a`) must be finite.
fn check_model_finite(
    lengths: &[f64],
    masses: &[f64],
    com: &[f64],
    inertias: &[f64],
    gravity: f64,
) -> Result<()> {
    let n = lengths.len();
    let (mut tail, mut bound, mut g_sum) = (0.0, 0.0, 0.0);
    let mut g_coef = vec![0.0; n];
    for a in (0..n).rev() {
        g_coef[a] = masses[a] * com[a] + lengths[a] * tail;
        bound += inertias[a] + masses[a] * com[a] * com[a] + lengths[a] * lengths[a] * tail;
        g_sum += g_coef[a];
        tail += masses[a];
    }
    let mut prefix = 0.0;
    for b in 0..n {
        bound += 2.0 * prefix * g_coef[b];
        prefix += lengths[b];
    }
    crate::error::check_overflow(
        "the arm's mass matrix",
        &[bound, g_sum * gravity, tail, prefix],
        &[
            ("lengths", lengths),
            ("masses", masses),
            ("inertias", inertias),
            ("gravity", &[gravity]),
        ],
    )
}

impl Default for PlanarArm {
    fn default() -> Self {
        Self::default_robot()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_parameters() {
        let e = PlanarArm::try_new(&[0.5, 0.4], &[8.0, -1.0], &[0.25, 0.2], &[0.1, 0.1], 0.0)
            .unwrap_err();
        assert_eq!(e.to_string(), "masses[1]: must be > 0, got -1.0");
        let e = PlanarArm::try_new(&[0.5, 0.4], &[8.0, 1.0], &[0.25, 0.5], &[0.1, 0.1], 0.0)
            .unwrap_err();
        assert!(
            e.to_string().starts_with("com[1]: must be in [0.0, 0.4]"),
            "{e}"
        );
        let e = PlanarArm::try_new(&[], &[], &[], &[], 0.0).unwrap_err();
        assert!(e.to_string().starts_with("lengths:"));
        let e = PlanarArm::try_new(&[0.5], &[1.0], &[0.2], &[0.1], f64::NAN).unwrap_err();
        assert!(e.to_string().starts_with("gravity: must be finite"));
    }
}
