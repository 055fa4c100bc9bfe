"""Section 4 reproduced: Tables 2 and 4 and Figs. 3-10 on MuJoCo and on the linear model,
computed (`build_report` -> `ReportResult`); `validate.present` writes the figures,
report.md and report.json from it.

Every number is labelled by where it came from: "paper" (as printed), "linear" (exact ZOH
model), "MuJoCo" (RK4 physics engine). The paper prints no numbers for Figs. 5, 6, 9 and 10,
so those are compared with its statements ("ratio below 1 for tau <= 50 ms", "significant
improvement"), not with values.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from designer.controllers import as_run_on
from designer.errors import CertificateError
from designer.gains import Gains
from designer.parameters import DEFAULT_GAMMA2, QuarterCar
from designer.vehicles import PAPER_VEHICLE, Vehicle
from suite.cluster import TaskRunner, run_tasks
from validate.scenarios import envelope
from validate.scenarios.bump import BumpResult, BumpScenario, run_bumps_on
from validate.scenarios.random import RandomResult, RandomScenario, run_random_split
from validate.sim.controllers import Controller, select_controllers
from validate.sim.defaults import BUMP_TIMESTEP_S
from validate.sim.defaults import RANDOM_TIMESTEP_S as DEFAULT_RANDOM_TIMESTEP_S
from validate.sim.roads import Bump, kmh_to_m_per_s
from validate.sim.timegrid import delay_grid_s, floor_to_grid_s

FULL_N_ROADS, REDUCED_N_ROADS, SMOKE_N_ROADS = 50, 4, 1
# A smoke-size run (--smoke: does the command work on this vehicle and these controllers?)
# simulates its bumps on the random roads' 1 ms step instead of 0.1 ms: a tenth of the steps.
SMOKE_BUMP_TIMESTEP_S = 1e-3
# ... and solves no LMI (each takes seconds): its certificates say where to get them.
SMOKE_CERTIFICATE = {"available": False, "reason": "not computed in a smoke-size run (designer "
                                                   "certify --controller-file FILE gives it)"}
# Figs. 5/9 sweep the delay over [0, tau_bar] in 10 steps (0-50 ms in 5 ms for the paper);
# Figs. 6/10 show the PSD at a fifth of the bound (the paper's 10 ms). Every delay is put on
# the run's time grid (validate.sim.timegrid.delay_grid_s), so any bound works.
DELAY_STEPS = 10
PSD_DELAY_FRACTION = 0.2
# The paper's figures of each role of Section 4: (bump at tau = 0, bump at the bound, RMS
# ratio against the delay, PSD); a controller in no role gets the same figures unnumbered.
PAPER_FIGURES = {"state": (3, 4, 5, 6), "output": (7, 8, 9, 10)}
# The paper's tables of bump peaks per role.
PAPER_TABLES = {"state": "Table 2", "output": "Table 4"}

# MuJoCo and the linear model are the same physics: their RMS values must agree within 1 %;
# measured ~1e-7 at dt = 1e-3 s, so a miss is a bug, not integration.
MODEL_AGREEMENT_RELATIVE = 0.01

# Frequency bands [Hz] for the PSD statement: body mode, between, wheel hop (11.25 Hz), above.
PSD_BANDS_HZ = ((0.2, 3.0), (3.0, 8.0), (8.0, 15.0), (15.0, 40.0))


@dataclass(frozen=True)
class ReportConfig:
    """What `validate report` computes: the vehicle, the controllers (passive first; None:
    the vehicle's default, the passive suspension and, for the paper's vehicle, the published
    state and output feedback), reduced or full size, seed, random-road step. For the paper's
    vehicle this is Section 4; for another, its protocol (the range's ends and nominal mass,
    delays up to its bound on the time grid, its bump and road). A smoke-size run (smoke)
    is smaller than reduced: the range's ends, one road, the bumps on a 1 ms step, no LMI
    certificates, no figures; it checks that everything runs, its numbers are not for conclusions."""

    chosen: tuple[Controller, ...] | None = None
    reduced: bool = False
    smoke: bool = False
    seed: int = 0
    random_timestep_s: float = DEFAULT_RANDOM_TIMESTEP_S
    vehicle: Vehicle = PAPER_VEHICLE

    @property
    def masses_kg(self) -> tuple[float, ...]:
        """The range's ends and the nominal mass (smoke: the ends)."""
        masses = self.vehicle.table_masses_kg
        return (masses[0], masses[-1]) if self.smoke else masses

    @property
    def bump_timestep_s(self) -> float:
        return SMOKE_BUMP_TIMESTEP_S if self.smoke else BUMP_TIMESTEP_S

    @property
    def figures(self) -> bool:
        """Whether the report draws its figures (not in a smoke-size run)."""
        return not self.smoke

    @property
    def bump_delays_s(self) -> tuple[float, float]:
        """Tables 2/4 and Figs. 3/4 and 7/8: no delay and the bound (on the bump's grid)."""
        return (0.0, floor_to_grid_s(self.vehicle.delay_bound_s, self.bump_timestep_s))

    @property
    def psd_delay_s(self) -> float:
        """Figs. 6/10: a fifth of the bound, on the random roads' grid."""
        return floor_to_grid_s(PSD_DELAY_FRACTION * self.vehicle.delay_bound_s,
                               self.random_timestep_s)

    @property
    def delays_s(self) -> tuple[float, ...]:
        """Figs. 5/9: 0 to the bound in DELAY_STEPS steps (reduced: 0, the PSD delay, the
        bound; smoke as reduced), every one on the random roads' grid."""
        grid = delay_grid_s(self.vehicle.delay_bound_s, self.random_timestep_s, DELAY_STEPS + 1)
        if self.reduced or self.smoke:
            return tuple(sorted({0.0, self.psd_delay_s, grid[-1]}))
        return tuple(sorted({*grid, self.psd_delay_s}))

    @property
    def n_roads(self) -> int:
        if self.smoke:
            return SMOKE_N_ROADS
        return REDUCED_N_ROADS if self.reduced else FULL_N_ROADS

    @staticmethod
    def paper_figures(controller: Controller) -> tuple[int, int, int, int] | None:
        """The paper's figure numbers of a static controller in the role of its state or
        output feedback (named by role), or None."""
        if controller.gains is None:
            return None
        return PAPER_FIGURES.get(controller.name)

    def controllers(self) -> tuple[Controller, ...]:
        """Exactly the controllers the report runs, tabulates and plots."""
        if self.chosen is not None:
            return self.chosen
        return select_controllers("all", published=self.vehicle.is_paper, name_by_role=True)

    def bump(self) -> Bump:
        d = self.vehicle.scenario
        return Bump(height_m=d.bump_height_m, length_m=d.bump_length_m,
                    speed_m_per_s=kmh_to_m_per_s(d.bump_speed_kmh))

    def bump_scenarios(self, controllers: tuple[Controller, ...]
                       ) -> dict[tuple[float, float], BumpScenario]:
        """(mass, delay) -> the vehicle's bump at that mass and delay, every controller."""
        return {(m, d): BumpScenario(car=self.vehicle.at_mass(m), delay_s=d, bump=self.bump(),
                                     timestep_s=self.bump_timestep_s, controllers=controllers,
                                     vehicle_name=self.vehicle.name)
                for m in self.masses_kg for d in self.bump_delays_s}

    def random_scenario(self, controllers: tuple[Controller, ...]) -> RandomScenario:
        d = self.vehicle.scenario
        return RandomScenario(controllers=controllers, sprung_masses_kg=self.masses_kg,
                              delays_s=self.delays_s, car=self.vehicle.car,
                              road_class=d.random_road_class,
                              speed_m_per_s=kmh_to_m_per_s(d.random_speed_kmh),
                              n_roads=self.n_roads, seed=self.seed,
                              timestep_s=self.random_timestep_s, psd_delays_s=(self.psd_delay_s,),
                              vehicle_name=self.vehicle.name)

    def check(self) -> None:
        """Build every scenario once: each checks its inputs and work caps (ScenarioError),
        so a report that cannot run is refused before any simulation."""
        controllers = self.controllers()
        self.bump_scenarios(controllers)
        self.random_scenario(controllers)


@dataclass(frozen=True)
class ReportResult:
    """Everything `validate report` computes, with the wall time of each part."""

    config: ReportConfig
    bumps: dict[tuple[float, float], BumpResult]  # (mass, delay) -> passive, state, output
    random: RandomResult
    certificates: dict[str, dict[str, Any]]  # gains name -> summary (or "not available")
    timings_s: dict[str, float] = field(default_factory=dict)
    # validate.envelope robustness maps: (mass-estimate rows, delay rows, delay margins)
    robustness: tuple[list, list, dict] = ((), (), {})
    # The random roads' rollout costs and their MuJoCo time against a bare mj_step loop.
    costs: dict[str, float] = field(default_factory=dict)

    @property
    def any_diverged(self) -> bool:
        return self.random.any_diverged or any(b.any_diverged for b in self.bumps.values())

def certificate_summary(gains: Gains, *, car: QuarterCar, delay_bound_s: float
                        ) -> dict[str, Any]:
    """The LMI certificate of the gains (designer.lmi) in its JSON form, at the gamma_2 and
    delay bound the gains file records (gamma_2 is not in the paper: the designer's default
    otherwise; the bound: the vehicle's); a certificate that fails is reported as not
    available, never fatal."""
    from designer.lmi import certify

    gamma2 = float(gains.extra.get("gamma2") or DEFAULT_GAMMA2)
    delay_bound_s = float(gains.extra.get("delay_bound_s") or delay_bound_s)
    try:
        cert = certify(gains, gamma2=gamma2, delay_bound_s=delay_bound_s, car=car)
    except CertificateError as exc:
        return {"available": False, "reason": f"certificate contradicts exact analysis: {exc}"}
    return {"available": True, "delay_bound_s": delay_bound_s, **cert.to_json_dict()}

def build_report(config: ReportConfig, *, runner: TaskRunner | None = None,
                 progress: Callable[[str], None] | None = None) -> ReportResult:
    """Every computation of the report: the bumps of Tables 2/4, the random roads of Figs.
    5/6/9/10, the certificates and the robustness maps, with their wall times. The work is
    split into tasks (a bump, a slice of the roads, a certificate, a robustness map) run on
    `runner` (None: in this process); every split gives the same numbers."""
    controllers = config.controllers()
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    scenarios = config.bump_scenarios(controllers)
    bumps = dict(zip(scenarios, run_bumps_on(runner, list(scenarios.values()), progress=progress),
                     strict=True))
    timings["bumps"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    random = run_random_split(config.random_scenario(controllers), runner, progress=progress)
    timings["random_roads"] = time.perf_counter() - t0
    costs = _mujoco_costs(random, config)

    t0 = time.perf_counter()
    with_gains = [c for c in controllers if c.gains is not None]
    if config.smoke:  # the LMIs were 60 % of a smoke-size run; `designer certify` gives them
        summaries = [SMOKE_CERTIFICATE] * len(with_gains)
    else:
        summaries = run_tasks(runner, certificate_summary, [dict(
            gains=as_run_on(c.gains, config.vehicle), car=config.vehicle.car,
            delay_bound_s=config.vehicle.delay_bound_s)
            for c in with_gains], progress=progress, what="certificates")
    certificates = {c.spec_name: cert for c, cert in zip(with_gains, summaries, strict=True)}
    timings["certificates"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    errors = envelope.mass_estimate_errors(reduced=config.reduced, smoke=config.smoke)
    v = config.vehicle
    active = [c for c in controllers if not c.is_passive]
    mass_rows = [row for rows in run_tasks(runner, envelope.mass_estimate_map, [dict(
        controllers=(c,), errors=errors, masses_kg=config.masses_kg, car=v.car,
        bump=config.bump()) for c in active], progress=progress,
        what="robustness to the mass estimate") for row in rows]
    delay_parts = run_tasks(runner, envelope.delay_map, [dict(
        controllers=(c,), masses_kg=(m,), car=v.car, bump=config.bump(),
        delay_step_s=envelope.delay_map_step_s(v.delay_bound_s, reduced=config.reduced,
                                               smoke=config.smoke))
        for c in active for m in config.masses_kg], progress=progress,
        what="robustness to the delay")
    delay_rows = [row for rows, _ in delay_parts for row in rows]
    margins = {k: d for _, part in delay_parts for k, d in part.items()}
    timings["robustness"] = time.perf_counter() - t0
    return ReportResult(config, bumps, random, certificates, timings,
                        robustness=(mass_rows, delay_rows, margins), costs=costs)


def _mujoco_costs(random: RandomResult, config: ReportConfig) -> dict[str, float]:
    """The random roads' MuJoCo time per step against a bare mj_step loop's, the latter measured
    now on this machine (the random roads are ~97 % of the report's simulated steps)."""
    from mjcf.quarter_car import build_model
    from validate.sim.rollout import bare_step_cost_s

    c = dict(random.costs)
    if not c.get("steps_per_model"):
        return c
    qc = build_model(config.vehicle.car, timestep_s=config.random_timestep_s)
    bare = bare_step_cost_s(qc)
    c["bare_mj_step_s_per_step"] = bare
    c["mujoco_s_per_step"] = c["mujoco_s"] / c["steps_per_model"]
    c["mujoco_over_bare_mj_step"] = c["mujoco_s_per_step"] / bare
    return c


def band_ratios(result: RandomResult, controller: str, mass: float, model: str) -> list[float]:
    """Active/passive ratio of the acceleration PSD integrated over each of PSD_BANDS_HZ."""
    a = result.case(controller, sprung_mass_kg=mass, delay_s=result.scenario.psd_delays_s[0],
                    model=model)
    p = result.case("passive", sprung_mass_kg=mass, delay_s=0.0, model=model)
    f = a.psd_freq_hz
    out = []
    for lo, hi in PSD_BANDS_HZ:
        band = (f >= lo - 1e-9) & (f < hi - 1e-9)
        out.append(float(np.sum(a.psd_accel_m2_per_s4_per_hz[band])
                         / np.sum(p.psd_accel_m2_per_s4_per_hz[band])))
    return out

def passive_band_shares(result: RandomResult, mass: float) -> list[float]:
    """Fraction of the passive acceleration power (MuJoCo) in each of PSD_BANDS_HZ."""
    p = result.case("passive", sprung_mass_kg=mass, delay_s=0.0, model="mujoco")
    f, psd = p.psd_freq_hz, p.psd_accel_m2_per_s4_per_hz
    total = np.sum(psd)
    return [float(np.sum(psd[(f >= lo - 1e-9) & (f < hi - 1e-9)]) / total)
            for lo, hi in PSD_BANDS_HZ]

def body_mode_peak_hz(result: RandomResult, controller: str, mass: float, delay: float) -> float:
    """Frequency of the body-mode peak (below 5 Hz) of the MuJoCo acceleration PSD [Hz]."""
    c = result.case(controller, sprung_mass_kg=mass, delay_s=delay, model="mujoco")
    f, p = c.psd_freq_hz, c.psd_accel_m2_per_s4_per_hz
    low = f < 5.0  # the body-mode peak
    return float(f[low][np.argmax(p[low])])
