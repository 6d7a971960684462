"""What phri's writers and readers of files share: atomic outputs, capped inputs, bounded
messages.

An output is written under a fresh temporary name in its own directory (never a name a user's
file could have: `tempfile` picks an unused one), flushed to disk (``fsync``) and renamed into
place. An interruption (an error, a full disk, Ctrl-C, ``kill -9``) therefore leaves the old
file or the new one, never a partial file under the output's name; a failed write removes its
temporary file. With ``overwrite=False`` the rename refuses a file that appeared meanwhile
(``link`` + ``unlink``: the target is never replaced), so a user's file created while a long
run was computing is kept.

Readers take their bytes with `read_bytes` (a regular file only, so a FIFO never blocks, and
a size cap) and TOML with `read_toml`; `bounded` cuts a message that quotes a user's data.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path

from phri._errors import DomainError, PhriError, PhriFileNotFoundError

__all__ = [
    "MAX_TOML_BYTES",
    "atomic_dir",
    "atomic_file",
    "bounded",
    "nesting",
    "parse_toml",
    "read_bytes",
    "read_toml",
    "same_file",
]

#: Characters of a message shown before the rest is left out (`bounded`).
MESSAGE_LIMIT = 400


def bounded(text: str, limit: int = MESSAGE_LIMIT) -> str:
    """`text` cut to `limit` characters, stating how many were left out."""
    if len(text) <= limit:
        return text
    return f"{text[:limit]}… ({len(text) - limit} more characters)"


def same_file(a: str | os.PathLike, b: str | os.PathLike) -> bool:
    """Whether `a` and `b` name the same existing file (hard links and symlinks included)."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def _fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_dir(path: Path) -> None:
    with contextlib.suppress(OSError):  # not every system can open a directory
        _fsync(path)


def _new_file_mode() -> int:
    """0666 less the process's umask (read without changing it where the system says it)."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return 0o666 & ~int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


def _exists(target: Path) -> PhriError:
    return PhriError(f"{target}: already exists (it appeared while phri was writing); kept it")


@contextlib.contextmanager
def atomic_file(target: str | os.PathLike, *, overwrite: bool = True) -> Iterator[Path]:
    """Yields a new empty temporary file beside `target` (with `target`'s suffix, so that a
    writer choosing its format by suffix chooses the same); after the block it is synced and
    renamed to `target`. With `overwrite` False an existing `target` is refused (PhriError),
    also one created while the block ran. On any exception, Ctrl-C included, the temporary
    file is removed and `target` is untouched."""
    out = Path(target)
    parent = out.parent
    if not overwrite and os.path.lexists(out):
        raise PhriError(f"{out}: already exists; nothing written")
    try:
        fd, name = tempfile.mkstemp(
            dir=parent, prefix=f".{out.name}.", suffix=f".partial{out.suffix}"
        )
    except OSError as exc:
        raise PhriError(f"{out}: cannot write in {parent} ({exc.strerror or exc})") from None
    tmp = Path(name)
    try:
        # mkstemp makes the file private (0600): give it the mode a new file of this process
        # would have, or the mode of the file it replaces
        try:
            mode = stat.S_IMODE(os.stat(out).st_mode) if overwrite else None
        except OSError:
            mode = None
        os.fchmod(fd, _new_file_mode() if mode is None else mode)
    except OSError:
        pass
    finally:
        os.close(fd)
    try:
        yield tmp
        _fsync(tmp)
        if overwrite:
            os.replace(tmp, out)
        else:
            try:
                os.link(tmp, out)
            except FileExistsError:
                raise _exists(out) from None
            except OSError:  # no hard links here: check, then rename
                if os.path.lexists(out):
                    raise _exists(out) from None
                os.replace(tmp, out)
            else:
                os.unlink(tmp)
        _fsync_dir(parent)
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink()


@contextlib.contextmanager
def atomic_dir(target: str | os.PathLike) -> Iterator[Path]:
    """Yields a path that does not exist yet, in a fresh temporary directory beside `target`
    and with `target`'s name; whatever the block writes there (a directory, e.g. a ROS 2 bag)
    is synced and renamed to `target` afterwards. An existing `target` is refused, also one
    created while the block ran. On any exception the temporary directory is removed."""
    out = Path(target)
    parent = out.parent
    if os.path.lexists(out):
        raise PhriError(f"{out}: already exists; nothing written")
    try:
        holder = Path(tempfile.mkdtemp(dir=parent, prefix=f".{out.name}.", suffix=".partial"))
    except OSError as exc:
        raise PhriError(f"{out}: cannot write in {parent} ({exc.strerror or exc})") from None
    inner = holder / out.name
    try:
        yield inner
        for root, _, files in os.walk(inner):
            for f in files:
                _fsync(Path(root) / f)
            _fsync_dir(Path(root))
        if os.path.lexists(out):
            raise _exists(out)
        os.rename(inner, out)
        _fsync_dir(parent)
    finally:
        shutil.rmtree(holder, ignore_errors=True)


# ----------------------------------------------------------------------------------- reading
#: The largest TOML file read (a scenario, a robot, a column map).
MAX_TOML_BYTES = 1 << 20


def read_bytes(path: str | os.PathLike, what: str, limit: int) -> bytes:
    """The bytes of the regular file `path` (at most `limit` of them), or PhriError naming the
    file: a missing file, a FIFO, a device or a directory (never opened, so nothing blocks), a
    file above the cap."""
    p = Path(path)
    try:
        st = os.stat(p)
    except OSError as exc:
        why = f"{p}: cannot read the {what} ({exc.strerror or exc})"
        if isinstance(exc, FileNotFoundError):
            raise PhriFileNotFoundError(why, file=p) from None
        raise PhriError(why, file=p) from None
    if not stat.S_ISREG(st.st_mode):
        raise PhriError(f"{p}: the {what} is not a regular file", file=p)
    if st.st_size > limit:
        raise DomainError(
            f"{p}: the {what} is larger than {limit} bytes ({st.st_size})", file=p, value=st.st_size
        )
    try:
        with p.open("rb") as fh:
            data = fh.read(limit + 1)
    except OSError as exc:
        raise PhriError(f"{p}: cannot read the {what} ({exc.strerror or exc})", file=p) from None
    if len(data) > limit:
        raise DomainError(f"{p}: the {what} is larger than {limit} bytes", file=p)
    return data


def nesting(text: str) -> int:
    """The deepest nesting of brackets in JSON text, outside string literals (so that deep
    nesting can be refused before a recursive parser sees it)."""
    deepest = depth = 0
    in_string = escaped = False
    for ch in text:
        if in_string:
            if escaped:
                escaped = False
            elif ch == "\\":
                escaped = True
            elif ch == '"':
                in_string = False
        elif ch == '"':
            in_string = True
        elif ch in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif ch in "]}":
            depth -= 1
    return deepest


def parse_toml(text: str, where: str) -> dict:
    """TOML text parsed, every failure a PhriError starting with `where`: invalid syntax,
    nesting too deep for the parser, an integer with more digits than Python converts (the
    message names its key and line)."""
    import tomllib

    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise PhriError(f"{where}: invalid TOML ({bounded(str(exc), 200)})") from None
    except RecursionError:
        raise PhriError(f"{where}: invalid TOML (nested too deep)") from None
    except (ValueError, MemoryError) as exc:
        raise PhriError(f"{where}: {_long_number(text) or bounded(str(exc), 200)}") from None


def _long_number(text: str) -> str | None:
    """Where a TOML text holds an integer too long to convert: "field: …" with its table."""
    import re

    table = ""
    for k, line in enumerate(text.splitlines(), start=1):
        head = re.match(r"\s*\[+\s*([^\]]+?)\s*\]+", line)
        if head:
            table = head.group(1).replace('"', "") + "."
            continue
        m = re.match(r"\s*([^=\s]+)\s*=.*?[0-9_]{1000,}", line)
        if m:
            key = m.group(1).strip("\"'")
            return (
                f"{table}{key}: a number with too many digits (line {k}); numbers must be "
                "of a physical size"
            )
    return None


def read_toml(path: str | os.PathLike, what: str, limit: int = MAX_TOML_BYTES) -> dict:
    """A TOML file parsed: `read_bytes` (regular file, at most `limit` bytes), UTF-8
    (the first bad byte named), `parse_toml`; every failure a PhriError naming the file."""
    data = read_bytes(path, what, limit)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise PhriError(
            f"{path}: the {what} is not UTF-8 text (byte {exc.start})", file=path
        ) from None
    return parse_toml(text, str(path))


def write_text(path: str | os.PathLike, text: str) -> Path:
    """`text` written to `path` as UTF-8 through `atomic_file` (replacing an existing file of
    phri's own output, never leaving a partial one); OSError as a PhriError naming the file."""
    p = Path(path)
    try:
        with atomic_file(p) as tmp:
            tmp.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise PhriError(f"{p}: cannot write ({exc.strerror or exc})") from None
    return p


def save_figure(fig: object, path: str | os.PathLike, **kwargs: object) -> Path:
    """A matplotlib figure saved to `path` through `atomic_file` (the format from the suffix)."""
    p = Path(path)
    try:
        with atomic_file(p) as tmp:
            fig.savefig(tmp, **kwargs)  # type: ignore[attr-defined]
    except OSError as exc:
        raise PhriError(f"{p}: cannot write the figure ({exc.strerror or exc})") from None
    return p
