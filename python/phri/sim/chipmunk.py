"""The one door to pymunk's C library (Chipmunk/Munk2D through its cffi binding).

The world's per-substep and per-tick work runs in Rust (`phri._core._SimWorld`), which calls
Chipmunk's C functions directly: this module hands it their addresses (`world_functions`, each
checked against the C type the Rust side declares) and those of the space and the bodies
(`address`); the hand's script runs there too. What reads or sets a body from Python
(`phri.sim.Hand.state`) uses the accessors below on the raw handles: pymunk's property
wrappers cost 3–4× the C calls (measured: 0.7 µs per property write, 0.15 µs direct).
pyproject pins pymunk 7, whose binding (`pymunk._chipmunk`) this module relies on; importing
it with another pymunk fails with one clear error. Building the scene (bodies, shapes, joints)
uses pymunk's public API.
"""

from __future__ import annotations

from typing import Any

import pymunk

try:
    from pymunk._chipmunk import ffi, lib
except ImportError as exc:  # pragma: no cover - depends on the installed pymunk
    raise ImportError(
        f"phri.sim needs pymunk 7 (its cffi binding); found pymunk {pymunk.version} ({exc})"
    ) from exc

__all__ = [
    "address",
    "body_handle",
    "position",
    "set_position",
    "set_velocity",
    "space_handle",
    "velocity",
    "world_functions",
]

#: Body accessors on a handle (`body_handle`): (x, y) structs with .x, .y.
position = lib.cpBodyGetPosition
velocity = lib.cpBodyGetVelocity
set_position = lib.cpBodySetPosition
set_velocity = lib.cpBodySetVelocity


def body_handle(body: pymunk.Body) -> Any:
    """The C handle of a pymunk body, for the accessors above."""
    return body._body


def space_handle(space: pymunk.Space) -> Any:
    """The C handle of a pymunk space, for `address`."""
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
