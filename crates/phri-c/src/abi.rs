//! The boundary itself: status codes, the per-thread last-error message, the panic guard, and
//! the checked conversions from C pointers to Rust references. All of this crate's `unsafe`
//! code that touches caller memory goes through the few functions at the end of this file.

use std::cell::RefCell;
use std::ffi::c_char;
use std::fmt::{self, Write as _};
use std::panic::{AssertUnwindSafe, catch_unwind};

use phri_core::Error;

/// The result of every fallible call. `PHRI_STATUS_OK` is 0; every other value is an error,
/// and `phri_last_error_message()` then says which argument and why.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PhriStatus {
    /// Success.
    Ok = 0,
    /// A required pointer is NULL, or a `double` pointer is not 8-byte aligned.
    NullPointer = 1,
    /// An array has the wrong length (e.g. `n` differs from the arm's number of links).
    Shape = 2,
    /// A value is NaN or infinite, not positive, or outside its range (including link indices).
    Domain = 3,
    /// Arguments that are well-formed but inconsistent, or an unknown enum value.
    Invalid = 4,
    /// A configuration that would make the closed loop unstable (reaction gains with the
    /// momentum residual).
    Unstable = 5,
    /// A matrix that must be invertible is singular.
    Singular = 6,
    /// The handle is not an object of the expected type (or was destroyed), or it was
    /// disabled by an internal error.
    BadHandle = 7,
    /// An internal error (a bug in phri) was caught at the boundary; the handle it happened on
    /// is disabled (every further call on it returns `PHRI_STATUS_BAD_HANDLE`).
    Internal = 8,
}

impl PhriStatus {
    /// The status names, indexed by code (NUL-terminated for `phri_status_name`).
    pub(crate) const NAMES: [&'static str; 9] = [
        "PHRI_STATUS_OK\0",
        "PHRI_STATUS_NULL_POINTER\0",
        "PHRI_STATUS_SHAPE\0",
        "PHRI_STATUS_DOMAIN\0",
        "PHRI_STATUS_INVALID\0",
        "PHRI_STATUS_UNSTABLE\0",
        "PHRI_STATUS_SINGULAR\0",
        "PHRI_STATUS_BAD_HANDLE\0",
        "PHRI_STATUS_INTERNAL\0",
    ];
}

/// Why a call failed, before it is turned into a status and a message.
#[derive(Debug)]
pub(crate) enum Failure {
    /// The core refused an argument (its message names it).
    Core(Error),
    /// A NULL pointer where one is required.
    Null(&'static str),
    /// A `double` (or struct) pointer that is not suitably aligned.
    Misaligned(&'static str),
    /// A pointer that is not a live handle of the expected type.
    BadHandle(&'static str),
    /// A handle disabled by an earlier internal error.
    Disabled(&'static str),
    /// An integer that is not one of an enum's values.
    BadEnum {
        arg: &'static str,
        expected: &'static str,
        got: i64,
    },
    /// A query whose result is not finite: the model's parameters or the state are so large
    /// (finite, but far outside a physical range) that the arithmetic overflows.
    Overflow { what: &'static str },
    /// An array length above [`crate::PHRI_MAX_LINKS`].
    TooLong { arg: &'static str, got: usize },
    /// A refused robot-profile file: its status and a message naming the file and the key.
    Profile { status: PhriStatus, message: String },
    /// A panic caught at the boundary.
    Panic,
}

impl From<Error> for Failure {
    fn from(e: Error) -> Self {
        Self::Core(e)
    }
}

impl Failure {
    pub(crate) fn status(&self) -> PhriStatus {
        match self {
            Self::Core(e) => match e {
                Error::Length { .. } | Error::PerJointLength { .. } | Error::Empty { .. } => {
                    PhriStatus::Shape
                }
                Error::NotFinite { .. }
                | Error::NotFiniteAt { .. }
                | Error::NotPositive { .. }
                | Error::OutOfRange { .. }
                | Error::LinkOutOfRange { .. }
                | Error::Overflow { .. }
                | Error::Diverged { .. }
                | Error::Row { .. }
                | Error::TooLarge { .. } => PhriStatus::Domain,
                Error::UnstableReaction { .. } => PhriStatus::Unstable,
                Error::Singular { .. } => PhriStatus::Singular,
                _ => PhriStatus::Invalid,
            },
            Self::Null(_) | Self::Misaligned(_) => PhriStatus::NullPointer,
            Self::BadHandle(_) | Self::Disabled(_) => PhriStatus::BadHandle,
            Self::BadEnum { .. } => PhriStatus::Invalid,
            Self::Overflow { .. } => PhriStatus::Domain,
            Self::TooLong { .. } => PhriStatus::Shape,
            Self::Profile { status, .. } => *status,
            Self::Panic => PhriStatus::Internal,
        }
    }
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Core(e) => write!(f, "{e}"),
            Self::Null(arg) => write!(f, "{arg}: must not be NULL"),
            Self::Misaligned(arg) => write!(f, "{arg}: pointer is not suitably aligned"),
            Self::BadHandle(ty) => write!(
                f,
                "{ty}: not a live {ty} handle (wrong type, or already destroyed)"
            ),
            Self::Disabled(ty) => write!(
                f,
                "{ty}: disabled by an earlier internal error; destroy it and create a new one"
            ),
            Self::BadEnum { arg, expected, got } => {
                write!(f, "{arg}: expected {expected}, got {got}")
            }
            Self::Overflow { what } => write!(
                f,
                "{what}: not finite: the model's parameters or the state are far outside a \
                 physical range"
            ),
            Self::TooLong { arg, got } => write!(
                f,
                "{arg}: expected at most {} values, got {got}",
                crate::PHRI_MAX_LINKS
            ),
            Self::Profile { message, .. } => f.write_str(message),
            Self::Panic => f.write_str(
                "internal error in phri (a bug: please report it); the handle is disabled",
            ),
        }
    }
}

/// Capacity of the last-error message, including its NUL terminator.
const MESSAGE_CAPACITY: usize = 512;

/// A fixed buffer: recording an error allocates nothing, so even a refused call inside a
/// real-time loop stays allocation-free.
struct Message {
    bytes: [u8; MESSAGE_CAPACITY],
    len: usize,
}

impl fmt::Write for Message {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        // Keep one byte for the NUL; truncate at a character boundary.
        let room = MESSAGE_CAPACITY - 1 - self.len;
        let mut take = s.len().min(room);
        while !s.is_char_boundary(take) {
            take -= 1;
        }
        self.bytes[self.len..self.len + take].copy_from_slice(&s.as_bytes()[..take]);
        self.len += take;
        Ok(())
    }
}

thread_local! {
    static LAST_ERROR: RefCell<Message> = const {
        RefCell::new(Message { bytes: [0; MESSAGE_CAPACITY], len: 0 })
    };
}

fn record(failure: &Failure) -> PhriStatus {
    LAST_ERROR.with_borrow_mut(|m| {
        m.len = 0;
        let _ = write!(m, "{failure}");
        m.bytes[m.len] = 0;
    });
    failure.status()
}

/// The NUL-terminated message of the last failed call on this thread ("" before any).
pub(crate) fn last_error_message() -> *const c_char {
    LAST_ERROR.with_borrow(|m| m.bytes.as_ptr().cast())
}

/// Runs one entry point: a panic becomes `PHRI_STATUS_INTERNAL` (it never unwinds into C),
/// an error is recorded for `phri_last_error_message`.
pub(crate) fn guard(f: impl FnOnce() -> Result<(), Failure>) -> PhriStatus {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(())) => PhriStatus::Ok,
        Ok(Err(e)) => record(&e),
        Err(_) => record(&Failure::Panic),
    }
}

/// The first field of every object behind an opaque C handle (each handle type is `repr(C)`
/// with this header first): a type tag, checked on every call so that a handle of another type,
/// or one already destroyed, is refused rather than misread; and a flag set when an internal
/// error interrupted a call on the object, whose state may then be half-updated.
#[repr(C)]
pub(crate) struct Header {
    tag: u64,
    disabled: bool,
}

impl Header {
    pub(crate) fn new<T: Object>() -> Self {
        Self {
            tag: T::TAG,
            disabled: false,
        }
    }
}

/// A type behind an opaque handle: `repr(C)`, its first field a [`Header`].
pub(crate) trait Object: Sized {
    const TAG: u64;
    /// The C type name, for messages.
    const NAME: &'static str;
}

/// The tag written into an object as it is destroyed.
const DEAD: u64 = 0xDEAD_DEAD_DEAD_DEAD;

/// Reads the header of a non-null, aligned handle pointer without forming a reference to the
/// object (which may be of another type).
///
/// # Safety
/// `p` points to a live object of this library (of any handle type).
unsafe fn header_of<T: Object>(p: *const T) -> (u64, bool) {
    let h = p.cast::<Header>();
    // SAFETY: every handle type is `repr(C)` with the header first, so the header is at `p`
    // whatever the object's type; the fields are read through raw places, no reference made.
    unsafe {
        (
            (&raw const (*h).tag).read(),
            (&raw const (*h).disabled).read(),
        )
    }
}

/// Checks a handle: non-null, aligned, of type `T`, not disabled.
///
/// # Safety
/// `p` is NULL or points to a live object of this library (of any handle type).
unsafe fn check_handle<T: Object>(p: *const T) -> Result<(), Failure> {
    if p.is_null() {
        return Err(Failure::Null(T::NAME));
    }
    if !p.is_aligned() {
        return Err(Failure::BadHandle(T::NAME));
    }
    match unsafe { header_of(p) } {
        (tag, _) if tag != T::TAG => Err(Failure::BadHandle(T::NAME)),
        (_, true) => Err(Failure::Disabled(T::NAME)),
        _ => Ok(()),
    }
}

/// Creates an object and stores its handle in `*out` (written only on success). The caller
/// owns the handle until it passes it to the type's `_destroy` function.
///
/// # Safety
/// `out` is NULL or a valid, aligned place for a pointer.
pub(crate) unsafe fn create<T: Object>(
    out: *mut *mut T,
    make: impl FnOnce() -> Result<T, Failure>,
) -> PhriStatus {
    guard(|| {
        let out = unsafe { place(out, "out")? };
        *out = Box::into_raw(Box::new(make()?));
        Ok(())
    })
}

/// Destroys the object behind `*handle` and sets `*handle` to NULL. NULL, `*handle` NULL, or a
/// pointer that is not a live handle of this type: nothing happens.
///
/// # Safety
/// `handle` is NULL or points to NULL or to a handle returned by this library and not yet
/// destroyed.
pub(crate) unsafe fn destroy<T: Object>(handle: *mut *mut T) {
    if handle.is_null() || !handle.is_aligned() {
        return;
    }
    let _ = guard(|| {
        let slot = unsafe { place(handle, "handle")? };
        let p = *slot;
        if p.is_null() || !p.is_aligned() || unsafe { header_of(p) }.0 != T::TAG {
            return Ok(());
        }
        // SAFETY: a live object of type `T` (tag checked), made by `create` with `Box`; the
        // caller's pointer is cleared, so the box is reclaimed once. The tag is overwritten
        // first, so a stale copy of the pointer is refused while the memory is not reused.
        unsafe {
            (*p.cast::<Header>()).tag = DEAD;
            *slot = std::ptr::null_mut();
            drop(Box::from_raw(p));
        }
        Ok(())
    });
}

/// The object behind a handle, read-only.
///
/// # Safety
/// `p` is NULL or a live handle of this library; no call that mutates it runs while the
/// reference is used.
pub(crate) unsafe fn get<'a, T: Object>(p: *const T) -> Result<&'a T, Failure> {
    unsafe { check_handle(p)? };
    // SAFETY: a live object of type `T` (checked), not mutated meanwhile (the contract).
    Ok(unsafe { &*p })
}

/// Runs `f` on the object behind a handle, read-only.
///
/// # Safety
/// `p` is NULL or a live handle of this library; no call that mutates it runs meanwhile.
pub(crate) unsafe fn with_ref<T: Object>(
    p: *const T,
    f: impl FnOnce(&T) -> Result<(), Failure>,
) -> PhriStatus {
    guard(|| {
        unsafe { check_handle(p)? };
        // SAFETY: a live object of type `T` (checked), not mutated meanwhile (the contract).
        f(unsafe { &*p })
    })
}

/// Runs `f` on the object behind a handle; a panic inside `f` disables the handle.
///
/// # Safety
/// `p` is NULL or a live handle of this library; no other call on it runs meanwhile.
pub(crate) unsafe fn with_mut<T: Object>(
    p: *mut T,
    f: impl FnOnce(&mut T) -> Result<(), Failure>,
) -> PhriStatus {
    // One `catch_unwind` for the whole call (the hot path pays for one): a panic after the
    // handle check disables the handle.
    let mut checked = false;
    let result = catch_unwind(AssertUnwindSafe(|| {
        unsafe { check_handle(p)? };
        checked = true;
        // SAFETY: a live object of type `T` (checked), used by this call alone (the contract).
        f(unsafe { &mut *p })
    }));
    match result {
        Ok(Ok(())) => PhriStatus::Ok,
        Ok(Err(e)) => record(&e),
        Err(_) => {
            if checked {
                // SAFETY: checked live above; the borrow of the object ended with the unwinding.
                unsafe { (*p.cast::<Header>()).disabled = true };
            }
            record(&Failure::Panic)
        }
    }
}

/// Checks a pointer for NULL and alignment.
fn check_ptr<T>(p: *const T, arg: &'static str) -> Result<(), Failure> {
    if p.is_null() {
        Err(Failure::Null(arg))
    } else if !p.is_aligned() {
        Err(Failure::Misaligned(arg))
    } else {
        Ok(())
    }
}

/// `len` doubles at `p`. The caller has already checked `len` against the model (a length the
/// model does not expect is refused before any memory is read).
///
/// # Safety
/// `p` is NULL or points to at least `len` readable doubles that no one writes meanwhile.
pub(crate) unsafe fn input<'a>(
    p: *const f64,
    len: usize,
    arg: &'static str,
) -> Result<&'a [f64], Failure> {
    check_ptr(p, arg)?;
    // SAFETY: non-null, aligned, and `len` readable doubles by the contract above.
    Ok(unsafe { std::slice::from_raw_parts(p, len) })
}

/// Like [`input`], but NULL is `None` (an optional argument).
///
/// # Safety
/// As [`input`].
pub(crate) unsafe fn optional_input<'a>(
    p: *const f64,
    len: usize,
    arg: &'static str,
) -> Result<Option<&'a [f64]>, Failure> {
    if p.is_null() {
        Ok(None)
    } else {
        unsafe { input(p, len, arg) }.map(Some)
    }
}

/// An output array, checked before the call does anything (a refused call changes nothing).
pub(crate) struct Output {
    p: *mut f64,
    len: usize,
}

impl Output {
    /// # Safety
    /// `p` is NULL or points to at least `len` writable doubles.
    pub(crate) unsafe fn new(p: *mut f64, len: usize, arg: &'static str) -> Result<Self, Failure> {
        check_ptr(p, arg)?;
        Ok(Self { p, len })
    }

    /// Copies `src` (exactly `len` values) out. Written through the raw pointer after every
    /// input view has been used, so an output that aliases an input is well-defined.
    pub(crate) fn write(self, src: &[f64]) {
        assert_eq!(src.len(), self.len, "output length");
        // Element by element: for the few values of a state vector this is cheaper than a
        // call to memcpy.
        for (i, &v) in src.iter().enumerate() {
            // SAFETY: `p` was checked non-null and aligned and holds `len` writable doubles
            // (the constructor's contract), and i < len.
            unsafe { self.p.add(i).write(v) };
        }
    }
}

impl Output {
    /// Like [`Output::write`], but a result that is not finite is refused (nothing written):
    /// nothing non-finite is ever reported as a success.
    pub(crate) fn write_finite(self, src: &[f64], what: &'static str) -> Result<(), Failure> {
        if all_finite(src) {
            self.write(src);
            Ok(())
        } else {
            Err(Failure::Overflow { what })
        }
    }
}

/// An optional output array (NULL: not wanted).
///
/// # Safety
/// As [`Output::new`].
pub(crate) unsafe fn optional_output(
    p: *mut f64,
    len: usize,
    arg: &'static str,
) -> Result<Option<Output>, Failure> {
    if p.is_null() {
        Ok(None)
    } else {
        unsafe { Output::new(p, len, arg) }.map(Some)
    }
}

/// A place for one value of type `T` (an out-parameter struct or pointer).
///
/// # Safety
/// `p` is NULL or points to a writable `T`.
pub(crate) unsafe fn place<'a, T>(p: *mut T, arg: &'static str) -> Result<&'a mut T, Failure> {
    check_ptr(p, arg)?;
    // SAFETY: non-null and aligned, writable by the contract above. `T` is a plain C type
    // (numbers, pointers) so any bit pattern the caller left there is valid.
    Ok(unsafe { &mut *p })
}

/// One value of type `T` passed by pointer (an options struct).
///
/// # Safety
/// `p` is NULL or points to a readable, initialized `T`.
pub(crate) unsafe fn read<T: Copy>(p: *const T, arg: &'static str) -> Result<T, Failure> {
    check_ptr(p, arg)?;
    // SAFETY: non-null, aligned and initialized by the contract above; `T` is a plain C type
    // whose fields accept every bit pattern (integers, doubles, pointers).
    Ok(unsafe { p.read() })
}

/// Whether every value is finite.
#[inline]
pub(crate) fn all_finite(values: &[f64]) -> bool {
    values.iter().all(|v| v.is_finite())
}

/// Checks an array length given by the caller against the largest arm the ABI accepts.
pub(crate) fn check_count(arg: &'static str, n: usize) -> Result<(), Failure> {
    if n > crate::PHRI_MAX_LINKS {
        Err(Failure::TooLong { arg, got: n })
    } else {
        Ok(())
    }
}

/// Checks that a state-sized argument has the model's `n` values.
pub(crate) fn check_n(arg: &'static str, got: usize, n: usize) -> Result<(), Failure> {
    if got == n {
        Ok(())
    } else {
        Err(Failure::Core(Error::Length {
            arg,
            expected: n,
            got,
        }))
    }
}
