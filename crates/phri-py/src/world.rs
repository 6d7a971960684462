//! The simulated world's per-tick glue (`phri-world`) for `phri.sim`: joint friction, encoder,
//! velocity estimate, motors, and the world around pymunk's Chipmunk space. Private classes
//! (`phri._core._Sim*`): `phri.sim` builds them from a validated scenario.

use numpy::{
    PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2,
    PyUntypedArrayMethods,
};
use phri_world::chipmunk::{Chipmunk, FUNCTIONS};
use phri_world::{
    Encoder, Friction, Hand, HandMode, HandParams, LuGre, Motor, Velocity, World, controller_row,
};
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use crate::conv::{read_vec, read_vec_into};
use crate::errors::{IntoPyResult, PhriError};

fn check_len(name: &str, v: &[f64], n: usize) -> PyResult<()> {
    if v.len() == n {
        Ok(())
    } else {
        Err(crate::errors::shape_error(
            name,
            format!("{name}: expected {n} values, got {}", v.len()),
        ))
    }
}

/// A `ticks × n` float64 array as one row-major block, or empty for None.
fn read_block(
    block: Option<PyReadonlyArray2<'_, f64>>,
    name: &str,
    n: usize,
) -> PyResult<Vec<f64>> {
    let Some(block) = block else {
        return Ok(Vec::new());
    };
    if block.shape()[1] != n {
        return Err(crate::errors::shape_error(
            name,
            format!("{name}: expected {n} columns, got {}", block.shape()[1]),
        ));
    }
    Ok(block.as_array().iter().copied().collect())
}

#[doc = doc!(_SimFriction)]
#[pyclass(name = "_SimFriction", module = "phri._core")]
#[derive(Clone)]
pub struct PySimFriction {
    inner: Friction,
    n: usize,
}

#[pymethods]
impl PySimFriction {
    #[doc = doc!(_SimFriction.none)]
    #[staticmethod]
    fn none(n: usize) -> Self {
        Self {
            inner: Friction::None,
            n,
        }
    }

    #[doc = doc!(_SimFriction.viscous_coulomb)]
    #[staticmethod]
    fn viscous_coulomb(
        viscous: &Bound<'_, PyAny>,
        coulomb: &Bound<'_, PyAny>,
        smoothing_velocity: f64,
    ) -> PyResult<Self> {
        let viscous = read_vec(viscous, "viscous")?;
        let n = viscous.len();
        let coulomb = read_vec(coulomb, "coulomb")?;
        check_len("coulomb", &coulomb, n)?;
        Ok(Self {
            inner: Friction::ViscousCoulomb {
                viscous,
                coulomb,
                smoothing_velocity,
            },
            n,
        })
    }

    #[doc = doc!(_SimFriction.lugre)]
    #[staticmethod]
    fn lugre(
        coulomb: &Bound<'_, PyAny>,
        stiction: &Bound<'_, PyAny>,
        stiffness: &Bound<'_, PyAny>,
        damping: &Bound<'_, PyAny>,
        viscous: &Bound<'_, PyAny>,
        stribeck_velocity: f64,
    ) -> PyResult<Self> {
        let coulomb = read_vec(coulomb, "coulomb")?;
        let n = coulomb.len();
        let read = |obj, name: &'static str| -> PyResult<Vec<f64>> {
            let v = read_vec(obj, name)?;
            check_len(name, &v, n)?;
            Ok(v)
        };
        let (stiction, stiffness) = (read(stiction, "stiction")?, read(stiffness, "stiffness")?);
        let (damping, viscous) = (read(damping, "damping")?, read(viscous, "viscous")?);
        Ok(Self {
            inner: Friction::LuGre(LuGre {
                coulomb,
                stiction,
                stiffness,
                damping,
                viscous,
                stribeck_velocity,
                z: vec![0.0; n],
            }),
            n,
        })
    }

    #[doc = doc!(_SimFriction.torques)]
    fn torques(&mut self, qd: &Bound<'_, PyAny>, h: f64) -> PyResult<Vec<f64>> {
        let mut v = vec![0.0; self.n];
        read_vec_into(qd, "qd", &mut v)?;
        let mut out = vec![0.0; self.n];
        self.inner.torques(&v, h, &mut out);
        Ok(out)
    }

    #[doc = doc!(_SimFriction.reset)]
    fn reset(&mut self) {
        self.inner.reset();
    }

    #[doc = doc!(_SimFriction.bristle_state)]
    #[getter]
    fn bristle_state(&self) -> Vec<f64> {
        self.inner.bristle_state().to_vec()
    }
}

#[doc = doc!(_SimEncoder)]
#[pyclass(name = "_SimEncoder", module = "phri._core")]
#[derive(Clone)]
pub struct PySimEncoder {
    inner: Encoder,
    n: usize,
}

#[pymethods]
impl PySimEncoder {
    #[new]
    fn new(n: usize, quantum: f64) -> Self {
        Self {
            inner: Encoder {
                quantum,
                jitter: Vec::new(),
            },
            n,
        }
    }

    #[doc = doc!(_SimEncoder.set_jitter)]
    #[pyo3(signature = (jitter = None))]
    fn set_jitter(&mut self, jitter: Option<PyReadonlyArray2<'_, f64>>) -> PyResult<()> {
        self.inner.jitter = read_block(jitter, "jitter", self.n)?;
        Ok(())
    }

    #[doc = doc!(_SimEncoder.measure)]
    fn measure(&self, tick: usize, q: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        let mut v = vec![0.0; self.n];
        read_vec_into(q, "q", &mut v)?;
        let mut out = vec![0.0; self.n];
        self.inner.measure(tick, &v, &mut out).py()?;
        Ok(out)
    }
}

#[doc = doc!(_SimVelocity)]
#[pyclass(name = "_SimVelocity", module = "phri._core")]
#[derive(Clone)]
pub struct PySimVelocity {
    inner: Velocity,
    n: usize,
}

#[pymethods]
impl PySimVelocity {
    #[doc = doc!(_SimVelocity.true_velocity)]
    #[staticmethod]
    fn true_velocity(n: usize) -> Self {
        Self {
            inner: Velocity::True,
            n,
        }
    }

    #[doc = doc!(_SimVelocity.tracking)]
    #[staticmethod]
    fn tracking(n: usize, a: f64, b: f64, dt: f64) -> Self {
        Self {
            inner: Velocity::Tracking {
                a,
                b,
                dt,
                theta: vec![0.0; n],
                omega: vec![0.0; n],
            },
            n,
        }
    }

    #[doc = doc!(_SimVelocity.lowpass)]
    #[staticmethod]
    fn lowpass(n: usize, alpha: f64, dt: f64) -> Self {
        Self {
            inner: Velocity::LowPass {
                alpha,
                dt,
                previous: vec![0.0; n],
                velocity: vec![0.0; n],
            },
            n,
        }
    }

    #[doc = doc!(_SimVelocity.reset)]
    fn reset(&mut self, q: &Bound<'_, PyAny>, qd: &Bound<'_, PyAny>) -> PyResult<()> {
        let (mut a, mut b) = (vec![0.0; self.n], vec![0.0; self.n]);
        read_vec_into(q, "q", &mut a)?;
        read_vec_into(qd, "qd", &mut b)?;
        self.inner.reset(&a, &b);
        Ok(())
    }

    #[doc = doc!(_SimVelocity.state)]
    #[getter]
    fn state(&self) -> (Vec<f64>, Vec<f64>) {
        match &self.inner {
            Velocity::True => (Vec::new(), Vec::new()),
            Velocity::Tracking { theta, omega, .. } => (theta.clone(), omega.clone()),
            Velocity::LowPass {
                previous, velocity, ..
            } => (previous.clone(), velocity.clone()),
        }
    }

    #[doc = doc!(_SimVelocity.update)]
    fn update(
        &mut self,
        q_meas: &Bound<'_, PyAny>,
        qd_true: &Bound<'_, PyAny>,
    ) -> PyResult<Vec<f64>> {
        let (mut a, mut b) = (vec![0.0; self.n], vec![0.0; self.n]);
        read_vec_into(q_meas, "q_meas", &mut a)?;
        read_vec_into(qd_true, "qd_true", &mut b)?;
        let mut out = vec![0.0; self.n];
        self.inner.update(&a, &b, &mut out);
        Ok(out)
    }
}

#[doc = doc!(_SimMotor)]
#[pyclass(name = "_SimMotor", module = "phri._core")]
#[derive(Clone)]
pub struct PySimMotor {
    inner: Motor,
    n: usize,
}

#[pymethods]
impl PySimMotor {
    #[new]
    fn new(limits: &Bound<'_, PyAny>) -> PyResult<Self> {
        let limits = read_vec(limits, "limits")?;
        Ok(Self {
            n: limits.len(),
            inner: Motor {
                limits,
                noise: Vec::new(),
            },
        })
    }

    #[doc = doc!(_SimMotor.set_noise)]
    #[pyo3(signature = (noise = None))]
    fn set_noise(&mut self, noise: Option<PyReadonlyArray2<'_, f64>>) -> PyResult<()> {
        self.inner.noise = read_block(noise, "noise", self.n)?;
        Ok(())
    }

    #[doc = doc!(_SimMotor.apply)]
    fn apply(&self, tick: usize, tau: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        let mut v = vec![0.0; self.n];
        read_vec_into(tau, "tau", &mut v)?;
        let mut out = vec![0.0; self.n];
        self.inner.apply(tick, &v, &mut out).py()?;
        Ok(out)
    }
}

#[doc = doc!(_SimWorld)]
#[pyclass(name = "_SimWorld", module = "phri._core", unsendable)]
pub struct PySimWorld {
    inner: World<Chipmunk>,
    keep: Vec<Py<PyAny>>,
    n: usize,
    extra: usize,
    /// The run's log: each block of columns (`blocks`) one `ticks × width` row-major block
    /// after the other, in `log` (the blocks kept as floats) or `aux` (the others).
    log: Vec<f64>,
    aux: Vec<f64>,
    /// Per block: its first column in a row, its width, whether it is in `log`, and where its
    /// block starts there (or in `aux`).
    blocks: Vec<LogBlock>,
    /// Whether the log was handed over (`log`, `log_blocks`) since `start`.
    handed: bool,
    /// The coming tick's row, scattered into the blocks once the tick is done.
    row: Vec<f64>,
    ticks: usize,
    width: usize,
    buf: [Vec<f64>; 2],
    /// The reference (q_d, qd_d, qdd_d), `ticks × n` row-major each, set before every tick of
    /// `run`; empty when the controller has its own.
    reference: [Vec<f64>; 3],
}

/// The two stores of a run's log (`PySimWorld::log_blocks`): the float blocks, the others.
type Stores<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// One block of a log row's columns (see `PySimWorld::blocks`).
#[derive(Clone, Copy, Debug)]
struct LogBlock {
    col: usize,
    width: usize,
    float: bool,
    start: usize,
}

impl PySimWorld {
    /// Copies the coming tick's row (`row`) into its blocks, at tick `i`.
    fn store_row(&mut self, i: usize) {
        for b in &self.blocks {
            let store = if b.float {
                &mut self.log
            } else {
                &mut self.aux
            };
            let at = b.start + i * b.width;
            store[at..at + b.width].copy_from_slice(&self.row[b.col..b.col + b.width]);
        }
    }

    /// The run's two stores, moved out (no copy); the world keeps no log until `start`.
    fn hand_over(&mut self) -> PyResult<(Vec<f64>, Vec<f64>)> {
        if self.handed {
            return Err(crate::errors::arg_error(
                "log",
                "log: the run's log was handed over already; start a new run".to_owned(),
            ));
        }
        self.handed = true;
        Ok((std::mem::take(&mut self.log), std::mem::take(&mut self.aux)))
    }

    fn hand(&self) -> PyResult<&Hand> {
        self.inner.hand().ok_or_else(|| {
            crate::errors::arg_error("hand", "hand: the world has no hand".to_owned())
        })
    }

    /// Checks the coming tick and writes the caller's `extra` values at the end of its row;
    /// returns the tick and the width of the world's part of the row.
    fn begin_row(&mut self, extra: &[f64]) -> PyResult<(usize, usize)> {
        let i = self.inner.tick_index();
        if i >= self.ticks {
            return Err(crate::errors::arg_error(
                "tick",
                format!("tick: the run has {} ticks, all done", self.ticks),
            ));
        }
        if extra.len() != self.extra {
            return Err(crate::errors::shape_error(
                "extra",
                format!("extra: expected {} values, got {}", self.extra, extra.len()),
            ));
        }
        if self.handed {
            return Err(crate::errors::arg_error(
                "tick",
                "tick: the run's log was handed over (log()); start a new run".to_owned(),
            ));
        }
        let engine = self.width - self.extra;
        self.row[engine..].copy_from_slice(extra);
        Ok((i, engine))
    }
}

fn read_extra(extra: &Bound<'_, PyTuple>) -> PyResult<[f64; 8]> {
    let mut out = [0.0; 8];
    if extra.len() > out.len() {
        return Err(crate::errors::shape_error(
            "extra",
            "extra: at most 8 values".to_owned(),
        ));
    }
    for (o, v) in out.iter_mut().zip(extra.iter()) {
        *o = v.extract()?;
    }
    Ok(out)
}

#[pymethods]
impl PySimWorld {
    /// The world of the space at address `space` with link bodies at `links` (in link order),
    /// the Chipmunk functions at `functions` (addresses in the order of `function_names()`,
    /// whose C types `phri.sim.chipmunk` checked), `arm` the nominal model, `com` the world's
    /// centre-of-mass distances (m), `dt` (s), `substeps`, `friction`. `keep`: the Python
    /// objects owning the space and bodies, held as long as this world lives.
    #[new]
    #[allow(clippy::too_many_arguments)]
    fn new(
        functions: Vec<usize>,
        space: usize,
        links: Vec<usize>,
        #[pyo3(from_py_with = crate::conv::args::arm)] arm: PyRef<'_, crate::arm::PyPlanarArm>,
        com: Vec<f64>,
        dt: f64,
        substeps: usize,
        friction: PyRef<'_, PySimFriction>,
        keep: Vec<Py<PyAny>>,
    ) -> PyResult<Self> {
        let n = arm.inner.n();
        if links.len() != n || com.len() != n || friction.n != n || substeps == 0 {
            return Err(crate::errors::shape_error(
                "world",
                format!(
                    "world: expected {n} links, centres of mass and friction joints, substeps ≥ 1"
                ),
            ));
        }
        // SAFETY: `phri.sim.chipmunk.world_handles` reads the addresses from pymunk's cffi
        // module, checking each function's C type against `function_names()`; `space` and
        // `links` are the C structures of the pymunk objects in `keep`, which this world
        // holds, and the class is unsendable (used on the creating thread only).
        #[allow(unsafe_code)]
        let physics = unsafe { Chipmunk::new(&functions, space, &links) }
            .ok_or_else(|| PhriError::new_err("world: null or missing Chipmunk addresses"))?;
        let world = World::new(
            physics,
            arm.inner.clone(),
            com,
            dt,
            substeps,
            friction.inner.clone(),
        );
        Ok(Self {
            inner: world,
            keep,
            n,
            extra: 0,
            log: Vec::new(),
            aux: Vec::new(),
            blocks: Vec::new(),
            handed: true,
            row: Vec::new(),
            ticks: 0,
            width: 0,
            buf: [vec![0.0; n], vec![0.0; n]],
            reference: [Vec::new(), Vec::new(), Vec::new()],
        })
    }

    #[doc = doc!(_SimWorld.function_names)]
    #[staticmethod]
    fn function_names() -> Vec<(&'static str, &'static str)> {
        FUNCTIONS.to_vec()
    }

    #[doc = doc!(_SimWorld.keep_alive)]
    fn keep_alive(&mut self, obj: Py<PyAny>) {
        self.keep.push(obj);
    }

    #[doc = doc!(_SimWorld.register_part)]
    fn register_part(&mut self, body: usize, part: i64) {
        self.inner.sensor.register(body, part);
    }

    #[doc = doc!(_SimWorld.track)]
    fn track(&mut self, body: usize, x: f64, y: f64) {
        self.inner.track(body, [x, y]);
    }

    #[doc = doc!(_SimWorld.state)]
    fn state(&self) -> (Vec<f64>, Vec<f64>) {
        let (mut q, mut qd) = (vec![0.0; self.n], vec![0.0; self.n]);
        self.inner.read_state(&mut q, &mut qd);
        (q, qd)
    }

    #[doc = doc!(_SimWorld.step)]
    fn step(&mut self, tau: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        read_vec_into(tau, "tau", &mut self.buf[0])?;
        let mut out = vec![0.0; self.n];
        self.inner.step(&self.buf[0], &mut out);
        Ok(out)
    }

    #[doc = doc!(_SimWorld.collect)]
    fn collect(&mut self, q: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        read_vec_into(q, "q", &mut self.buf[1])?;
        let mut out = vec![0.0; phri_world::CONTACT_FIELDS + self.n];
        let q = std::mem::take(&mut self.buf[1]);
        self.inner.collect(&q, &mut out);
        self.buf[1] = q;
        Ok(out)
    }

    #[doc = doc!(_SimWorld.last_contact_count)]
    #[getter]
    fn last_contact_count(&self) -> i32 {
        self.inner.sensor.last_contact_count()
    }

    #[doc = doc!(_SimWorld.reset_friction)]
    fn reset_friction(&mut self) {
        self.inner.friction.reset();
    }

    #[doc = doc!(_SimWorld.bristle_state)]
    #[getter]
    fn bristle_state(&self) -> Vec<f64> {
        self.inner.friction.bristle_state().to_vec()
    }

    #[doc = doc!(_SimWorld.row_width)]
    #[getter]
    fn row_width(&self) -> usize {
        self.inner.row_width()
    }

    #[doc = doc!(_SimWorld.start)]
    #[pyo3(signature = (ticks, encoder, velocity, motor, extra, blocks = None))]
    fn start(
        &mut self,
        ticks: usize,
        encoder: PyRef<'_, PySimEncoder>,
        velocity: PyRef<'_, PySimVelocity>,
        motor: PyRef<'_, PySimMotor>,
        extra: usize,
        blocks: Option<Vec<(usize, bool)>>,
    ) -> PyResult<(Vec<f64>, Vec<f64>, Vec<f64>)> {
        if encoder.n != self.n || velocity.n != self.n || motor.n != self.n || extra > 8 {
            return Err(crate::errors::shape_error(
                "sensors",
                format!(
                    "sensors: expected {} joints and at most 8 extra values",
                    self.n
                ),
            ));
        }
        let width = self.inner.row_width() + extra;
        let blocks = blocks.unwrap_or_else(|| vec![(width, true)]);
        let total: usize = blocks.iter().map(|&(w, _)| w).sum();
        if total != width || blocks.iter().any(|&(w, _)| w == 0) {
            return Err(crate::errors::shape_error(
                "blocks",
                format!("blocks: widths ≥ 1 adding up to the row's {width} columns, got {total}"),
            ));
        }
        self.inner.set_sensors(
            encoder.inner.clone(),
            velocity.inner.clone(),
            motor.inner.clone(),
        );
        self.extra = extra;
        self.ticks = ticks;
        self.width = width;
        self.blocks.clear();
        let (mut col, mut floats, mut others) = (0, 0, 0);
        for (w, float) in blocks {
            let start = if float { &mut floats } else { &mut others };
            self.blocks.push(LogBlock {
                col,
                width: w,
                float,
                start: *start,
            });
            *start += ticks * w;
            col += w;
        }
        self.log = vec![0.0; floats];
        self.aux = vec![0.0; others];
        self.row = vec![0.0; width];
        self.handed = false;
        let (q, qd, qm) = self.inner.start().py()?;
        Ok((q.to_vec(), qd.to_vec(), qm.to_vec()))
    }

    #[doc = doc!(_SimWorld.set_reference)]
    #[pyo3(signature = (q_d = None, qd_d = None, qdd_d = None))]
    fn set_reference(
        &mut self,
        q_d: Option<PyReadonlyArray2<'_, f64>>,
        qd_d: Option<PyReadonlyArray2<'_, f64>>,
        qdd_d: Option<PyReadonlyArray2<'_, f64>>,
    ) -> PyResult<()> {
        let n = self.n;
        let blocks = [
            read_block(q_d, "q_d", n)?,
            read_block(qd_d, "qd_d", n)?,
            read_block(qdd_d, "qdd_d", n)?,
        ];
        if blocks.iter().any(|b| b.len() != blocks[0].len()) {
            return Err(crate::errors::shape_error(
                "reference",
                "reference: q_d, qd_d and qdd_d must have the same shape".to_owned(),
            ));
        }
        self.reference = blocks;
        Ok(())
    }

    #[doc = doc!(_SimWorld.set_hand)]
    #[pyo3(signature = (
        wrist, hand, *, mode, force, depth, x_touch, wrist_start, t_start, approach_speed,
        hold_time, slide_distance, slide_speed, release_speed, force_gain, stiffness, damping,
        rest_length, origin, approach, tangent
    ))]
    #[allow(clippy::too_many_arguments)]
    fn set_hand(
        &mut self,
        wrist: usize,
        hand: usize,
        mode: &str,
        force: f64,
        depth: f64,
        x_touch: f64,
        wrist_start: f64,
        t_start: f64,
        approach_speed: f64,
        hold_time: f64,
        slide_distance: f64,
        slide_speed: f64,
        release_speed: f64,
        force_gain: f64,
        stiffness: f64,
        damping: f64,
        rest_length: f64,
        origin: [f64; 2],
        approach: [f64; 2],
        tangent: [f64; 2],
    ) -> PyResult<()> {
        if wrist == 0 || hand == 0 {
            return Err(PhriError::new_err("hand: null body address"));
        }
        let mode = match mode {
            "depth" => HandMode::Depth,
            "force" => HandMode::Force,
            other => {
                return Err(crate::errors::arg_error(
                    "mode",
                    format!("mode: expected 'depth' or 'force', got {other:?}"),
                ));
            }
        };
        let params = HandParams {
            mode,
            force,
            depth,
            x_touch,
            wrist_start,
            t_start,
            approach_speed,
            hold_time,
            slide_distance,
            slide_speed,
            release_speed,
            force_gain,
            stiffness,
            damping,
            rest_length,
            origin,
            approach,
            tangent,
        };
        match self.inner.hand_mut() {
            Some(h) if h.bodies() == (wrist, hand) => h.set_params(params).py(),
            Some(_) => Err(crate::errors::arg_error(
                "hand",
                "hand: the world has a hand already".to_owned(),
            )),
            None => {
                let h = Hand::try_new(params, wrist, hand).py()?;
                self.inner.set_hand(Some(h));
                Ok(())
            }
        }
    }

    #[doc = doc!(_SimWorld.update_hand)]
    fn update_hand(&mut self, t: f64, dt: f64) {
        self.inner.update_hand(t, dt);
    }

    #[doc = doc!(_SimWorld.hand_state)]
    fn hand_state(&self) -> PyResult<(u8, f64, f64, f64, f64)> {
        let s = self.hand()?.state();
        Ok((
            s.phase as u8,
            s.spring_force,
            s.wrist,
            s.slide,
            s.phase_start,
        ))
    }

    #[doc = doc!(_SimWorld.hand_spring_force)]
    fn hand_spring_force(&self) -> PyResult<f64> {
        Ok(self.hand()?.spring_force(&self.inner.physics))
    }

    #[doc = doc!(_SimWorld.sense)]
    fn sense(&mut self) -> PyResult<(Vec<f64>, Vec<f64>)> {
        let (qm, qdm) = self.inner.sense().py()?;
        Ok((qm.to_vec(), qdm.to_vec()))
    }

    #[doc = doc!(_SimWorld.act)]
    #[pyo3(signature = (tau_cmd, state, *extra))]
    fn act(
        &mut self,
        tau_cmd: &Bound<'_, PyAny>,
        state: Vec<f64>,
        extra: &Bound<'_, PyTuple>,
    ) -> PyResult<()> {
        read_vec_into(tau_cmd, "tau_cmd", &mut self.buf[0])?;
        check_len("state", &state, phri_world::controller_width(self.n))?;
        let values = read_extra(extra)?;
        let (i, engine) = self.begin_row(&values[..extra.len()])?;
        let tau = std::mem::take(&mut self.buf[0]);
        let res = self.inner.act(
            &tau,
            |out| out.copy_from_slice(&state),
            &mut self.row[..engine],
        );
        self.buf[0] = tau;
        res.py()?;
        self.store_row(i);
        Ok(())
    }

    #[doc = doc!(_SimWorld.run)]
    #[pyo3(signature = (controller, stop, *extra))]
    fn run(
        &mut self,
        #[pyo3(from_py_with = crate::conv::args::controller)] controller: Bound<
            '_,
            crate::controller::PyController,
        >,
        stop: usize,
        extra: &Bound<'_, PyTuple>,
    ) -> PyResult<()> {
        let values = read_extra(extra)?;
        let mut controller = crate::controller::lock(&controller)?;
        let ctl = controller.core_mut();
        while self.inner.tick_index() < stop.min(self.ticks) {
            let (i, engine) = self.begin_row(&values[..extra.len()])?;
            let n = self.n;
            if !self.reference[0].is_empty() {
                let [q, qd, qdd] = &self.reference;
                let rows = i * n..(i + 1) * n;
                match (q.get(rows.clone()), qd.get(rows.clone()), qdd.get(rows)) {
                    (Some(q), Some(qd), Some(qdd)) => {
                        ctl.set_reference(q, Some(qd), Some(qdd)).py()?;
                    }
                    _ => {
                        return Err(crate::errors::shape_error(
                            "reference",
                            format!("reference: no row for tick {i}"),
                        ));
                    }
                }
            }
            self.inner.tick(ctl, &mut self.row[..engine]).py()?;
            self.store_row(i);
            if !self.inner.is_finite() {
                break;
            }
        }
        Ok(())
    }

    #[doc = doc!(_SimWorld.tick)]
    #[getter]
    fn tick(&self) -> usize {
        self.inner.tick_index()
    }

    #[doc = doc!(_SimWorld.finite)]
    #[getter]
    fn finite(&self) -> bool {
        self.inner.is_finite()
    }

    #[doc = doc!(_SimWorld.log)]
    fn log<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        if !self.handed && (self.blocks.len() > 1 || !self.aux.is_empty()) {
            return Err(crate::errors::arg_error(
                "log",
                "log: the run logs in blocks of columns; read it with log_blocks()".to_owned(),
            ));
        }
        let (floats, _) = self.hand_over()?;
        numpy::PyArray1::from_vec(py, floats).reshape([self.ticks, self.width])
    }

    #[doc = doc!(_SimWorld.log_blocks)]
    fn log_blocks<'py>(&mut self, py: Python<'py>) -> PyResult<Stores<'py>> {
        let (floats, others) = self.hand_over()?;
        Ok((
            numpy::PyArray1::from_vec(py, floats),
            numpy::PyArray1::from_vec(py, others),
        ))
    }
}

#[doc = doc!(_sim_hypot)]
#[pyfunction(name = "_sim_hypot")]
pub fn sim_hypot<'py>(
    py: Python<'py>,
    x: PyReadonlyArray1<'py, f64>,
    y: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (x, y) = (x.as_array(), y.as_array());
    if x.len() != y.len() {
        return Err(crate::errors::shape_error(
            "y",
            format!("y: expected {} values, got {}", x.len(), y.len()),
        ));
    }
    let out: Vec<f64> = x
        .iter()
        .zip(y.iter())
        .map(|(&a, &b)| phri_world::hand::hypot(a, b))
        .collect();
    Ok(PyArray1::from_vec(py, out))
}

#[doc = doc!(_sim_joint_positions)]
#[pyfunction(name = "_sim_joint_positions")]
pub fn sim_joint_positions<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = crate::conv::args::arm)] arm: PyRef<'py, crate::arm::PyPlanarArm>,
    q: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, PyArray3<f64>>> {
    let n = arm.inner.n();
    let (ticks, cols) = (q.shape()[0], q.shape()[1]);
    if cols != n {
        return Err(crate::errors::shape_error(
            "q",
            format!("q: expected {n} columns, got {cols}"),
        ));
    }
    let view = q.as_array();
    let mut row = vec![0.0; n];
    let mut out = Vec::with_capacity(ticks * (n + 1) * 2);
    for r in view.rows() {
        for (x, v) in row.iter_mut().zip(r.iter()) {
            *x = *v;
        }
        for p in arm.inner.joint_positions(&row).py()? {
            out.extend_from_slice(&p);
        }
    }
    numpy::PyArray1::from_vec(py, out).reshape([ticks, n + 1, 2])
}

/// `controller_row` for the binding's `Controller.state_row`.
pub fn state_row(c: &phri_core::Controller, out: &mut Vec<f64>) {
    out.resize(phri_world::controller_width(c.arm().n()), 0.0);
    controller_row(c, out);
}
