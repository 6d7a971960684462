"""The one door to pymunk's C library (Chipmunk/Munk2D through its cffi binding) for the calls
the world makes every substep or every tick.

pymunk's public property and `Space.step` wrappers cost 3–4× the physics itself (measured:
0.7 µs per torque write and 1.8 µs per step through the wrappers, 0.15 µs and 0.65 µs
direct), so the world, the force sensor and the hand call the C functions on the raw body and
space handles instead. pyproject pins pymunk 7, whose binding (`pymunk._chipmunk`) and batch
arbiter reader (`pymunk.batch`) this module relies on; importing it with another pymunk fails
with one clear error. Building the scene (bodies, shapes, joints) uses pymunk's public API.
"""

from __future__ import annotations

from typing import Any

import pymunk

from phri import PhriError

try:
    from pymunk._chipmunk import ffi, lib
    from pymunk.batch import ArbiterFields, Buffer
except ImportError as exc:  # pragma: no cover - depends on the installed pymunk
    raise ImportError(
        f"phri.sim needs pymunk 7 (its cffi binding and pymunk.batch); found pymunk "
        f"{pymunk.version} ({exc})"
    ) from exc

__all__ = [
    "ArbiterReader",
    "address",
    "angle",
    "angular_velocity",
    "body_handle",
    "position",
    "set_position",
    "set_torque",
    "set_velocity",
    "space_handle",
    "space_step",
    "velocity",
    "world_functions",
]

#: Body accessors on a handle (`body_handle`): plain floats or (x, y) structs with .x, .y.
set_torque = lib.cpBodySetTorque
angle = lib.cpBodyGetAngle
angular_velocity = lib.cpBodyGetAngularVelocity
position = lib.cpBodyGetPosition
velocity = lib.cpBodyGetVelocity
set_position = lib.cpBodySetPosition
set_velocity = lib.cpBodySetVelocity
#: `space_step(space_handle, h)` advances the space by h seconds.
space_step = lib.cpSpaceStep


def body_handle(body: pymunk.Body) -> Any:
    """The C handle of a pymunk body, for the accessors above."""
    return body._body


def space_handle(space: pymunk.Space) -> Any:
    """The C handle of a pymunk space, for `space_step` and `ArbiterReader`."""
    return space._space


def address(handle: Any) -> int:
    """The address of a C handle (`body_handle`, `space_handle`) as an int, for the world's
    Rust tick (`phri._core._SimWorld`)."""
    return int(ffi.cast("uintptr_t", handle))


def world_functions(names: list[tuple[str, str]]) -> list[int]:
    """The addresses of the Chipmunk functions the world's Rust tick calls, given as (name,
    C type) pairs (`phri._core._SimWorld.function_names()`). Each function's C type in pymunk's
    binding must be exactly the declared one: the Rust side calls them by address."""
    out = []
    for name, ctype in names:
        fn = getattr(lib, name, None)
        got = None if fn is None else ffi.getctype(ffi.typeof(fn))
        if got != ctype:
            raise ImportError(
                f"phri.sim: pymunk {pymunk.version}'s {name} is {got}, expected {ctype}"
            )
        out.append(int(ffi.cast("uintptr_t", ffi.addressof(lib, name))))
    return out


class ArbiterReader:
    """Copies every cached arbiter of a space into flat buffers with one C call (pymunk's
    batch iterator): 0.4 µs per substep, instead of ~8 µs for a Python post_solve callback per
    contact (measured).

    `read()` returns the integers and floats of the arbiters touched since the last call: per
    arbiter 3 ints [body a id, body b id, contact count] and 12 floats [total impulse x, y;
    normal x, y; point a1 x, y; point b1 x, y; point a2 x, y; point b2 x, y] (the impulse acts
    on body a, the normal points from a to b), or None when there are none.
    """

    def __init__(self, space: pymunk.Space) -> None:
        self._buffer = Buffer()  # keeps the C arrays alive
        data = ffi.new("pmBatchedData *")
        data.fields = (
            ArbiterFields.BODY_A_ID
            | ArbiterFields.BODY_B_ID
            | ArbiterFields.CONTACT_COUNT
            | ArbiterFields.TOTAL_IMPULSE
            | ArbiterFields.NORMAL
            | ArbiterFields.POINT_A_1
            | ArbiterFields.POINT_B_1
            | ArbiterFields.POINT_A_2
            | ArbiterFields.POINT_B_2
        ).value
        data.floatArray = self._buffer._float_arr
        data.intArray = self._buffer._int_arr
        self._data = data
        self._floats = self._buffer._float_arr
        self._ints = self._buffer._int_arr
        self._space = space_handle(space)
        self._iterator = ffi.addressof(lib, "pmSpaceArbiterIteratorFuncBatched")

    def read(self) -> tuple[list[int], list[float]] | None:
        """The arbiters of the space now (see the class doc), or None."""
        fa, ia = self._floats, self._ints
        fa.num = 0
        ia.num = 0
        lib.cpSpaceEachCachedArbiter(self._space, self._iterator, self._data)
        m = ia.num
        if not m:
            return None
        if fa.num != 4 * m:  # 12 floats per 3 ints: the layout this reader assumes
            raise PhriError(f"force sensor: unexpected pymunk batch layout ({fa.num}, {m})")
        return ffi.unpack(ia.arr, m), ffi.unpack(fa.arr, fa.num)

    @property
    def last_contact_count(self) -> int:
        """The contact count of the first arbiter of the last `read` (for tests)."""
        return int(self._ints.arr[2])
