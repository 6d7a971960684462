//! The stability bound of the momentum-residual reaction (`docs/reaction.md`), in one place:
//! the largest eigenvalue of `M K_C` over the poses, the reaction filter's coefficient, the
//! check a configuration must pass and the largest stable uniform K_C it reports.

use nalgebra::{DMatrix, SymmetricEigen};

use crate::defaults::MOMENTUM_REACTION_KC_FRACTION;
use crate::error::{Error, Result};
use crate::model::arm::PlanarArm;

/// The coefficient a of the reaction filter at `reaction_filter` (1/s) and period `dt` (s):
/// `τ̄_k = τ̄_{k−1} + a (u_k − τ̄_{k−1})` with `a = 1 − exp(−reaction_filter · dt)`, the exact
/// discretization of a first-order low-pass for an input held over the period; 1 (no filter)
/// when `reaction_filter` is 0.
pub fn reaction_filter_coefficient(reaction_filter: f64, dt: f64) -> f64 {
    if reaction_filter > 0.0 {
        -(-reaction_filter * dt).exp_m1()
    } else {
        1.0
    }
}

/// The largest uniform K_C for which the momentum-residual reaction is stable at period `dt`
/// with observer gains `observer_gain` (1/s) and the reaction filter `reaction_filter` (1/s,
/// 0 = none): with κ = max K_I · dt and a the filter coefficient,
/// `(2 − κ)(2 − a) / (a κ max_q λ_max(M(q)))` (`docs/reaction.md`); without a filter
/// `(2/κ − 1) / max_q λ_max(M(q))`. Zero when the observer alone is at its limit. The maximum
/// over q is at the straight arm ([`max_eig_mass_kc`]).
pub fn max_stable_kc(arm: &PlanarArm, observer_gain: &[f64], dt: f64, reaction_filter: f64) -> f64 {
    let k_max = observer_gain.iter().fold(0.0f64, |a, &b| a.max(b));
    let lam = max_eig_mass_kc(arm, &vec![1.0; arm.n()]);
    let kappa = k_max * dt;
    let a = reaction_filter_coefficient(reaction_filter, dt);
    if a == 1.0 {
        return ((2.0 / kappa - 1.0) / lam).max(0.0);
    }
    ((2.0 - kappa) * (2.0 - a) / (a * kappa * lam)).max(0.0)
}

/// `max_q λ_max(M(q) K_C)`. It is attained at the straight arm, q = 0: in absolute angles
/// `xᵀ M x = wᵀ (diag(I) + D ∘ cos(θ_a − θ_b)) w` with `w = T x` and D ≥ 0 elementwise, so
/// `xᵀ M(q) x ≤ |x|ᵀ M(0) |x|` for every q (|w| ≤ T|x| elementwise), and likewise with
/// `K_C^{1/2}` on both sides (K_C diagonal, positive).
///
/// The rotors of drives with positive gear ratios add `Σ_j I_r,j (N_j x_j + w_{j−1})²`, whose
/// coefficients are non-negative too, so the same argument holds. A negative gear ratio breaks
/// it; then the bound is `λ_max` of the rigid chain at q = 0 plus that of the (constant) rotor
/// matrix (Weyl's inequality): safe, no longer exact.
pub fn max_eig_mass_kc(arm: &PlanarArm, kc: &[f64]) -> f64 {
    let n = arm.n();
    let scaled_max = |m: &[f64]| {
        let mut a = DMatrix::from_row_slice(n, n, m);
        for i in 0..n {
            for j in 0..n {
                a[(i, j)] *= (kc[i] * kc[j]).sqrt();
            }
        }
        SymmetricEigen::new(a).eigenvalues.max()
    };
    match arm.drives() {
        Some(d) if d.gear_ratio.iter().any(|&g| g < 0.0) => {
            let rigid = arm
                .without_drives()
                .mass_matrix(&vec![0.0; n])
                .expect("zeros are a valid state");
            scaled_max(&rigid) + scaled_max(&d.mass_matrix())
        }
        _ => scaled_max(
            &arm.mass_matrix(&vec![0.0; n])
                .expect("zeros are a valid state"),
        ),
    }
}

/// Checks the linearized stability of the momentum-residual reaction (`docs/reaction.md`):
/// with κ = max_i(k_i) dt, the filter coefficient a of `reaction_filter` (1/s; a = 1 without a
/// filter, [`reaction_filter_coefficient`]) and λ = max_q λ_max(M(q) K_C),
/// `κ (1 + a λ / (2 − a)) < 2`; without a filter this is `κ (1 + λ) < 2`. On failure the
/// error states the value, the largest stable uniform K_C, and 80 % of it.
pub fn check_momentum_reaction_stability(
    arm: &PlanarArm,
    observer_gain: &[f64],
    dt: f64,
    reaction_filter: f64,
    kc: &[f64],
) -> Result<()> {
    let k_max = observer_gain.iter().fold(0.0f64, |a, &b| a.max(b));
    let lam = max_eig_mass_kc(arm, kc);
    let a = reaction_filter_coefficient(reaction_filter, dt);
    let value = k_max * dt * (1.0 + a * lam / (2.0 - a));
    if value < 2.0 {
        return Ok(());
    }
    let max_stable = max_stable_kc(arm, observer_gain, dt, reaction_filter);
    Err(Error::UnstableReaction {
        value,
        max_stable_kc: max_stable,
        recommended_kc: MOMENTUM_REACTION_KC_FRACTION * max_stable,
    })
}
