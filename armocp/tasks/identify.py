"""Task ``identify``: fit the problem's model to a recording and write the identified problem file and the fit
report (the table it reads is :mod:`armocp.problems.identify`'s; the command ``armocp identify`` runs the same)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..identification.fit import TRUNCATION_MODES
from ..model import ArmModel
from ..problems import Problem
from .common import header as _header

__all__ = ["run_identify", "identify_into"]


def identify_into(model: ArmModel, recording: str | Path, out: Path, *, parameters: Sequence[str],
                  noise: Mapping[str, float] | None = None, initial: Mapping[str, float] | None = None,
                  max_time: float = math.inf, rtol: float = 1e-8, ocp: Mapping[str, Any] | None = None,
                  name: str = "identified", plots: bool = True,
                  truncation_modes: int = TRUNCATION_MODES) -> dict[str, Any]:
    """Fit ``model`` to the recording and write ``identified.toml``, ``fit_report.json``, ``fit_report.txt`` and
    (``plots``) ``fit.png`` into ``out``; returns the identification section of the summary.

    Parameters
    ----------
    model : ArmModel
        The fit model.
    recording : path
        The recording (CSV or NPZ).
    out : Path
        An existing directory.
    parameters : sequence of str
        What to fit (:data:`armocp.identification.IDENTIFIABLE`).
    noise, initial : mapping, optional
        As :func:`armocp.identification.identify` (noise by output, missing: estimated).
    max_time : float
        Wall-clock limit of the fit [s].
    rtol : float
        Tolerance of the fit's simulations.
    ocp : mapping, optional
        The ``[ocp]`` table of the identified problem file (default 22.5 deg in 5 s).
    name : str
        The identified problem's name.
    plots : bool
        Draw ``fit.png``.
    truncation_modes : int
        The modes the fit's truncation check adds (0: none).

    Returns
    -------
    dict
        The fit report (:meth:`~armocp.identification.IdentificationResult.summary`) with the identified file's path.
    """
    from ..identification import identify, plot_fit, read_recording, robust_damping_ratios
    from .resultdir import write_json

    rec = read_recording(recording, noise=noise)
    result = identify(model, rec, tuple(parameters), initial=initial, max_time=max_time, rtol=rtol,
                      atol=rtol * 1e-2, truncation_modes=truncation_modes)
    ratios = robust_damping_ratios(result)       # the re-design held at rest over the fitted damping's uncertainty
    result.write_problem(out / "identified.toml", name=name, ocp=ocp,
                         robust={"damping_ratios": list(ratios)} if ratios else None)
    report = {**result.summary(), "identified_problem": "identified.toml"}
    write_json(out / "fit_report.json", report)
    (out / "fit_report.txt").write_text(_text(report), encoding="utf-8")
    if plots:
        plot_fit(result, out / "fit.png")
    return report


def _text(report: Mapping[str, Any]) -> str:
    lines = [f"identification: {report['status']}", f"  {report['message']}", f"  recording {report['source']}, "
             f"{report['samples']} samples over [{report['window_s'][0]:g}, {report['window_s'][1]:g}] s, modes "
             f"{report['modes']} ({report['basis']} basis)"]
    for name, p in report["parameters_fitted"].items():
        a, b = p["interval_95"]
        lines.append(f"  {name:18s} {p['value']:.8g} {p['unit']}  +- {p['std']:.3g}  95 % [{a:.8g}, {b:.8g}]  "
                     f"(start {p['initial']:.6g})")
    for k, s in report["noise_std"].items():
        how = "estimated" if report["noise_estimated"][k] else "given"
        lines.append(f"  noise {k:14s} {s:.4g} ({how}), residual rms {report['residual_rms_over_noise'][k]:.3f} x noise")
    lines.append(f"  {report['iterations']} iterations, {report['evaluations']} simulations, "
                 f"{report['wall_time_s']:.1f} s wall, {report['cpu_time_s']:.1f} s CPU")
    lines.append(f"  identified problem file: {report['identified_problem']} (armocp run it to re-design the torque)")
    return "\n".join(lines) + "\n"


def run_identify(problem: Problem, out: Path, *, progress: bool = False) -> dict[str, Any]:
    """Task ``identify``: the problem's model fitted to its ``[identify]`` recording.

    Writes ``identified.toml`` (task rest_to_rest on the identified arm, the ``[ocp]`` table given),
    ``fit_report.json``, ``fit_report.txt`` and ``fit.png`` (as ``[output] plots``).

    Parameters
    ----------
    problem : Problem
        A validated identify problem.
    out : Path
        The (empty) directory to write into.
    progress : bool
        Unused (the fit has no progress bar; the argument of every task).

    Returns
    -------
    dict
        The summary: the header and ``identification`` (the fit report).
    """
    o = problem.options
    model = problem.model()
    report = identify_into(model, o["recording"], out, parameters=o["parameters"], noise=o["noise_std"],
                           initial=o["initial"], max_time=o["max_time"], rtol=o["rtol"], ocp=o["ocp"],
                           name=f"{problem.name}_identified", plots=problem.outputs["plots"])
    return {**_header(problem, model), "identification": report}
