"""Output folders: the files of `validate report`, `validate envelope`, `validate compare` and
`validate jitter`, written into a folder that `suite.files.staged_folder` swaps in when
complete (with the manifest of every file, written last). Every file name here is fixed by
the code (a figure's number, a built-in controller's role), never taken from a file."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

from suite import cli, files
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


def _write_markdown(path: Path, text: str) -> Path:
    """A Markdown document with the terminal's control characters escaped, as on the terminal
    (suite.cli.printable): a name from a file may hold ESC or a bidi override (U+202E), which
    would reorder or hide what a viewer of the document shows."""
    return files.write_text(path, cli.printable(text))


def _report_figures(result: ReportResult) -> Iterator[tuple[str, str, F.Figure]]:
    """(label, file stem, figure) of every report figure, drawn one at a time, per active
    controller: its bumps at no delay and at the bound, its RMS ratio against the delay, its
    PSD. A static controller in the role of the paper's state or output feedback takes the
    paper's figure numbers (Figs. 3-10, 'fig3_bump_state_0ms'); any other is labelled by its
    name and its files by its place in the run ('c3_bump_0ms': no file name from a file)."""
    cfg = result.config
    for i, c in enumerate(result.random.scenario.controllers):
        if c.is_passive:
            continue
        numbers = cfg.paper_figures(c) or (None,) * 4
        labels = [f"Fig. {n}" if n else f"{c.name}: {what}" for n, what in zip(
            numbers, ("bump, no delay", "bump at the delay bound", "RMS ratio", "PSD"),
            strict=True)]

        def stem(k: int, what: str, i=i, c=c, numbers=numbers) -> str:
            return f"fig{numbers[k]}_{what}_{c.name}" if numbers[k] else f"c{i}_{what}"

        for k, delay in enumerate(cfg.bump_delays_s):
            by_mass = {m: result.bumps[(m, delay)] for m in cfg.masses_kg}
            yield labels[k], stem(k, "bump") + f"_{delay * 1e3:g}ms", F.bump_figure(
                by_mass, controller=c.name, figure_number=numbers[k])
        yield labels[2], stem(2, "rms_ratio"), F.rms_ratio_figure(
            result.random, controller=c.name, figure_number=numbers[2])
        yield labels[3], stem(3, "psd"), F.psd_figure(
            result.random, controller=c.name, delay_s=cfg.psd_delay_s, figure_number=numbers[3])


def _write_figures(result: ReportResult, out_dir: Path) -> list[tuple[str, list[Path]]]:
    """Every report figure (`_report_figures`) and the robustness maps (PNG + PDF) under
    out_dir/figures; returns (label, paths) of each figure but the robustness maps."""
    fig_dir = out_dir / "figures"
    written = [(label, F.save_figure(fig, fig_dir, stem))
               for label, stem, fig in _report_figures(result)]
    F.save_figure(F.robustness_figure(*result.robustness,
                                      delay_bound_s=result.config.vehicle.delay_bound_s,
                                      bump=result.config.bump()), fig_dir, "robustness")
    return written


def write_report(result: ReportResult, out_dir: str | os.PathLike, *, versions: dict[str, str],
                 command: str = "validate report", wall_time_s: float = float("nan")) -> list[Path]:
    """Figures (PNG + PDF; none in a smoke-size run), report.md and report.json under out_dir
    (a folder being built, `suite.files.staged_folder`); returns every path."""
    out_dir = Path(out_dir)
    figures = _write_figures(result, out_dir) if result.config.figures else []
    md = _write_markdown(out_dir / "report.md", report_markdown(
        result, figures=figures, out_dir=out_dir, versions=versions, command=command,
        wall_time_s=wall_time_s))
    js = files.write_json(out_dir / "report.json", report_json(result))
    return [p for _, ps in figures for p in ps] + [md, js]


def write_envelope(result: EnvelopeResult, out_dir: str | os.PathLike) -> list[Path]:
    """The figures envelope, envelope_random and robustness (PNG + PDF; none in a smoke-size
    run), envelope.md and envelope.json under out_dir (a folder being built); returns every
    path."""
    out_dir = Path(out_dir)
    written = []
    if not result.smoke:  # a smoke-size run draws no figures
        written += F.save_figure(F.envelope_figure(result.points, length_m=result.bump.length_m),
                                 out_dir, "envelope")
        written += F.save_figure(F.random_envelope_figure(result.random_points), out_dir,
                                 "envelope_random")
        written += F.save_figure(F.robustness_figure(result.mass_rows, result.delay_rows,
                                                     result.margins,
                                                     delay_bound_s=result.delay_bound_s,
                                                     bump=result.bump), out_dir, "robustness")
    written.append(_write_markdown(out_dir / "envelope.md", envelope_document(result)))
    written.append(files.write_json(out_dir / "envelope.json", envelope_json(result)))
    return written


def write_compare(result: CompareResult, out_dir: str | os.PathLike, *, versions: dict[str, str],
                  command: str, wall_time_s: float) -> list[Path]:
    """compare.png/.pdf, compare.md and compare.json under out_dir (a folder being built)."""
    out_dir = Path(out_dir)
    written = F.save_figure(F.compare_figure(result), out_dir, "compare")
    written.append(_write_markdown(out_dir / "compare.md", compare_markdown(
        result, figure="compare.png", versions=versions, command=command,
        wall_time_s=wall_time_s)))
    written.append(files.write_json(out_dir / "compare.json", compare_json(result)))
    return written


def write_jitter(result, out_dir: str | os.PathLike, *, vehicle_name: str,
                 note: str | None = None) -> list[Path]:
    """jitter.png/.pdf (none in a smoke-size run), jitter.md and jitter.json under out_dir (a
    folder being built)."""
    out_dir = Path(out_dir)
    smoke = result.sweep.smoke
    written = [] if smoke else F.save_figure(F.jitter_figure(result), out_dir, "jitter")
    written.append(_write_markdown(out_dir / "jitter.md", jitter_markdown(
        result, vehicle_name=vehicle_name, figure=None if smoke else "jitter.png", note=note)))
    written.append(files.write_json(out_dir / "jitter.json", jitter_json(
        result, vehicle_name=vehicle_name, note=note)))
    return written
