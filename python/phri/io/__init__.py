"""File formats: the log of a simulated run (`Log`, `save`, `load`: one `.npz` with the
signals and their JSON metadata) and results as JSON (`jsonable`)."""

from .jsonable import jsonable
from .log import FORMAT, FORMAT_VERSION, Log, load, save

__all__ = ["FORMAT", "FORMAT_VERSION", "Log", "jsonable", "load", "save"]
