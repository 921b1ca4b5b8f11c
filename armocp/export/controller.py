"""One sample of a fixed loop as a CasADi function, generated as standalone C with a plain-array entry point.

:func:`step_function` builds, from a :class:`~armocp.closed_loop.TrackingController`'s matrices or a
:class:`~armocp.closed_loop.PDController`'s gains, the step :func:`~armocp.closed_loop.simulate_closed_loop`
takes at each sample, operation for operation; :func:`export_controller` generates it as C (CasADi's code
generation) and adds a header and a ``name_step`` function of plain ``double`` arrays for a rig's code.
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from .. import _validate
from ..closed_loop import SENSORS, ClosedLoopRun, PDController, TrackingController
from ..errors import InvalidArgument, InvalidType
from ..inputs import as_torque
from .record import (
    ExportedC,
    Signal,
    c_array,
    c_double,
    check_name,
    comment_block,
    freeze,
    generated_by,
    prepare_directory,
    signal_lines,
    write_text,
)

__all__ = ["export_controller", "step_function"]

Controller = TrackingController | PDController


def _check_controller(controller: object) -> Controller:
    if not isinstance(controller, (TrackingController, PDController)):
        raise InvalidType(f"controller must be TrackingController or PDController (the fixed loops "
                          f"simulate_closed_loop runs itself), got {type(controller).__name__}")
    return controller


def _sensor_text(sensors: tuple[str, ...]) -> str:
    return ", ".join(f"{s} [{SENSORS[s][0]}]" for s in sensors)


def _signals(controller: Controller) -> tuple[tuple[Signal, ...], tuple[Signal, ...]]:
    if isinstance(controller, TrackingController):
        n, ny = len(controller.state_names), len(controller.sensors)
        unit = SENSORS[controller.sensors[0]][0] if ny == 1 else "various"
        inputs = (
            Signal("y", (ny,), unit, f"the sensors' readings at this sample: {_sensor_text(controller.sensors)}"),
            Signal("y_ref", (ny,), unit, "the same outputs of the reference run (the design model under the "
                   "feedforward, without feedback, no noise) at this sample"),
            Signal("u_ff", (), "N m", "the feedforward torque T_ff(t_k)"),
            Signal("torque_bound", (), "N m", "the motor's saturation, > 0 (INFINITY: none)"),
            Signal("memory", (n + 1,), "various", "the loop's memory before this sample: x_bar "
                   f"({', '.join(controller.state_names)}; rad, -, rad/s, 1/s), then the roll-off "
                   "filter's torque [N m] (unused without the filter); all zero at the start"),
        )
        outputs = (
            Signal("torque", (), "N m", "the motor torque to hold until the next sample, T_ff + dT saturated"),
            Signal("memory_next", (n + 1,), "various", "the memory for the next sample (may be memory itself)"),
            Signal("x_hat", (n,), "various", "the Kalman estimate of the tracking error at this sample"),
        )
    else:
        inputs = (
            Signal("y", (1,), "rad", "the hub encoder's reading at this sample"),
            Signal("y_ref", (1,), "rad", "the reference hub angle theta_ref(t_k) (the reference run's, no noise)"),
            Signal("torque_bound", (), "N m", "the motor's saturation, > 0 (INFINITY: none)"),
            Signal("memory", (2,), "various", "the previous reading [rad] and 1 once there is one (0 at the start: "
                   "the first sample's rate is 0); all zero at the start"),
        )
        outputs = (
            Signal("torque", (), "N m", "the motor torque to hold until the next sample, saturated"),
            Signal("memory_next", (2,), "various", "the memory for the next sample (may be memory itself)"),
        )
    return inputs, outputs


def step_function(controller: TrackingController | PDController, *, name: str = "armocp_controller") -> ca.Function:
    """One sample of the fixed loop as a CasADi function, the step :func:`~armocp.closed_loop.simulate_closed_loop` takes.

    For a :class:`~armocp.closed_loop.TrackingController`, with the memory m = (x_bar, f)::

        dy = y - y_ref;  x_hat = x_bar + M (dy - C x_bar)
        dT = -K x_hat,  f_next = f                                     (no roll-off filter)
        dT = f,         f_next = a f + (1 - a) (-K_x x_hat - K_f f)    (roll-off filter, a = filter_pole)
        torque = min(max(u_ff + dT, -bound), bound)
        x_bar_next = A_d x_hat + B_d (torque - u_ff)

    For a :class:`~armocp.closed_loop.PDController`, with the memory m = (theta_prev, started)::

        rate = (y - theta_prev) / sample_time if started else 0
        torque = min(max(K_p (y_ref - y) - K_d rate, -bound), bound),   m_next = (y, 1)

    Parameters
    ----------
    controller : TrackingController or PDController
        The designed loop.
    name : str
        The function's name.

    Returns
    -------
    casadi.Function
        Inputs ``y``, ``y_ref``, ``u_ff`` (the tracking loop only), ``torque_bound``, ``memory``; outputs
        ``torque``, ``memory_next`` and ``x_hat`` (the tracking loop only), as :func:`export_controller` lists
        them with their units.

    Raises
    ------
    InvalidType
        ``controller`` is neither.
    """
    controller = _check_controller(controller)
    if isinstance(controller, TrackingController):
        n, ny = len(controller.state_names), len(controller.sensors)
        y, y_ref, u_ff = ca.SX.sym("y", ny), ca.SX.sym("y_ref", ny), ca.SX.sym("u_ff")
        bound, memory = ca.SX.sym("torque_bound"), ca.SX.sym("memory", n + 1)
        Ad, Bd = ca.DM(controller.A_d), ca.DM(controller.B_d[:, 0])
        C, M, K = ca.DM(controller.C), ca.DM(controller.estimator_gain), np.asarray(controller.gain, dtype=float)
        x_bar, f = memory[:n], memory[n]
        dy = y - y_ref
        x_hat = x_bar + ca.mtimes(M, dy - ca.mtimes(C, x_bar))
        if controller.rolloff is None:
            dT, f_next = -ca.dot(ca.DM(K), x_hat), f
        else:
            a = controller.filter_pole
            dT = f
            f_next = a * f + (1.0 - a) * (-ca.dot(ca.DM(K[:-1]), x_hat) - float(K[-1]) * f)
        command = u_ff + dT
        torque = ca.fmin(ca.fmax(command, -bound), bound)
        x_bar_next = ca.mtimes(Ad, x_hat) + Bd * (torque - u_ff)
        return ca.Function(name, [y, y_ref, u_ff, bound, memory], [torque, ca.vertcat(x_bar_next, f_next), x_hat],
                           ["y", "y_ref", "u_ff", "torque_bound", "memory"], ["torque", "memory_next", "x_hat"])
    y, y_ref, bound, memory = ca.SX.sym("y"), ca.SX.sym("y_ref"), ca.SX.sym("torque_bound"), ca.SX.sym("memory", 2)
    rate = ca.if_else(memory[1] != 0, (y - memory[0]) / controller.sample_time, 0.0)
    command = controller.kp * (y_ref - y) - controller.kd * rate
    torque = ca.fmin(ca.fmax(command, -bound), bound)
    return ca.Function(name, [y, y_ref, bound, memory], [torque, ca.vertcat(y, 1.0)],
                       ["y", "y_ref", "torque_bound", "memory"], ["torque", "memory_next"])


def _prototype(fname: str, inputs: tuple[Signal, ...], outputs: tuple[Signal, ...], up: str) -> str:
    sizes = {"y": f"{up}_N_SENSORS", "y_ref": f"{up}_N_SENSORS", "memory": f"{up}_N_MEMORY",
             "memory_next": f"{up}_N_MEMORY", "x_hat": f"{up}_N_STATES"}
    args = [f"const double {s.name}[{sizes[s.name]}]" if s.shape else f"double {s.name}" for s in inputs]
    args += [f"double {s.name}[{sizes[s.name]}]" if s.shape else f"double *{s.name}" for s in outputs]
    return f"int {fname}(" + ", ".join(args) + ")"


def _casadi_source(f: ca.Function, name: str) -> str:
    """CasADi's generated C of ``f`` (doubles, CasADi's external interface kept so ``casadi.external`` loads it)."""
    with tempfile.TemporaryDirectory(prefix="armocp_export_") as tmp:
        cg = ca.CodeGenerator(f"{name}_casadi.c", {"with_header": False, "casadi_real": "double",
                                                   "prefix": f"{name}_"})
        cg.add(f)
        path = cg.generate(tmp + os.sep)
        return Path(path).read_text(encoding="ascii")


def _schedule(controller: Controller, reference: object, feedforward: object) -> tuple[float, np.ndarray, np.ndarray]:
    """The reference run's sample times' start [s], its outputs at the samples (n, n_sensors) and the feedforward
    there (n,), as simulate_closed_loop samples them."""
    if reference is None:
        if feedforward is not None:
            raise InvalidArgument("feedforward is given without a reference; allowed: both (the reference run under "
                                  "that feedforward) or neither")
        return math.nan, np.empty((0, 0)), np.empty(0)
    reference = _validate.instance("reference", reference, ClosedLoopRun)
    if not math.isclose(reference.sample_time, controller.sample_time, rel_tol=1e-12):
        raise InvalidArgument(f"reference has sample time {reference.sample_time!r} s; allowed: the controller's "
                              f"{controller.sample_time!r} s")
    tracking = isinstance(controller, TrackingController)
    sensors = controller.sensors if tracking else ("hub_angle",)
    y_ref = np.column_stack([np.asarray(reference.measurements[s], dtype=float) for s in sensors])
    if not tracking and feedforward is not None:
        raise InvalidArgument("feedforward is given with a PDController, whose loop adds none; allowed: None")
    t = np.asarray(reference.t, dtype=float)
    u_ff = np.zeros(t.size) if feedforward is None else np.asarray(as_torque(feedforward)(t), dtype=float).reshape(t.size)
    if not (np.all(np.isfinite(y_ref)) and np.all(np.isfinite(u_ff))):
        raise InvalidArgument("the reference's outputs or the feedforward are not finite at every sample; allowed: "
                              "finite values")
    return float(t[0]), y_ref, u_ff


def _sample_entry(name: str, up: str, tracking: bool, t0: float, y_ref: np.ndarray,
                  u_ff: np.ndarray) -> tuple[str, str, str]:
    """The prototype, the header's macros and the C of ``name_step_sample``: the step with the reference and
    the feedforward looked up by the sample's index in tables."""
    n, ny = y_ref.shape
    args = ["long k", f"const double y[{up}_N_SENSORS]", "double torque_bound", f"const double memory[{up}_N_MEMORY]",
            "double *torque", f"double memory_next[{up}_N_MEMORY]"] + ([f"double x_hat[{up}_N_STATES]"] if tracking else [])
    prototype = f"int {name}_step_sample(" + ", ".join(args) + ")"
    macros = (f"/* the tables of {name}_step_sample: samples k = 0 .. {up}_N_SAMPLES - 1 at t_k = {up}_T0 + k "
              f"{up}_SAMPLE_TIME [s] */\n#define {up}_N_SAMPLES {n}\n#define {up}_T0 {c_double(t0)}\n")
    rows = ",\n".join("    {" + ", ".join(c_double(v) for v in row) + "}" for row in y_ref)
    code = (f"\n/* ---- the reference's outputs and the feedforward at the samples (see {name}.h) ---- */\n\n"
            f"static const double {name}_y_ref[{n}][{ny}] = {{\n{rows}\n}};\n\n"
            + (f"static const double {name}_u_ff[{n}] = {{\n{c_array(u_ff)}\n}};\n\n" if tracking else "")
            + f"{prototype}\n{{\n"
            f"    long j = k < 0 ? 0 : k >= {up}_N_SAMPLES ? {up}_N_SAMPLES - 1 : k;   /* held before and after */\n"
            + (f"    return {name}_step(y, {name}_y_ref[j], {name}_u_ff[j], torque_bound, memory, torque, memory_next, "
               "x_hat);\n" if tracking else
               f"    return {name}_step(y, {name}_y_ref[j], torque_bound, memory, torque, memory_next);\n")
            + "}\n")
    return prototype, macros, code


def export_controller(controller: TrackingController | PDController, directory: str | os.PathLike[str], *,
                      name: str = "armocp_controller", force: bool = False, reference: ClosedLoopRun | None = None,
                      feedforward: object | None = None) -> ExportedC:
    """Write one sample of a fixed loop as standalone C: ``name.c`` and ``name.h`` in ``directory``.

    The step is :func:`step_function`'s (the observer, the gains and the saturation of
    :func:`~armocp.closed_loop.simulate_closed_loop`, from the same matrices), generated by CasADi as C. A rig
    calls, once per sample, ``int name_step(...)`` (the header's prototype; 0 on success) with the sensors'
    readings, the reference, the feedforward (tracking loop), the saturation bound and the loop's memory,
    and gets the torque to hold until the next sample and the memory for the next call. The memory starts
    at zero (``name_reset``). The header's comment lists every input and output with its unit and the
    memory's layout; its macros give the sizes and the sample time (``NAME_SAMPLE_TIME`` [s]). The code uses
    nothing but the C standard library (``math.h``: fmin, fmax); CasADi's own entry point ``name`` stays
    (``casadi.external`` loads a library built from the file).

    Parameters
    ----------
    controller : TrackingController or PDController
        The designed loop (:func:`~armocp.closed_loop.design_tracking_controller`,
        :func:`~armocp.closed_loop.pd_hub_controller`).
    directory : path
        Where to write; created if missing. An existing directory must be empty unless ``force``.
    name : str
        The files' stem and the prefix of every symbol: a C identifier (see Raises).
    force : bool
        Write into a directory that holds files, replacing ``name.c`` and ``name.h`` (nothing else is touched).
    reference : ClosedLoopRun, optional
        The reference run (the design model under the feedforward, without feedback, ``noise=False``; for the
        PD loop the plant's, as :func:`~armocp.closed_loop.simulate_closed_loop` makes it), at the controller's
        sample time. Given, the C also holds its outputs at every sample as a table, and
        ``int name_step_sample(long k, y, torque_bound, memory, torque, memory_next[, x_hat])`` takes the
        step at sample k (t_k = ``NAME_T0`` + k ``NAME_SAMPLE_TIME``) with the reference and the feedforward
        from the tables: before the first sample the first's, after the last the last's (run the reference
        past the manoeuvre, so that the last sample is the arm at rest and the feedforward after it).
    feedforward : TorqueInput, callable, number or None
        The feedforward T_ff [N m] the reference ran under, tabulated at the reference's samples (the tracking
        loop; None: zero). Only with ``reference``; not for the PD loop, which adds none.

    Returns
    -------
    ExportedC
        ``kind`` ``"tracking_controller"`` or ``"pd_controller"``, ``function="name_step"``, its inputs and
        outputs, ``prototypes`` (every function the header declares), the macros (``NAME_SAMPLE_TIME`` [s],
        ``NAME_N_SENSORS``, ``NAME_N_MEMORY``, ``NAME_N_STATES`` for the tracking loop, ``NAME_N_SAMPLES`` and
        ``NAME_T0`` [s] with a reference) and ``casadi_function`` (what :func:`step_function` returns).

    Raises
    ------
    InvalidType
        ``controller`` is neither (an MPC or another SampledController is not exported).
    InvalidArgument
        ``name`` is no C identifier, a C keyword, longer than 40 characters or starts with ``__``, ``_`` and
        a capital or ``casadi_``; ``directory`` exists and is a file, or holds files and ``force`` is False;
        a reference at another sample time, a feedforward without a reference or with a PD loop, a reference or
        feedforward that is not finite at a sample.
    InvalidType
        ``reference`` is not a ClosedLoopRun, ``feedforward`` is no usable torque.
    """
    controller = _check_controller(controller)
    name = check_name(name)
    t0, y_ref, u_ff = _schedule(controller, reference, feedforward)
    directory = prepare_directory(directory, [f"{name}.c", f"{name}.h"], force=_validate.flag("force", force))
    f = step_function(controller, name=name)
    inputs, outputs = _signals(controller)
    up = name.upper()
    tracking = isinstance(controller, TrackingController)
    fname = f"{name}_step"
    signature = _prototype(fname, inputs, outputs, up)
    n_memory = int(f.size1_in(len(inputs) - 1))
    constants = {f"{up}_SAMPLE_TIME": float(controller.sample_time),
                 f"{up}_N_SENSORS": float(len(controller.sensors) if tracking else 1),
                 f"{up}_N_MEMORY": float(n_memory)}
    sample_prototype, sample_macros, sample_code = "", "", ""
    if reference is not None:
        sample_prototype, sample_macros, sample_code = _sample_entry(name, up, tracking, t0, y_ref, u_ff)
        constants[f"{up}_N_SAMPLES"], constants[f"{up}_T0"] = float(y_ref.shape[0]), t0
    prototypes = [signature, f"void {name}_reset(double memory[{up}_N_MEMORY])"] + \
        ([sample_prototype] if reference is not None else [])
    if tracking:
        constants[f"{up}_N_STATES"] = float(len(controller.state_names))
        filt = ("no roll-off filter" if controller.rolloff is None else
                f"a roll-off filter at {controller.rolloff:.6g} rad/s")
        what = (f"a TrackingController (LQR + steady-state Kalman filter, {controller.method} design on modes "
                f"{', '.join(map(str, controller.model.modes))}, {filt}, sensors {', '.join(controller.sensors)})")
        law = ["    dy = y - y_ref;   x_hat = x_bar + M (dy - C x_bar)          (Kalman update)",
               "    dT = -K x_hat                 (no roll-off filter; f passes through)"
               if controller.rolloff is None else
               "    dT = f;   f_next = a f + (1 - a) (-K_x x_hat - K_f f)     (roll-off filter, a = exp(-rolloff Ts))",
               "    torque = min(max(u_ff + dT, -torque_bound), torque_bound)",
               "    x_bar_next = A_d x_hat + B_d (torque - u_ff)              (prediction with the torque applied)",
               "with the matrices of the design (A_d, B_d, C, M = estimator_gain, K = gain) as constants."]
        kind = "tracking_controller"
    else:
        what = (f"a PDController (K_p = {controller.kp:.6g} N m/rad, K_d = {controller.kd:.6g} N m s/rad, "
                "on the hub encoder)")
        law = ["    rate = started ? (y - theta_prev) / Ts : 0",
               "    torque = min(max(K_p (y_ref - y) - K_d rate, -torque_bound), torque_bound)",
               "    memory_next = (y, 1)"]
        kind = "pd_controller"
    lines = [f"{name}.h: one sample of a fixed feedback loop as standalone C.",
             generated_by(what, casadi=True), "",
             f"    {signature};", "",
             f"Call it once per sample, every {up}_SAMPLE_TIME = {controller.sample_time:.10g} s, at the sample time t_k,",
             "with what the sensors read then; hold the torque it returns until the next sample. It computes",
             "the step armocp.closed_loop.simulate_closed_loop takes at each sample:"] + law + [
             "",
             *signal_lines(inputs, outputs), "",
             f"Start with the memory zero ({name}_reset); pass memory_next back as memory at the next sample",
             "(memory_next may be the same array). Returns 0 (the generated code cannot fail).",
             *(["The reference and the feedforward come from the design (the reference run's outputs and T_ff at t_k);",
                "this file holds neither (export_controller(..., reference=, feedforward=) adds them as tables)."]
               if reference is None else
               [f"With the reference{' and the feedforward' if tracking else ''} from this file's tables "
                f"({y_ref.shape[0]} samples from t = {t0:.10g} s):", f"    {sample_prototype};",
                f"takes the step at sample k (t_k = {up}_T0 + k {up}_SAMPLE_TIME); before the first sample it uses "
                "the first's",
                "values, after the last the last's."]), "",
             "Uses the C standard library only (math.h: fmin, fmax); no allocation, no static state.",
             f"CasADi's own entry point {name}(arg, res, iw, w, mem) is kept: casadi.external loads a shared",
             "library built from this file.", "",
             f"Build: cc -std=c99 -O2 -ffp-contract=off -c {name}.c (link with -lm)"]
    header = (comment_block(lines) + f"#ifndef {up}_H\n#define {up}_H\n\n#ifdef __cplusplus\nextern \"C\" {{\n#endif\n\n"
              f"/* the sample time the loop was designed for [s] */\n#define {up}_SAMPLE_TIME "
              f"{c_double(controller.sample_time)}\n"
              f"/* sizes */\n#define {up}_N_SENSORS {int(constants[f'{up}_N_SENSORS'])}\n#define {up}_N_MEMORY {n_memory}\n"
              + (f"#define {up}_N_STATES {len(controller.state_names)}\n" if tracking else "")
              + sample_macros
              + f"\n/* one sample of the loop (0 on success) */\n{signature};\n\n"
              + (f"/* the same with the reference{' and the feedforward' if tracking else ''} of sample k from the "
                 "tables */\n"
                 f"{sample_prototype};\n\n" if reference is not None else "")
              + f"/* the memory at the start: all zero */\nvoid {name}_reset(double memory[{up}_N_MEMORY]);\n\n"
              f"#ifdef __cplusplus\n}}\n#endif\n\n#endif /* {up}_H */\n")
    n_arg, n_res = max(int(f.sz_arg()), 1), max(int(f.sz_res()), 1)
    n_iw, n_w = int(f.sz_iw()) + 1, int(f.sz_w()) + 1
    arg_set = "".join(f"    arg[{i}] = {'&' if not s.shape else ''}{'memory_in' if s.name == 'memory' else s.name};\n"
                      for i, s in enumerate(inputs))
    res_set = "".join(f"    res[{i}] = {s.name};\n" for i, s in enumerate(outputs))
    wrapper = (f"\n/* ---- the plain-array entry point (see {name}.h) ---- */\n\n"
               f"{signature}\n{{\n"
               f"    const casadi_real *arg[{n_arg}];\n    casadi_real *res[{n_res}];\n"
               f"    casadi_int iw[{n_iw}];\n    casadi_real w[{n_w}];\n"
               f"    double memory_in[{up}_N_MEMORY];\n    int i;\n"
               f"    for (i = 0; i < {up}_N_MEMORY; ++i)     /* memory_next may be memory itself */\n"
               "        memory_in[i] = memory[i];\n"
               + arg_set + res_set +
               f"    return {name}(arg, res, iw, w, 0);\n}}\n\n"
               f"void {name}_reset(double memory[{up}_N_MEMORY])\n{{\n    int i;\n"
               f"    for (i = 0; i < {up}_N_MEMORY; ++i)\n        memory[i] = 0.0;\n}}\n")
    source = (comment_block([f"{name}.c: one sample of a fixed feedback loop; see {name}.h.", generated_by(what, casadi=True),
                             "CasADi's generated code, then the plain-array entry point."])
              + f"#include \"{name}.h\"\n\n" + _casadi_source(f, name) + wrapper + sample_code)
    header_path, source_path = Path(directory) / f"{name}.h", Path(directory) / f"{name}.c"
    write_text(header_path, header)
    write_text(source_path, source)
    return ExportedC(name=name, kind=kind, directory=Path(directory), header=header_path, source=source_path,
                     function=fname, signature=signature, inputs=inputs, outputs=outputs,
                     constants=freeze(constants), casadi_function=f, prototypes=tuple(prototypes))
