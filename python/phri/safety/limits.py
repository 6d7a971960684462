"""Safety limits for contact with a person: ISO/TS 15066 power-and-force limiting, per body region.

The table ships with the package (``phri/data/iso_ts_15066.json``): for each body region of the
ISO/TS 15066:2016 body model, the maximum permissible **quasi-static** force (clamping, or the
part unable to recoil) and the multiplier for **transient** contact (the part can recoil), both
from Annex A, Table A.2; and the effective mass and spring constant of the part (Table A.3).
Pressure limits (N/cm², per specific body area) are not included: the simulation has no contact
area. Some values, N:

    region          quasi-static  transient
    hand                 140         280
    lower_arm            160         320
    chest                140         280
    face                  65         (none: judged against 65 throughout)
    skull_forehead       130         (none: judged against 130 throughout)

Use your own limits with ``load_limits(path)`` (same JSON layout; see the shipped file) or
``--limits FILE`` on the command line.

Judging a run (`LimitTable.judge`): every contact episode (contact after at least
``gap_s`` without contact) has a transient phase, its first ``transient_window_s`` (default
0.5 s), judged against the transient limit, and a quasi-static phase after it, judged against the
quasi-static limit. A clamped part (backed by a wall: it cannot recoil) and a region without a
transient value are judged against the quasi-static limit throughout. The 0.5 s split is a
project choice (the usual length of the transient phase in ISO/TS 15066 measurements), not a
value of Table A.2; set your own.

Forces are in N, times in s, masses in kg, stiffnesses in N/m (the file stores N/mm, as the
standard does).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from phri import PhriError
from phri._checks import flags, number, shown

__all__ = [
    "DEFAULT_TRANSIENT_WINDOW_S",
    "Judgement",
    "LimitTable",
    "RegionLimits",
    "default_limits",
    "load_limits",
]

#: Length of the transient phase of a contact episode (s): project choice, see the module doc.
DEFAULT_TRANSIENT_WINDOW_S = 0.5
#: A contact-free gap (s) this long ends a contact episode.
DEFAULT_GAP_S = 0.02
_FORMAT = "phri.safety.limits"


@dataclass(frozen=True)
class RegionLimits:
    """The limits of one body region.

    Attributes:
        region: the region's key (``"hand"``, ``"lower_arm"``, ...).
        name: its name in the standard ("Hands and fingers").
        quasi_static_force_n: maximum permissible quasi-static force (N).
        transient_force_n: maximum permissible transient force (N), or None where the table
            gives none (the quasi-static limit then applies throughout).
        effective_mass_kg: effective mass of the body model (kg), or None.
        stiffness_n_per_m: effective spring constant of the body model (N/m), or None.
    """

    region: str
    name: str
    quasi_static_force_n: float
    transient_force_n: float | None
    effective_mass_kg: float | None
    stiffness_n_per_m: float | None

    def permissible_speed(self, robot_mass_kg: float, *, transient: bool = True) -> float:
        """The largest relative speed (m/s) at which a free impact stays within the limit, by
        the energy model of ISO/TS 15066 Annex A: ½ μ v² = F² / (2k), so v = F / √(μ k), with
        μ = (1/m_robot + 1/m_body)⁻¹ (kg). `robot_mass_kg`: the robot's effective mass at the
        contact point (kg). Needs the region's mass and spring constant."""
        if self.effective_mass_kg is None or self.stiffness_n_per_m is None:
            raise PhriError(f"{self.region}: the table gives no effective mass or spring constant")
        if not (math.isfinite(robot_mass_kg) and robot_mass_kg > 0.0):
            raise PhriError(
                f"robot_mass_kg: must be finite and > 0, got {robot_mass_kg}", arg="robot_mass_kg"
            )
        force = (
            self.transient_force_n
            if transient and self.transient_force_n is not None
            else self.quasi_static_force_n
        )
        mu = 1.0 / (1.0 / robot_mass_kg + 1.0 / self.effective_mass_kg)
        return force / math.sqrt(mu * self.stiffness_n_per_m)


@dataclass(frozen=True)
class Judgement:
    """One run judged against its region's limits (forces in N).

    Attributes:
        region: the ISO region used (aliases resolved).
        quasi_static_limit_n, transient_limit_n: the limits applied (transient_limit_n equals
            the quasi-static limit where none applies: clamped part or no transient value).
        peak_transient_n: the largest force in the transient phases (0 without contact).
        peak_quasi_static_n: the largest force in the quasi-static phases (0 if none).
        transient_ok, quasi_static_ok, passed: the verdicts (passed = both).
        margin: the smallest ``1 − peak / limit`` over both phases (negative: exceeded).
    """

    region: str
    quasi_static_limit_n: float
    transient_limit_n: float
    peak_transient_n: float
    peak_quasi_static_n: float
    transient_ok: bool
    quasi_static_ok: bool
    passed: bool
    margin: float

    def as_dict(self, prefix: str = "iso_") -> dict[str, Any]:
        """The fields as a flat dict with `prefix` on every key (for table rows)."""
        return {f"{prefix}{k}": v for k, v in self.__dict__.items()}


class LimitTable:
    """Body-region limits loaded from a JSON file (`default_limits`, `load_limits`).

    Attributes:
        regions: region key → `RegionLimits`.
        aliases: other names → region key (``"head"`` → ``"skull_forehead"``).
        source: where the values come from (the file's ``source`` text).
        path: the file read (None when built from a dict).
    """

    def __init__(self, data: dict[str, Any], *, path: Path | None = None) -> None:
        where = str(path) if path is not None else "limits"
        if not isinstance(data, dict):
            raise PhriError(f"{where}: expected a JSON object at the top level")
        if data.get("format", _FORMAT) != _FORMAT:
            raise PhriError(f"{where}: format must be {_FORMAT!r}, got {data.get('format')!r}")
        raw = data.get("regions")
        if not isinstance(raw, dict) or not raw:
            raise PhriError(f"{where}: 'regions' must be a non-empty object of body regions")
        self.path = path
        self.source: str = str(data.get("source", ""))
        self.regions: dict[str, RegionLimits] = {
            key: _region(where, key, value) for key, value in raw.items()
        }
        aliases = data.get("aliases", {})
        if not isinstance(aliases, dict):
            raise PhriError(f"{where}: 'aliases' must be an object of name → region")
        for name, target in aliases.items():
            if not isinstance(target, str) or target not in self.regions:
                raise PhriError(
                    f"{where}: aliases.{name}: unknown region {shown(target)}; "
                    f"expected one of {sorted(self.regions)}"
                )
        self.aliases: dict[str, str] = dict(aliases)

    def __repr__(self) -> str:
        return f"LimitTable({len(self.regions)} regions from {self.path or 'a dict'})"

    def resolve(self, region: str) -> str:
        """The region key for `region` (an alias resolved); PhriError if unknown."""
        if region in self.regions:
            return region
        if region in self.aliases:
            return self.aliases[region]
        known = sorted(self.regions) + sorted(self.aliases)
        raise PhriError(f"region: no limits for {region!r}; the table has {known}", arg="region")

    def __getitem__(self, region: str) -> RegionLimits:
        return self.regions[self.resolve(region)]

    def __contains__(self, region: object) -> bool:
        return region in self.regions or region in self.aliases

    def judge(
        self,
        force: np.ndarray,
        contact: np.ndarray,
        dt: float,
        region: str,
        *,
        clamped: bool = False,
        transient_window_s: float = DEFAULT_TRANSIENT_WINDOW_S,
        gap_s: float = DEFAULT_GAP_S,
    ) -> Judgement:
        """Judges a force history against `region`'s limits (see the module doc).

        Args:
            force: contact force magnitude per tick (N), shape (T,).
            contact: whether the part touches the robot per tick, shape (T,) bool.
            dt: the tick (s).
            region: body region or alias.
            clamped: the part is backed by a wall (cannot recoil): quasi-static limit throughout.
            transient_window_s: length of the transient phase of each contact episode (s).
            gap_s: a contact-free gap that ends an episode (s).
        """
        lim = self[region]
        f = np.asarray(force, dtype=np.float64)
        c = np.asarray(contact, dtype=bool)
        if f.shape != c.shape or f.ndim != 1:
            raise PhriError(f"force, contact: need equal 1-D shapes, got {f.shape} and {c.shape}")
        if not (math.isfinite(dt) and dt > 0.0):
            raise PhriError(f"dt: must be finite and > 0, got {dt}", arg="dt")
        qs = lim.quasi_static_force_n
        tr = qs if (clamped or lim.transient_force_n is None) else lim.transient_force_n
        transient = transient_mask(c, dt, transient_window_s, gap_s)
        fc = np.where(c, f, 0.0)
        peak_t = float(fc[transient].max()) if transient.any() else 0.0
        steady = c & ~transient
        peak_q = float(fc[steady].max()) if steady.any() else 0.0
        t_ok, q_ok = peak_t <= tr, peak_q <= qs
        return Judgement(
            region=lim.region,
            quasi_static_limit_n=qs,
            transient_limit_n=tr,
            peak_transient_n=peak_t,
            peak_quasi_static_n=peak_q,
            transient_ok=bool(t_ok),
            quasi_static_ok=bool(q_ok),
            passed=bool(t_ok and q_ok),
            margin=float(min(1.0 - peak_t / tr, 1.0 - peak_q / qs)),
        )


def transient_mask(contact: np.ndarray, dt: float, window_s: float, gap_s: float) -> np.ndarray:
    """Ticks in the transient phase: the first `window_s` (s) of every contact episode, an
    episode starting at a contact after at least `gap_s` (s) without contact (or at the first
    contact). Returns a bool array like `contact`."""
    c = flags("contact", contact)
    dt = number("dt", dt, low=0.0, low_open=True)
    window_s = number("window_s", window_s, low=0.0)
    gap_s = number("gap_s", gap_s, low=0.0)
    out = np.zeros_like(c)
    if not c.any():
        return out
    idx = np.flatnonzero(c)
    gap_ticks = max(round(gap_s / dt), 1)
    starts = idx[np.concatenate(([True], np.diff(idx) > gap_ticks))]
    width = max(round(window_s / dt), 0)
    for s in starts:
        out[s : s + width] = True
    return out & c


def _number(where: str, key: str, value: Any, *, required: bool, positive: bool = True) -> Any:
    if value is None:
        if required:
            raise PhriError(f"{where}: {key}: required")
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise PhriError(f"{where}: {key}: expected a number, got {shown(value)}")
    try:
        v = float(value)
    except OverflowError:
        raise PhriError(f"{where}: {key}: too large, got {shown(value)}") from None
    if not math.isfinite(v) or (positive and v <= 0.0):
        raise PhriError(f"{where}: {key}: must be finite and > 0, got {shown(value)}")
    return v


def _region(where: str, key: str, value: Any) -> RegionLimits:
    if not isinstance(value, dict):
        raise PhriError(f"{where}: regions.{key}: expected an object, got {shown(value)}")
    path = f"regions.{key}"
    known = {
        "name",
        "quasi_static_force_n",
        "transient_multiplier",
        "transient_force_n",
        "effective_mass_kg",
        "spring_constant_n_per_mm",
    }
    extra = sorted(set(value) - known)
    if extra:
        raise PhriError(f"{where}: {path}: unknown field(s) {extra}; expected {sorted(known)}")
    qs = _number(
        where, f"{path}.quasi_static_force_n", value.get("quasi_static_force_n"), required=True
    )
    mult = _number(
        where, f"{path}.transient_multiplier", value.get("transient_multiplier"), required=False
    )
    tf = _number(where, f"{path}.transient_force_n", value.get("transient_force_n"), required=False)
    if mult is not None and tf is not None:
        raise PhriError(
            f"{where}: {path}: give transient_multiplier or transient_force_n, not both"
        )
    transient = tf if tf is not None else (qs * mult if mult is not None else None)
    if transient is not None and not math.isfinite(transient):
        raise PhriError(
            f"{where}: {path}: quasi_static_force_n × transient_multiplier overflows "
            f"({qs!r} × {mult!r})"
        )
    mass = _number(
        where, f"{path}.effective_mass_kg", value.get("effective_mass_kg"), required=False
    )
    k_mm = _number(
        where,
        f"{path}.spring_constant_n_per_mm",
        value.get("spring_constant_n_per_mm"),
        required=False,
    )
    stiffness = None if k_mm is None else 1000.0 * k_mm
    if stiffness is not None and not math.isfinite(stiffness):
        raise PhriError(
            f"{where}: {path}.spring_constant_n_per_mm: too large: {k_mm!r} N/mm overflows in N/m"
        )
    return RegionLimits(
        region=key,
        name=str(value.get("name", key)),
        quasi_static_force_n=qs,
        transient_force_n=transient,
        effective_mass_kg=mass,
        stiffness_n_per_m=stiffness,
    )


def load_limits(path: str | os.PathLike | None = None) -> LimitTable:
    """The limit table in the JSON file at `path` (None: the shipped ISO/TS 15066 table).
    Every problem (missing file, invalid JSON, a bad value) raises `phri.PhriError` naming the
    file and the field."""
    if path is None:
        return default_limits()
    from phri.io import read_json

    p = Path(path)
    return LimitTable(read_json(p, "the limits file"), path=p)


_DEFAULT: LimitTable | None = None


def default_limits() -> LimitTable:
    """The shipped table (ISO/TS 15066:2016 Annex A, Tables A.2 and A.3), read once."""
    global _DEFAULT
    if _DEFAULT is None:
        ref = resources.files("phri") / "data" / "iso_ts_15066.json"
        data = json.loads(ref.read_text(encoding="utf-8"))
        _DEFAULT = LimitTable(data, path=Path(str(ref)))
    return _DEFAULT
