//! [`Physics`] on a Chipmunk space (pymunk 7's Munk2D) through the C functions of the library
//! pymunk has loaded, called by address.
//!
//! This is the crate's one module with `unsafe` code: the addresses of the functions,
//! of the space and of the link bodies come from Python (`phri.sim.chipmunk`, which reads them
//! from pymunk's cffi module and checks each function's C signature against the one declared
//! here), and whoever builds a [`Chipmunk`] promises that they stay valid for its lifetime.
#![allow(unsafe_code)]

use std::ffi::{c_int, c_void};

use crate::physics::{Arbiter, BodyId, Physics};

/// `cpVect`: two `cpFloat` (double), passed and returned by value.
#[repr(C)]
#[derive(Clone, Copy)]
struct CpVect {
    x: f64,
    y: f64,
}

type BodyF64 = unsafe extern "C" fn(*mut c_void) -> f64;
type BodyVect = unsafe extern "C" fn(*mut c_void) -> CpVect;
type BodySetF64 = unsafe extern "C" fn(*mut c_void, f64);
type BodySetVect = unsafe extern "C" fn(*mut c_void, CpVect);
type SpaceStep = unsafe extern "C" fn(*mut c_void, f64);
type ArbiterFunc = unsafe extern "C" fn(*mut c_void, *mut c_void);
type SpaceEachCachedArbiter = unsafe extern "C" fn(*mut c_void, ArbiterFunc, *mut c_void);
type ArbiterInt = unsafe extern "C" fn(*mut c_void) -> c_int;
type ArbiterVect = unsafe extern "C" fn(*mut c_void) -> CpVect;
type ArbiterPoint = unsafe extern "C" fn(*mut c_void, c_int) -> CpVect;
type ArbiterBodies = unsafe extern "C" fn(*mut c_void, *mut *mut c_void, *mut *mut c_void);

/// The C functions the world calls, with the signatures (from pymunk's `chipmunk.h`):
/// the names are the Chipmunk names, in [`FUNCTIONS`]'s order.
#[derive(Clone, Copy)]
struct Api {
    body_get_angle: BodyF64,
    body_get_angular_velocity: BodyF64,
    body_get_position: BodyVect,
    body_set_torque: BodySetF64,
    space_step: SpaceStep,
    space_each_cached_arbiter: SpaceEachCachedArbiter,
    arbiter_get_count: ArbiterInt,
    arbiter_total_impulse: ArbiterVect,
    arbiter_get_normal: ArbiterVect,
    arbiter_get_point_a: ArbiterPoint,
    arbiter_get_point_b: ArbiterPoint,
    arbiter_get_bodies: ArbiterBodies,
    body_get_velocity: BodyVect,
    body_set_position: BodySetVect,
    body_set_velocity: BodySetVect,
}

/// The Chipmunk functions [`Chipmunk::new`] needs, by name, with the C type each must have
/// (as cffi spells it): the order of its `functions` argument.
pub const FUNCTIONS: [(&str, &str); 15] = [
    ("cpBodyGetAngle", "double(*)(struct cpBody *)"),
    ("cpBodyGetAngularVelocity", "double(*)(struct cpBody *)"),
    ("cpBodyGetPosition", "struct cpVect(*)(struct cpBody *)"),
    ("cpBodySetTorque", "void(*)(struct cpBody *, double)"),
    ("cpSpaceStep", "void(*)(struct cpSpace *, double)"),
    (
        "cpSpaceEachCachedArbiter",
        "void(*)(struct cpSpace *, void(*)(struct cpArbiter *, void *), void *)",
    ),
    ("cpArbiterGetCount", "int(*)(struct cpArbiter *)"),
    (
        "cpArbiterTotalImpulse",
        "struct cpVect(*)(struct cpArbiter *)",
    ),
    ("cpArbiterGetNormal", "struct cpVect(*)(struct cpArbiter *)"),
    (
        "cpArbiterGetPointA",
        "struct cpVect(*)(struct cpArbiter *, int)",
    ),
    (
        "cpArbiterGetPointB",
        "struct cpVect(*)(struct cpArbiter *, int)",
    ),
    (
        "cpArbiterGetBodies",
        "void(*)(struct cpArbiter *, struct cpBody * *, struct cpBody * *)",
    ),
    ("cpBodyGetVelocity", "struct cpVect(*)(struct cpBody *)"),
    (
        "cpBodySetPosition",
        "void(*)(struct cpBody *, struct cpVect)",
    ),
    (
        "cpBodySetVelocity",
        "void(*)(struct cpBody *, struct cpVect)",
    ),
];

/// A Chipmunk space with the arm's link bodies.
pub struct Chipmunk {
    api: Api,
    space: *mut c_void,
    links: Vec<*mut c_void>,
}

impl Chipmunk {
    /// Wraps a space and its link bodies, driven through the C functions at `functions`
    /// (addresses in [`FUNCTIONS`]'s order). Returns None unless there are 15 non-null
    /// addresses, a non-null space and non-null link bodies.
    ///
    /// # Safety
    /// Each address must be that of the Chipmunk function [`FUNCTIONS`] names, with the C type
    /// listed there; `space` must be a live `cpSpace` and `links` live `cpBody`s of it, and all
    /// of them must stay valid (loaded, not freed) for as long as the returned value is used.
    /// The value must only be used on the thread that owns the space.
    pub unsafe fn new(functions: &[usize], space: usize, links: &[usize]) -> Option<Self> {
        if functions.len() != FUNCTIONS.len()
            || functions.contains(&0)
            || space == 0
            || links.is_empty()
            || links.contains(&0)
        {
            return None;
        }
        // SAFETY: the caller guarantees each address is the named function with that type;
        // a function pointer and a usize have the same size on every supported target.
        let api = unsafe {
            let f = |i: usize| functions[i] as *const ();
            Api {
                body_get_angle: std::mem::transmute::<*const (), BodyF64>(f(0)),
                body_get_angular_velocity: std::mem::transmute::<*const (), BodyF64>(f(1)),
                body_get_position: std::mem::transmute::<*const (), BodyVect>(f(2)),
                body_set_torque: std::mem::transmute::<*const (), BodySetF64>(f(3)),
                space_step: std::mem::transmute::<*const (), SpaceStep>(f(4)),
                space_each_cached_arbiter: std::mem::transmute::<*const (), SpaceEachCachedArbiter>(
                    f(5),
                ),
                arbiter_get_count: std::mem::transmute::<*const (), ArbiterInt>(f(6)),
                arbiter_total_impulse: std::mem::transmute::<*const (), ArbiterVect>(f(7)),
                arbiter_get_normal: std::mem::transmute::<*const (), ArbiterVect>(f(8)),
                arbiter_get_point_a: std::mem::transmute::<*const (), ArbiterPoint>(f(9)),
                arbiter_get_point_b: std::mem::transmute::<*const (), ArbiterPoint>(f(10)),
                arbiter_get_bodies: std::mem::transmute::<*const (), ArbiterBodies>(f(11)),
                body_get_velocity: std::mem::transmute::<*const (), BodyVect>(f(12)),
                body_set_position: std::mem::transmute::<*const (), BodySetVect>(f(13)),
                body_set_velocity: std::mem::transmute::<*const (), BodySetVect>(f(14)),
            }
        };
        Some(Self {
            api,
            space: space as *mut c_void,
            links: links.iter().map(|&b| b as *mut c_void).collect(),
        })
    }
}

/// What the arbiter callback needs: the API and where to put the pairs.
struct Gather<'a> {
    api: Api,
    out: &'a mut Vec<Arbiter>,
}

/// Called by `cpSpaceEachCachedArbiter` for every cached pair; copies the pair out.
unsafe extern "C" fn gather(arb: *mut c_void, data: *mut c_void) {
    // SAFETY: `data` is the `Gather` that `arbiters` passes for the duration of the iteration,
    // and `arb` a live arbiter of the space (Chipmunk's contract for the iterator).
    unsafe {
        let g = &mut *(data as *mut Gather<'_>);
        let api = g.api;
        let count = (api.arbiter_get_count)(arb);
        let mut a = std::ptr::null_mut();
        let mut b = std::ptr::null_mut();
        (api.arbiter_get_bodies)(arb, &mut a, &mut b);
        let j = (api.arbiter_total_impulse)(arb);
        let nrm = (api.arbiter_get_normal)(arb);
        let mut points = [[0.0; 2]; 4];
        for i in 0..count.clamp(0, 2) {
            let pa = (api.arbiter_get_point_a)(arb, i);
            let pb = (api.arbiter_get_point_b)(arb, i);
            points[2 * i as usize] = [pa.x, pa.y];
            points[2 * i as usize + 1] = [pb.x, pb.y];
        }
        g.out.push(Arbiter {
            a: a as BodyId,
            b: b as BodyId,
            count,
            impulse: [j.x, j.y],
            normal: [nrm.x, nrm.y],
            points,
        });
    }
}

impl Physics for Chipmunk {
    fn link_body(&self, k: usize) -> BodyId {
        self.links[k] as BodyId
    }

    #[inline]
    fn link_angle(&self, k: usize) -> f64 {
        // SAFETY: a live body of the space (`new`'s contract).
        unsafe { (self.api.body_get_angle)(self.links[k]) }
    }

    #[inline]
    fn link_angular_velocity(&self, k: usize) -> f64 {
        // SAFETY: as above.
        unsafe { (self.api.body_get_angular_velocity)(self.links[k]) }
    }

    #[inline]
    fn body_position(&self, body: BodyId) -> [f64; 2] {
        // SAFETY: `body` is a link body or a body the caller registered (the force sensor's
        // parts, the tracked bodies, the hand's), all live bodies of the space by `new`'s contract.
        let p = unsafe { (self.api.body_get_position)(body as *mut c_void) };
        [p.x, p.y]
    }

    #[inline]
    fn body_velocity(&self, body: BodyId) -> [f64; 2] {
        // SAFETY: as `body_position` (the hand's bodies are registered by the caller).
        let v = unsafe { (self.api.body_get_velocity)(body as *mut c_void) };
        [v.x, v.y]
    }

    #[inline]
    fn set_body_position(&mut self, body: BodyId, p: [f64; 2]) {
        // SAFETY: as `body_position`.
        unsafe { (self.api.body_set_position)(body as *mut c_void, CpVect { x: p[0], y: p[1] }) }
    }

    #[inline]
    fn set_body_velocity(&mut self, body: BodyId, v: [f64; 2]) {
        // SAFETY: as `body_position`.
        unsafe { (self.api.body_set_velocity)(body as *mut c_void, CpVect { x: v[0], y: v[1] }) }
    }

    #[inline]
    fn set_link_torque(&mut self, k: usize, torque: f64) {
        // SAFETY: as above.
        unsafe { (self.api.body_set_torque)(self.links[k], torque) }
    }

    #[inline]
    fn step(&mut self, h: f64) {
        // SAFETY: a live space (`new`'s contract).
        unsafe { (self.api.space_step)(self.space, h) }
    }

    fn arbiters(&mut self, out: &mut Vec<Arbiter>) {
        out.clear();
        let mut g = Gather { api: self.api, out };
        // SAFETY: a live space; `gather` matches the iterator type and `g` outlives the call.
        unsafe {
            (self.api.space_each_cached_arbiter)(
                self.space,
                gather,
                &mut g as *mut Gather<'_> as *mut c_void,
            )
        }
    }
}
