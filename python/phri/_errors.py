"""The exception tree of phri (docs/errors.md), defined here and raised both by the compiled
core (``phri._core`` imports these classes) and by the Python package.

Every class is a `PhriError`, a `ValueError`, so ``except ValueError`` catches every error phri
raises. Each carries what it blames as attributes, so that a caller (the command line, a GUI, a
test) never has to parse the message:

- ``arg``: the argument (``"q"``, ``"masses"``) or option (``"--hold"``) at fault;
- ``index``: the element of ``arg`` (``1`` for ``masses[1]``; a row for a log), or None;
- ``field``: the dotted path of the entry in a file (``"world.substeps"``);
- ``value``: the offending value, when there is one;
- ``file``: the file at fault (a path, as given).

Each is None when it does not apply. Standard mixins where Python users expect them: an unknown
keyword or an argument of the wrong type is a `PhriTypeError` (also a `TypeError`), a missing
file a `PhriFileNotFoundError` (also a `FileNotFoundError`, with ``filename`` set).
"""

from __future__ import annotations

__all__ = [
    "ATTRIBUTES",
    "DomainError",
    "PhriError",
    "PhriFileNotFoundError",
    "PhriTypeError",
    "ShapeError",
    "SingularityError",
    "StabilityError",
]


#: The attributes every `PhriError` carries.
ATTRIBUTES = ("arg", "index", "field", "value", "file")


class PhriError(ValueError):
    """Every bad input to phri raises this (a ValueError) or a subclass; the message starts with
    what it blames, and the attributes ``arg``, ``index``, ``field``, ``value`` and ``file`` say
    it without parsing (None where they do not apply)."""

    arg: str | None
    index: int | None
    field: str | None
    value: object
    file: str | None

    def __init__(
        self,
        message: str = "",
        /,
        *,
        arg: str | None = None,
        index: int | None = None,
        field: str | None = None,
        value: object = None,
        file: object = None,
    ) -> None:
        super().__init__(message)
        self.arg = arg
        self.index = index
        self.field = field
        self.value = value
        self.file = None if file is None else str(file)

    def restated(self, message: str, **attributes: object) -> PhriError:
        """This error again (same class, same attributes, those in ``attributes`` replaced)
        with another message: what a caller raises when it adds context."""
        kept: dict[str, object] = {name: getattr(self, name, None) for name in ATTRIBUTES}
        return type(self)(message, **(kept | attributes))  # type: ignore[arg-type]

    def in_file(self, file: object) -> PhriError:
        """This error again with its message prefixed by ``file`` and ``file`` set: what a
        reader raises for an entry of a file it read."""
        return self.restated(f"{file}: {self}", file=file)


class ShapeError(PhriError):
    """An argument has the wrong length or shape (``q: expected 2 values, got 3``)."""


class DomainError(PhriError):
    """A value is NaN/inf, not positive, or outside its allowed range (including link indices
    and sizes), or so large that a result overflows, e.g. ``masses[1]: must be > 0, got -1.0``."""


class StabilityError(PhriError):
    """A configuration (e.g. reaction gains with the momentum residual) would be unstable."""


class SingularityError(PhriError):
    """A matrix that must be invertible is singular."""


class PhriTypeError(PhriError, TypeError):
    """An unknown keyword argument, or an argument of the wrong type (a string where a number
    is expected, an object that is not a `phri.PlanarArm`): also a `TypeError`."""


class PhriFileNotFoundError(PhriError, FileNotFoundError):
    """A file that does not exist: also a `FileNotFoundError` (``filename`` is ``file``)."""

    def __init__(self, message: str = "", /, **attributes: object) -> None:
        super().__init__(message, **attributes)  # type: ignore[arg-type]
        self.filename = self.file

    def __str__(self) -> str:  # the message, not OSError's "[Errno …] …: 'file'"
        return str(self.args[0]) if self.args else ""


# Shown and pickled under the public names (``phri.PhriError``), where users import them.
for _cls in (
    PhriError,
    ShapeError,
    DomainError,
    StabilityError,
    SingularityError,
    PhriTypeError,
    PhriFileNotFoundError,
):
    _cls.__module__ = "phri"
del _cls
