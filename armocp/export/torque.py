"""A designed torque T(t) as standalone C: its pieces as tables, found by a binary search, evaluated as Python does.

A piecewise-polynomial torque (an OCP's :class:`~armocp.inputs.PiecewiseQuadraticTorque`, a
:class:`~armocp.inputs.TabulatedTorque`, any :class:`~armocp.inputs.PiecewisePolynomialTorque`) is read through
the public piece interface the integrator uses (``piece_times``, ``piece_parameters``, ``fill``) and written as
C tables: the stretches' ends, each stretch's start and coefficients. The C function evaluates a piece with
the arithmetic of armocp's numpy evaluation (scipy ``PPoly``'s: powers by repeated products, added from the
lowest), so that compiled without fused multiply-adds it gives Python's values bit for bit. A shaped torque
(:class:`~armocp.shaping.ShapedTorque`, an input shaper's impulse train on such a torque) is its base torque's
tables and the sum over the impulses, added in Python's order.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .. import _validate
from ..errors import InvalidArgument, InvalidType
from ..inputs import PiecewisePolynomialTorque, PiecewiseQuadraticTorque, TabulatedTorque, TorqueInput
from ..shaping import ShapedTorque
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
    write_text,
)

__all__ = ["export_torque"]


def _describe(torque: TorqueInput, n: int, t0: float, t1: float) -> str:
    if isinstance(torque, ShapedTorque):
        base = _describe(torque.base, n, t0, t1).split(":")[0]
        return (f"a ShapedTorque ({torque.amplitudes.size} impulses at {', '.join(f'{v:.6g}' for v in torque.times)} s) "
                f"of {base}: {n} pieces on [{t0:.10g}, {t1:.10g}) s before shaping")
    if isinstance(torque, PiecewiseQuadraticTorque):
        kind = "a PiecewiseQuadraticTorque (an optimal control design's C1 piecewise-quadratic torque)"
    elif isinstance(torque, TabulatedTorque):
        kind = f"a TabulatedTorque ({torque.kind} interpolation of {torque.t_table.size} points)"
    else:
        kind = f"a {type(torque).__name__}"
    return f"{kind}: {n} pieces on [{t0:.10g}, {t1:.10g}) s"


def _pieces(torque: PiecewisePolynomialTorque) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The stretches' ends (n + 1,), each stretch's start (n,) and coefficients (n, k), highest power first."""
    times = np.asarray(torque.piece_times, dtype=float)
    times = times[np.concatenate([[True], np.diff(times) > 0])]
    params = np.array([torque.piece_parameters(a, b) for a, b in zip(times[:-1], times[1:])])
    return times, params[:, 0], params[:, 1:]


def _piece_function(signature: str, name: str, times: np.ndarray, starts: np.ndarray, coefficients: np.ndarray,
                    fill: float) -> str:
    """The C tables of the pieces and the function ``signature`` that evaluates them (numpy's arithmetic)."""
    n, k = coefficients.shape
    return (f"/* the pieces' ends [s]: piece j holds {name}_times[j] <= t < {name}_times[j+1] */\n"
            f"static const double {name}_times[{n + 1}] = {{\n{c_array(times)}\n}};\n\n"
            f"/* each piece's start [s] (the origin of its polynomial) */\n"
            f"static const double {name}_start[{n}] = {{\n{c_array(starts)}\n}};\n\n"
            f"/* each piece's coefficients, highest power first [N m / s^p] */\n"
            f"static const double {name}_coefficients[{n}][{k}] = {{\n"
            + ",\n".join("    {" + ", ".join(c_double(v) for v in row) + "}" for row in coefficients)
            + "\n};\n\n"
            f"{signature}\n{{\n"
            f"    int lo = 0, hi = {n}, mid, j;\n"
            "    double s, z = 1.0, out = 0.0;\n"
            f"    if (!(t >= {c_double(times[0])} && t < {c_double(times[-1])}))\n"
            f"        return {c_double(fill)};\n"
            "    while (hi - lo > 1) {          /* the last piece that starts at or before t */\n"
            "        mid = lo + (hi - lo) / 2;\n"
            f"        if ({name}_times[mid] <= t)\n"
            "            lo = mid;\n"
            "        else\n"
            "            hi = mid;\n"
            "    }\n"
            f"    s = t - {name}_start[lo];\n"
            f"    for (j = 0; j < {k}; ++j) {{        /* from the lowest power up, as numpy does it */\n"
            f"        out = out + {name}_coefficients[lo][{k - 1} - j] * z;\n"
            f"        if (j < {k - 1})\n"
            "            z = z * s;\n"
            "    }\n"
            "    return out;\n"
            "}\n")


def export_torque(torque: TorqueInput, directory: str | os.PathLike[str], *, name: str = "armocp_torque",
                  force: bool = False) -> ExportedC:
    """Write a designed torque T(t) [N m] as standalone C: ``name.c`` and ``name.h`` in ``directory``.

    The C function ``double name(double t)`` returns the torque at time t [s] as ``torque(t)`` does in
    Python: on the torque's span [t_start, t_end) the polynomial piece that holds t (a binary search over
    the pieces, then the piece's polynomial with numpy's arithmetic), outside it (before the start, from the
    end on, and for t = NaN) the torque's ``fill`` value, 0 for an OCP's torque: the torque its verification
    simulated after the manoeuvre. A shaped torque is the sum over its impulses of the amplitude times its
    base torque at t minus the impulse's time. The header names the span, the value outside it and the sizes
    as macros (``NAME_T_START``, ``NAME_T_END`` [s], ``NAME_FILL`` [N m], ``NAME_N_PIECES``, and
    ``NAME_N_IMPULSES`` for a shaped torque) and says all this in its comment. The code uses nothing but C99
    (no header but its own, no state, no allocation: it may be called from an interrupt); compiled without
    fused multiply-adds (``-ffp-contract=off``; x86-64 compilers do not fuse unless told the processor has
    FMA) its values are Python's bit for bit.

    Parameters
    ----------
    torque : PiecewisePolynomialTorque or ShapedTorque
        The torque: a :class:`~armocp.inputs.PiecewiseQuadraticTorque` (what
        :func:`~armocp.ocp.solve_rest_to_rest` designs, ``OcpResult.torque``), a
        :class:`~armocp.inputs.TabulatedTorque` (linear or cubic) or another piecewise polynomial, with finite
        coefficients and fill; or a :class:`~armocp.shaping.ShapedTorque` of one (an input shaper's baseline).
    directory : path
        Where to write; created if missing. An existing directory must be empty unless ``force``.
    name : str
        The C function's name and the files' stem: a C identifier (see Raises).
    force : bool
        Write into a directory that holds files, replacing ``name.c`` and ``name.h`` (nothing else is touched).

    Returns
    -------
    ExportedC
        ``kind="torque"``, ``function=name``, one input ``t`` [s] and one output (the return value) [N m].

    Raises
    ------
    InvalidType
        ``torque`` is no piecewise-polynomial torque nor a shaped one (an analytic or callable torque: tabulate
        it with :class:`~armocp.inputs.TabulatedTorque` first; an OCP result: pass its ``torque``).
    InvalidArgument
        ``name`` is no C identifier, a C keyword, longer than 40 characters or starts with ``__``, ``_`` and
        a capital or ``casadi_``; ``directory`` exists and is a file, or holds files and ``force`` is False;
        coefficients or fill that are not finite.

    Examples
    --------
    >>> import tempfile
    >>> from armocp.inputs import TabulatedTorque
    >>> from armocp.export import export_torque
    >>> with tempfile.TemporaryDirectory() as directory:
    ...     out = export_torque(TabulatedTorque([0.0, 1.0, 2.0], [0.0, 3.0, 0.0]), directory)
    >>> out.function, out.constants["ARMOCP_TORQUE_T_END"]
    ('armocp_torque', 2.0)
    """
    shaped = isinstance(torque, ShapedTorque) and isinstance(torque.base, PiecewisePolynomialTorque)
    if not (isinstance(torque, PiecewisePolynomialTorque) or shaped):
        hint = ""
        if not isinstance(torque, TorqueInput) and isinstance(getattr(torque, "torque", None), TorqueInput):
            hint = " (for a design's result, pass its .torque)"
        elif isinstance(torque, ShapedTorque):
            hint = f" shaping a {type(torque.base).__name__}"
        raise InvalidType(f"torque must be a PiecewisePolynomialTorque (a PiecewiseQuadraticTorque as the OCP designs "
                          f"it, a TabulatedTorque) or a ShapedTorque of one, got {type(torque).__name__}{hint}; an "
                          "analytic or callable torque can be tabulated first: TabulatedTorque(t, torque(t))")
    name = check_name(name)
    base = torque.base if shaped else torque
    times, starts, coefficients = _pieces(base)
    fill = float(base.fill)
    amplitudes = np.asarray(torque.amplitudes, dtype=float) if shaped else np.ones(1)
    delays = np.asarray(torque.times, dtype=float) if shaped else np.zeros(1)
    if not (np.all(np.isfinite(times)) and np.all(np.isfinite(starts)) and np.all(np.isfinite(coefficients))
            and np.isfinite(fill)):
        raise InvalidArgument(f"torque {torque!r} has coefficients or fill={fill!r} that are not finite; allowed: "
                              "finite pieces [N m] and a finite fill value")
    directory = prepare_directory(directory, [f"{name}.c", f"{name}.h"], force=_validate.flag("force", force))
    n, k = coefficients.shape
    t0, t1 = float(times[0]), float(times[-1])
    span = (t0 + float(delays.min()), t1 + float(delays.max())) if shaped else (t0, t1)
    outside = float(torque(np.array([-np.inf]))[0]) if shaped else fill
    up = name.upper()
    what = _describe(torque, n, t0, t1)
    signature = f"double {name}(double t)"
    inputs = (Signal("t", (), "s", "time, on the design's clock (t = 0 where the design starts)"),)
    outputs = (Signal("return value", (), "N m", "the hub torque T(t)"),)
    if shaped:
        how = [f"On {up}_T_START <= t < {up}_T_END [s] it is the shaped torque: the sum over the {amplitudes.size}",
               f"impulses of A_i T_base(t - t_i), T_base the base torque whose piece j, with {name}_base_times[j] <= t <",
               f"{name}_base_times[j+1], is sum_i c[j][i] (t - start[j])^({k - 1} - i). Outside the span (before the",
               f"start, from the end on, and for t = NaN) it returns {up}_FILL [N m]: the value armocp's torque(t)",
               "takes there, which its verification simulated (0 when the base torque ends at 0: the arm coasts",
               "after the manoeuvre; a rig that must hold the hub then does so with its own loop)."]
        cost = f"{amplitudes.size} binary searches over the {n} pieces and {amplitudes.size * k} multiply-adds"
    else:
        how = [f"On {up}_T_START <= t < {up}_T_END [s] it is the designed torque: piece j, with",
               f"{name}_times[j] <= t < {name}_times[j+1], is sum_i c[j][i] (t - start[j])^({k - 1} - i), the pieces'",
               f"polynomials of degree {k - 1} as armocp holds them. Outside the span (before the start, from the end on,",
               f"and for t = NaN) it returns {up}_FILL [N m]: the value armocp's torque(t) takes there, which its",
               "verification simulated (0 for an optimal control design: the arm coasts after the manoeuvre; a rig that",
               "must hold the hub then does so with its own loop)."]
        cost = f"a binary search over the {n} pieces and {k} multiply-adds"
    header = comment_block([
        f"{name}.h: a designed hub torque T(t) [N m] as standalone C.",
        generated_by(what),
        "",
        f"    {signature};      t [s] -> T [N m]",
        "",
        *how,
        "",
        f"Cost: {cost}; no state, no allocation, no library",
        "call (it may run in an interrupt). The evaluation repeats armocp's numpy arithmetic operation for",
        "operation: compiled without fused multiply-adds (-ffp-contract=off with gcc and clang; x86-64 compilers",
        "do not fuse unless told the processor has FMA) it returns Python's values bit for bit.",
        "",
        "Build: cc -std=c99 -O2 -ffp-contract=off -c " + f"{name}.c",
    ])
    macros = (f"/* the span of the designed torque [s] */\n#define {up}_T_START {c_double(span[0])}\n"
              f"#define {up}_T_END {c_double(span[1])}\n"
              f"/* the torque outside the span [N m] */\n#define {up}_FILL {c_double(outside)}\n"
              f"/* pieces and coefficients per piece{' of the base torque' if shaped else ''} */\n"
              f"#define {up}_N_PIECES {n}\n#define {up}_ORDER {k}\n"
              + (f"/* the shaper's impulses */\n#define {up}_N_IMPULSES {amplitudes.size}\n" if shaped else ""))
    header_text = (header + f"#ifndef {up}_H\n#define {up}_H\n\n#ifdef __cplusplus\nextern \"C\" {{\n#endif\n\n"
                   + macros + f"\n/* T(t) [N m] at time t [s] */\n{signature};\n\n"
                   f"#ifdef __cplusplus\n}}\n#endif\n\n#endif /* {up}_H */\n")
    if shaped:
        code = (_piece_function(f"static double {name}_base(double t)", f"{name}_base", times, starts, coefficients, fill)
                + f"\n/* the impulses: amplitudes [-] and times [s] */\n"
                f"static const double {name}_amplitudes[{amplitudes.size}] = {{\n{c_array(amplitudes)}\n}};\n"
                f"static const double {name}_delays[{amplitudes.size}] = {{\n{c_array(delays)}\n}};\n\n"
                f"{signature}\n{{\n    int i;\n    double out = 0.0;\n"
                f"    for (i = 0; i < {amplitudes.size}; ++i)      /* in Python's order */\n"
                f"        out = out + {name}_amplitudes[i] * {name}_base(t - {name}_delays[i]);\n"
                "    return out;\n}\n")
    else:
        code = _piece_function(signature, name, times, starts, coefficients, fill)
    source_text = (comment_block([f"{name}.c: the designed hub torque T(t) [N m]; see {name}.h.", generated_by(what)])
                   + f"#include \"{name}.h\"\n\n" + code)
    header_path, source_path = Path(directory) / f"{name}.h", Path(directory) / f"{name}.c"
    write_text(header_path, header_text)
    write_text(source_path, source_text)
    constants = {f"{up}_T_START": span[0], f"{up}_T_END": span[1], f"{up}_FILL": outside, f"{up}_N_PIECES": float(n),
                 f"{up}_ORDER": float(k)}
    if shaped:
        constants[f"{up}_N_IMPULSES"] = float(amplitudes.size)
    return ExportedC(name=name, kind="torque", directory=Path(directory), header=header_path, source=source_path,
                     function=name, signature=signature, inputs=inputs, outputs=outputs, constants=freeze(constants),
                     prototypes=(signature,))
