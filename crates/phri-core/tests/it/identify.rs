//! Identification of base parameters and friction from free motion on the exact plant, and the
//! exciting trajectory, the friction model and the input checks around them.

use phri_core::{
    FourierConfig, FourierTrajectory, IdentifyOptions, JointFriction, PlanarArm, Plant,
    TorqueSignal, VelocitySource, arm_from_base, base_parameters, fourier_trajectory, identify,
    zero_phase_velocity,
};

/// A log of `arm` tracking `traj` (computed torque with the true model and friction), with
/// `friction` acting on the joints: the plant runs `substeps` RK4 steps per sample with the
/// friction re-evaluated in each (continuous friction, held command). Returns (t, q, qd, tau).
fn free_motion_log(
    arm: &PlanarArm,
    friction: &JointFriction,
    traj: &FourierTrajectory,
    substeps: usize,
) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
    let n = arm.n();
    let dt = traj.dt;
    let mut plant = Plant::try_new(arm, dt / substeps as f64).unwrap();
    plant.set_state(&traj.q[..n], &traj.qd[..n]).unwrap();
    let steps = traj.t.len();
    let (mut q, mut qd, mut tau) = (Vec::new(), Vec::new(), Vec::new());
    let mut f = vec![0.0; n];
    let mut net = vec![0.0; n];
    for k in 0..steps {
        let span = k * n..(k + 1) * n;
        q.extend_from_slice(plant.q());
        qd.extend_from_slice(plant.qd());
        let mut a = traj.qdd[span.clone()].to_vec();
        for i in 0..n {
            let e = traj.q[span.start + i] - plant.q()[i];
            let ed = traj.qd[span.start + i] - plant.qd()[i];
            a[i] += 400.0 * e + 40.0 * ed;
        }
        let mut u = arm.inverse_dynamics(plant.q(), plant.qd(), &a).unwrap();
        let fd = friction.torque(plant.qd()).unwrap();
        for i in 0..n {
            u[i] += fd[i];
        }
        tau.extend_from_slice(&u);
        for _ in 0..substeps {
            friction.torque_into(plant.qd(), &mut f);
            for i in 0..n {
                net[i] = u[i] - f[i];
            }
            plant.step(&net, None).unwrap();
        }
    }
    (traj.t.clone(), q, qd, tau)
}

fn three_link(gravity: f64, masses: &[f64]) -> PlanarArm {
    PlanarArm::try_new(
        &[0.5, 0.4, 0.3],
        masses,
        &[0.22, 0.18, 0.12],
        &[0.15, 0.05, 0.012],
        gravity,
    )
    .unwrap()
}

fn trajectory(n: usize, seed: u64) -> FourierTrajectory {
    let mut cfg = FourierConfig::new(&[-1.2], &[1.2], &[2.0], &[12.0]);
    cfg.base_frequency = 0.2;
    cfg.candidates = 5;
    cfg.seed = seed;
    let lo = vec![-1.2; n];
    let hi = vec![1.2; n];
    cfg.position_min = lo;
    cfg.position_max = hi;
    fourier_trajectory(
        &PlanarArm::uniform_rods(&vec![0.4; n], &vec![1.0; n], 0.0).unwrap(),
        &cfg,
    )
    .unwrap()
}

fn max_rel_err(got: &[f64], want: &[f64]) -> f64 {
    got.iter()
        .zip(want)
        .map(|(g, w)| ((g - w) / w).abs())
        .fold(0.0, f64::max)
}

/// On the exact plant (no sensor noise, no pre-sliding) with a 3-link arm in gravity: every base
/// parameter, G_0 included, within 0.05 % of the truth, viscous and Coulomb friction within
/// 0.2 %, from a model arm whose masses are 30 % off.
#[test]
fn recovers_a_three_link_arm_in_gravity() {
    let truth = three_link(9.81, &[6.0, 2.5, 1.0]);
    let friction =
        JointFriction::try_new(3, &[0.4, 0.15, 0.05], &[0.6, 0.25, 0.1], &[0.02]).unwrap();
    let traj = trajectory(3, 2);
    let (t, q, qd, tau) = free_motion_log(&truth, &friction, &traj, 10);
    let model = three_link(9.81, &[7.8, 1.75, 1.3]);
    let r = identify(
        &model,
        &t,
        &q,
        Some(&qd),
        &tau,
        &IdentifyOptions::new(TorqueSignal::Held),
    )
    .unwrap();
    let want = base_parameters(&truth);
    assert_eq!(
        want.names,
        ["diag[0]", "diag[1]", "diag[2]", "G[0]", "G[1]", "G[2]"]
    );
    assert_eq!(r.base.names, want.names);
    let e = max_rel_err(&r.base.values, &want.values);
    assert!(
        e < 5e-4,
        "base: {:?} vs {:?} ({e:e})",
        r.base.values,
        want.values
    );
    let ef = max_rel_err(r.friction.viscous(), friction.viscous())
        .max(max_rel_err(r.friction.coulomb(), friction.coulomb()));
    assert!(
        ef < 2e-3,
        "friction {:?} {:?} ({ef:e})",
        r.friction.viscous(),
        r.friction.coulomb()
    );
    // Standard errors are positive and small next to the values; the fit is at the noise floor.
    for (v, s) in r.base.values.iter().zip(&r.base_std) {
        assert!(*s > 0.0 && *s < 1e-2 * v.abs(), "{v} ± {s}");
    }
    assert!(
        r.residual_rms.iter().all(|&x| x < 5e-3),
        "{:?}",
        r.residual_rms
    );
    assert!(r.condition_number > 1.0 && r.condition_number < 100.0);
    // The rebuilt arm has the identified dynamics: its base parameters are the identified ones.
    let back = base_parameters(&r.arm);
    assert!(max_rel_err(&back.values, &r.base.values) < 1e-12);
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
}

/// In a horizontal plane G_0 has no effect on the dynamics and is not estimated.
#[test]
fn horizontal_plane_leaves_out_g0() {
    let truth =
        PlanarArm::try_new(&[0.5, 0.4], &[7.0, 3.5], &[0.25, 0.2], &[0.16, 0.04], 0.0).unwrap();
    let friction = JointFriction::try_new(2, &[0.5, 0.1], &[0.5, 0.2], &[0.02]).unwrap();
    let traj = trajectory(2, 0);
    let (t, q, qd, tau) = free_motion_log(&truth, &friction, &traj, 10);
    let r = identify(
        &PlanarArm::default_robot(),
        &t,
        &q,
        Some(&qd),
        &tau,
        &IdentifyOptions::new(TorqueSignal::Held),
    )
    .unwrap();
    assert_eq!(r.base.names, ["diag[0]", "diag[1]", "G[1]"]);
    let e = max_rel_err(&r.base.values, &base_parameters(&truth).values);
    assert!(e < 5e-4, "{e:e}");
    // The same from the logged velocity (exact here).
    let mut opts = IdentifyOptions::new(TorqueSignal::Held);
    opts.velocity = VelocitySource::Measured;
    let m = identify(&PlanarArm::default_robot(), &t, &q, Some(&qd), &tau, &opts).unwrap();
    assert!(max_rel_err(&m.base.values, &base_parameters(&truth).values) < 5e-4);
}

/// The torque convention matters: a held torque read as sampled is off by half a period, which
/// at 100 Hz biases the viscous estimates; read as held it is right.
#[test]
fn the_torque_convention_matters_at_100_hz() {
    let truth = PlanarArm::default_robot();
    let friction = JointFriction::try_new(2, &[0.5, 0.1], &[0.5, 0.2], &[0.02]).unwrap();
    let mut cfg = FourierConfig::new(&[-1.2, 0.3], &[1.2, 2.4], &[2.0], &[12.0]);
    cfg.base_frequency = 0.2;
    cfg.candidates = 3;
    cfg.dt = 0.01;
    let traj = fourier_trajectory(&truth, &cfg).unwrap();
    let (t, q, qd, tau) = free_motion_log(&truth, &friction, &traj, 100);
    let mut held = IdentifyOptions::new(TorqueSignal::Held);
    held.cutoff_hz = 5.0;
    let good = identify(&truth, &t, &q, Some(&qd), &tau, &held).unwrap();
    let mut sampled = held.clone();
    sampled.torque = TorqueSignal::Sampled;
    let bad = identify(&truth, &t, &q, Some(&qd), &tau, &sampled).unwrap();
    let err = |r: &phri_core::Identification| max_rel_err(r.friction.viscous(), friction.viscous());
    assert!(err(&good) < 0.01, "held {:e}", err(&good));
    assert!(
        err(&bad) > 0.05,
        "sampled {:e} (held {:e})",
        err(&bad),
        err(&good)
    );
}

/// Irregular timestamps (periods from 0.6 to 1.4 ms) are resampled onto a uniform grid; a
/// sampled torque is interpolated, and the result is as good as from the regular log.
#[test]
fn irregular_sampling_is_resampled() {
    let truth = PlanarArm::default_robot();
    let friction = JointFriction::try_new(2, &[0.5, 0.1], &[0.5, 0.2], &[0.02]).unwrap();
    let mut cfg = FourierConfig::new(&[-1.2, 0.3], &[1.2, 2.4], &[2.0], &[12.0]);
    cfg.base_frequency = 0.2;
    cfg.candidates = 3;
    cfg.dt = 1e-4;
    let traj = fourier_trajectory(&truth, &cfg).unwrap();
    let (t, q, qd, tau) = free_motion_log(&truth, &friction, &traj, 1);
    // Keep samples 6 to 14 apart (deterministic pattern): a 0.6–1.4 ms irregular log.
    let mut keep = vec![0usize];
    let mut k = 0usize;
    let mut step = 0usize;
    while k + 14 < t.len() {
        k += 6 + (step * 7) % 9;
        step += 1;
        keep.push(k);
    }
    let pick = |x: &[f64], w: usize| -> Vec<f64> {
        keep.iter()
            .flat_map(|&j| x[j * w..(j + 1) * w].to_vec())
            .collect()
    };
    let (ti, qi, qdi, taui) = (pick(&t, 1), pick(&q, 2), pick(&qd, 2), pick(&tau, 2));
    let r = identify(
        &truth,
        &ti,
        &qi,
        Some(&qdi),
        &taui,
        &IdentifyOptions::new(TorqueSignal::Sampled),
    )
    .unwrap();
    assert!(r.resampled);
    let e = max_rel_err(&r.base.values, &base_parameters(&truth).values);
    assert!(e < 2e-3, "base {e:e}");
    let ef = max_rel_err(r.friction.viscous(), friction.viscous())
        .max(max_rel_err(r.friction.coulomb(), friction.coulomb()));
    assert!(ef < 1e-2, "friction {ef:e}");
    // The velocity of a resampled log comes back at the log's own times.
    let v = zero_phase_velocity(&ti, &qi, 2, 10.0, 4).unwrap();
    let mid = keep.len() / 2;
    for i in 0..2 {
        let (got, want) = (v[mid * 2 + i], qdi[mid * 2 + i]);
        assert!(
            (got - want).abs() < 1e-3 * (1.0 + want.abs()),
            "{got} vs {want}"
        );
    }
}

/// With the Stribeck velocity fixed, the static level is linear too and is identified.
#[test]
fn identifies_the_static_level_at_a_fixed_stribeck_velocity() {
    let truth = PlanarArm::default_robot();
    let friction = JointFriction::try_new(2, &[0.5, 0.1], &[0.5, 0.2], &[0.02])
        .unwrap()
        .with_stribeck(&[0.8, 0.3], &[0.3])
        .unwrap();
    let traj = trajectory(2, 4);
    let (t, q, qd, tau) = free_motion_log(&truth, &friction, &traj, 10);
    let mut opts = IdentifyOptions::new(TorqueSignal::Held);
    opts.stribeck_velocity = Some(vec![0.3]);
    opts.min_speed = 0.02;
    let r = identify(&truth, &t, &q, Some(&qd), &tau, &opts).unwrap();
    assert_eq!(r.friction_names[4..], ["static[0]", "static[1]"]);
    let fs = r.friction.static_level().unwrap();
    assert!(max_rel_err(fs, &[0.8, 0.3]) < 0.02, "{fs:?}");
    assert!(max_rel_err(r.friction.coulomb(), &[0.5, 0.2]) < 0.02);
    assert_eq!(r.friction.stribeck_velocity().unwrap(), [0.3, 0.3]);
    // A Stribeck velocity far below min_speed leaves the static level unexcited: refused.
    opts.stribeck_velocity = Some(vec![0.01]);
    opts.min_speed = 0.1;
    let e = identify(&truth, &t, &q, Some(&qd), &tau, &opts)
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("stribeck_velocity: static[0] is not excited"),
        "{e}"
    );
}

/// The physical arm: exact for the true masses; refused with the link named when the given
/// masses cannot produce the base parameters; scaled when the model's masses cannot.
#[test]
fn rebuilds_a_physical_arm() {
    let truth = three_link(9.81, &[6.0, 2.5, 1.0]);
    let base = base_parameters(&truth);
    let back = arm_from_base(&truth, &base.values, truth.masses()).unwrap();
    for (a, b) in back
        .com()
        .iter()
        .chain(back.inertias())
        .zip(truth.com().iter().chain(truth.inertias()))
    {
        assert!((a - b).abs() < 1e-12);
    }
    let e = arm_from_base(&truth, &base.values, &[6.0, 2.5, 0.5])
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("masses: no arm with masses [6.0, 2.5, 0.5] kg"),
        "{e}"
    );
    assert!(e.contains("link 2"), "{e}");

    // A lighter real arm than the model (20 % less mass and inertia): the model's masses give a
    // negative inertia on link 0, so identify scales them and says so.
    let model = PlanarArm::default_robot();
    let light = PlanarArm::try_new(
        model.lengths(),
        &[6.4, 2.4],
        model.com(),
        &[0.8 * model.inertias()[0], 0.8 * model.inertias()[1]],
        0.0,
    )
    .unwrap();
    assert!(arm_from_base(&model, &base_parameters(&light).values, model.masses()).is_err());
    let friction = JointFriction::try_new(2, &[0.5, 0.1], &[0.5, 0.2], &[0.02]).unwrap();
    let (t, q, qd, tau) = free_motion_log(&light, &friction, &trajectory(2, 0), 10);
    let r = identify(
        &model,
        &t,
        &q,
        Some(&qd),
        &tau,
        &IdentifyOptions::new(TorqueSignal::Held),
    )
    .unwrap();
    assert!(r.mass_scale < 1.0, "{}", r.mass_scale);
    assert!(
        r.warnings.iter().any(|w| w.contains("scaled by")),
        "{:?}",
        r.warnings
    );
    assert!(max_rel_err(&base_parameters(&r.arm).values, &r.base.values) < 1e-12);
    // Exactly the masses asked for, or a refusal naming them.
    let mut opts = IdentifyOptions::new(TorqueSignal::Held);
    opts.masses = Some(vec![8.0, 3.0]);
    let e = identify(&model, &t, &q, Some(&qd), &tau, &opts)
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("masses: no arm with masses [8.0, 3.0] kg"),
        "{e}"
    );
    opts.masses = Some(vec![6.4, 2.4]);
    let exact = identify(&model, &t, &q, Some(&qd), &tau, &opts).unwrap();
    assert_eq!(exact.arm.masses(), [6.4, 2.4]);
}

/// Every bad input is refused with a message naming the argument, and nothing panics.
#[test]
fn refuses_bad_logs_and_options() {
    let arm = PlanarArm::default_robot();
    let friction = JointFriction::none(2).unwrap();
    let (t, q, qd, tau) = free_motion_log(&arm, &friction, &trajectory(2, 0), 1);
    let held = IdentifyOptions::new(TorqueSignal::Held);
    let err = |t: &[f64], q: &[f64], qd: Option<&[f64]>, tau: &[f64], o: &IdentifyOptions| {
        identify(&arm, t, q, qd, tau, o).unwrap_err().to_string()
    };
    assert!(err(&t, &q[..q.len() - 2], Some(&qd), &tau, &held).starts_with("q: expected a T×2"));
    assert!(err(&t, &q, Some(&qd[2..]), &tau, &held).starts_with("qd: expected a T×2"));
    let mut bad_t = t.clone();
    bad_t[100] = bad_t[99];
    assert_eq!(
        err(&bad_t, &q, Some(&qd), &tau, &held),
        format!(
            "t: must be strictly increasing: t[100] = {} after t[99] = {}",
            t[99], t[99]
        )
    );
    let mut gap_t = t.clone();
    gap_t.iter_mut().skip(500).for_each(|x| *x += 1.0);
    assert!(err(&gap_t, &q, Some(&qd), &tau, &held).starts_with("t: a gap of"));
    let mut nan_q = q.clone();
    nan_q[7] = f64::NAN;
    assert_eq!(
        err(&t, &nan_q, Some(&qd), &tau, &held),
        "q[7]: must be finite, got NaN"
    );
    assert!(
        err(&t[..300], &q[..600], None, &tau[..600], &held).starts_with("t: the log is too short")
    );
    let mut measured = held.clone();
    measured.velocity = VelocitySource::Measured;
    assert_eq!(
        err(&t, &q, None, &tau, &measured),
        "qd: required with velocity = \"measured\""
    );
    let mut o = held.clone();
    o.cutoff_hz = 600.0;
    assert!(err(&t, &q, None, &tau, &o).starts_with("cutoff_hz: must be in [0.0, 500"));
    o = held.clone();
    o.filter_order = 3;
    assert!(err(&t, &q, None, &tau, &o).starts_with("filter_order: expected an even order"));
    o = held.clone();
    o.decimation = Some(0);
    assert!(err(&t, &q, None, &tau, &o).starts_with("decimation:"));
    o = held.clone();
    o.smoothing_velocity = vec![0.02, 0.0];
    assert!(err(&t, &q, None, &tau, &o).starts_with("smoothing_velocity[1]: must be > 0"));
    // A joint that never moves: its parameters are not excited.
    let still: Vec<f64> = q.chunks(2).flat_map(|r| [r[0], 0.4]).collect();
    let e = err(&t, &still, None, &tau, &held);
    assert!(e.starts_with("q: the log does not excite"), "{e}");
    assert!(
        phri_core::TorqueSignal::from_name("measured")
            .unwrap_err()
            .to_string()
            .starts_with("torque: expected \"held\" or \"sampled\"")
    );
}

/// A single link (a pendulum in gravity): diag_0 and G_0, and its friction.
#[test]
fn identifies_a_pendulum() {
    let truth = PlanarArm::try_new(&[0.6], &[2.0], &[0.35], &[0.07], 9.81).unwrap();
    let friction = JointFriction::try_new(1, &[0.3], &[0.4], &[0.02]).unwrap();
    let (t, q, qd, tau) = free_motion_log(&truth, &friction, &trajectory(1, 3), 10);
    let model = PlanarArm::uniform_rods(&[0.6], &[1.5], 9.81).unwrap();
    let r = identify(
        &model,
        &t,
        &q,
        Some(&qd),
        &tau,
        &IdentifyOptions::new(TorqueSignal::Held),
    )
    .unwrap();
    assert_eq!(r.base.names, ["diag[0]", "G[0]"]);
    assert!(max_rel_err(&r.base.values, &base_parameters(&truth).values) < 5e-4);
    assert!(max_rel_err(r.friction.viscous(), &[0.3]) < 2e-3);
    assert!(max_rel_err(r.friction.coulomb(), &[0.4]) < 2e-3);
    // With the model's 1.5 kg, c = G/m = 0.467 m and I = diag − m c² = −0.012 kg·m²: no arm.
    // The mass is scaled up until the inertia is positive, and the dynamics are unchanged.
    assert!(r.mass_scale > 1.0, "{}", r.mass_scale);
    assert!(r.arm.inertias()[0] > 0.0);
    assert!(max_rel_err(&base_parameters(&r.arm).values, &r.base.values) < 1e-12);
}
