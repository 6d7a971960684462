"""The typed TOML/JSON conversion of the scenario files: `phri._parsing` (a module below both
`phri.io` and `phri.sim`, so that reading a robot description needs no simulator)."""

from phri._parsing import MAX_ENTRIES, MAX_INT, MAX_MAGNITUDE, MAX_STRING, build, drop_none

__all__ = ["MAX_ENTRIES", "MAX_INT", "MAX_MAGNITUDE", "MAX_STRING", "build", "drop_none"]
