//! [`Exclusive`]: the state of a Python object that one caller at a time may use, the check
//! costing a load and a store instead of a locked read-modify-write.
//!
//! pyo3's own borrow flag is an atomic compare-exchange on every borrow: a locked instruction
//! of ~20 cycles, a measurable share of a ~100 ns call such as `Controller.step_scalars`. A
//! thread reaches a method only while it holds the interpreter's lock, and no other thread runs
//! Python code between the flag's load and its store, so the plain pair is enough: the one case
//! of a caller on another thread is `phri.simulate`, which takes the state before it releases
//! the interpreter's lock and gives it back after it has taken the lock again. On an
//! interpreter without that lock (a free-threaded build) the check is a compare-exchange.
#![allow(unsafe_code)]

use std::cell::UnsafeCell;
use std::ops::{Deref, DerefMut};
use std::sync::atomic::{AtomicBool, Ordering};

/// A value behind a busy flag; [`Exclusive::lock`] hands out one [`Guard`] at a time.
pub(crate) struct Exclusive<T> {
    held: AtomicBool,
    value: UnsafeCell<T>,
}

// SAFETY: the value is reached only through a `Guard`, of which `lock` hands out at most one at
// a time (module docs); `T: Send` since the guard's holder may use it on another thread while
// the interpreter's lock is released.
unsafe impl<T: Send> Sync for Exclusive<T> {}

impl<T> Exclusive<T> {
    pub(crate) fn new(value: T) -> Self {
        Self {
            held: AtomicBool::new(false),
            value: UnsafeCell::new(value),
        }
    }

    /// The value for the caller alone, or None while another guard exists. `_py`: the caller
    /// holds the interpreter's lock (what makes the load and store below one step).
    #[inline(always)]
    pub(crate) fn lock(&self, _py: pyo3::Python<'_>) -> Option<Guard<'_, T>> {
        #[cfg(not(Py_GIL_DISABLED))]
        {
            if self.held.load(Ordering::Acquire) {
                return None;
            }
            self.held.store(true, Ordering::Relaxed);
        }
        #[cfg(Py_GIL_DISABLED)]
        {
            if self
                .held
                .compare_exchange(false, true, Ordering::Acquire, Ordering::Relaxed)
                .is_err()
            {
                return None;
            }
        }
        Some(Guard { cell: self })
    }
}

/// The one live access to an [`Exclusive`] value; released when dropped.
pub(crate) struct Guard<'a, T> {
    cell: &'a Exclusive<T>,
}

impl<T> Deref for Guard<'_, T> {
    type Target = T;
    #[inline(always)]
    fn deref(&self) -> &T {
        // SAFETY: this guard is the only one (`lock`), so nothing else reaches the value.
        unsafe { &*self.cell.value.get() }
    }
}

impl<T> DerefMut for Guard<'_, T> {
    #[inline(always)]
    fn deref_mut(&mut self) -> &mut T {
        // SAFETY: as in `deref`, and `&mut self` makes this the only reference from the guard.
        unsafe { &mut *self.cell.value.get() }
    }
}

impl<T> Drop for Guard<'_, T> {
    #[inline(always)]
    fn drop(&mut self) {
        self.cell.held.store(false, Ordering::Release);
    }
}
