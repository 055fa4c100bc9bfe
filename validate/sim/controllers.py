"""The controllers a rollout runs, and the control law that steps them.

A `Controller` is the passive suspension, or a controller file of any kind
(designer.controllers: static gains K(alpha) of eq. (13), a linear dynamic controller, a
Python class), with the note every table must carry when its vehicle is not the one
simulated. `ControlLaw` steps any mix of them for many simulations at once, the same way on
both models: at t_k the rollout hands it x_k (eq. (2)) and gets the command u_k, which then
passes the rollout's control history buffer (the delay). Static gains and linear
controllers are one discrete-time form (a static gain is a controller of order 0):
  u_k = C_d x_c,k + D_d y_k,  x_c,k+1 = A_d x_c,k + B_d y_k,  y_k = C_y x_k,
updated every control period (a whole number of simulation steps) and held between updates;
a continuous-time controller is discretised exactly (zero-order hold) at its control period.
Python controllers and FMUs are stepped one object per simulation, each step checked
(designer.controllers.checked_step: one finite force within its time budget, or a
ControllerError naming the controller, the step and what it returned); an FMU once per its
control period (default every step), like a linear controller, its force held between.

Time-varying scheduling (an online mass estimate, `validate.sim.loop`):
`ControlLaw.set_scheduling_mass(m)` re-schedules every static and every scheduled linear
controller on new masses m (nsim,) [kg] between two commands. A static gain is affine in
1/m_s (eq. (13) with eq. (42)), F(m) = alpha_1(m) K_1 C + (1 - alpha_1(m)) K_2 C, so it costs two
multiply-adds per gain; a scheduled linear controller is re-discretised at the new mass (its
state x_c is kept: frozen-time switching); a Python controller and an unscheduled linear one
do not depend on the mass. The constant-mass path is untouched: a law that is never
re-scheduled runs exactly as before, and `reset()` restores the masses it was built for.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from designer.controllers import (
    LTIController,
    PythonController,
    StateSpace,
    checked_call,
    checked_step,
)
from designer.gains import Gains, paper_gains
from designer.parameters import N_STATES
from suite.errors import InputError
from validate.sim.timegrid import WHOLE_STEP_RTOL, is_whole_steps

CONTROLLER_NAMES = ("passive", "state", "output")


@dataclass(frozen=True)
class Controller:
    """A named controller: 'passive' (spec None), or a controller file of any kind. `note`:
    what every table must say about it (gains for another vehicle, or for none)."""

    name: str
    spec: Gains | LTIController | PythonController | None
    note: str | None = None

    @property
    def kind(self) -> str:
        if self.spec is None:
            return "passive"
        return "static" if isinstance(self.spec, Gains) else self.spec.kind

    @property
    def is_passive(self) -> bool:
        return self.spec is None

    @property
    def gains(self) -> Gains | None:
        """The static gains, or None (passive, or a controller of another kind)."""
        return self.spec if isinstance(self.spec, Gains) else None

    @property
    def spec_name(self) -> str:
        """The spec's own name (its file's `name`, "paper-state-feedback", ...); `name` is the
        result's, which is the role ("state") for a published or a role-named static file."""
        return "passive" if self.spec is None else self.spec.name

    @property
    def is_linear(self) -> bool:
        """A data controller (static, lti) or passive; False for code the user named (a
        Python class or an FMU), which may be nonlinear."""
        return self.kind not in ("python", "fmu")

    def state_gain_at(self, sprung_mass_kg: float) -> np.ndarray:
        """F = K(alpha(m_s)) C (4,) of a static controller; zeros for the passive one."""
        if self.spec is None:
            return np.zeros(N_STATES)
        if not isinstance(self.spec, Gains):
            raise InputError(f"controller {self.name!r} is {self.kind}, not static gains")
        return self.spec.state_gain_at(sprung_mass_kg)

    def law(self, sprung_mass_kg: float, timestep_s: float) -> ControlLaw:
        """This controller's law for one simulation, scheduled on `sprung_mass_kg`."""
        return ControlLaw([self], [sprung_mass_kg], timestep_s=timestep_s)


def select_controllers(selection: str, gains: Sequence = (), *, published: bool = True,
                       published_note: Callable[[Gains], str | None] | None = None,
                       name_by_role: bool = False) -> tuple[Controller, ...]:
    """'passive' | 'state' | 'output' | 'all' of the built-in controllers, plus every
    controller file of `gains`: a static file of feedback kind 'state' or 'output' takes the
    place of that built-in when it is selected, every other file is added. A built-in no file
    replaces runs the published gains when `published` (each with `published_note(gains)`,
    the note its tables carry: on another vehicle, that they are foreign); without
    `published`, a built-in the selection names alone is InputError and 'all' leaves it out
    (a sweep's "whatever there is": an entry point refuses first with `missing_published`).
    Each is named by its file, or, with `name_by_role` (the report and the envelope, laid
    out as the paper's state and output feedback), a static file by the role it takes."""
    if selection not in (*CONTROLLER_NAMES, "all"):
        raise InputError(f"controller must be one of passive, state, output, all; got {selection!r}")
    static = _static_by_feedback(gains)
    names = CONTROLLER_NAMES if selection == "all" else (selection,)
    chosen = []
    for n in names:
        if n == "passive":
            chosen.append(Controller("passive", None))
        elif n in static:
            chosen.append(Controller(n if name_by_role else static[n].name, static[n]))
        elif published:
            spec = paper_gains(n)
            chosen.append(Controller(n, spec, published_note and published_note(spec)))
        elif selection != "all":
            raise InputError(f"there are no published {n}-feedback gains for this vehicle (the "
                             f"paper's are for its Table 1 car): give --controller-file FILE designed for it")
    used = {id(c.spec) for c in chosen}
    chosen += [Controller(g.name, g) for g in gains if id(g) not in used]
    names_seen = [c.name for c in chosen]
    if len(set(names_seen)) != len(names_seen):
        raise InputError(f"controller names must differ, got {names_seen}")
    return tuple(chosen)


def _static_by_feedback(gains: Sequence) -> dict[str, Gains]:
    static = {g.feedback: g for g in gains if isinstance(g, Gains)}
    if len(static) != sum(isinstance(g, Gains) for g in gains):
        raise InputError("give at most one static gains file per feedback kind (state, output)")
    return static


def missing_published(selection: str, gains: Sequence = ()) -> tuple[str, ...]:
    """The feedbacks ('state', 'output') that `selection` names and no static file of `gains`
    replaces: those run the published gains."""
    names = CONTROLLER_NAMES if selection == "all" else (selection,)
    static = _static_by_feedback(gains)
    return tuple(n for n in names if n != "passive" and n not in static)


def published_refusal(option: str, missing: Sequence[str], vehicle_name: str, *,
                      allow_flag: str = "--allow-foreign-gains",
                      files_flag: str = "--controller-file FILE") -> InputError:
    """The one line that refuses a selection of published gains on a vehicle they are not
    designed for, naming what the user can give instead."""
    kinds = " and ".join(f"{n}-feedback" for n in missing)
    return InputError(f"{option}: there are no published {kinds} gains for vehicle "
                      f"{vehicle_name!r} (the paper's are designed for its Table 1 car): pass "
                      f"{allow_flag} to run the paper's anyway (noted in every table), or give "
                      f"{files_flag} designed for it")


# -- the control law ----------------------------------------------------------------------


def period_steps(period_s: float, timestep_s: float, *, what: str) -> int:
    """A control period as a whole number of simulation steps (InputError otherwise)."""
    steps = round(period_s / timestep_s)
    if steps < 1 or not is_whole_steps(period_s, timestep_s):
        raise InputError(f"{what}: control period {period_s!r} s is not a whole number of time "
                         f"steps of {timestep_s!r} s")
    return steps


def zoh(ss: StateSpace, period_s: float) -> StateSpace:
    """The exact zero-order-hold discretisation of a continuous controller at `period_s`."""
    n, p = ss.B.shape
    if n == 0:
        return ss
    M = np.zeros((n + p, n + p))
    M[:n, :n] = ss.A
    M[:n, n:] = ss.B
    E = expm(M * period_s)
    return StateSpace(E[:n, :n], E[:n, n:], ss.C, ss.D)


def _discrete(c: Controller, mass_kg: float, timestep_s: float) -> tuple[StateSpace, int]:
    """(the controller in discrete form on the state x, its period in steps)."""
    if c.spec is None:
        return StateSpace(np.zeros((0, 0)), np.zeros((0, N_STATES)), np.zeros((1, 0)),
                          np.zeros((1, N_STATES))), 1
    if isinstance(c.spec, Gains):
        F = c.spec.state_gain_at(mass_kg)
        return StateSpace(np.zeros((0, 0)), np.zeros((0, N_STATES)), np.zeros((1, 0)),
                          F.reshape(1, N_STATES)), 1
    lti = c.spec
    ss = lti.at_mass(mass_kg)
    if lti.is_discrete:
        period = lti.control_period_s or lti.dt_s
        if not math.isclose(period, lti.dt_s, rel_tol=WHOLE_STEP_RTOL, abs_tol=0.0):
            raise InputError(f"controller {c.name!r}: a discrete controller runs at its dt_s "
                             f"{lti.dt_s!r} s, not at control_period_s {period!r} s")
    else:
        period = lti.control_period_s or timestep_s
        ss = zoh(ss, period)
    steps = period_steps(period, timestep_s, what=f"controller {c.name!r}")
    # Fold the measurement in: the law acts on the state x directly.
    return StateSpace(ss.A, ss.B @ lti.C_y, ss.C, ss.D @ lti.C_y), steps


def check_controllers(controllers: Sequence[Controller], *, timestep_s: float,
                      sprung_mass_kg: float) -> None:
    """Every controller checked whole before any simulation: a linear controller's control
    period in whole steps of `timestep_s` (InputError), a Python controller built, reset and
    stepped once (load errors InputError, a bad step ControllerError). The scenarios call it
    in their own checks, so the command line and the API refuse the same things up front."""
    for c in controllers:
        if c.is_linear:
            _discrete(c, sprung_mass_kg, timestep_s)
        elif c.kind == "fmu":
            _fmu_period_steps(c, timestep_s)
            c.spec.preflight(timestep_s, sprung_mass_kg)
        else:
            c.spec.preflight()


def _fmu_period_steps(c: Controller, timestep_s: float) -> int:
    """An FMU's control period (default the simulation step) in whole simulation steps."""
    period = c.spec.control_period_s
    return 1 if period is None else period_steps(period, timestep_s,
                                                 what=f"controller {c.name!r}")


def _new_object(c: Controller, mass_kg: float, timestep_s: float):
    """The object that steps code controller `c` in one simulation: a Python controller's
    object, or an FMU instance for its control period and scheduling mass."""
    if c.kind == "fmu":
        return c.spec.new(period_s=_fmu_period_steps(c, timestep_s) * timestep_s,
                          mass_kg=mass_kg)
    return c.spec.new()


class ControlLaw:
    """The controllers of `nsim` simulations, stepped together: `command(k, t_s, x)` with
    x (nsim, 4) the state at step k returns the commands u_k (nsim,) [N]."""

    def __init__(self, controllers: Sequence[Controller], scheduling_masses_kg: Sequence[float],
                 *, timestep_s: float):
        if len(controllers) != len(scheduling_masses_kg):
            raise ValueError("one scheduling mass per controller")
        self.nsim = len(controllers)
        self.controllers = tuple(controllers)
        linear = [i for i, c in enumerate(controllers) if c.is_linear]
        self._python = [i for i, c in enumerate(controllers) if not c.is_linear]
        forms = {i: _discrete(controllers[i], scheduling_masses_kg[i], timestep_s) for i in linear}
        n = max((f[0].order for f in forms.values()), default=0)
        self._order = n
        nsim = self.nsim
        self._A = np.zeros((nsim, n, n))
        self._B = np.zeros((nsim, n, N_STATES))
        self._C = np.zeros((nsim, n))
        self._D = np.zeros((nsim, N_STATES))
        self._period = np.ones(nsim, dtype=int)
        for i, (ss, steps) in forms.items():
            m = ss.order
            self._A[i, :m, :m], self._B[i, :m] = ss.A, ss.B
            self._C[i, :m], self._D[i] = ss.C[0], ss.D[0]
            self._period[i] = steps
        for i in self._python:
            if controllers[i].kind == "fmu":
                self._period[i] = _fmu_period_steps(controllers[i], timestep_s)
        self._C_y = {i: controllers[i].spec.C_y for i in self._python}
        self._objects = {i: _new_object(controllers[i], scheduling_masses_kg[i], timestep_s)
                         for i in self._python}
        self._every_step = bool(np.all(self._period == 1))
        self._timestep_s = timestep_s
        self._masses0 = np.array(scheduling_masses_kg, dtype=float).reshape(nsim)
        self._schedule: _Schedule | None = None
        self.reset()

    @classmethod
    def static(cls, state_gains: np.ndarray) -> ControlLaw:
        """u = F x for gains F (nsim, 4) (or (4,) for one simulation)."""
        F = np.atleast_2d(np.asarray(state_gains, dtype=float))
        law = cls.__new__(cls)
        law.nsim, law.controllers, law._python, law._order = F.shape[0], (), [], 0
        law._A = np.zeros((F.shape[0], 0, 0))
        law._B = np.zeros((F.shape[0], 0, N_STATES))
        law._C = np.zeros((F.shape[0], 0))
        law._D, law._period, law._every_step = F, np.ones(F.shape[0], dtype=int), True
        law._C_y, law._objects = {}, {}
        law._timestep_s, law._masses0, law._schedule = None, None, None
        law.reset()
        return law

    # -- time-varying scheduling ------------------------------------------------------------

    @property
    def schedulable(self) -> np.ndarray:
        """(nsim,) bool: the simulations whose controller depends on the scheduling mass (static
        gains, scheduled linear controllers); all False for a law made from raw gains."""
        if self._masses0 is None:
            return np.zeros(self.nsim, dtype=bool)
        return np.array([_is_scheduled(c) for c in self.controllers])

    @property
    def design_range_kg(self) -> np.ndarray:
        """(nsim, 2) [kg]: the vertex masses (min, max) each controller is scheduled between,
        (-inf, inf) where it does not depend on the mass."""
        out = np.tile([-np.inf, np.inf], (self.nsim, 1))
        for i, c in enumerate(self.controllers):
            vertices = _vertices(c)
            if vertices is not None:
                out[i] = (min(vertices), max(vertices))
        return out

    @property
    def scheduling_mass_kg(self) -> np.ndarray | None:
        """(nsim,) [kg]: the masses the law is scheduled on now (None for raw gains)."""
        if self._masses0 is None:
            return None
        return (self._masses0 if self._schedule is None else self._schedule.current).copy()

    def set_scheduling_mass(self, masses_kg: np.ndarray | float) -> None:
        """Re-schedule on masses (nsim,) [kg] (a scalar for all): static gains F = K(alpha(m)) C,
        scheduled linear controllers at m; the others are unchanged. ValueError for a law made
        from raw gains or a mass that is not finite and > 0."""
        if self._masses0 is None:
            raise ValueError("a control law made from raw state gains has no scheduling mass")
        m = np.asarray(masses_kg, dtype=float)
        if m.shape != (self.nsim,):
            m = np.broadcast_to(m, (self.nsim,))
        if not (np.isfinite(m).all() and (m > 0).all()):
            raise ValueError(f"scheduling masses must be finite and > 0, got {m.tolist()}")
        if self._schedule is None:
            self._schedule = _Schedule.of(self)
        sch = self._schedule
        if sch.one_static:  # one simulation of static gains: the same arithmetic on floats
            alpha_1 = (1.0 / float(m[0]) - sch.inv_vertex_2[0]) / (sch.inv_vertex_1[0]
                                                                   - sch.inv_vertex_2[0])
            self._D[0] = alpha_1 * sch.F_vertex_1[0] + (1.0 - alpha_1) * sch.F_vertex_2[0]
        elif sch.static_rows.size:
            inv = 1.0 / m[sch.static_rows]
            alpha_1 = (inv - sch.inv_vertex_2) / (sch.inv_vertex_1 - sch.inv_vertex_2)
            self._D[sch.static_rows] = (alpha_1[:, None] * sch.F_vertex_1
                                        + (1.0 - alpha_1)[:, None] * sch.F_vertex_2)
        for i in sch.lti_rows:
            if m[i] != sch.current[i]:
                ss, _ = _discrete(self.controllers[i], float(m[i]), self._timestep_s)
                k = ss.order
                self._A[i, :k, :k], self._B[i, :k] = ss.A, ss.B
                self._C[i, :k], self._D[i] = ss.C[0], ss.D[0]
        sch.current = m.copy()

    def reset(self) -> None:
        if self._schedule is not None:  # back to the masses the law was built for
            self._schedule.restore(self)
            self._schedule = None
        self._xc = np.zeros((self.nsim, self._order))
        self._held = np.zeros(self.nsim)
        for i, obj in self._objects.items():
            c = self.controllers[i]
            checked_call(obj.reset, where=f"{c.kind} controller {c.name!r}", method="reset")

    def command(self, k: int, t_s: float, x: np.ndarray) -> np.ndarray:
        """The commands u_k (nsim,) for the states x_k (nsim, 4) at step k, time t_s."""
        if self._every_step and not self._python:  # every simulation updates: nothing held
            u, self._xc = self._linear_step(x)
            return u
        update = (k % self._period) == 0
        u_new, xc_new = self._linear_step(x)
        if self._order:
            self._xc = np.where(update[:, None], xc_new, self._xc)
        u = np.where(update, u_new, self._held)
        for i in self._python:
            if update[i]:
                def where(i=i):  # formatted only if the step fails
                    c = self.controllers[i]
                    return f"{c.kind} controller {c.name!r} at step {k} (t = {t_s:.6g} s)"
                u[i] = checked_step(self._objects[i], t_s, self._C_y[i] @ x[i], where=where)
        self._held = u
        return u

    def _linear_step(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(u, x_c,k+1) of every linear controller updating on the states x (nsim, 4):
        u = C_d x_c + D_d x, x_c,k+1 = A_d x_c + B_d x; a static law (order 0) keeps x_c."""
        if not self._order:
            return np.einsum("ij,ij->i", self._D, x), self._xc
        u = np.einsum("ij,ij->i", self._C, self._xc) + np.einsum("ij,ij->i", self._D, x)
        return u, (np.einsum("ijl,il->ij", self._A, self._xc) + np.einsum("ijl,il->ij", self._B, x))


def _vertices(c: Controller) -> tuple[float, ...] | None:
    if isinstance(c.spec, Gains):
        return c.spec.vertex_sprung_mass_kg
    if isinstance(c.spec, LTIController):
        return c.spec.vertex_sprung_mass_kg
    return None


def _is_scheduled(c: Controller) -> bool:
    return _vertices(c) is not None


class _Schedule:
    """What re-scheduling a law needs, built on its first `set_scheduling_mass`: the static
    simulations' vertex gains F_i = K_i C (r, 4) and inverse vertex masses (r,), the scheduled
    linear simulations, the masses now, and the law's matrices as built (restored by reset)."""

    def __init__(self) -> None:
        self.static_rows = np.zeros(0, dtype=int)
        self.one_static = False
        self.F_vertex_1 = self.F_vertex_2 = np.zeros((0, N_STATES))
        self.inv_vertex_1 = self.inv_vertex_2 = np.zeros(0)
        self.lti_rows: list[int] = []
        self.current = np.zeros(0)
        self.saved: tuple[np.ndarray, ...] = ()

    @classmethod
    def of(cls, law: ControlLaw) -> _Schedule:
        sch = cls()
        static = [i for i, c in enumerate(law.controllers) if isinstance(c.spec, Gains)]
        sch.static_rows = np.array(static, dtype=int)
        sch.one_static = static == [0] and law.nsim == 1
        if static:
            specs = [law.controllers[i].spec for i in static]
            sch.F_vertex_1 = np.array([g.K[0] @ g.C for g in specs])
            sch.F_vertex_2 = np.array([g.K[1] @ g.C for g in specs])
            sch.inv_vertex_1 = np.array([1.0 / g.vertex_sprung_mass_kg[0] for g in specs])
            sch.inv_vertex_2 = np.array([1.0 / g.vertex_sprung_mass_kg[1] for g in specs])
        sch.lti_rows = [i for i, c in enumerate(law.controllers)
                        if isinstance(c.spec, LTIController) and c.spec.vertex_sprung_mass_kg]
        sch.current = law._masses0.copy()
        sch.saved = (law._A.copy(), law._B.copy(), law._C.copy(), law._D.copy())
        return sch

    def restore(self, law: ControlLaw) -> None:
        A, B, C, D = self.saved
        law._A[...], law._B[...], law._C[...], law._D[...] = A, B, C, D
