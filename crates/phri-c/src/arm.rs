//! `PhriArm`: the planar arm model and its validated dynamics queries. The plain queries
//! allocate their scratch space (for set-up and analysis); the `_with` forms take a
//! caller-owned `PhriArmWorkspace`, made once, and allocate nothing (for a real-time thread).
//! An arm handle is never modified after creation, so it may be queried from several threads
//! at once (with one workspace per thread for the `_with` forms).

use phri_core::{PlanarArm, Workspace};

use crate::abi::{
    Failure, Header, Object, Output, PhriStatus, check_count, check_n, create, destroy, get, input,
    optional_input, place, with_mut, with_ref,
};

/// An opaque arm handle (see `phri_arm_new`).
#[repr(C)]
pub struct PhriArm {
    header: Header,
    pub(crate) inner: PlanarArm,
}

impl Object for PhriArm {
    const TAG: u64 = u64::from_le_bytes(*b"phriARM1");
    const NAME: &'static str = "PhriArm";
}

impl PhriArm {
    pub(crate) fn new(inner: PlanarArm) -> Self {
        Self {
            header: Header::new::<Self>(),
            inner,
        }
    }
}

/// Creates an arm of `n` links from per-link parameters, each an array of `n` values:
/// `lengths` (m, > 0), `masses` (kg, > 0), `com` (m, distance of the centre of mass from the
/// joint along the link, in [0, l]), `inertias` (kg·m² about the centre of mass, > 0), and
/// `gravity` (m/s², along −y of the base frame; 0 for a horizontal arm). Stores it in `*out`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_arm_new(
    lengths: *const f64,
    masses: *const f64,
    com: *const f64,
    inertias: *const f64,
    n: usize,
    gravity: f64,
    out: *mut *mut PhriArm,
) -> PhriStatus {
    unsafe {
        create(out, || {
            check_count("n", n)?;
            let arm = PlanarArm::try_new(
                input(lengths, n, "lengths")?,
                input(masses, n, "masses")?,
                input(com, n, "com")?,
                input(inertias, n, "inertias")?,
                gravity,
            )?;
            Ok(PhriArm::new(arm))
        })
    }
}

/// Creates an arm of `n` uniform rods (centre of mass mid-link, I = m l²/12) from `lengths`
/// (m) and `masses` (kg), each of `n` values, with `gravity` (m/s², along −y).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_arm_new_uniform_rods(
    lengths: *const f64,
    masses: *const f64,
    n: usize,
    gravity: f64,
    out: *mut *mut PhriArm,
) -> PhriStatus {
    unsafe {
        create(out, || {
            check_count("n", n)?;
            let arm = PlanarArm::uniform_rods(
                input(lengths, n, "lengths")?,
                input(masses, n, "masses")?,
                gravity,
            )?;
            Ok(PhriArm::new(arm))
        })
    }
}

/// Creates in `*out` a copy of `arm` with motors, one per joint (`n` = the arm's links):
/// `rotor_inertia` (kg·m², ≥ 0, the rotor about its axis) and `gear_ratio` (signed, non-zero:
/// the rotor turns `gear_ratio · q̇_j` relative to the link it is mounted on, link j − 1; the
/// base for joint 0), each `n` values or NULL (zeros, ones). Both NULL: the arm as it is, bit
/// for bit. Every model query, observer, controller, plant and estimator made from the new arm
/// includes the rotors' constant term in M.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_arm_with_drives(
    arm: *const PhriArm,
    rotor_inertia: *const f64,
    gear_ratio: *const f64,
    n: usize,
    out: *mut *mut PhriArm,
) -> PhriStatus {
    unsafe {
        create(out, || {
            let a = get(arm)?;
            check_n("n", n, a.inner.n())?;
            let ri = optional_input(rotor_inertia, n, "rotor_inertia")?;
            let gr = optional_input(gear_ratio, n, "gear_ratio")?;
            Ok(PhriArm::new(a.inner.clone().with_drives(ri, gr)?))
        })
    }
}

/// Creates phri's default robot: two uniform rods, l = (0.5, 0.4) m, m = (8, 3) kg, in the
/// horizontal plane.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_arm_new_default(out: *mut *mut PhriArm) -> PhriStatus {
    unsafe { create(out, || Ok(PhriArm::new(PlanarArm::default_robot()))) }
}

/// Destroys the arm in `*arm` and sets `*arm` to NULL (NULL: nothing). Controllers, plants,
/// observers and estimators made from it keep their own copy and stay valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_arm_destroy(arm: *mut *mut PhriArm) {
    unsafe { destroy(arm) }
}

/// The number of links.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_arm_n(arm: *const PhriArm, n: *mut usize) -> PhriStatus {
    unsafe {
        with_ref(arm, |a| {
            *place(n, "n")? = a.inner.n();
            Ok(())
        })
    }
}

/// The mass matrix M(q) (kg·m²) at `q` (rad, `n` values), row-major into `m` (`m_len` = n·n
/// values).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_arm_mass_matrix(
    arm: *const PhriArm,
    q: *const f64,
    n: usize,
    m: *mut f64,
    m_len: usize,
) -> PhriStatus {
    unsafe {
        with_ref(arm, |a| {
            let a = &a.inner;
            check_n("n", n, a.n())?;
            check_n("m_len", m_len, n * n)?;
            let q = input(q, n, "q")?;
            let out = Output::new(m, m_len, "m")?;
            out.write_finite(&a.mass_matrix(q)?, "m")
        })
    }
}

/// The gravity torque g(q) (N·m, `n` values) at `q` (rad, `n` values) into `g`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_arm_gravity_torque(
    arm: *const PhriArm,
    q: *const f64,
    n: usize,
    g: *mut f64,
) -> PhriStatus {
    unsafe {
        with_ref(arm, |a| {
            let a = &a.inner;
            check_n("n", n, a.n())?;
            let q = input(q, n, "q")?;
            let out = Output::new(g, n, "g")?;
            out.write_finite(&a.gravity_torque(q)?, "g")
        })
    }
}

/// Positions (m, base frame) of the base, every joint and the tip at `q` (rad, `n` values):
/// n + 1 rows of (x, y) into `xy` (`xy_len` = 2(n + 1) values).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_arm_joint_positions(
    arm: *const PhriArm,
    q: *const f64,
    n: usize,
    xy: *mut f64,
    xy_len: usize,
) -> PhriStatus {
    unsafe {
        with_ref(arm, |a| {
            let a = &a.inner;
            check_n("n", n, a.n())?;
            check_n("xy_len", xy_len, 2 * (n + 1))?;
            let q = input(q, n, "q")?;
            let out = Output::new(xy, xy_len, "xy")?;
            let rows = a.joint_positions(q)?;
            out.write_finite(rows.as_flattened(), "xy")
        })
    }
}

/// The point Jacobian (rows v_x, v_y, ω_z; columns above `link` are zero) of the point at
/// `distance` (m) along `link` at `q` (rad, `n` values): 3 × n row-major into `jac`
/// (`jac_len` = 3n values).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_arm_point_jacobian(
    arm: *const PhriArm,
    q: *const f64,
    n: usize,
    link: i64,
    distance: f64,
    jac: *mut f64,
    jac_len: usize,
) -> PhriStatus {
    unsafe {
        with_ref(arm, |a| {
            let a = &a.inner;
            check_n("n", n, a.n())?;
            check_n("jac_len", jac_len, 3 * n)?;
            let q = input(q, n, "q")?;
            let out = Output::new(jac, jac_len, "jac")?;
            out.write_finite(&a.point_jacobian(q, link, distance)?, "jac")
        })
    }
}

/// An opaque workspace for the arm queries of one arm size (see `phri_arm_workspace_new`).
#[repr(C)]
pub struct PhriArmWorkspace {
    header: Header,
    ws: Workspace,
    /// Results are computed here and copied out only when they are valid, so that a refused
    /// query writes nothing: n·n values, the largest result (at least 3n and 2(n + 1)).
    scratch: Vec<f64>,
}

impl Object for PhriArmWorkspace {
    const TAG: u64 = u64::from_le_bytes(*b"phriAWS1");
    const NAME: &'static str = "PhriArmWorkspace";
}

impl PhriArmWorkspace {
    /// The workspace's scratch and core workspace for `arm`, refused when it was made for an
    /// arm of another size.
    fn parts(
        &mut self,
        arm: &PlanarArm,
        len: usize,
    ) -> Result<(&mut Workspace, &mut [f64]), Failure> {
        arm.check_workspace(&self.ws)?;
        Ok((&mut self.ws, &mut self.scratch[..len]))
    }
}

/// Creates the scratch space of the arm queries for arms of `arm`'s size, so that the `_with`
/// queries (`phri_arm_mass_matrix_with`, ...) allocate nothing: create it at set-up, use it from
/// one thread at a time (one per thread), destroy it with `phri_arm_workspace_destroy`. It
/// serves every arm with the same number of links.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_arm_workspace_new(
    arm: *const PhriArm,
    out: *mut *mut PhriArmWorkspace,
) -> PhriStatus {
    unsafe {
        create(out, || {
            let a = &get(arm)?.inner;
            let n = a.n();
            let len = (n * n).max(3 * n).max(2 * (n + 1));
            Ok(PhriArmWorkspace {
                header: Header::new::<PhriArmWorkspace>(),
                ws: Workspace::new(a),
                scratch: phri_core::try_buffer("arm", "the workspace", len)?,
            })
        })
    }
}

/// Destroys the workspace in `*ws` and sets `*ws` to NULL (NULL: nothing).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_arm_workspace_destroy(ws: *mut *mut PhriArmWorkspace) {
    unsafe { destroy(ws) }
}

/// `phri_arm_mass_matrix` with the caller's workspace `ws` (made for an arm of this size):
/// the same checks and numbers, no allocation.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_arm_mass_matrix_with(
    arm: *const PhriArm,
    ws: *mut PhriArmWorkspace,
    q: *const f64,
    n: usize,
    m: *mut f64,
    m_len: usize,
) -> PhriStatus {
    unsafe {
        with_mut(ws, |w| {
            let a = &get(arm)?.inner;
            check_n("n", n, a.n())?;
            check_n("m_len", m_len, n * n)?;
            let q = input(q, n, "q")?;
            let out = Output::new(m, m_len, "m")?;
            let (ws, buf) = w.parts(a, m_len)?;
            a.mass_matrix_with(q, ws, buf)?;
            out.write_finite(buf, "m")
        })
    }
}

/// `phri_arm_gravity_torque` with the caller's workspace `ws`: no allocation.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_arm_gravity_torque_with(
    arm: *const PhriArm,
    ws: *mut PhriArmWorkspace,
    q: *const f64,
    n: usize,
    g: *mut f64,
) -> PhriStatus {
    unsafe {
        with_mut(ws, |w| {
            let a = &get(arm)?.inner;
            check_n("n", n, a.n())?;
            let q = input(q, n, "q")?;
            let out = Output::new(g, n, "g")?;
            let (ws, buf) = w.parts(a, n)?;
            a.gravity_torque_with(q, ws, buf)?;
            out.write_finite(buf, "g")
        })
    }
}

/// `phri_arm_joint_positions` with the caller's workspace `ws`: no allocation.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_arm_joint_positions_with(
    arm: *const PhriArm,
    ws: *mut PhriArmWorkspace,
    q: *const f64,
    n: usize,
    xy: *mut f64,
    xy_len: usize,
) -> PhriStatus {
    unsafe {
        with_mut(ws, |w| {
            let a = &get(arm)?.inner;
            check_n("n", n, a.n())?;
            check_n("xy_len", xy_len, 2 * (n + 1))?;
            let q = input(q, n, "q")?;
            let out = Output::new(xy, xy_len, "xy")?;
            let (ws, buf) = w.parts(a, xy_len)?;
            a.joint_positions_with(q, ws, buf)?;
            out.write_finite(buf, "xy")
        })
    }
}

/// `phri_arm_point_jacobian` with the caller's workspace `ws`: no allocation.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_arm_point_jacobian_with(
    arm: *const PhriArm,
    ws: *mut PhriArmWorkspace,
    q: *const f64,
    n: usize,
    link: i64,
    distance: f64,
    jac: *mut f64,
    jac_len: usize,
) -> PhriStatus {
    unsafe {
        with_mut(ws, |w| {
            let a = &get(arm)?.inner;
            check_n("n", n, a.n())?;
            check_n("jac_len", jac_len, 3 * n)?;
            let q = input(q, n, "q")?;
            let out = Output::new(jac, jac_len, "jac")?;
            let (ws, buf) = w.parts(a, jac_len)?;
            a.point_jacobian_with(q, link, distance, ws, buf)?;
            out.write_finite(buf, "jac")
        })
    }
}
