"""The design's checks: observability of the measurement set, a Riccati equation without a solution, the
user's weight matrices; and the loop's: a time on the sample grid."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Mapping
from typing import Any

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import AnalysisError, InvalidArgument

__all__: list[str] = []


@contextlib.contextmanager
def _riccati(what: str, options: Mapping[str, Any]) -> Iterator[None]:
    """A Riccati equation without a finite solution (weights or noise levels many decades apart) as an
    :class:`~armocp.errors.AnalysisError` that names the options, not as numpy's, scipy's or python-control's
    own exception."""
    try:
        yield
    except (np.linalg.LinAlgError, ValueError, OverflowError, control.ControlArgument) as exc:
        # ValueError: scipy's Schur reordering failed; OverflowError, ControlArgument: weights so extreme that the
        # matrices overflow or lose their symmetry
        chosen = ", ".join(f"{k}={options[k]!r}" for k in ("tip_error", "angle_error", "tip_rate_error",
                                                               "torque_weight", "torque_noise", "state_noise",
                                                               "decay_rate", "sample_time") if k in options)
        raise AnalysisError(f"no controller: {what}'s Riccati equation has no finite solution ({exc}) with "
                            f"{chosen}; allowed: weights and noise levels closer to the defaults "
                            f"(docs/ocp.md, 'Feedback around the optimal torque')") from exc


def _matrix(name: str, value: ArrayLike, shape: tuple[int, int], unit: str) -> NDArray[np.float64]:
    a = np.asarray(value, dtype=float)
    if a.shape != shape or not np.all(np.isfinite(a)):
        raise InvalidArgument(f"{name} of shape {a.shape} is not a finite {shape[0]}x{shape[1]} matrix; allowed: "
                              f"finite, shape {shape} [{unit}]")
    if not np.allclose(a, a.T, rtol=1e-10, atol=0.0) or np.linalg.eigvalsh(0.5 * (a + a.T)).min() < -1e-12 * max(
            1.0, float(np.abs(a).max())):
        raise InvalidArgument(f"{name} is not symmetric positive semi-definite; allowed: a symmetric PSD matrix [{unit}]")
    return 0.5 * (a + a.T)


def _check_observable(A: NDArray, Ts: float, C: NDArray, state_names: tuple[str, ...],
                      sensors: tuple[str, ...]) -> None:
    """The PBH test on each eigenvalue of the continuous plant (A and the rows of C scaled to unit norm), then
    the sampling: two modes whose eigenvalues exp(lambda T_s) coincide cannot be told apart by the sampled
    loop. (A numerical rank of the sampled system's observability matrix refused the rigid-body angle of a
    3-mode arm at 10 kHz: the powers of A_d = exp(A T_s) are then too nearly alike.)"""
    n = A.shape[0]
    lam, V = np.linalg.eig(A)
    a = max(float(np.linalg.norm(A, 2)), 1e-300)
    Cs = C / np.maximum(np.linalg.norm(C, axis=1, keepdims=True), 1e-300)
    blind = []
    for k, z in enumerate(lam):
        sv = np.linalg.svd(np.vstack([(z * np.eye(n) - A) / a, Cs]), compute_uv=False)
        if sv[-1] < 1e-9 * sv[0]:
            dominant = state_names[int(np.argmax(np.abs(V[:, k])))]
            blind.append(f"{abs(z):.3g} rad/s (mostly {dominant})")
    if not blind:
        zd = np.exp(lam * Ts)
        for i in range(n):
            for j in range(i + 1, n):
                if abs(lam[i] - lam[j]) > 1e-6 * a and abs(zd[i] - zd[j]) < 1e-9:
                    raise InvalidArgument(
                        f"sample_time={Ts!r} s aliases the modes at {abs(lam[i]):.4g} and {abs(lam[j]):.4g} rad/s "
                        f"onto one discrete pole: the sampled loop cannot tell them apart; allowed: a sample time "
                        f"that is not a multiple of 2 pi / {abs(lam[i].imag - lam[j].imag):.4g} s")
        return
    rank = n - len(blind)
    raise InvalidArgument(f"sensors={sensors!r}: the observability matrix has rank {rank} of {n}; unobservable "
                          f"mode(s): {'; '.join(sorted(set(blind)))}; allowed: a measurement set "
                          "that observes every mode, e.g. ('hub_angle',) or ('hub_angle', 'root_moment')")


def _on_sample_grid(name: str, value: float, sample_time: float, whose: str = "") -> None:
    """``value`` [s] must be a multiple of ``sample_time`` (to 1e-6 of a sample), else InvalidArgument naming it."""
    if abs(value / sample_time - round(value / sample_time)) > 1e-6:
        raise InvalidArgument(f"{name}={value!r} s is not a sample time{whose}; allowed: a multiple of "
                              f"sample_time={sample_time!r} s")
