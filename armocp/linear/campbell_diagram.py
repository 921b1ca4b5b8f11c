"""Campbell diagrams (modes tracked by shape) and Southwell coefficients."""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _validate
from ..errors import InvalidArgument
from ..model import ArmModel
from .frame import Hub, RotatingFrame, _check_hub, _check_isotropic, _frame, _solve_equilibria


@dataclasses.dataclass(frozen=True)
class CampbellResult:
    """Natural frequencies against hub speed, modes tracked by shape continuity.

    hub_speeds : (n_speeds,) [rad/s]; frequencies : (n_speeds, n_modes) [rad/s] (imaginary parts);
    growth : (n_speeds, n_modes) real parts [1/s] (> 0: unstable); column k follows one mode.

    Parameters
    ----------
    hub_speeds : ndarray, shape (n_speeds,)
        Hub speeds Omega [rad/s], in the order the modes were tracked.
    frequencies : ndarray, shape (n_speeds, n_modes)
        Natural frequencies omega [rad/s] (imaginary parts of the eigenvalues); column k follows one
        mode, the k-th lowest at the first speed.
    growth : ndarray, shape (n_speeds, n_modes)
        Real parts of the same eigenvalues [1/s] (> 0: unstable), columns as in ``frequencies``.
    hub : str
        ``"prescribed"`` or ``"free"``, as passed to :func:`campbell`.
    """

    hub_speeds: NDArray[np.float64]
    frequencies: NDArray[np.float64]
    growth: NDArray[np.float64]
    hub: str

    def plot(self, path=None, *, ax=None, speed_line: bool = True, title: str = ""):
        """The Campbell diagram: each tracked mode's frequency against hub speed, with a legend.

        The legend names each line as a branch (the k-th lowest frequency at the first speed, the
        compliant base's modes among them) with that frequency, not by the model's mode numbers.

        Parameters
        ----------
        path : path, optional
            Write a PNG there (when the axes are this method's own; the figure is then closed).
        ax : matplotlib Axes, optional
            Draw into these axes instead of a new figure.
        speed_line : bool
            Draw the lines ω = Ω (dotted) and ω = 2Ω (dash-dotted), where a mode meets the
            once- and twice-per-revolution excitation.
        title : str
            Title (default: "Campbell diagram (<hub> hub)").

        Returns
        -------
        matplotlib Axes
        """
        import matplotlib
        matplotlib.use("Agg") if path is not None and ax is None else None
        import matplotlib.pyplot as plt
        own = ax is None
        if own:
            fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
        for k in range(self.frequencies.shape[1]):
            # a branch is the k-th lowest frequency at the first speed (arm and base modes alike), not mode number k
            ax.plot(self.hub_speeds, self.frequencies[:, k], lw=1.2,
                    label=f"branch {k + 1}: {self.frequencies[0, k]:.4g} rad/s at Ω = {self.hub_speeds[0]:g}")
        if speed_line:
            for n, style, label in ((1, "k:", "ω = Ω (once per revolution)"), (2, "k-.", "ω = 2Ω (twice per revolution)")):
                ax.plot(self.hub_speeds, n * self.hub_speeds, style, lw=0.8, label=label)
        ax.set_xlabel("hub speed Ω [rad/s]")
        ax.set_ylabel("natural frequency ω [rad/s]")
        ax.set_title(title or f"Campbell diagram ({self.hub} hub)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        if own and path is not None:
            ax.figure.savefig(path, dpi=120)
            plt.close(ax.figure)
        return ax


def _modes_of(lam: NDArray, V: NDArray, n: int, n_modes: int) -> tuple[NDArray, NDArray, NDArray]:
    """The n_modes modes among the eigenvalues lam and eigenvectors V of one A (one per conjugate
    pair, or a divergent real pair): frequency [rad/s], real part [1/s] and the position part of the
    eigenvector (unit norm)."""
    scale = max(1.0, np.abs(lam).max())
    rigid = np.abs(lam) <= 1e-7 * scale
    osc = (lam.imag > 1e-9 * scale) & ~rigid
    real = (np.abs(lam.imag) <= 1e-9 * scale) & ~rigid
    idx = list(np.flatnonzero(osc))
    if len(idx) < n_modes:            # divergence: real pairs +-sigma, take the growing one of each
        r = np.flatnonzero(real)
        idx += list(r[np.argsort(-lam[r].real)][: n_modes - len(idx)])
    idx = idx[:n_modes]
    vec = V[:n, idx]
    vec = vec / np.maximum(np.linalg.norm(vec, axis=0, keepdims=True), 1e-300)
    return np.abs(lam[idx].imag), lam[idx].real, vec


def _reduced(A: NDArray, fr: RotatingFrame) -> tuple[NDArray, int]:
    """Drop phi and phi' for a prescribed hub (phi'' = u decouples); keep them for a free hub.
    A: shape (N, 2n, 2n), one state matrix per speed."""
    if fr.hub == "free":
        return A, fr.n
    k = [i for i in range(fr.n) if i != fr.i_phi]
    kk = k + [fr.n + i for i in k]
    return A[:, kk][:, :, kk], fr.n - 1


def campbell(model: ArmModel, hub_speeds: ArrayLike, hub: Hub = "prescribed") -> CampbellResult:
    """Natural frequencies [rad/s] at each hub speed, tracked by eigenvector continuity (MAC).

    Each speed is linearised about its own relative equilibrium. Modes are matched between
    neighbouring speeds by the modal assurance criterion (Hungarian assignment), not sorted by
    value, so crossings and veerings stay visible. Column k of the result follows the mode that is
    k-th lowest at the first speed.

    The equilibria (Newton from the undeflected arm; a speed where that fails is continued from the
    previous speed's equilibrium), the second-order matrices and the eigenvalues are computed for
    all speeds at once (one mapped CasADi evaluation per Newton iteration, one batched ``eig``).

    Parameters
    ----------
    model : ArmModel
        A model with a rigid or isotropic base (an anisotropic base needs :func:`floquet`).
    hub_speeds : array, shape (n_speeds,)
        Hub speeds Omega [rad/s], in the order the modes are tracked.
    hub : {"prescribed", "free"}
        Ideal drive (phi is not a mode) or torque-free hub.

    Returns
    -------
    CampbellResult
        frequencies and growth rates, shape (n_speeds, n_modes); n_modes = n - 1 (r, s, q_i, and
        with a free hub the hub's own mode instead of a rigid-body pair).

    Raises
    ------
    InvalidArgument
        ``hub_speeds`` is empty or not finite, ``hub`` is neither "prescribed" nor "free", or the base
        is anisotropic (S1 != S2) at a speed other than 0.
    AnalysisError
        No relative equilibrium found at one of the speeds (beyond a divergence speed).
    """
    speeds = np.asarray(hub_speeds, dtype=float).ravel()
    if speeds.size == 0 or not np.all(np.isfinite(speeds)):
        raise InvalidArgument("hub_speeds must be a non-empty array of finite speeds [rad/s]")
    hub = _check_hub(hub)
    _check_isotropic(model, "campbell", speeds)
    fr = _frame(model, hub)
    n_modes = fr.n - 1                       # phi is a rigid-body (free) or driven (prescribed) coordinate
    _, blocks = _solve_equilibria(fr, speeds)
    A, n = _reduced(fr._linearisations(blocks)[0], fr)
    lam, V = np.linalg.eig(A)
    freqs = np.full((speeds.size, n_modes), np.nan)
    growth = np.full((speeds.size, n_modes), np.nan)
    prev = None
    for i in range(speeds.size):
        w, sig, vec = _modes_of(lam[i], V[i], n, n_modes)
        if prev is None:
            order = np.argsort(w)
            cols = np.arange(order.size)
        else:
            mac = np.abs(prev.conj().T @ vec) ** 2
            from scipy.optimize import linear_sum_assignment

            cols, order = linear_sum_assignment(-mac)
        freqs[i, cols] = w[order]
        growth[i, cols] = sig[order]
        new = np.zeros((n, n_modes), complex) if prev is None else prev.copy()
        new[:, cols] = vec[:, order]
        prev = new
    return CampbellResult(hub_speeds=speeds, frequencies=freqs, growth=growth, hub=hub)


def southwell(model: ArmModel, *, hub: Hub = "prescribed", step: float | None = None) -> NDArray[np.float64]:
    """Southwell coefficients K_i = d(omega_i^2)/d(Omega^2) at Omega = 0, one per mode (sorted by omega_0).

    Richardson extrapolation of (omega^2(Omega) - omega^2(0)) / Omega^2 from two small speeds cancels
    the Omega^4 term. Dimensionless: omega^2 = omega_0^2 + K Omega^2.

    Parameters
    ----------
    model : ArmModel
        A model with a rigid or isotropic base.
    hub : {"prescribed", "free"}
        Ideal drive (phi is not a mode) or torque-free hub.
    step : float or None
        The smaller of the two small positive speeds h [rad/s] extrapolated from (the other is 2 h);
        default ``1e-3 * model.params.beta``.

    Returns
    -------
    ndarray, shape (n_modes,)
        The Southwell coefficients K_i [-], in the order of the frequencies at rest omega_0 (lowest first).

    Raises
    ------
    InvalidArgument
        ``hub`` is neither "prescribed" nor "free", the base is anisotropic (S1 != S2), or ``step`` is
        not > 0.
    AnalysisError
        No relative equilibrium found at the speed h or 2 h.
    """
    hub = _check_hub(hub)
    h = _validate.positive("step", step, unit="rad/s") if step is not None else 1e-3 * model.params.beta
    res = campbell(model, [0.0, h, 2 * h], hub)
    w2 = res.frequencies**2
    k1 = (w2[1] - w2[0]) / h**2
    k2 = (w2[2] - w2[0]) / (2 * h) ** 2
    k = (4 * k1 - k2) / 3
    return k[np.argsort(res.frequencies[0])]
