"""Numbers from trajectories: peaks and RMS (Tables 2 and 4), hard limits (eqs. (5), (8)),
ISO 2631-1 comfort of the sprung acceleration, and the comparison of MuJoCo with the linear
model and with the paper."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from designer.parameters import QuarterCar
from validate.analysis.comfort import WK, ComfortMetrics, comfort_metrics
from validate.analysis.paper_tables import QUANTITIES, PaperValue
from validate.sim.trajectory import Trajectory

# Paper tables are reproduced "within 1 %": relative tolerance on each entry,
# widened to the paper's own rounding where that is coarser (see PaperValue.agrees).
PAPER_RELATIVE_TOLERANCE = 0.01


@dataclass(frozen=True)
class Metrics:
    """Peaks and RMS of one trajectory (by QUANTITIES name) and its hard-limit ratios:
    suspension_limit_ratio = max|x1| / z_max (eq. (5)), tyre_load_ratio = max k_t |x2| over
    the static load 9.8 (m_s + m_u) (eq. (8)); both must stay below 1. comfort: ISO 2631-1
    of the sprung acceleration, Wk-weighted (what a rider feels, beside the paper's RMS)."""

    peaks: dict[str, float]
    rms: dict[str, float]
    suspension_limit_ratio: float
    tyre_load_ratio: float
    comfort: ComfortMetrics | None = None

    @property
    def holds_hard_limits(self) -> bool:
        return self.suspension_limit_ratio < 1.0 and self.tyre_load_ratio < 1.0


def metrics(trajectory: Trajectory, car: QuarterCar) -> Metrics:
    """Peaks, RMS and hard-limit ratios of one trajectory of `car`."""
    series = trajectory.quantities()
    peaks = {q: float(np.max(np.abs(v))) for q, v in series.items()}
    rms = {q: float(np.sqrt(np.mean(np.square(v)))) for q, v in series.items()}
    return Metrics(
        peaks=peaks, rms=rms,
        suspension_limit_ratio=peaks["suspension_deflection_m"] / car.max_suspension_deflection_m,
        tyre_load_ratio=car.tyre_stiffness_n_per_m * peaks["tyre_deflection_m"] / car.static_tyre_load_n,
        comfort=comfort_metrics(series["sprung_accel_m_per_s2"], trajectory.timestep_s, WK),
    )


def relative_difference(value: float, reference: float) -> float:
    """(value - reference) / |reference|; 0 when both are 0 (e.g. the passive force)."""
    if reference == 0.0:
        return 0.0 if value == 0.0 else float("inf")
    return (value - reference) / abs(reference)


@dataclass(frozen=True)
class ModelComparison:
    """One controller on one scenario: the linear and MuJoCo metrics side by side.

    max_abs_difference[q]: the largest |MuJoCo - linear| over the trajectory, per quantity;
    peak_relative_difference[q]: (peak_mj - peak_lin) / peak_lin;
    paper[q]: the printed value where the case is in Tables 2/4, else None.
    """

    controller: str
    spec_name: str
    linear: Metrics
    mujoco: Metrics
    max_abs_difference: dict[str, float]
    peak_relative_difference: dict[str, float]
    paper: dict[str, PaperValue | None] | None

    def paper_agreement(self, model: str) -> dict[str, bool]:
        """Per quantity with a printed value: does this model reproduce it?"""
        measured = self.linear if model == "linear" else self.mujoco
        return {q: p.agrees(measured.peaks[q], relative_tolerance=PAPER_RELATIVE_TOLERANCE)
                for q, p in (self.paper or {}).items() if p is not None}


def compare_models(linear: Trajectory, mujoco: Trajectory, car: QuarterCar, *, spec_name: str,
                   paper: dict[str, PaperValue | None] | None) -> ModelComparison:
    """MuJoCo beside the linear model (and the paper's printed peaks, when given)."""
    lin_m, mj_m = metrics(linear, car), metrics(mujoco, car)
    lin_q, mj_q = linear.quantities(), mujoco.quantities()
    return ModelComparison(
        controller=linear.controller, spec_name=spec_name, linear=lin_m, mujoco=mj_m,
        max_abs_difference={q: float(np.max(np.abs(mj_q[q] - lin_q[q]))) for q in QUANTITIES},
        peak_relative_difference={q: relative_difference(mj_m.peaks[q], lin_m.peaks[q])
                                  for q in QUANTITIES},
        paper=paper,
    )
