"""What the command line prints of each task's summary: one printer per task, lengths in the unit that shows them."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

__all__ = ["PRINTERS", "report"]


def _length(x: float, *, trim: bool = False) -> str:
    """A length [m] in the unit that shows it (m, mm, um, nm), to four digits ("6.000 um"; ``trim``: "1 um")."""
    if not math.isfinite(x):
        return f"{x}"
    for unit, f in (("m", 1.0), ("mm", 1e3), ("um", 1e6), ("nm", 1e9)):
        if abs(x) * f >= 1.0 or unit == "nm":
            return f"{x * f:{'' if trim else '#'}.4g} {unit}"
    return f"{x:.4g} m"  # pragma: no cover


def _modes(n: int) -> str:
    return f"{n} mode{'' if n == 1 else 's'}"                 # "1 mode", "5 modes"


def _print_summary(summary: dict[str, Any], out: Path) -> None:
    print(f"{summary['problem']}: modes {summary['modes']}, {summary['formulation']} model, {summary['torque']}")
    m = summary.get("manoeuvre")
    if m:
        print(f"  final hub angle          {m['final_hub_angle_deg']:.5f} deg at the end of the run, "
              f"{m['coast_mean_hub_angle_deg']:.5f} deg mean over the coast")
        print(f"  peak tip deflection      {_length(m['peak_tip_deflection_m'])}")
        print(f"  residual tip amplitude   {_length(m['residual_tip_amplitude_m'])} "
              f"(largest |tip deflection| over the {m['coast_s']:.3g} s coast after the manoeuvre)")
        f = m["residual_tip_frequency_rad_s"]
        if f is not None and math.isfinite(f):
            print(f"  residual frequency       {f:.4f} rad/s")
        print(f"  peak torque              {m['peak_torque_Nm']:.4f} N m")
    s = summary["simulation"]
    if not m and s.get("no_manoeuvre_section"):
        print(f"  no manoeuvre figures     {s['no_manoeuvre_section']}")
    print(f"  simulation               {s['method']}, rtol {s['rtol']:g}, {s['nsteps']} steps, {s['wall_time']:.3f} s")
    print(f"  written to               {out}/")


def _print_ocp(summary: dict[str, Any], out: Path) -> None:
    o = summary["ocp"]
    st = o["stats"]
    print(f"{summary['problem']}: {summary['task']}, modes {summary['modes']}"
          + (f", {summary['description']}" if summary["description"] else ""))
    print(f"  status                   {o['status']}: {o['message']}")
    mesh = st.get("refinement")
    method = st.get("method", "")
    iterations = "" if "iteration" in method else f"{st['iterations']} iterations, "     # shooting's names them
    print(f"  method                   {method}, {iterations}"
          f"construction {st['construction_time']:.3f} s, solve {st['solve_time']:.3f} s"
          + (f"; meshes {[n for n, _ in mesh]}" if mesh else ""))
    start = o.get("start")
    if start:
        sim = start.get("simulated")
        x = start.get("state") or {}
        print("  start                    " + (f"where the {sim['torque']} torque brings the arm at t = {sim['time_s']:g} s: "
                                                if sim else "")
              + f"theta {math.degrees(x.get('theta', 0.0)):.4f} deg, theta' {x.get('theta_dot', 0.0):.4g} rad/s, "
              f"T {start['torque_Nm']:.4f} N m, T' {start['torque_rate_Nm_s']:.4f} N m/s")
    for modes, d, rmodes, r in st.get("mode_ladder", []):
        print(f"  converged design         modes {list(modes)}: {_length(d)}; on modes {list(rmodes)}: {_length(r)}")
    if "smoothing" in st:
        print("  minimum time tries       " + "; ".join(f"w {w:g}: {tf:.4f} s, {_length(r)}" for w, tf, r, _ in st["smoothing"]))
    ver, rich = o["verification"], o.get("richer")
    if ver is None:
        print("  no torque to verify")
        print(f"  written to               {out}/")
        return
    design = o.get("design_modes", summary["modes"])
    print(f"  verified (CVODES 1e-10)  modes {design}: residual tip {_length(ver['residual_tip_amplitude_m'])}, final "
          f"angle error {ver['final_angle_error_rad']:.2e} rad, base {_length(ver['residual_base_amplitude_m'])}")
    if rich:
        verdict = "converged in modes" if rich["mode_converged"] else "not converged in modes"
        bar, r = o.get("residual_tol_m"), rich["residual_tip_amplitude_m"]
        if bar is not None and r <= bar and not rich["mode_converged"]:
            verdict += f", below the bar of {_length(bar, trim=True)}"
        elif bar is not None and r > bar:
            verdict += f", {r / bar:.3g} times the bar of {_length(bar, trim=True)}"
        print(f"  verified on richer model modes {rich['modes']}: residual tip {_length(rich['residual_tip_amplitude_m'])} "
              f"({verdict})")
    _print_constraints(o, len(design), len(rich["modes"]) if rich else 0)
    comp = summary["comparison"]
    names = list(comp)
    print("  " + f"{'(residual: max |tip|, coast)':30s}" + "".join(f"{n:>15s}" for n in names))
    rows = [("manoeuvre_end_s", "duration [s]", lambda x: f"{x:.4f}"),
            ("residual_tip_amplitude_m", f"residual tip, {_modes(len(design))}", _length)]
    if rich:
        rows.append(("richer_residual_tip_amplitude_m", f"residual tip, {_modes(len(rich['modes']))}", _length))
    rows += [("peak_tip_deflection_m", "peak tip deflection", _length),
             ("peak_torque_Nm", "peak torque [N m]", lambda x: f"{x:.4f}"),
             ("torque_energy_N2m2s", "int T^2 dt [N^2 m^2 s]", lambda x: f"{x:.4f}")]
    for key, label, fmt in rows:
        print("  " + f"{label:30s}" + "".join(f"{fmt(comp[n][key]):>15s}" for n in names))
    if "best" in o:
        print(f"  {o['best']['verdict']}")
    labels = [_robust_label(r) for r in summary.get("robust", [])]
    for label, r in zip(labels, summary.get("robust", [])):
        print(f"  robust model {label:<{max(map(len, labels))}s}   residual tip {_length(r['residual_tip_amplitude_m'])}")
    if summary.get("range_check"):
        _print_range_check(summary["range_check"], len(design), len(rich["modes"]) if rich else 0)
    print(f"  written to               {out}/")


#: how a range parameter is printed: (symbol, unit, "x" for a factor)
_RANGE_SYMBOLS = {"rigidity": ("EI x", ""), "tip_mass": ("m_t", " kg"), "base_stiffness": ("K x", ""),
                  "setting_angle": ("Psi", " rad"), "damping": ("zeta", "")}


def _print_range_check(rc: dict[str, Any], n_design: int, n_richer: int) -> None:
    """A range design's check: the ranges, the worst residual over the grid and where, on each model, against the
    bar."""
    def at(name: str, v: float) -> str:
        symbol, unit = _RANGE_SYMBOLS.get(name, (name, ""))
        return f"{symbol} {v:.4g}{unit}"

    ranges = ", ".join(f"{_RANGE_SYMBOLS.get(k, (k, ''))[0]} {lo:g} ... {hi:g}{_RANGE_SYMBOLS.get(k, (k, ''))[1]}"
                       for k, (lo, hi) in rc["ranges"].items())
    bar = _length(rc["tolerance_m"], trim=True)
    if not rc.get("checked"):
        print(f"  robust over the range    {ranges}: not checked (no torque came out)")
        return
    where = ", ".join(at(k, v) for k, v in rc["worst_point"].items())
    verdict = "met: within" if rc["met"] else f"NOT met: {rc['worst_m'] / rc['tolerance_m']:.3g} times"
    print(f"  robust over the range    {ranges}: worst residual tip {_length(rc['worst_m'])} at {where} "
          f"({verdict} the bar of {bar}; {len(rc['points'])} points)")
    richer = rc.get("worst_richer_m")
    print(f"  range worst by model     {_modes(n_design)}: {_length(rc['worst_design_m'])}"
          + (f"; {_modes(n_richer)}: {_length(richer)}" if n_richer and richer is not None else "")
          + f"; designed on {len(rc['design_points'])} point{'' if len(rc['design_points']) == 1 else 's'} of the range")


def _value(x: float | None, unit: str) -> str:
    """A constraint's value in its unit: lengths as :func:`_length`, the others to four digits."""
    if x is None or not math.isfinite(x):
        return f"{x}"
    return _length(x) if unit == "m" else f"{x:#.4g} {unit}"


def _bound(lower: float | None, upper: float | None, unit: str) -> str:
    """``|y| <= 10.00 mm``, ``y <= 0.1200 rad/s``, ``y >= -0.05000 rad/s``, ``-0.05000 ... 0.1200 rad/s``."""
    lo = -math.inf if lower is None else lower              # summary.json writes a missing bound as null
    hi = math.inf if upper is None else upper
    if math.isfinite(hi) and lo == -hi:
        return f"|y| <= {_value(hi, unit)}"
    if not math.isfinite(lo):
        return f"y <= {_value(hi, unit)}"
    if not math.isfinite(hi):
        return f"y >= {_value(lo, unit)}"
    return f"{_value(lo, unit).split()[0]} ... {_value(hi, unit)}"


def _print_constraints(o: dict[str, Any], n_design: int, n_richer: int) -> None:
    """Each path constraint: its bound, and where the verified trajectory comes nearest it (or goes farthest past
    it) on the design and on the richer model, and when."""
    rows = o.get("constraints") or []
    if not rows:
        return

    def cell(c: dict[str, Any] | None, unit: str) -> str:
        if c is None:
            return "-"
        text = f"{_value(c['extreme'], unit)} at {c['t_extreme_s']:.3f} s"
        return text if c["satisfied"] else f"{text} OVER by {_value(c['violation'], unit)}"

    head = ["path constraint", "bound", f"verified, {_modes(n_design)}"] + ([f"verified, {_modes(n_richer)}"]
                                                                             if n_richer else [])
    table = [[r["name"], _bound(r["lower"], r["upper"], r["unit"]), cell(r["design"], r["unit"])]
             + ([cell(r["richer"], r["unit"])] if n_richer else []) for r in rows]
    # each column as wide as its widest cell (an excess widens one), the last one unpadded
    widths = [max(w, *(len(row[k]) + 2 for row in table)) for k, w in enumerate((20, 24, 36))][:len(head) - 1]
    for cells in [head, *table]:
        print(("  " + "".join(f"{c:<{w}s}" for c, w in zip(cells, widths)) + cells[-1]).rstrip())


def _robust_label(entry: dict[str, Any]) -> str:
    """What a robust model of a summary changes: "EI x 0.9", "K x 2", "m_t 1.2 kg"."""
    if "rigidity_factor" in entry:
        return f"EI x {entry['rigidity_factor']:g}"
    if "base_stiffness_factor" in entry:
        return f"K x {entry['base_stiffness_factor']:g}"
    return f"m_t {entry['tip_mass_kg']:g} kg"


def _print_campbell(summary: dict[str, Any], out: Path) -> None:
    c = summary["campbell"]
    print(f"{summary['problem']}: Campbell diagram, modes {summary['modes']}, {c['hub']} hub, "
          f"0 ... {c['speed_max_rad_s']:g} rad/s")
    print("  at rest                  " + ", ".join(f"{w:.4f}" for w in c["frequencies_at_rest_rad_s"]) + " rad/s")
    at = f"at {c['speed_max_rad_s']:g} rad/s"
    print(f"  {at:<25s}" + ", ".join(f"{w:.4f}" for w in c["frequencies_at_speed_max_rad_s"]) + " rad/s")
    runs = c.get("unstable_ranges_rad_s", [c["unstable_speeds_rad_s"]] if c["unstable_speeds_rad_s"] else [])
    print("  unstable speeds          " + (", ".join(f"{a:g} ... {b:g}" if b > a else f"{a:g}" for a, b in runs)
                                           + " rad/s (grid speeds)" if runs else "none on the grid"))
    print(f"  written to               {out}/")


def _print_floquet(summary: dict[str, Any], out: Path) -> None:
    f = summary["floquet"]
    print(f"{summary['problem']}: Floquet stability, modes {summary['modes']}, {f['hub']} hub, S1 = "
          f"{summary['parameters']['S1']:g}, S2 = {summary['parameters']['S2']:g}")
    for w, m, g, tip, how in zip(f["speeds_rad_s"], f["max_multiplier"], f["growth_rate_1_s"],
                                 f["tip_amplitude_over_length"], f["found_by"]):
        if m is None or not math.isfinite(m):
            print(f"  {w:8.4g} rad/s   no periodic orbit found")
            continue
        state = "unstable" if g > f["unstable_threshold_1_s"] else "stable"
        print(f"  {w:8.4g} rad/s   max |mu| {m:.10f}   growth {g:+.3e} 1/s   {state:8s}   max |tip|/l {tip:.3g} ({how})")
    print(f"  written to               {out}/")


def _column_names(paths: list[str]) -> list[str]:
    """The shortest tail of each dotted path that tells it from the others (``rows.0.residual_tip``)."""
    names = []
    for path in paths:
        parts = path.split(".")
        k = 1
        while k < len(parts) and sum(p.split(".")[-k:] == parts[-k:] for p in paths) > 1:
            k += 1
        names.append(".".join(parts[-k:]))
    return names


def _print_sweep(summary: dict[str, Any], out: Path) -> None:
    rows = summary["rows"]
    cols = [k for k in rows[0] if k not in ("case", "error")]
    run_now = "" if summary["cases_run"] == summary["n_cases"] else f" ({summary['cases_run']} run now, the others resumed)"
    print(f"{summary['problem']}: sweep of {summary['base_task']} over {summary['parameter']}, {summary['n_cases']} cases"
          f"{run_now}, {summary['n_failed']} failed, {summary['wall_time_s']:.1f} s")
    names = _column_names(cols)
    table = [[f"{r[c]:.6g}" if isinstance(r[c], float) else str(r[c]) for c in cols] for r in rows]
    widths = [max(14, len(name), *(len(row[k]) for row in table)) + 2 for k, name in enumerate(names)]   # names whole
    print("  " + "".join(f"{name:>{w}s}" for name, w in zip(names, widths)))
    for r, cells in zip(rows, table):
        print("  " + "".join(f"{c:>{w}s}" for c, w in zip(cells, widths)) + (f"   error: {r['error']}" if r["error"] else ""))
    if "residual_definition" in summary:
        print(f"  residual: {summary['residual_definition']}")
    print(f"  written to               {out}/ (sweep.csv, one result directory per case in cases/)")


def _print_closed_loop(summary: dict[str, Any], out: Path) -> None:
    o, c = summary["ocp"], summary["closed_loop"]
    print(f"{summary['problem']}: closed loop, design modes {summary['modes']}; feedforward: {o['status']} "
          f"({_length(o['residual_tip_amplitude_m']) if o['residual_tip_amplitude_m'] is not None else 'no torque'} "
          "on the design model)")
    if c["status"] != "done":
        print(f"  {c['message']}\n  written to               {out}/")
        return
    p = c["plant"]
    print(f"  true plant               modes {p['modes']}, EI x {p['rigidity_factor']:g}, base K x {p['base_stiffness_factor']:g}"
          f", payload {p['tip_mass_kg']:g} kg, {p['tip_inertia_kg_m2']:g} kg m^2, damping {p.get('damping_ratio', 0.0):g}")
    print(f"  loop                     {c['loop']['message']}")
    sp = c.get("loop_spillover_plant", {"modes": p["modes"], "stable": True})
    if sp["modes"] != p["modes"]:
        print(f"  {'on modes 1-' + str(sp['modes'][-1]):<25s}" + ("stable" if sp["stable"] else
              f"UNSTABLE: the mode at {sp['largest_pole_open_loop_frequency_rad_s']:.4g} rad/s grows at "
              f"{sp['growth_rate_per_s']:.3g} /s (spillover)"))
    r0 = c["rows"][0]
    print(f"  (residual: largest |tip| over [t_end + {r0['delay']:g} s, t_end + {r0['delay'] + r0['window']:g} s]; "
          "settling: after t_end, last time above 1 % of the peak)")
    print(f"  {'':22s}{'residual tip':>14s}{'settling [s]':>14s}{'peak torque':>13s}{'final angle err':>17s}")
    for r in c["rows"]:
        settle = "never" if r["settling_time"] is None or r["settling_time"] == float("inf") else f"{r['settling_time']:.3f}"
        print(f"  {r['configuration']:22s}{_length(r['residual_tip']):>14s}{settle:>14s}{r['peak_torque']:13.4f}"
              f"{r['final_angle_error']:17.3e}")
    ratio = c["improvement"]
    why = (" (the loop is unstable on the true plant)" if not c["loop"]["stable"] else "" if sp["stable"] else
           f" on modes {p['modes']}; on modes 1-{sp['modes'][-1]} the loop is unstable")
    if ratio is None or not 0.0 < ratio < math.inf:            # nan, zero, infinite: no ratio to state
        print(f"  feedforward + feedback against the feedforward alone: no ratio ({ratio})")
    else:
        print(f"  feedforward + feedback leaves {max(ratio, 1 / ratio):.3g} times {'less' if ratio >= 1.0 else 'MORE'} "
              f"tip vibration than the feedforward alone{why}")
    if "adaptive" in c:
        a, ra, sp2 = c["adaptive"], c["adaptive"].get("improvement"), c["adaptive"].get("second_loop_spillover_plant", {})
        print(f"  adaptive loop            {a['status']}: {a['message']}" + ("" if not sp2 else " On modes 1-"
              f"{sp2['modes'][-1]} the second phase is {'stable' if sp2['stable'] else 'UNSTABLE'}."))
        if ra is not None and 0.0 < ra < math.inf:
            print(f"  identify + re-plan leaves {max(ra, 1 / ra):.3g} times {'less' if ra >= 1.0 else 'MORE'} tip vibration "
                  "than the feedforward alone")
    print(f"  written to               {out}/")


def _print_mpc(summary: dict[str, Any], out: Path) -> None:
    o, c = summary["ocp"], summary["mpc"]
    print(f"{summary['problem']}: model predictive control, design modes {summary['modes']}; feedforward: {o['status']}")
    if c["status"] == "not_run":
        print(f"  {c['message']}")
        return
    pl, s = c["plant"], c["controller"]
    print(f"  true plant               modes {pl['modes']}, EI x {pl['rigidity_factor']:g}, payload {pl['tip_mass_kg']:g} kg, "
          f"damping {pl['damping_ratio']:g}")
    print(f"  controller               {c['solver']}, horizon {c['horizon_s']:g} s in {len(c['blocks'])} moves; per step "
          f"median {s['solve_time_median'] * 1e3:.3g} ms, largest {s['solve_time_max'] * 1e3:.3g} ms (sample "
          f"{c['sample_time_s'] * 1e3:g} ms); {s['failures']} failed QPs")
    for r in c["rows"]:
        print(f"  {r['configuration']:24s} residual {r['residual_tip'] * 1e6:.4g} um, peak torque {r['peak_torque']:.4g} N m, "
              f"final angle err {r['final_angle_error']:.3e} rad")
    if c.get("improvement"):
        ratio = c["improvement"]
        print(f"  feedforward + MPC leaves {max(ratio, 1 / ratio):.3g} times {'less' if ratio >= 1 else 'MORE'} tip "
              "vibration than the feedforward alone")
    print(f"  written to               {out}/")


def _print_identify(summary: dict[str, Any], out: Path) -> None:
    r = summary["identification"]
    print(f"{summary['problem']}: identify, modes {summary['modes']}, {r['samples']} samples of "
          f"{', '.join(r['noise_std'])} from {r['source']}")
    print(f"  status                   {r['status']}: {r['message']}")
    for name, p in r["parameters_fitted"].items():
        a, b = p["interval_95"]
        print(f"  {name:24s} {p['value']:.6g} {p['unit']} (95 % {a:.6g} ... {b:.6g})".replace(" - (", " ("))
    print(f"  fit                      {r['iterations']} iterations, {r['evaluations']} simulations, "
          f"{r['wall_time_s']:.1f} s")
    print(f"  written to               {out}/ (re-design: armocp run {out}/identified.toml)")


#: the printer of each task's summary
PRINTERS = {"simulate": _print_summary, "rest_to_rest": _print_ocp, "minimum_time": _print_ocp, "campbell": _print_campbell,
             "floquet": _print_floquet, "closed_loop": _print_closed_loop, "mpc": _print_mpc, "identify": _print_identify,
             "sweep": _print_sweep}


def report(summary: dict[str, Any], out: Path) -> dict[str, Any]:
    """Print a task's summary (its task's printer) and return it.

    Parameters
    ----------
    summary : dict
        A task's summary.
    out : Path
        Where its result was written (printed last).

    Returns
    -------
    dict
        ``summary``.
    """
    PRINTERS[summary["task"]](summary, out)
    return summary
