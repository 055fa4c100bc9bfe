"""Output folders: the files of `validate report`, `validate envelope`, `validate compare` and
`validate jitter`, written into a folder that `suite.files.staged_folder` swaps in when
complete (with the manifest of every file, written last). Every file name here is fixed by
the code (a figure's number, a built-in controller's role), never taken from a file."""

from __future__ import annotations

import os
from pathlib import Path

from suite import files
from validate.present import figures as F
from validate.present.json_doc import compare_json, envelope_json, jitter_json, report_json
from validate.present.markdown import (
    compare_markdown,
    envelope_document,
    jitter_markdown,
    report_markdown,
)
from validate.scenarios.compare import CompareResult
from validate.scenarios.envelope import EnvelopeResult
from validate.scenarios.report import ReportResult


def write_figures(result: ReportResult, out_dir: Path) -> dict[int, list[Path]]:
    """Figs. 3-10 and the robustness maps (PNG + PDF) under out_dir/figures; returns the
    paths of each paper figure by its number."""
    fig_dir = out_dir / "figures"
    written: dict[int, list[Path]] = {}
    for number, (controller, delay) in result.config.figures.items():
        by_mass = {m: result.bumps[(m, delay)] for m in result.config.masses_kg}
        written[number] = F.save_figure(F.bump_figure(by_mass, controller=controller,
                                                      figure_number=number),
                                        fig_dir, f"fig{number}_bump_{controller}_{delay * 1e3:g}ms")
    for number, controller in ((5, "state"), (9, "output")):
        written[number] = F.save_figure(F.rms_ratio_figure(result.random, controller=controller,
                                                           figure_number=number),
                                        fig_dir, f"fig{number}_rms_ratio_{controller}")
    for number, controller in ((6, "state"), (10, "output")):
        written[number] = F.save_figure(F.psd_figure(result.random, controller=controller,
                                                     delay_s=result.config.psd_delay_s,
                                                     figure_number=number),
                                        fig_dir, f"fig{number}_psd_{controller}")
    F.save_figure(F.robustness_figure(*result.robustness), fig_dir, "robustness")
    return written


def write_report(result: ReportResult, out_dir: str | os.PathLike, *, versions: dict[str, str],
                 command: str = "validate report", wall_time_s: float = float("nan")) -> list[Path]:
    """Figures (PNG + PDF), report.md and report.json under out_dir (a folder being built,
    `suite.files.staged_folder`); returns every path."""
    out_dir = Path(out_dir)
    figures = write_figures(result, out_dir)
    md = files.write_text(out_dir / "report.md", report_markdown(
        result, figures=figures, out_dir=out_dir, versions=versions, command=command,
        wall_time_s=wall_time_s))
    js = files.write_json(out_dir / "report.json", report_json(result))
    return [p for ps in figures.values() for p in ps] + [md, js]


def write_envelope(result: EnvelopeResult, out_dir: str | os.PathLike) -> list[Path]:
    """The figures envelope, envelope_random and robustness (PNG + PDF), envelope.md and
    envelope.json under out_dir (a folder being built); returns every path."""
    out_dir = Path(out_dir)
    written = F.save_figure(F.envelope_figure(result.points), out_dir, "envelope")
    written += F.save_figure(F.random_envelope_figure(result.random_points), out_dir,
                             "envelope_random")
    written += F.save_figure(F.robustness_figure(result.mass_rows, result.delay_rows,
                                                 result.margins), out_dir, "robustness")
    written.append(files.write_text(out_dir / "envelope.md", envelope_document(result)))
    written.append(files.write_json(out_dir / "envelope.json", envelope_json(result)))
    return written


def write_compare(result: CompareResult, out_dir: str | os.PathLike, *, versions: dict[str, str],
                  command: str, wall_time_s: float) -> list[Path]:
    """compare.png/.pdf, compare.md and compare.json under out_dir (a folder being built)."""
    out_dir = Path(out_dir)
    written = F.save_figure(F.compare_figure(result), out_dir, "compare")
    written.append(files.write_text(out_dir / "compare.md", compare_markdown(
        result, figure="compare.png", versions=versions, command=command,
        wall_time_s=wall_time_s)))
    written.append(files.write_json(out_dir / "compare.json", compare_json(result)))
    return written


def write_jitter(result, out_dir: str | os.PathLike, *, vehicle_name: str,
                 note: str | None = None) -> list[Path]:
    """jitter.png/.pdf, jitter.md and jitter.json under out_dir (a folder being built)."""
    out_dir = Path(out_dir)
    written = F.save_figure(F.jitter_figure(result), out_dir, "jitter")
    written.append(files.write_text(out_dir / "jitter.md", jitter_markdown(
        result, vehicle_name=vehicle_name, figure="jitter.png", note=note)))
    written.append(files.write_json(out_dir / "jitter.json", jitter_json(
        result, vehicle_name=vehicle_name, note=note)))
    return written
