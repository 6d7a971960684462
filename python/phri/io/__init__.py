"""File formats: the log of a simulated run (`Log`, `save`, `load`: one `.npz` with the
signals and their JSON metadata), results as JSON (`jsonable`) and JSON read from a user's
file (`read_json`)."""

from .jsonable import jsonable, read_json
from .log import FORMAT, FORMAT_VERSION, Log, load, save

__all__ = ["FORMAT", "FORMAT_VERSION", "Log", "jsonable", "load", "read_json", "save"]
