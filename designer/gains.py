"""Parameter-dependent gains K(alpha) of eq. (13) and the JSON file that carries them.

A gains file is JSON with at least
    "C":                      the n x 4 measurement matrix (y = C x, eq. (10)),
    "K":                      one row of n gains per vertex [N per unit of y],
    "vertex_sprung_mass_kg":  the sprung mass of the vertex each row belongs to.
Optional keys: "name", "feedback" ("state" | "output"), "delay_bound_s", "mass_range_kg",
"gamma1", "gamma2", "provenance" and whatever a designer records (seed, method, settings).
Unknown keys are kept in `extra` and written back, so a file keeps its history.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from typing import Any

import numpy as np

from designer.errors import GainsFileError
from designer.model import vertex_weights
from designer.parameters import N_STATES, MassRange
from suite import checks, files
from suite.errors import InputError

PAPER_GAINS_FILES = {"state": "paper_state_feedback.json", "output": "paper_output_feedback.json"}


@dataclass(frozen=True)
class Gains:
    """K_i (shape (N, n)) for the vertices `vertex_sprung_mass_kg` (N,), with y = C x, C (n, 4)."""

    C: np.ndarray
    K: np.ndarray
    vertex_sprung_mass_kg: tuple[float, ...]
    name: str = "gains"
    feedback: str = "output"
    extra: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        # numbers only (no strings, no booleans: np.asarray would take "1" and True)
        C = checks.matrix("C", self.C, error=GainsFileError)
        K = checks.matrix("K", self.K, error=GainsFileError)
        masses = checks.numbers_of("vertex_sprung_mass_kg", self.vertex_sprung_mass_kg,
                                   error=GainsFileError)
        if not isinstance(self.name, str):
            raise GainsFileError(f"name must be a string, got {checks.show(self.name)}")
        if C.ndim != 2 or C.shape[1] != N_STATES or not 1 <= C.shape[0] <= N_STATES:
            raise GainsFileError(f"C must be n x 4 with 1 <= n <= 4, got shape {C.shape}")
        if K.ndim != 2 or K.shape != (len(masses), C.shape[0]):
            raise GainsFileError(f"K must have one row of {C.shape[0]} gains per vertex "
                                 f"({len(masses)} vertices), got shape {K.shape}")
        if len(masses) != 2:
            raise GainsFileError(f"vertex_sprung_mass_kg must list 2 vertices (one uncertain "
                                 f"parameter), got {list(masses)}")
        if not (np.all(np.isfinite(C)) and np.all(np.isfinite(K))):
            raise GainsFileError("C and K must be finite numbers")
        if not np.any(C):
            raise GainsFileError("C must measure something, got all zeros")
        if not all(math.isfinite(m) and m > 0 for m in masses) or masses[0] == masses[1]:
            raise GainsFileError(f"vertex_sprung_mass_kg must be two distinct positive masses, "
                                 f"got {list(masses)}")
        if self.feedback not in ("state", "output"):
            raise GainsFileError(f"feedback must be 'state' or 'output', got {self.feedback!r}")
        object.__setattr__(self, "C", C)
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "vertex_sprung_mass_kg", masses)

    @property
    def vertex_range(self) -> MassRange:
        return MassRange(min(self.vertex_sprung_mass_kg), max(self.vertex_sprung_mass_kg))

    def gain_at(self, sprung_mass_kg: float) -> np.ndarray:
        """K(alpha(m_s)) of eq. (13), shape (n,)."""
        return vertex_weights(self.vertex_sprung_mass_kg, sprung_mass_kg) @ self.K

    def state_gain_at(self, sprung_mass_kg: float) -> np.ndarray:
        """K(alpha(m_s)) C, shape (4,): u = state_gain_at(m_s) @ x."""
        return self.gain_at(sprung_mass_kg) @ self.C

    def to_json_dict(self) -> dict[str, Any]:
        return {**self.extra, "name": self.name, "feedback": self.feedback,
                "C": self.C.tolist(), "K": self.K.tolist(),
                "vertex_sprung_mass_kg": list(self.vertex_sprung_mass_kg)}


# The vertex masses a controller is scheduled between: the vehicle files' mass bounds
# (designer.vehicles.KEY_BOUNDS); a vertex at 1e308 kg broke the certificate's eigen-solver.
_VERTEX_MASS_BOUNDS_KG = (1e-3, 1e6)


def check_vertex_masses(masses: tuple[float, ...], where: str) -> None:
    """InputError naming `where` for a vertex mass outside _VERTEX_MASS_BOUNDS_KG."""
    lo, hi = _VERTEX_MASS_BOUNDS_KG
    for m in masses:
        if not lo <= m <= hi:
            raise InputError(f"{where}: {m!r} kg is outside [{lo:g}, {hi:g}] kg")


def gains_from_dict(data: Any, *, source: str = "gains", default_name: str = "gains") -> Gains:
    """A `Gains` from a parsed gains file, every field checked: numbers must be JSON numbers
    (not strings or booleans) and finite, C must measure something, the vertex masses must be
    positive and distinct. Raises GainsFileError naming `source` and the field."""
    if not isinstance(data, dict):
        raise GainsFileError(f"{source}: top level must be a JSON object, got {type(data).__name__}")
    missing = [k for k in ("C", "K", "vertex_sprung_mass_kg") if k not in data]
    if missing:
        raise GainsFileError(f"{source}: missing key(s) {', '.join(missing)}")
    try:
        C = files.matrix(data["C"], f"{source}: C", cols=N_STATES)
        K = files.matrix(data["K"], f"{source}: K")
        masses = files.number_list(data["vertex_sprung_mass_kg"],
                                   f"{source}: vertex_sprung_mass_kg", positive=True)
        check_vertex_masses(masses, f"{source}: vertex_sprung_mass_kg")
        name = files.string(data.get("name", default_name), f"{source}: name")
        feedback = data.get("feedback")
        if feedback is not None:
            feedback = files.string(feedback, f"{source}: feedback")
        # What a designer records and the suite reads back: numbers, checked like the rest.
        for key in ("gamma2", "delay_bound_s"):
            if data.get(key) is not None:
                files.number(data[key], f"{source}: {key}", positive=True)
        if data.get("mass_range_kg") is not None:
            files.number_list(data["mass_range_kg"], f"{source}: mass_range_kg", length=2,
                              positive=True)
        if data.get("vehicle") is not None:
            record = data["vehicle"]
            if not isinstance(record, dict):
                raise InputError(f"{source}: vehicle must be an object, got {record!r}")
            files.string(record.get("name"), f"{source}: vehicle.name")
            digest = files.string(record.get("sha256"), f"{source}: vehicle.sha256")
            if len(digest) != 64 or any(ch not in "0123456789abcdef" for ch in digest):
                raise InputError(f"{source}: vehicle.sha256 must be 64 hex digits, got {digest!r}")
    except InputError as exc:
        raise GainsFileError(str(exc)) from None
    extra = {k: v for k, v in data.items()
             if k not in ("C", "K", "vertex_sprung_mass_kg", "name", "feedback")}
    if feedback is None:
        feedback = "state" if np.array_equal(C, np.eye(N_STATES)) else "output"
    try:
        return Gains(C=C, K=K, vertex_sprung_mass_kg=masses, name=name, feedback=feedback,
                     extra=extra)
    except GainsFileError as exc:
        raise GainsFileError(f"{source}: {exc}") from None


def paper_gains(feedback: str) -> Gains:
    """The published gains of Section 4.1 ("state") or 4.2 ("output")."""
    if feedback not in PAPER_GAINS_FILES:
        raise GainsFileError(f"no published gains for feedback {feedback!r}; "
                             f"choose from {sorted(PAPER_GAINS_FILES)}")
    text = resources.files("designer.data").joinpath(PAPER_GAINS_FILES[feedback]).read_text()
    return gains_from_dict(files.parse_json(text, source=PAPER_GAINS_FILES[feedback]),
                           source=PAPER_GAINS_FILES[feedback], default_name=f"paper-{feedback}")


def vehicle_note(gains: Gains, vehicle, *, allow_foreign: bool = False,
                 allow_flag: str = "--allow-foreign-gains") -> str | None:
    """Whether `gains` may run on `vehicle` (a designer.vehicles.Vehicle), and the note every
    table must then carry: None when the gains record this vehicle; a note when they record
    none (hand-written); for gains designed for another vehicle GainsFileError, or with
    `allow_foreign` a note that says so."""
    record = gains.extra.get("vehicle")
    if record is None:
        what = "gains" if isinstance(gains, Gains) else "controller"
        verb = "record" if isinstance(gains, Gains) else "records"
        return (f"{what} {gains.name!r} {verb} no vehicle: run on {vehicle.name!r} as given, "
                f"without a design for it")
    if record["sha256"] == vehicle.digest:
        return None
    message = (f"gains {gains.name!r} were designed for vehicle {record['name']!r} "
               f"(sha256 {record['sha256'][:12]}), not {vehicle.name!r} ({vehicle.digest[:12]})")
    if not allow_foreign:
        raise GainsFileError(f"{message}; pass {allow_flag} to run them anyway")
    return f"FOREIGN GAINS: {message}"
