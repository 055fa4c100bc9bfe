"""Markdown: `report.md` of `validate report`, `envelope.md` of `validate envelope` and
`compare.md` of `validate compare`.
Pure functions of computed results (no I/O)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from validate.analysis.metrics import PAPER_RELATIVE_TOLERANCE
from validate.analysis.paper_tables import QUANTITIES
from validate.present.formats import relative
from validate.scenarios.compare import CompareResult
from validate.scenarios.envelope import EnvelopeResult
from validate.scenarios.random import RMS_QUANTITIES
from validate.scenarios.report import (
    MODEL_AGREEMENT_RELATIVE,
    PAPER_TABLES,
    PSD_BANDS_HZ,
    ReportResult,
    band_ratios,
    body_mode_peak_hz,
    passive_band_shares,
)


def _cell(text: object) -> str:
    """A table cell: pipes escaped, so that '|x1|/z_max' stays one cell."""
    return str(text).replace("|", "\\|")


def table(header: list[str], rows: list[list[object]]) -> list[str]:
    """A GitHub-flavoured markdown table, every row with the header's column count."""
    for row in rows:
        if len(row) != len(header):
            raise ValueError(f"markdown row has {len(row)} cells for {len(header)} columns: {row}")
    lines = ["| " + " | ".join(_cell(h) for h in header) + " |",
             "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return lines + [""]


def envelope_document(result: EnvelopeResult) -> str:
    """envelope.md: the bump envelope, the random-road envelope and the robustness maps."""
    return "\n".join([
        "# Hard-limit envelope and robustness", "",
        *(["**A smoke-size run (--smoke)**: the range's end masses at one speed, one road, no "
           "LMI certificates (`designer certify` gives them), no figures. It shows that every "
           "part of the envelope runs; its numbers are not for conclusions.", ""]
          if result.smoke else []),
        *(f"- {name}: {why}" for name, why in result.not_scaled.items()),
        *([""] if result.not_scaled else []),
        _envelope_markdown(result.points, gamma2=result.gamma2, certified=result.certified,
                           force_limit_n=result.force_limit_n, delay_s=result.delay_s,
                           length_m=result.bump.length_m),
        _random_envelope_markdown(result.random_points, gamma2=result.gamma2),
        robustness_markdown(result.mass_rows, result.delay_rows, result.margins,
                            delay_bound_s=result.delay_bound_s, bump=result.bump)])


def _envelope_markdown(points, *, gamma2: float | None, certified: dict[str, bool | None],
                       force_limit_n: float, delay_s: float, length_m: float) -> str:
    """The envelope as a markdown table per controller, with the findings spelled out."""
    lines = [f"## Bumps (eq. (43), l = {length_m:g} m)", "",
             f"MuJoCo effects: one-sided tyre, bump stops at +/- z_max, force limit "
             f"{force_limit_n:g} N; actuator delay {delay_s * 1e3:g} ms. Heights in m.",
             f"Guarantee: gamma2 ||w||_2 <= 1 with gamma2 = {gamma2:g} (bump height "
             f"a_g = sqrt(2 l / v0) / (pi gamma2))." if gamma2 else "No guarantee line (no gamma2).",
             ""]
    for controller in dict.fromkeys(p.controller for p in points):
        rows = [p for p in points if p.controller == controller]
        cert = certified.get(controller)
        note = {True: "certified at this gamma2", False: "NOT certified at this gamma2",
                None: "no certificate"}[cert]
        body = []
        for p in rows:
            g = "-" if p.guaranteed_height_m is None else f"{p.guaranteed_height_m:.4f}"
            ratio = ("-" if p.guaranteed_height_m is None
                     else f"{p.guaranteed_height_m / p.first_limit_height_m:.2f}")
            mj = (f"at {p.first_event_height_m:.4f} (confirmed +/-2 %)" if p.mujoco_confirms
                  else "NOT as predicted")
            body.append([f"{p.sprung_mass_kg:g}", f"{p.speed_m_per_s * 3.6:g}", g,
                         f"{p.linear_suspension_height_m:.4f}", f"{p.linear_tyre_height_m:.4f}",
                         f"{p.linear_saturation_height_m:.4f}", mj, ratio])
        lines += [f"### {controller} ({note})", ""] + table(
            ["m_s [kg]", "v0 [km/h]", "guaranteed a", "linear: x1 = z_max", "linear: lift-off",
             "linear: saturation", "MuJoCo first event", "guarantee / limit"], body)
    active = [p for p in points if p.guaranteed_height_m is not None]
    if active:
        worst = max(active, key=lambda p: p.guaranteed_height_m / p.first_limit_height_m)
        best = min(active, key=lambda p: p.guaranteed_height_m / p.first_limit_height_m)
        holds = all(p.guarantee_holds for p in active)
        lines += ["### Findings", "",
                  f"- The guarantee {'holds at every point' if holds else 'is BROKEN somewhere'}: "
                  f"the guaranteed height is {worst.guaranteed_height_m / worst.first_limit_height_m:.2f} "
                  f"of the measured hard-limit height at its tightest ({worst.controller}, "
                  f"{worst.sprung_mass_kg:g} kg, {worst.speed_m_per_s * 3.6:g} km/h) and "
                  f"{best.guaranteed_height_m / best.first_limit_height_m:.2f} at its most "
                  f"conservative ({best.controller}, {best.sprung_mass_kg:g} kg, "
                  f"{best.speed_m_per_s * 3.6:g} km/h).",
                  f"- MuJoCo's first lift-off / bump-stop / saturation comes where the linear model "
                  f"predicts it (none 2 % below that height, one 2 % above) at "
                  f"{sum(p.mujoco_confirms for p in points)} of {len(points)} points.", ""]
    return "\n".join(lines)


_ROBUSTNESS_COLUMNS = ["peak accel MuJoCo [m/s^2]", "linear", "RMS accel MuJoCo",
                       "|x1|/z_max", "tyre load/static"]


def robustness_markdown(mass_rows, delay_rows, margins, *, delay_bound_s: float, bump) -> str:
    """Robustness maps as tables, on the vehicle's bump: mass-estimate error and delay
    beyond its design bound."""
    lines = [f"## Robustness (the bump a = {bump.height_m:g} m, l = {bump.length_m:g} m, "
             f"{3.6 * bump.speed_m_per_s:g} km/h; MuJoCo and linear)", "",
             "### Mass-estimate error: K(alpha) scheduled on m_s (1 + error)", ""]
    lines += table(["controller", "m_s [kg]", "estimate [kg]", "error", *_ROBUSTNESS_COLUMNS],
                   [[r.controller, f"{r.sprung_mass_kg:g}", f"{r.estimated_mass_kg:.1f}",
                     f"{100 * (r.estimated_mass_kg / r.sprung_mass_kg - 1.0):+.0f} %",
                     *_robustness_cells(r)] for r in mass_rows])
    lines += [f"### Delay beyond the {1e3 * delay_bound_s:g} ms design bound, up to the exact "
              f"delay margin", ""]
    lines += table(["controller", "m_s [kg]", "delay [ms]", *_ROBUSTNESS_COLUMNS],
                   [[r.controller, f"{r.sprung_mass_kg:g}", f"{r.delay_s * 1e3:g}",
                     *_robustness_cells(r)] for r in delay_rows])
    lines += ["Exact delay margins (designer.exact): " + (", ".join(
        f"{c} at {m:g} kg: {1e3 * d:.1f} ms" for (c, m), d in margins.items())
        or "none (no static or continuous linear controller)"), ""]
    holds = [r for r in mass_rows if not r.diverged and max(r.suspension_ratio_mujoco,
                                                            r.tyre_ratio_mujoco) < 1.0]
    lines.append(f"Hard limits hold in {len(holds)} of {len(mass_rows)} mass-estimate runs; the "
                 f"worst |x1|/z_max there is "
                 f"{max((r.suspension_ratio_mujoco for r in mass_rows if not r.diverged), default=0):.3f}.")
    return "\n".join(lines) + "\n"


def _robustness_cells(r) -> list[str]:
    if r.diverged:
        return ["diverged", "", "", "", ""]
    return [f"{r.peak_accel_mujoco:.4f}", f"{r.peak_accel_linear:.4f}", f"{r.rms_accel_mujoco:.4f}",
            f"{r.suspension_ratio_mujoco:.3f}", f"{r.tyre_ratio_mujoco:.3f}"]


def _random_envelope_markdown(points, *, gamma2: float | None) -> str:
    """The random-road envelope section of envelope.md."""
    lines = ["## Random roads (eqs. (44)-(45), worst of the seeded roads)", "",
             "Roughness S_g(Omega_0) in Table 3 units [m^3] at which the linear model first breaks "
             "|x1| < z_max or lifts the wheel; MuJoCo with one-sided tyre and bump stops run 2 % "
             "(in amplitude) below and above it.", ""]
    lines += table(["controller", "m_s [kg]", "v0 [km/h]", "limit S_g", "class", "guaranteed S_g",
                    "MuJoCo"],
                   [[p.controller, f"{p.sprung_mass_kg:g}", f"{p.speed_m_per_s * 3.6:g}",
                     f"{p.limit_roughness_m3:.2e}", p.limit_class,
                     "-" if p.guaranteed_roughness_m3 is None else f"{p.guaranteed_roughness_m3:.2e}",
                     "confirmed" if p.mujoco_confirms else "NOT as predicted"] for p in points])
    lowest = min(points, key=lambda p: p.limit_roughness_m3)
    lines += [f"The lowest limit is {lowest.limit_roughness_m3:.2e} m^3 (class {lowest.limit_class}; "
              f"{lowest.controller}, {lowest.sprung_mass_kg:g} kg, {lowest.speed_m_per_s * 3.6:g} km/h)."]
    guaranteed = [p for p in points if p.guaranteed_roughness_m3 is not None]
    if guaranteed and gamma2:
        worst = max(p.guaranteed_roughness_m3 for p in guaranteed)
        lines.append(f"The gamma2 = {gamma2:g} guarantee covers at most S_g = {worst:.2e} m^3 over these "
                     f"records: the energy-to-peak bound grows with the road's whole energy, so on "
                     f"random roads it is conservative by orders of magnitude.")
    return "\n".join(lines) + "\n"


def _fmt(q: str, v: float | None) -> str:
    if v is None:
        return "-"
    return f"{v:.2f}" if q == "actuator_force_n" else f"{v:.4f}"


def _controller_heading(c) -> str:
    """How a controller is named in a heading: 'state feedback, paper-state-feedback' for a
    static file in a paper role, 'skyhook-py, a python controller' for any other."""
    if c.gains is not None and c.name in PAPER_TABLES:
        return f"{c.name} feedback, {c.spec_name}"
    return f"{c.name}, {'static gains' if c.gains is not None else f'a {c.kind} controller'}"


def bump_tables_markdown(result: ReportResult) -> tuple[str, list[str], int]:
    """The bump peaks per active controller, beside the passive suspension's: for the
    paper's vehicle as Tables 2 and 4 (paper | linear | MuJoCo | differences), for another
    linear | MuJoCo | difference; returns (markdown, the disagreements, how many printed
    entries were compared: 0 for another vehicle)."""
    cfg = result.config
    paper = cfg.vehicle.is_paper
    lines, misses = [], []
    compared = 0
    active = [c for c in result.random.scenario.controllers if not c.is_passive]
    passive = next(c for c in result.random.scenario.controllers if c.is_passive)
    for controller in active or [passive]:
        role = PAPER_TABLES.get(controller.name) if controller.gains is not None else None
        rows: list[list[str]] = []
        for c in ([passive] if controller is passive else [passive, controller]):
            delays = cfg.bump_delays_s
            for delay in (delays[:1] if c.is_passive else delays):
                for mass in cfg.masses_kg:
                    o = next(o for o in result.bumps[(mass, delay)].outcomes
                             if o.controller.name == c.name)
                    if o.diverged:
                        rows.append([c.name, f"{delay * 1e3:g}", f"{mass:g}", "DIVERGED",
                                     *[""] * (5 if paper else 3)])
                        misses.append(f"bump {c.name} {mass:g} kg {delay * 1e3:g} ms diverged")
                        continue
                    cmp = o.comparison
                    agree = {m: cmp.paper_agreement(m) for m in ("linear", "mujoco")}
                    for q in QUANTITIES:
                        if c.is_passive and q == "actuator_force_n":
                            continue
                        p = (cmp.paper or {}).get(q)
                        lin, mj = cmp.linear.peaks[q], cmp.mujoco.peaks[q]
                        vs_paper = None if p is None else (lin - p.value) / p.value
                        mark = ""
                        compared += p is not None
                        if p is not None and not (agree["linear"][q] and agree["mujoco"][q]):
                            mark = " **differs**"
                            misses.append(f"{role or c.name} {c.name} {mass:g} kg "
                                          f"{delay * 1e3:g} ms {q}: paper {p.text}, linear "
                                          f"{_fmt(q, lin)}, MuJoCo {_fmt(q, mj)}")
                        rows.append([f"{c.name} ({o.controller.spec_name})", f"{delay * 1e3:g}",
                                     f"{mass:g}", q,
                                     *([p.text if p else "-"] if paper else []),
                                     _fmt(q, lin), _fmt(q, mj),
                                     *([relative(vs_paper) + mark] if paper else []),
                                     relative(cmp.peak_relative_difference[q])])
        what = "peaks of the bump response"
        heading = (f"### {role} ({controller.name} feedback): {what}" if paper and role else
                   f"### {_controller_heading(controller)}: {what}" if not controller.is_passive
                   else f"### passive: {what}")
        lines += [heading, ""]
        lines += table(["controller", "tau [ms]", "m_s [kg]", "quantity",
                        *(["paper"] if paper else []), "linear", "MuJoCo",
                        *(["linear vs paper"] if paper else []), "MuJoCo vs linear"], rows)
    return "\n".join(lines), misses, compared


def random_markdown(result: ReportResult) -> tuple[str, list[str], list[str], list[str]]:
    """Figs. 5/6/9/10 as tables; returns (markdown, agreements, disagreements, notes)."""
    PSD_DELAY_S = result.config.psd_delay_s  # noqa: N806 (a constant of this report)
    r = result.random
    s = r.scenario
    active = [c for c in s.controllers if not c.is_passive]
    lines, good, bad, notes = [], [], [], []
    worst_model = 0.0
    paper = result.config.vehicle.is_paper
    bound_ms = 1e3 * result.config.vehicle.delay_bound_s

    def fig_of(c, k: int) -> str:
        """'Fig. 5' (k = 2: RMS ratio) or 'Fig. 6' (k = 3: PSD) of a paper role; else the name."""
        numbers = result.config.paper_figures(c)
        return f"Fig. {numbers[k]}" if numbers else c.name

    for c in active:
        fig = fig_of(c, 2)
        above, rows = [], []
        for d in s.delays_s:
            cells = [f"{d * 1e3:g}"]
            for m in s.sprung_masses_kg:
                lin = r.ratio_to_passive(c.name, sprung_mass_kg=m, delay_s=d, model="linear")
                mj = r.ratio_to_passive(c.name, sprung_mass_kg=m, delay_s=d, model="mujoco")
                cells += [f"{lin:.4f}", f"{mj:.4f}"]
                if not (lin < 1 and mj < 1):
                    above.append(f"{m:g} kg {d * 1e3:g} ms")
            rows.append(cells)
        lines += [f"### {fig + ' (' if fig != c.name else ''}{_controller_heading(c)}"
                  f"{')' if fig != c.name else ''}: RMS ratio active / passive of sprung "
                  f"acceleration", ""]
        lines += table(["tau [ms]", *(f"{m:g} kg {model}" for m in s.sprung_masses_kg
                                      for model in ("linear", "MuJoCo"))], rows)
        claim = (f"the paper states < 1 for every mass and tau <= {bound_ms:g} ms" if paper
                 else f"below 1 is better than passive; the delay bound is {bound_ms:g} ms")
        if above:
            bad.append(f"{fig}: RMS ratio >= 1 at {', '.join(above)} ({claim})")
        else:
            who = fig if fig == c.spec_name else f"{fig} ({c.spec_name})"
            good.append(f"{who}: RMS ratio < 1 for every mass and delay "
                        f"0-{max(s.delays_s) * 1e3:g} ms on both models"
                        + (", as the paper states" if paper else ""))
    for case in r.cases:
        if case.model != "mujoco" or case.any_diverged:
            continue
        lin = r.case(case.controller, sprung_mass_kg=case.sprung_mass_kg, delay_s=case.delay_s,
                     model="linear")
        for q in RMS_QUANTITIES:
            worst_model = max(worst_model, abs(case.mean_rms[q] / lin.mean_rms[q] - 1))
    spread = max(float(np.ptp(v) / np.mean(v)) for case in r.cases if not case.any_diverged
                 for v in case.rms.values())
    notes.append(f"road-to-road spread of every RMS (max - min over {s.n_roads} roads, relative): "
                f"{spread:.1e}. Only the phases of eq. (45) are random, so the RMS over a whole road "
                f"period is the same for every road; the spread is the residual start transient")
    (good if worst_model < MODEL_AGREEMENT_RELATIVE else bad).append(
        f"MuJoCo vs linear, mean RMS of every quantity, controller, mass and delay: largest "
        f"relative difference {worst_model:.1e} (tolerance {MODEL_AGREEMENT_RELATIVE:.0%})")

    for c in active:
        x2 = [r.ratio_to_passive(c.name, sprung_mass_kg=m, delay_s=d, model="mujoco",
                                 quantity="tyre_deflection_m")
              for m in s.sprung_masses_kg for d in s.delays_s]
        notes.append(f"{c.spec_name}: RMS tyre deflection (road holding) relative to passive "
                     f"{min(x2):.3f}-{max(x2):.3f} over every mass and delay"
                     + ("; the paper reports only the sprung acceleration ratio" if paper else ""))
    rows = []
    for c in s.controllers:
        for m in s.sprung_masses_kg:
            d = 0.0 if c.is_passive else PSD_DELAY_S
            mr = r.case(c.name, sprung_mass_kg=m, delay_s=d, model="mujoco").mean_rms
            ratios = (["-"] * 3 if c.is_passive else
                      [f"{r.ratio_to_passive(c.name, sprung_mass_kg=m, delay_s=d, model='mujoco', quantity=q):.3f}"  # noqa: E501
                       for q in RMS_QUANTITIES[:3]])
            rows.append([c.name, f"{m:g}", f"{mr['sprung_accel_m_per_s2']:.4f}",
                         f"{mr['suspension_deflection_m']:.5f}", f"{mr['tyre_deflection_m']:.5f}",
                         f"{mr['tyre_load_ratio']:.4f}", *ratios])
    lines += [f"### RMS at tau = {PSD_DELAY_S * 1e3:g} ms (mean over {s.n_roads} roads, MuJoCo)", ""]
    lines += table(["controller", "m_s [kg]", "sprung accel [m/s^2]", "x1 [m]", "x2 [m]",
                    "tyre load / static", "ratio accel", "ratio x1", "ratio x2"], rows)

    car = result.config.vehicle.car
    hop_hz = math.sqrt(car.tyre_stiffness_n_per_m / car.unsprung_mass_kg) / (2 * math.pi)
    for c in active:
        fig = fig_of(c, 3)
        rows = []
        for m in s.sprung_masses_kg:
            mj = band_ratios(r, c.name, m, "mujoco")
            lin = band_ratios(r, c.name, m, "linear")
            rows.append([f"{m:g}", f"{body_mode_peak_hz(r, 'passive', m, 0.0):.1f} / "
                                   f"{body_mode_peak_hz(r, c.name, m, PSD_DELAY_S):.1f}",
                         *(f"{a:.3f}; {b:.3f}" for a, b in zip(mj, lin, strict=True))])
        share = np.array([passive_band_shares(r, m) for m in s.sprung_masses_kg])
        rows.append(["passive share of the power", "", *(
            f"{lo:.2f}-{hi:.2f}" for lo, hi in zip(share.min(axis=0), share.max(axis=0),
                                                    strict=True))])
        lines += [f"### {fig + ' (' if fig != c.name else ''}{_controller_heading(c)}"
                  f"{')' if fig != c.name else ''}: PSD of sprung acceleration at tau = "
                  f"{PSD_DELAY_S * 1e3:g} ms, active/passive power per band (MuJoCo; linear)", ""]
        lines += table(["m_s [kg]", "body-mode peak passive / active [Hz]",
                        *(f"{lo:g}-{hi:g} Hz" for lo, hi in PSD_BANDS_HZ)], rows)
        body = [band_ratios(r, c.name, m, "mujoco")[0] for m in s.sprung_masses_kg]
        mid = [band_ratios(r, c.name, m, "mujoco")[1] for m in s.sprung_masses_kg]
        hop = [band_ratios(r, c.name, m, "mujoco")[2] for m in s.sprung_masses_kg]
        ratio = [r.ratio_to_passive(c.name, sprung_mass_kg=m, delay_s=PSD_DELAY_S, model="mujoco")
                 for m in s.sprung_masses_kg]
        msg = (f"{fig}: the active PSD is "
               f"{'below' if max(body) < 1 else 'not everywhere below'} the passive one around "
               f"the body mode (0.2-3 Hz power ratio {min(body):.2f}-{max(body):.2f}); near the "
               f"wheel hop (8-15 Hz, around the tyre-hop invariant point at {hop_hz:.2f} Hz "
               f"where no force between the masses changes the response) the ratio "
               f"is {min(hop):.2f}-{max(hop):.2f}, and at 3-8 Hz the active PSD is "
               f"{'above' if min(mid) > 1 else 'below' if max(mid) < 1 else 'on both sides of'}"
               f" the passive ({min(mid):.2f}-{max(mid):.2f}). The wheel-hop band carries "
               f"{share[:, 2].min():.0%}-{share[:, 2].max():.0%} of the passive power, which "
               f"limits the RMS ratio (here {min(ratio):.2f}-{max(ratio):.2f} at "
               f"{PSD_DELAY_S * 1e3:g} ms)")
        (good if max(body) < 1 else bad).append(
            msg + (" (the paper: 'significant improvement')" if paper else ""))
    return "\n".join(lines), good, bad, notes


def _comfort_markdown(result: ReportResult) -> str:
    """ISO 2631-1 comfort on the bump: the paper's designs against passive, beside the
    paper's peak and RMS, at every mass and delay of Tables 2 and 4 (MuJoCo; the linear
    model's a_w differs by the last column)."""
    rows = []
    for (mass, delay), bump in sorted(result.bumps.items()):
        passive = next((o for o in result.bumps[(mass, 0.0)].outcomes if o.controller.is_passive),
                       None)
        for o in bump.outcomes:
            if o.controller.is_passive and delay != 0.0:
                continue
            if o.diverged:
                rows.append([o.controller.name, f"{mass:g}", f"{delay * 1e3:g}", "diverged",
                             "", "", "", "", "", ""])
                continue
            c, lin = o.comparison.mujoco.comfort, o.comparison.linear.comfort
            ref = None if passive is None or passive.diverged else passive.comparison.mujoco.comfort
            rows.append([o.controller.name, f"{mass:g}", f"{delay * 1e3:g}",
                         f"{o.comparison.mujoco.rms['sprung_accel_m_per_s2']:.4f}",
                         f"{c.a_w_m_per_s2:.4f}",
                         "-" if ref is None else f"{c.a_w_m_per_s2 / ref.a_w_m_per_s2:.3f}",
                         f"{c.vdv_m_per_s1_75:.4f}", f"{c.mtvv_m_per_s2:.4f}",
                         " / ".join(c.comfort_reactions),
                         relative((lin.a_w_m_per_s2 - c.a_w_m_per_s2) / c.a_w_m_per_s2)])
    lines = ["## Comfort (ISO 2631-1): what a rider feels on the bump", "",
             "Sprung acceleration weighted by Wk (vertical, with band limiting; "
             "validate/analysis/comfort.py), over the whole 3 s record. a_w is the weighted "
             "RMS, VDV = (integral of a_w^4 dt)^(1/4), MTVV the largest 1 s running RMS; the "
             "reaction is the standard's Annex C for a_w. Where MTVV/a_w exceeds 1.5 the record "
             "holds a shock and MTVV and VDV are the measures that count (ISO 2631-1 6.3).", "",
             *table(["controller", "m_s [kg]", "tau [ms]", "RMS accel (paper's measure)",
                     "a_w Wk [m/s^2]", "a_w / passive", "VDV [m/s^1.75]", "MTVV [m/s^2]",
                     "Annex C reaction", "linear vs MuJoCo a_w"], rows)]
    return "\n".join(lines) + "\n"


def _certificates_markdown(result: ReportResult) -> str:
    """The LMI certificate of each gain set, one line each."""
    lines = ["## LMI certificates (designer.lmi)", ""]
    for name, cert in result.certificates.items():
        if not cert.get("available"):
            lines.append(f"- {name}: {cert.get('reason', 'certificate not available')}")
            continue
        g1 = cert.get("gamma1")
        lines.append(f"- {name}: certified = {cert.get('certified')}, gamma_1 = "
                     f"{g1 if isinstance(g1, str) or g1 is None else f'{g1:.4g}'}, gamma_2 = "
                     f"{cert.get('gamma2')}, beta = {cert.get('beta')}, status "
                     f"{cert.get('status')!r}, tau_bar = {cert.get('delay_bound_s', 0) * 1e3:g} ms")
    if not result.certificates:
        lines.append("- no gains (passive only)")
    return "\n".join(lines) + "\n"


def _cost_line(costs: dict[str, float]) -> str:
    """What MuJoCo cost on the random roads, against a bare mj_step loop measured in the run."""
    if "mujoco_over_bare_mj_step" not in costs:
        return ""
    return (f"MuJoCo on the random roads: {costs['steps_per_model'] / 1e6:.1f} M steps in "
            f"{costs['mujoco_s']:.1f} s, {1e6 * costs['mujoco_s_per_step']:.2f} us per step "
            f"(batched, closed loop), {costs['mujoco_over_bare_mj_step']:.2f} times a bare "
            f"mj_step loop measured in this run ({1e6 * costs['bare_mj_step_s_per_step']:.2f} us "
            f"per step); the linear model {costs['linear_s']:.1f} s.")


def report_markdown(result: ReportResult, *, figures: list[tuple[str, list[Path]]],
                    out_dir: Path, versions: dict[str, str], command: str,
                    wall_time_s: float) -> str:
    """report.md: what agrees and what does not, the settings, the bump peaks (Tables 2/4),
    the random roads (Figs. 5/6/9/10), the certificates, the robustness maps and the figures
    ((label, paths) each). What the paper prints or states is cited for its vehicle only."""
    s = result.random.scenario
    v = result.config.vehicle
    bump_md, bump_misses, compared = bump_tables_markdown(result)
    random_md, good, bad, notes = random_markdown(result)
    if bump_misses:
        bad += [f"bump peaks: {m}" if not v.is_paper else f"Tables 2/4: {m}"
                for m in bump_misses]
    elif compared:
        good.insert(0, f"Tables 2 and 4: all {compared} printed entries compared are reproduced "
                       f"by both models within {PAPER_RELATIVE_TOLERANCE:.0%} or the printed "
                       f"rounding (active rows only for the published gains)")
    bump = result.config.bump()
    bound_ms = 1e3 * v.delay_bound_s
    title = ("# Section 4 reproduced on MuJoCo and on the linear model" if v.is_paper else
             f"# Section 4's protocol on vehicle {v.name}, MuJoCo and the linear model")
    smoke = ([f"**A smoke-size run (--smoke)**: {len(result.config.masses_kg)} masses, "
              f"{s.n_roads} road, the bumps on a {result.config.bump_timestep_s:g} s step, no "
              f"LMI certificates, no figures. It shows that every part of the report runs; its "
              f"numbers are not for conclusions.", ""] if result.config.smoke else [])
    notes_md = [f"- note on {c.name}: {c.note}" for c in s.controllers if c.note]
    sources = ("Sources: **paper** = as printed (Tables 2, 4); **linear** = exact ZOH "
               "discretisation of eq. (3) with the delayed sampled-data loop; **MuJoCo** = the "
               "MJCF quarter-car, RK4. Differences are relative." if v.is_paper else
               f"Vehicle {v.name} is not the paper's car, so nothing here is compared with the "
               f"paper's numbers: **linear** = exact ZOH discretisation of eq. (3) with the "
               f"delayed sampled-data loop; **MuJoCo** = the MJCF quarter-car, RK4. Its design "
               f"range is {v.mass_range.min_kg:g}-{v.mass_range.max_kg:g} kg and its delay "
               f"bound {bound_ms:g} ms. Differences are relative.")
    not_comparable = ("- not comparable: the paper prints no numbers for Figs. 5, 6, 9, 10; they "
                      "are checked against its statements. PSD levels depend on the road's unit "
                      "interpretation (validate/sim/ROADS.md); ratios do not." if v.is_paper else
                      "- PSD levels depend on the road's unit interpretation "
                      "(validate/sim/ROADS.md); ratios do not.")
    lines = [
        title, "", *smoke,
        f"Command: `{command}`  ",
        f"Compute wall time {wall_time_s:.1f} s (bumps {result.timings_s.get('bumps', 0):.1f} s, "
        f"random roads {result.timings_s.get('random_roads', 0):.1f} s, certificates "
        f"{result.timings_s.get('certificates', 0):.1f} s, robustness maps "
        f"{result.timings_s.get('robustness', 0):.1f} s); "
        + ", ".join(f"{k} {val}" for k, val in versions.items()) + "  ",
        _cost_line(result.costs), "",
        sources, "",
        "## What agrees and what does not", "",
        *notes_md,
        *(f"- agrees: {g}" for g in good),
        *(f"- **does not agree**: {b}" for b in bad),
        *(f"- note: {n}" for n in notes),
        not_comparable,
        "",
        "## Settings", "",
        f"- vehicle {v.name} ({v.source}); sprung masses "
        + ", ".join(f"{m:g}" for m in result.config.masses_kg) + f" kg; delay bound "
        f"{bound_ms:g} ms",
        "- controllers: " + ", ".join(f"{c.name} ({c.kind})" for c in s.controllers),
        f"- bumps: eq. (43), a = {bump.height_m:g} m, l = {bump.length_m:g} m, "
        f"{bump.speed_m_per_s * 3.6:g} km/h, dt = {result.config.bump_timestep_s:g} s, tau = "
        + " and ".join(f"{d * 1e3:g}" for d in result.config.bump_delays_s) + " ms",
        f"- random roads: class {s.road_class}, {s.speed_m_per_s * 3.6:g} km/h, {s.n_roads} roads "
        f"(seed {s.seed}), delays " + ", ".join(f"{d * 1e3:g}" for d in s.delays_s) + " ms, "
        f"dt = {s.timestep_s:g} s; RMS and PSD over one road period ({s.window_s:g} s) after a "
        f"lead-in of {s.lead_in_s(s.controllers[0]):g} s (passive) / "
        f"{s.lead_in_s(s.controllers[-1]):g} s (active); roads shared by every case",
        "", "## Tables 2 and 4" if v.is_paper else "## Bump peaks", "", bump_md,
        "## Random roads: Figs. 5, 6, 9, 10" if v.is_paper else "## Random roads", "", random_md,
        _comfort_markdown(result),
        _certificates_markdown(result),
        robustness_markdown(*result.robustness, delay_bound_s=v.delay_bound_s, bump=bump)
        + ("\n![robustness](figures/robustness.png)\n" if result.config.figures else ""),
        "## Figures", "",
        *([] if result.config.figures else ["None drawn: a smoke-size run.", ""]),
    ]
    for label, paths in figures:
        png = next(p for p in paths if p.suffix == ".png")
        lines.append(f"- {label}: [{png.name}]({png.relative_to(out_dir)}) "
                     f"(and {', '.join(p.name for p in paths if p.suffix != '.png')})")
    lines.append("")
    lines += [f"![{label}]({next(p for p in ps if p.suffix == '.png').relative_to(out_dir)})"
              for label, ps in figures]
    return "\n".join(lines) + "\n"


def _num(x: float | None, fmt: str = ".3f", *, none: str = "n/a", inf: str = "diverged") -> str:
    if x is None:
        return none
    if math.isnan(x):
        return "-"
    return inf if math.isinf(x) else format(x, fmt)


def compare_headline(result: CompareResult) -> list[str]:
    """The findings in sentences: who keeps stability and the limits up to the bound, who
    loses them where a paper design keeps them, and how MuJoCo and the linear model agree."""
    bound = f"{result.config.vehicle.delay_bound_s * 1e3:g} ms"
    keep = [s.name for s in result.standings if s.keeps]
    lose = result.lost_where_paper_keeps()
    lines = []
    if lose:
        paper = [s.name for s in result.standings if s.name.startswith("paper-") and s.keeps]
        for name, where in lose.items():
            more = f" (+{len(where) - 3} more)" if len(where) > 3 else ""
            lines.append(f"{name} loses inside the {bound} bound what {' and '.join(paper)} "
                         f"keep{'s' if len(paper) == 1 else ''}: {'; '.join(where[:3])}{more}")
    elif len(keep) == len(result.standings):
        lines.append(f"every controller keeps stability and both hard limits up to {bound} at "
                     f"every mass and delay compared")
    else:
        for s in result.standings:
            if not s.keeps:
                lines.append(f"{s.name}: {s.verdict}")
    for s in result.standings:
        if s.comfort_loss:
            best = min(c.rms_ratio["mujoco"] for c in s.cells)
            lines.append(f"{s.name} is {s.comfort_loss} (its best: {best:.3f})")
    best = next((s for s in result.standings if s.keeps), None)
    if best is not None:
        lines.append(f"first on the leaderboard: {best.name} (worst RMS ratio to passive "
                     f"{best.worst_rms_ratio():.3f} up to the bound, mean "
                     f"{best.mean_rms_ratio('mujoco'):.3f}, on MuJoCo)")
    return lines


_LEADERBOARD_HEADER = ["rank", "controller", "kind", "verdict (up to the delay bound)",
                       "RMS ratio MuJoCo (worst / mean)", "linear", "peak accel MuJoCo [m/s^2]",
                       "bump VDV Wk MuJoCo [m/s^1.75]",
                       "|x1|/z_max MuJoCo / linear", "tyre load/static MuJoCo / linear",
                       "delay margin [ms]", "exact H-inf (tau <= bound)", "certified gamma1"]


def _leaderboard_rows(result: CompareResult) -> list[list[str]]:
    """The leaderboard's cells, one row per controller in rank order (_LEADERBOARD_HEADER)."""
    rows = []
    for rank, s in enumerate(result.standings, 1):
        margin = s.delay_margin_s
        rows.append([
            str(rank), s.name, s.controller.kind, s.verdict,
            f"{_num(s.worst_rms_ratio('mujoco'))} / {_num(s.mean_rms_ratio('mujoco'))}",
            f"{_num(s.worst_rms_ratio('linear'))} / {_num(s.mean_rms_ratio('linear'))}",
            _num(s.peak_accel("mujoco")), _num(s.bump_vdv("mujoco")),
            f"{_num(s.limit_ratio('mujoco', 'suspension_limit_ratio'))} / "
            f"{_num(s.limit_ratio('linear', 'suspension_limit_ratio'))}",
            f"{_num(s.limit_ratio('mujoco', 'tyre_load_ratio'))} / "
            f"{_num(s.limit_ratio('linear', 'tyre_load_ratio'))}",
            _num(None if margin is None else 1e3 * margin, ".1f", inf="inf"),
            _num(s.max_hinf, ".3f", inf="unstable"),
            _num(s.gamma1, ".4f", none="n/a") if s.gamma1 is None or math.isfinite(s.gamma1)
            else "not certified"])
    return rows


def compare_markdown(result: CompareResult, *, figure: str, versions: dict[str, str],
                     command: str, wall_time_s: float) -> str:
    """compare.md: the findings, the leaderboard, every cell, the settings and the figure."""
    cfg, v = result.config, result.config.vehicle
    s0 = result.random.scenario
    bump = cfg.bump()
    cell_rows = []
    for s in result.standings:
        for c in s.cells:
            b = {m: c.bump[m] for m in ("mujoco", "linear")}

            def peak(m: str, q: str = "sprung_accel_m_per_s2", b=b) -> str:
                return "-" if b[m] is None else f"{b[m].peaks[q]:.4g}"

            def lim(m: str, attr: str, b=b) -> str:
                return "-" if b[m] is None else f"{getattr(b[m], attr):.3f}"

            def vdv(m: str, b=b) -> str:
                return "-" if b[m] is None else f"{b[m].comfort.vdv_m_per_s1_75:.4g}"

            cell_rows.append([
                s.name, f"{c.sprung_mass_kg:g}", f"{c.delay_s * 1e3:g}",
                f"{peak('mujoco')} / {peak('linear')}", f"{vdv('mujoco')} / {vdv('linear')}",
                f"{lim('mujoco', 'suspension_limit_ratio')} / {lim('linear', 'suspension_limit_ratio')}",
                f"{lim('mujoco', 'tyre_load_ratio')} / {lim('linear', 'tyre_load_ratio')}",
                f"{_num(c.rms_ratio['mujoco'])} / {_num(c.rms_ratio['linear'])}",
                c.diverged or ""])
    lines = [
        f"# Controllers compared on vehicle {v.name}", "",
        f"Command: `{command}`  ",
        f"Compute wall time {wall_time_s:.1f} s (bumps {result.timings_s.get('bumps', 0):.1f} s, "
        f"random roads {result.timings_s.get('random_roads', 0):.1f} s, exact analysis and "
        f"certificates {result.timings_s.get('analysis', 0):.1f} s); "
        + ", ".join(f"{k} {val}" for k, val in versions.items()), "",
        "## Findings", "",
        *(f"- note on {name}: {note}" for name, note in cfg.notes.items()),
        *(f"- {line}" for line in compare_headline(result)), "",
        "## Leaderboard", "",
        "Worst over every mass and delay simulated unless said; ranked: controllers that keep "
        "stability and both hard limits up to the delay bound first, each group by its worst "
        "RMS ratio to passive up to the bound. Delay "
        "margin and exact H-inf (sprung acceleration over road velocity, (m/s^2)/(m/s)) are "
        f"over the whole range {v.mass_range.min_kg:g}-{v.mass_range.max_kg:g} kg (n/a: a "
        "Python or discrete controller, judged by simulation only); the certified gamma1 is the "
        "LMI bound of eqs. (31)-(40) (n/a: not static gains).", "",
        *table(_LEADERBOARD_HEADER, _leaderboard_rows(result)),
        f"![compare]({figure})", "",
        "## Every mass and delay", "",
        "Each cell MuJoCo / linear; the hard limits must stay below 1.", "",
        *table(["controller", "m_s [kg]", "tau [ms]", "peak accel [m/s^2]",
                "VDV Wk [m/s^1.75]", "|x1|/z_max",
                "tyre load/static", "RMS ratio to passive", "diverged"], cell_rows),
        "## Settings", "",
        f"- vehicle {v.name} ({v.source}); design range {v.mass_range.min_kg:g}-"
        f"{v.mass_range.max_kg:g} kg, delay bound {v.delay_bound_s * 1e3:g} ms",
        "- masses " + ", ".join(f"{m:g}" for m in cfg.masses_kg) + " kg; delays "
        + ", ".join(f"{d * 1e3:g}" for d in cfg.delays_s) + " ms",
        f"- bump: eq. (43), a = {bump.height_m:g} m, l = {bump.length_m:g} m, "
        f"{bump.speed_m_per_s * 3.6:g} km/h, dt = {cfg.bump_timestep_s:g} s",
        f"- random roads: class {s0.road_class}, {s0.speed_m_per_s * 3.6:g} km/h, "
        f"{s0.n_roads} roads (seed {s0.seed}), dt = {s0.timestep_s:g} s, RMS over one road "
        f"period ({s0.window_s:g} s)",
        f"- MuJoCo-only effects: {cfg.effects.describe()}",
        f"- certificates at gamma2 = {cfg.gamma2:g} (or the one a gains file records), tau_bar "
        f"= {v.delay_bound_s * 1e3:g} ms",
        *(f"- {s.name}: {s.certificate_note}" for s in result.standings if s.certificate_note),
    ]
    return "\n".join(lines) + "\n"


def _jitter_failure_reason(point) -> str:
    """Why a jitter point fails, named: 'unstable', 'diverged', 'tyre lift-off (bump)',
    '|x1| >= z_max (bump)' (MuJoCo's verdict first, as JitterPoint.failure), '' if it holds."""
    for p in point.models.values():
        if p.failure == "hard limit":
            broken = [name for name, ratio in (("|x1| >= z_max", p.bump_suspension_limit_ratio),
                                               ("tyre lift-off", p.bump_tyre_load_ratio))
                      if not ratio < 1.0]
            return " and ".join(broken) + " (bump)"
        if p.failure:
            return p.failure
    return ""


def jitter_series_label(kind: str, rate_hz: float | None) -> str:
    """'sinusoidal 0.5 Hz', 'random, new delay every 2 s', 'constant'."""
    if kind == "constant":
        return "constant"
    if kind == "random":
        return f"random, new delay every {1.0 / rate_hz:g} s"
    return f"{kind} {rate_hz:g} Hz"


def _margin_ms(margin_s: float) -> str:
    """An exact delay margin in ms, 'n/a' where none exists (a Python or discrete controller)."""
    return "n/a" if math.isnan(margin_s) else f"{1e3 * margin_s:.1f}"


def _design_name(sweep, design: str) -> str:
    """'state feedback' for the published gains of a role, the controller's name otherwise."""
    c = next(c for c in sweep.controllers if c.name == design)
    return f"{design} feedback" if c.gains is not None and design in PAPER_TABLES else design


def jitter_headline(result, *, vehicle_name: str) -> list[str]:
    """The findings of a jitter sweep, one sentence per design (for jitter.md and the terminal):
    where the constant delay fails, the first failure under jitter and what held."""
    s = result.sweep
    top_ms = 1e3 * s.amplitudes_s[-1]
    lines = []
    for design in s.designs:
        ms = lambda x: f"{1e3 * x:g}"  # noqa: E731
        const = []
        for m in s.sprung_masses_kg:
            f = result.first_failure(design, m, "constant", None) if s.include_constant else None
            const.append(f"{ms(f.amplitude_s + s.base_delay_s)}" if f else f"> {top_ms:g}")
        values = [result.constant_delay_margin_s[(design, m)] for m in s.sprung_masses_kg]
        margins = ("/".join(_margin_ms(v) for v in values) + " ms"
                   if not all(math.isnan(v) for v in values) else "none: not a linear loop")
        masses = "/".join(f"{m:g}" for m in s.sprung_masses_kg)
        text = (f"{_design_name(s, design)} at {masses} kg: " + (
            f"a constant delay fails at {'/'.join(const)} ms (exact margins {margins}); "
            if s.include_constant else f"exact constant-delay margins {margins}; "))
        failures = [(result.first_failure(design, m, k, r), m, k, r)
                    for dd, k, r, m in s.series_keys() if dd == design and k != "constant"]
        failed = [x for x in failures if x[0] is not None]
        if failed:
            worst = min(failed, key=lambda x: (x[0].amplitude_s, x[1]))
            reasons = sorted({_jitter_failure_reason(f) for f, *_ in failed})
            text += (f"under jitter the first failure is at A = {ms(worst[0].amplitude_s)} ms "
                     f"({jitter_series_label(worst[2], worst[3])}, {worst[1]:g} kg: "
                     f"{_jitter_failure_reason(worst[0])}); failures seen: {', '.join(reasons)}")
        else:
            text += "no jitter series failed"
        series = dict.fromkeys((k, r) for _, _, k, r in failures)
        held = [jitter_series_label(k, r) for k, r in series
                if all(f is None for f, _, kk, rr in failures if (kk, rr) == (k, r))]
        if held:
            text += f"; held to A = {top_ms:g} ms at every mass: {', '.join(held)}"
        lines.append(text)
    return lines


def jitter_markdown(result, *, vehicle_name: str, figure: str | None,
                    note: str | None = None) -> str:
    """jitter.md: per design a table of every (mass, jitter kind, rate): the first failing
    amplitude and its reason, the largest delay applied there, the exact constant-delay margin
    beside it, and the amplitude from which the RMS ratio to passive is no better than 1; the
    figure's file (None: a smoke-size run, which draws none)."""
    s = result.sweep
    top_ms = 1e3 * s.amplitudes_s[-1]
    base_ms = 1e3 * s.base_delay_s
    steps = sorted({round(1e3 * (b - a), 6) for a, b in zip(s.amplitudes_s, s.amplitudes_s[1:],
                                                              strict=False)})
    names = ", ".join(f"{c.name} ({c.spec_name}, {c.kind})" for c in s.controllers)
    lines = ["# Delay jitter: how much the controllers take", "",
             f"**{result.outside_certificate}.** The paper's certificate holds for a constant "
             f"delay only; each point's time-varying certificate (inside or outside, with its "
             f"bound) is in jitter.json.", ""]
    if note:
        lines += [f"**{note}**", ""]
    if s.smoke:
        lines += ["**A smoke-size run (--smoke): it checks that the sweep runs on this vehicle "
                  "and these controllers; its numbers are not for conclusions.**", ""]
    lines += [
        f"Vehicle {vehicle_name}; controllers {names}, static gains scheduled on the true "
        f"mass. Each series delays every command by a delay in [{base_ms:g}, {base_ms:g} + A] "
        f"ms: a sinusoid or sawtooth at the rate given, or a random delay drawn uniformly every "
        f"1/rate s (validate.sim.delay; the actuator applies the newest command that has "
        f"arrived); the reference is the constant delay {base_ms:g} + A. A runs from "
        f"{1e3 * s.amplitudes_s[0]:g} to {top_ms:g} ms in steps of "
        f"{'/'.join(f'{x:g}' for x in steps)} ms, and a series stops at its first failure.", "",
        f"Per point, on MuJoCo and on the linear model: the mean RMS sprung acceleration over "
        f"one road period on {s.n_roads} class {s.road_class} road{'s' if s.n_roads > 1 else ''} "
        f"at {3.6 * s.speed_m_per_s:g} km/h (seed {s.seed}) over the passive suspension's "
        f"(below 1: better than passive), and the bump of eq. (43) (a = {s.bump.height_m:g} m, "
        f"l = {s.bump.length_m:g} m, {3.6 * s.bump.speed_m_per_s:g} km/h) with "
        f"{s.settle_s:g} s of settling; time step {s.timestep_s:g} s. A point fails when a "
        f"model diverges, when the bump response does not decay (unstable: no exact test "
        f"exists for a time-varying delay), or when a bump hard limit breaks (|x1| >= z_max, "
        f"or the dynamic tyre load above the static load: lift-off).", "",
        "## Findings", ""]
    lines += [f"- {line}." for line in jitter_headline(result, vehicle_name=vehicle_name)]
    lines.append("")
    header = ["m_s [kg]", "jitter", "first failure: A [ms]", "reason",
              "max delay applied there [ms]", "constant-delay margin [ms]",
              "RMS ratio >= 1 from A [ms]", "worst RMS ratio before failure", "peak accel [m/s^2]"]
    for design in s.designs:
        c = next(c for c in s.controllers if c.name == design)
        title = _design_name(s, design)
        lines += [f"## {title}" + ("" if c.spec_name == title else f" ({c.spec_name})"), ""]
        rows = []
        for d, kind, rate, m in s.series_keys():
            if d != design:
                continue
            series = result.series(design, m, kind, rate)
            f = result.first_failure(design, m, kind, rate)
            b = result.first_without_benefit(design, m, kind, rate)
            holding = [p for p in series if not p.failure]
            worst_rms = max((max(v.rms_ratio for v in p.models.values()) for p in holding),
                            default=float("nan"))
            peak = max((max(v.bump_peak_accel_m_per_s2 for v in p.models.values())
                        for p in holding), default=float("nan"))
            rows.append([
                f"{m:g}", jitter_series_label(kind, rate),
                f"{1e3 * f.amplitude_s:g}" if f else f"held to {top_ms:g}",
                _jitter_failure_reason(f) if f else "-",
                f"{1e3 * max(v.max_applied_delay_s for v in f.models.values()):.0f}" if f else "-",
                _margin_ms(result.constant_delay_margin_s[(design, m)]),
                f"{1e3 * b.amplitude_s:g}" if b else f"never up to {top_ms:g}",
                "-" if math.isnan(worst_rms) else f"{worst_rms:.3f}",
                "-" if math.isnan(peak) else f"{peak:.3f}"])
        lines += table(header, rows)
    lines += ["Worst RMS ratio and peak acceleration: the largest over the amplitudes the series "
              "held (MuJoCo and linear). The constant-delay margin is the exact delay margin of "
              "loop (14) (designer.exact) at that mass; every number is in jitter.json.", ""]
    if figure is not None:
        lines += ["## Figure", "", f"![jitter]({figure})", ""]
    return "\n".join(lines)
