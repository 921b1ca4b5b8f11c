"""Model predictive control around the optimal trajectory: a condensed QP re-solved at every sample.

:func:`design_mpc` builds a :class:`PredictiveController`, a :class:`~armocp.closed_loop.SampledController`
that :func:`~armocp.closed_loop.simulate_closed_loop` runs. It works on the tracking error, as the LQR/Kalman loop
does: dx = x - x_ref(t), dT = T - T_ff(t), with x_ref the design model's nominal run under the feedforward. The
error obeys :func:`~armocp.closed_loop.design_linear_model` (the free-hub linearisation at rest, base residualised)
discretised by zero-order hold at the sample time. At each sample a Kalman filter on that model, augmented with a
constant input-disturbance torque d (offset-free tracking: whatever the model gets wrong is seen as a torque), gives
(dx_hat, d_hat); then the QP over the horizon of ``sum(blocks)`` samples

    minimise   sum_k (dx_k' Q_k dx_k + R (dT_k + d)^2 + R_r ((T_k - T_k-1) / T_s)^2) + dx_N' P dx_N
    subject to dx_k+1 = A dx_k + B (dT_k + d),  |T_ff + dT| <= torque_bound,  |T_k - T_k-1| <= rate T_s,
               |tip_ref + C_tip dx| <= tip_bound + s,  |speed_ref + C_speed dx| <= hub_speed_bound + s,  s >= 0

is solved with dT held over each block (move blocking) and the state bounds at the ends of the blocks, softened by
one slack s of large L1 weight so that a noisy estimate never makes the QP infeasible; Q_k is the rest weights'
after the manoeuvre's end and may differ before it; P solves the discrete Riccati equation of the rest weights
(unconstrained, after the end, the plan is the LQR's). A root-moment bias state can join the filter
(``bias_noise``). The QP's matrices do not change from sample to sample: the solver
(CasADi ``conic``) is built once, and each sample updates only its vectors and starts from the last plan.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from typing import Any

import casadi as ca
import control
import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from .. import _validate
from .._quiet import captured_output
from ..errors import AnalysisError, InvalidArgument
from ..model import ArmModel
from .controller import design_linear_model
from .design import _check_noise, _check_sensors
from .sampled import SampledController

__all__ = ["QP_SOLVERS", "PredictiveController", "design_mpc", "tip_force_input"]

#: The QP solvers CasADi ships that the predictive controller can use (``solver=``), with the options it gives them.
QP_SOLVERS: Mapping[str, Mapping[str, Any]] = {
    "qpoases": {"printLevel": "none", "sparse": False, "error_on_fail": False},
    "osqp": {"osqp": {"verbose": False, "eps_abs": 1e-9, "eps_rel": 1e-9, "max_iter": 20000, "polish": True},
             "warm_start_primal": True, "warm_start_dual": True, "error_on_fail": False},
    "daqp": {"error_on_fail": False},
    "qrqp": {"print_iter": False, "print_header": False, "print_info": False, "error_on_fail": False},
}

#: The default move blocking: five single samples, then nine moves of 5 samples and eight of 25 (1.25 s at 5 ms).
DEFAULT_BLOCKS: tuple[int, ...] = (1,) * 5 + (5,) * 9 + (25,) * 8

_SLACK_WEIGHT = 1e6     # per unit of the normalised slack: the state bounds hold whenever they can


class PredictiveController(SampledController):
    """A receding-horizon controller on the tracking error; made by :func:`design_mpc` (which checks the arguments).

    Parameters
    ----------
    model : ArmModel
        The design model.
    sample_time : float
        [s].
    sensors : tuple of str
        The measurements.
    noise_std : tuple of float
        Each sensor's noise standard deviation.
    blocks : tuple of int
        Samples each move is held.
    solver : str
        A key of :data:`QP_SOLVERS`.
    bounds : dict
        ``torque``, ``torque_rate``, ``tip``, ``hub_speed`` (inf: none).
    Q, Q_moving : ndarray, shape (n, n)
        The stage weights after and before the manoeuvre's end.
    R : float
        The torque's weight [1/(N m)^2].
    t_end : float or None
        The manoeuvre's end [s] (None: where the feedforward ends).
    rate_weight : float
        The torque rate's weight [1/(N m/s)^2].
    torque_noise, state_noise, disturbance_noise, bias_noise : float
        The filter's process noise.
    design_damping : float or None
        The filter's model's modal damping ratio (None: the model's).
    disturbance : str
        ``"torque"`` or ``"tip_force"``: where the disturbance state acts.
    filter_switch : float or None
        From this time [s] on, the filter's covariance follows the recursion of the rest noise levels (None: a fixed
        gain).
    rest_torque_noise, rest_state_noise : float or None
        The rest filter's process noise (None: the design filter's).
    rest_noise_std : tuple of float or None
        The rest filter's sensor noise, one per sensor (None: ``noise_std``).
    scenarios : tuple of ArmModel
        Variants of the design model whose predicted costs the plan's cost averages with the design model's.
    fade_start : float or None
        From this time [s] on the feedback dT is faded to zero over ``fade_duration`` (None: never).
    fade_duration : float
        [s], > 0.

    Attributes
    ----------
    configuration : str
        ``"mpc"``.
    model : ArmModel
        The design model.
    sample_time : float
        [s].
    sensors : tuple of str
        The measurements (names of :data:`~armocp.closed_loop.SENSORS`).
    noise_std : tuple of float
        Each sensor's noise standard deviation (the Kalman design's; the loop's noise).
    state_names : tuple of str
        The linear model's states (``phi``, ``q1``.., rates).
    estimate_names : tuple of str
        ``state_names`` and ``"disturbance"`` [N m]: the rows of :meth:`estimate`.
    blocks : tuple of int
        Samples each move of the plan is held; the horizon is their sum.
    solver : str
        The QP solver (a key of :data:`QP_SOLVERS`).
    bounds : dict
        ``torque`` [N m] (the tighter of the design's and the loop's saturation), ``torque_rate`` [N m/s],
        ``tip`` [m], ``hub_speed`` [rad/s]; inf: none.
    A_d, B_d, C : ndarray
        The zero-order-hold model, shapes (n, n), (n,), and the sensor rows (n_sensors, n).
    disturbance : str
        ``"torque"`` or ``"tip_force"``.
    E_d : ndarray, shape (n,)
        The disturbance's input vector over a sample (``B_d`` for a torque, :func:`tip_force_input` for a tip force).
    estimator_gain : ndarray, shape (n + 1, n_sensors)
        The current-estimator Kalman gain of the disturbance-augmented model.
    terminal_cost : ndarray, shape (n, n)
        P, the discrete Riccati solution of the stage weights.
    """

    configuration = "mpc"

    def __init__(self, model: ArmModel, *, sample_time: float, sensors: tuple[str, ...],
                 noise_std: tuple[float, ...], blocks: tuple[int, ...], solver: str, bounds: dict[str, float],
                 Q: NDArray, Q_moving: NDArray, R: float, t_end: float | None, rate_weight: float,
                 torque_noise: float, state_noise: float,
                 disturbance_noise: float, bias_noise: float, design_damping: float | None,
                 disturbance: str = "torque", filter_switch: float | None = None,
                 rest_torque_noise: float | None = None, rest_state_noise: float | None = None,
                 rest_noise_std: tuple[float, ...] | None = None, scenarios: tuple[ArmModel, ...] = (),
                 fade_start: float | None = None, fade_duration: float = 0.5) -> None:
        self.model, self.sample_time, self.sensors, self.noise_std = model, sample_time, sensors, noise_std
        self.fade_start, self.fade_duration = fade_start, fade_duration
        self.blocks, self.solver, self.bounds = blocks, solver, dict(bounds)
        self.t_end = t_end
        sys = design_linear_model(model, damping_ratio=design_damping)
        n = sys.nstates
        self.state_names = tuple(sys.state_labels)
        self.estimate_names = self.state_names + ("disturbance", "root_moment_bias")
        dsys = control.c2d(sys, sample_time, "zoh")
        A, B = np.asarray(dsys.A), np.asarray(dsys.B).ravel()
        self.disturbance = disturbance
        # the disturbance's input vector (zero-order hold): the motor torque's, or a transverse force at the tip
        E = B if disturbance == "torque" else tip_force_input(model, sample_time, damping_ratio=design_damping)
        self.E_d = E
        rows = {"hub_angle": 1, "root_moment": 2}
        C = np.vstack([np.asarray(sys.C)[rows[s]] for s in sensors])
        self.A_d, self.B_d, self.C = A, B, C
        c_tip = np.asarray(sys.C)[0]
        c_speed = np.zeros(n)
        c_speed[self.state_names.index("phi_dot")] = 1.0
        self._c_tip, self._c_speed = c_tip, c_speed

        # Kalman filter on z = (dx, d, b): d an input-disturbance torque, b the root moment's bias, random walks
        # (a state whose noise is 0 stays 0: it is left out of the filter's design)
        nz = n + 2
        Aa = np.eye(nz)
        Aa[:n, :n], Aa[:n, n] = A, E
        Ca = np.zeros((C.shape[0], nz))
        Ca[:, :n] = C
        if "root_moment" in sensors:
            Ca[sensors.index("root_moment"), n + 1] = 1.0
        G = np.zeros((nz, n + 3))
        G[:n, 0], G[:n, 1:n + 1], G[n, n + 1], G[n + 1, n + 2] = B, np.eye(n), 1.0, 1.0
        keep = list(range(n)) + ([n] if disturbance_noise > 0.0 else []) + \
            ([n + 1] if bias_noise > 0.0 and "root_moment" in sensors else [])

        def process(tq: float, st: float) -> NDArray:
            W = G @ np.diag([tq**2] + [st**2] * n + [disturbance_noise**2, bias_noise**2]) @ G.T
            return (0.5 * (W + W.T))[np.ix_(keep, keep)]

        V = np.diag(np.square(noise_std))
        Ak, Ck, Wk = Aa[np.ix_(keep, keep)], Ca[:, keep], process(torque_noise, state_noise)
        Pk = _dare("the Kalman filter", Ak.T, Ck.T, Wk, V)
        self.estimator_gain = np.zeros((nz, C.shape[0]))
        self.estimator_gain[keep] = Pk @ Ck.T @ np.linalg.inv(Ck @ Pk @ Ck.T + V)
        self._Aa, self._Ca = Aa, Ca
        self._keep = keep                               # the filter's states (a state without noise stays 0)
        self._has_disturbance = disturbance_noise > 0.0
        # the rest filter: from filter_switch on, the covariance follows the Riccati recursion of other noise levels
        # (a time-varying gain from the design filter's steady state towards the rest filter's)
        self.filter_switch = filter_switch
        self.rest_estimator_gain = self.estimator_gain
        self._Ak, self._Ck, self._P0 = Ak, Ck, Pk
        if filter_switch is not None:
            Wr = process(torque_noise if rest_torque_noise is None else rest_torque_noise,
                         state_noise if rest_state_noise is None else rest_state_noise)
            Vr = V if rest_noise_std is None else np.diag(np.square(rest_noise_std))
            Pr = _dare("the rest Kalman filter", Ak.T, Ck.T, Wr, Vr)
            self.rest_estimator_gain = np.zeros((nz, C.shape[0]))
            self.rest_estimator_gain[keep] = Pr @ Ck.T @ np.linalg.inv(Ck @ Pr @ Ck.T + Vr)
            self._Wr, self._Vr = Wr, Vr

        # the condensed prediction over Np samples: dx_k = A^k dx_0 + sum_i A^(k-1-i) B v_i, v = dT + d
        Np = int(sum(blocks))
        nb = len(blocks)
        self._starts = np.concatenate([[0], np.cumsum(blocks)[:-1]]).astype(int)
        self._ends = np.cumsum(blocks).astype(int)              # the sample after each block's last move
        S = np.zeros((Np, nb))                                 # v_i = (S U)_i + d
        for j, (s0, s1) in enumerate(zip(self._starts, self._ends)):
            S[s0:s1, j] = 1.0

        def prediction(A: NDArray, B: NDArray, E: NDArray) -> tuple[NDArray, NDArray, NDArray, NDArray]:
            Phi = np.zeros((Np + 1, n, n))
            Gam = np.zeros((Np + 1, n, Np))
            Phi[0] = np.eye(n)
            for k in range(1, Np + 1):
                Phi[k] = A @ Phi[k - 1]
                Gam[k] = A @ Gam[k - 1]
                Gam[k][:, k - 1] = B
            Gd = np.zeros((Np + 1, n))                         # (Np+1, n): dx_k's map from d, held constant
            for k in range(1, Np + 1):
                Gd[k] = A @ Gd[k - 1] + E
            return Phi, Gam, np.einsum("kij,jb->kib", Gam, S), Gd   # Gu (Np+1, n, nb): dx_k's map from the moves

        Phi, Gam, Gu, Gd = prediction(A, B, E)
        # the cost: stage weights Q_moving before the manoeuvre's end, Q after it (and P, the Riccati solution of
        # the rest weights, on the horizon's last state); for each m = samples left to the end, the QP's Hessian
        # and gradient maps, from prefix sums over the stages; with scenarios, the mean of this cost over the design
        # model and each scenario's model (one move sequence, each model's prediction from the one estimate)
        Pt = _dare("the terminal cost", A, B[:, None], Q, np.array([[R]]))
        Pm = _dare("the moving phase's terminal cost", A, B[:, None], Q_moving, np.array([[R]]))
        self.terminal_cost = Pt
        self.scenarios = tuple(scenarios)
        models = [(A, B, E, Phi, Gu, Gd, Pt, Pm)]
        for sm in self.scenarios:
            ss = control.c2d(design_linear_model(sm, damping_ratio=design_damping), sample_time, "zoh")
            As, Bs = np.asarray(ss.A), np.asarray(ss.B).ravel()
            Es = Bs if disturbance == "torque" else E
            Phs, _, Gus, Gds = prediction(As, Bs, Es)
            models.append((As, Bs, Es, Phs, Gus, Gds,
                           _dare("a scenario's terminal cost", As, Bs[:, None], Q, np.array([[R]])),
                           _dare("a scenario's moving terminal cost", As, Bs[:, None], Q_moving, np.array([[R]]))))
        D = np.zeros((nb, nb))
        D[0, 0] = 1.0
        for j in range(1, nb):
            D[j, j], D[j, j - 1] = 1.0, -1.0
        rw = rate_weight / sample_time**2
        base_h = R * S.T @ S + rw * D.T @ D
        base_d = R * S.T @ np.ones(Np) if disturbance == "torque" else np.zeros(nb)   # R (dT + d)^2: d is a torque
        H_sum = gx_sum = gd_sum = 0.0
        for (_, _, _, Phi_s, Gu_s, Gd_s, Pt_s, Pm_s) in models:
            H_s, gx_s, gd_s = self._cost_maps(Np, Q, Q_moving, Phi_s, Gu_s, Gd_s, Pt_s, Pm_s)
            H_sum, gx_sum, gd_sum = H_sum + H_s, gx_sum + gx_s, gd_sum + gd_s
        ns = len(models)
        self._H_all = H_sum / ns + base_h
        self._gx_all = gx_sum / ns
        self._gd_all = gd_sum / ns + base_d
        self._H_all = 0.5 * (self._H_all + np.transpose(self._H_all, (0, 2, 1)))
        self._H_u = self._H_all[0]
        self._g_prev = -rw * D.T[:, 0]
        self._rate_weight = rw
        self._finish_constraints(c_tip, c_speed, Gam, Phi, Gd, S)

    @staticmethod
    def _cost_maps(Np: int, Q: NDArray, Q_moving: NDArray, Phi: NDArray, Gu: NDArray, Gd: NDArray, Pt: NDArray,
                   Pm: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        """One model's QP Hessian and gradient maps (from dx0 and d) for each m = samples left to the end."""
        cum = {}
        for key, W in (("m", Q_moving), ("r", Q)):
            h = np.einsum("kib,ij,kjc->kbc", Gu[1:Np], W, Gu[1:Np])
            fx = np.einsum("kib,ij,kjl->kbl", Gu[1:Np], W, Phi[1:Np])
            fd = np.einsum("kib,ij,kj->kb", Gu[1:Np], W, Gd[1:Np])
            z = np.zeros((1,) + h.shape[1:]), np.zeros((1,) + fx.shape[1:]), np.zeros((1,) + fd.shape[1:])
            cum[key] = (np.concatenate([z[0], np.cumsum(h, 0)]), np.concatenate([z[1], np.cumsum(fx, 0)]),
                        np.concatenate([z[2], np.cumsum(fd, 0)]))       # index j: stages 1..j
        H_all, gx_all, gd_all = [], [], []
        for m in range(Np + 2):                                # m >= Np + 1: the whole horizon before the end
            a = min(max(m - 1, 0), Np - 1)                     # stages 1..a move, a+1..Np-1 rest
            hm, fxm, fdm = (c[a] for c in cum["m"])
            hr, fxr, fdr = (c[Np - 1] - c[a] for c in cum["r"])
            T = Pt if m <= Np else Pm
            GN, PN = Gu[Np], Phi[Np]
            H_all.append(hm + hr + GN.T @ T @ GN)
            gx_all.append(fxm + fxr + GN.T @ T @ PN)
            gd_all.append(fdm + fdr + GN.T @ T @ Gd[Np])
        return np.array(H_all), np.array(gx_all), np.array(gd_all)

    def _finish_constraints(self, c_tip: NDArray, c_speed: NDArray, Gam: NDArray, Phi: NDArray, Gd: NDArray,
                            S: NDArray) -> None:
        """The state bounds' rows (on the design model's prediction) and the QP."""
        # state rows at the ends of the blocks: tip and hub speed, in U (with d and dx0 as vectors)
        Ge = np.stack([Gam[e] for e in self._ends])                  # (nb, n, Np)
        Pe = np.stack([Phi[e] for e in self._ends])                  # (nb, n, n)
        self._tip_u = np.einsum("i,jik->jk", c_tip, Ge) @ S           # (nb, nb)
        self._tip_x = np.einsum("i,jik->jk", c_tip, Pe)               # (nb, n)
        self._tip_d = Gd[self._ends] @ c_tip
        self._spd_u = np.einsum("i,jik->jk", c_speed, Ge) @ S
        self._spd_x = np.einsum("i,jik->jk", c_speed, Pe)
        self._spd_d = Gd[self._ends] @ c_speed
        self._build_qp()
        self._t: NDArray | None = None

    # -- the QP ---------------------------------------------------------------------------------------------------
    def _build_qp(self) -> None:
        nb = len(self.blocks)
        nv = nb + 1                                            # the moves and one slack
        rows = [("rate", math.isfinite(self.bounds["torque_rate"])), ("tip", math.isfinite(self.bounds["tip"])),
                ("hub_speed", math.isfinite(self.bounds["hub_speed"]))]
        self._rows = tuple(name for name, on in rows if on)
        H = np.zeros((nv, nv))
        H[:nb, :nb] = self._H_u
        H[nb, nb] = 1.0                                       # a small quadratic on the slack keeps H definite
        blocks = []
        if "rate" in self._rows:
            D = np.eye(nb) - np.eye(nb, k=-1)
            blocks.append(np.hstack([D, np.zeros((nb, 1))]))
        for name, Mu in (("tip", self._tip_u), ("hub_speed", self._spd_u)):
            if name in self._rows:
                scale = 1.0 / self.bounds[name]               # rows normalised by their bound
                blocks.append(np.hstack([scale * Mu, -np.ones((nb, 1))]))   # upper: x - s <= ub
                blocks.append(np.hstack([scale * Mu, np.ones((nb, 1))]))    # lower: x + s >= lb
        Acon = np.vstack(blocks) if blocks else np.zeros((0, nv))
        self._H, self._A = H, ca.DM(Acon)
        self._nv, self._nc = nv, Acon.shape[0]
        opts = dict(QP_SOLVERS[self.solver])
        with captured_output():        # qpOASES prints its banner to stdout on the first solve: solve once here
            self._qp = ca.conic("mpc_qp", self.solver, {"h": ca.Sparsity.dense(nv, nv), "a": self._A.sparsity()}, opts)
            self._qp(h=self._H, g=np.zeros(nv), a=self._A, lbx=np.full(nv, -1.0), ubx=np.ones(nv),
                     lba=np.full(self._nc, -np.inf), uba=np.full(self._nc, np.inf))

    def reset(self, t: NDArray[np.float64], feedforward: NDArray[np.float64], reference: Any,
              torque_bound: float) -> None:
        """Start a run: store the feedforward and the reference over the run (held after its end) and clear the
        filter and the plan.

        Parameters
        ----------
        t : ndarray, shape (n,)
            The run's sample times [s].
        feedforward : ndarray, shape (n,)
            T_ff(t_k) [N m].
        reference : ClosedLoopRun
            The design model's nominal run under the feedforward.
        torque_bound : float
            The loop's saturation [N m]; the plan holds the tighter of it and the design's torque bound.
        """
        Np = int(sum(self.blocks))
        n = t.size
        pad = Np + 2
        self._t = t
        self._uff = np.concatenate([feedforward, np.zeros(pad)])      # the feedforward is zero after the run
        ref = reference
        speed_row = ref.state_names.index("theta_dot")
        self._tip_ref = np.concatenate([ref.tip_deflection[:n], np.full(pad, ref.tip_deflection[n - 1])])
        self._spd_ref = np.concatenate([ref.x[speed_row, :n], np.full(pad, ref.x[speed_row, n - 1])])
        self._y_ref = {s: np.asarray(ref.measurements[s][:n], dtype=float) for s in self.sensors}
        self._torque_bound = min(self.bounds["torque"], float(torque_bound))
        if self.t_end is None:                         # the manoeuvre ends where the feedforward does
            on = np.flatnonzero(np.asarray(feedforward) != 0.0)
            self._i_end = int(on[-1]) + 1 if on.size else 0
        else:
            self._i_end = int(np.searchsorted(t, self.t_end - 1e-9 * max(1.0, abs(self.t_end))))
        self._m = -1
        self._P = self._P0.copy()                      # the filter's prior covariance (moves after filter_switch)
        self._i_filter = n + 1 if self.filter_switch is None else \
            int(np.searchsorted(t, self.filter_switch - 1e-9 * max(1.0, abs(self.filter_switch))))
        nz = self._Aa.shape[0]
        self._zbar = np.zeros(nz)
        self._zhat = np.zeros(nz)
        self._plan = np.zeros(len(self.blocks))        # the last plan's moves dT
        self._x_opt = np.zeros(self._nv)
        self._lam_x = np.zeros(self._nv)
        self._lam_a = np.zeros(self._nc)
        self._du_prev = 0.0             # the previous move as the plan made it (before the fade), saturated
        self._du_plan = 0.0             # this sample's planned move before the fade
        self._factor = 1.0              # this sample's fade factor
        self._times: list[float] = []
        self._cpu: list[float] = []
        self._iters: list[int] = []
        self._failures = 0
        self._failed_at: list[float] = []
        self._max_slack = 0.0

    def _window_bounds(self, k: int) -> tuple[NDArray, NDArray]:
        """Bounds on each block's dT from the torque bound: |T_ff(t) + dT| <= bound over the block's samples."""
        Tb = self._torque_bound
        lo, hi = np.full(len(self.blocks), -np.inf), np.full(len(self.blocks), np.inf)
        if math.isfinite(Tb):
            for j, (s0, s1) in enumerate(zip(self._starts, self._ends)):
                w = self._uff[k + s0:k + s1]
                lo[j], hi[j] = -Tb - w.min(), Tb - w.max()
            bad = lo > hi                                   # a feedforward above the bound: clip to the bound
            lo[bad] = hi[bad] = 0.5 * (lo[bad] + hi[bad])
        return lo, hi

    def command(self, k: int, measured: Mapping[str, float]) -> float:
        """The torque at sample k: the filter's update with the sensors' reading, then the QP's first move.

        Parameters
        ----------
        k : int
            The sample's index.
        measured : mapping of str to float
            The sensors' readings.

        Returns
        -------
        float
            T_ff(t_k) + dT_0 [N m]; where the QP fails, T_ff(t_k) plus the previous plan's next move; from
            ``fade_start`` on dT times the fade's factor.

        Raises
        ------
        InvalidArgument
            Called before :meth:`reset`.
        """
        if self._t is None:
            raise InvalidArgument("command() before reset(); allowed: simulate_closed_loop runs the controller")
        start, cpu = time.perf_counter(), time.process_time()
        dy = np.array([measured[s] - self._y_ref[s][k] for s in self.sensors])
        gain = self.estimator_gain
        if k >= self._i_filter:                        # the time-varying gain of the rest filter's noise levels
            P, Ck = self._P, self._Ck
            Mk = np.linalg.solve(Ck @ P @ Ck.T + self._Vr, Ck @ P).T
            gain = np.zeros_like(self.estimator_gain)
            gain[self._keep] = Mk
            I_MC = np.eye(P.shape[0]) - Mk @ Ck
            P = I_MC @ P @ I_MC.T + Mk @ self._Vr @ Mk.T
            self._P = self._Ak @ P @ self._Ak.T + self._Wr
        z = self._zbar + gain @ (dy - self._Ca @ self._zbar)
        self._zhat = z
        n = self.A_d.shape[0]
        dx0, d = z[:n], z[n]
        nb = len(self.blocks)
        g = np.zeros(self._nv)
        m = min(max(self._i_end - k, 0), len(self._H_all) - 1)
        g[:nb] = self._gx_all[m] @ dx0 + self._gd_all[m] * d + self._g_prev * self._du_prev
        if m != self._m:
            self._m = m
            self._H[:nb, :nb] = self._H_all[m]
        g[nb] = _SLACK_WEIGHT
        lbx, ubx = np.zeros(self._nv), np.full(self._nv, np.inf)
        lbx[:nb], ubx[:nb] = self._window_bounds(k)
        lba, uba = [], []
        if "rate" in self._rows:
            r = self.bounds["torque_rate"] * self.sample_time
            idx = k + self._starts
            dff = self._uff[idx] - np.concatenate([[self._uff[k - 1] if k > 0 else 0.0], self._uff[idx[1:] - 1]])
            prev = np.zeros(nb)
            prev[0] = self._du_prev if k > 0 else 0.0           # at t_0 the motor comes from rest
            lba.append(-r - dff + prev)
            uba.append(r - dff + prev)
        for name, Mx, Md, ref in (("tip", self._tip_x, self._tip_d, self._tip_ref),
                                  ("hub_speed", self._spd_x, self._spd_d, self._spd_ref)):
            if name in self._rows:
                b = self.bounds[name]
                off = (ref[k + self._ends] + Mx @ dx0 + Md * d) / b
                lba.append(np.full(nb, -np.inf))
                uba.append(1.0 - off)
                lba.append(-1.0 - off)
                uba.append(np.full(nb, np.inf))
        lba_v = np.concatenate(lba) if lba else np.zeros(0)
        uba_v = np.concatenate(uba) if uba else np.zeros(0)
        x0 = np.concatenate([np.append(self._plan[1:], self._plan[-1]), [0.0]])
        try:                            # nothing to capture: the solvers are built silent, error_on_fail off
            if True:
                sol = self._qp(h=self._H, g=g, a=self._A, lbx=lbx, ubx=ubx, lba=lba_v, uba=uba_v, x0=x0,
                               lam_x0=self._lam_x, lam_a0=self._lam_a)
            st = self._qp.stats()
            ok = bool(st.get("success", False))
            xo = np.asarray(sol["x"]).ravel()
            ok = ok and bool(np.all(np.isfinite(xo)))
        except RuntimeError:
            ok, st, xo = False, {}, None
        self._iters.append(int(st.get("iter_count", st.get("n_iter", -1)) or -1))
        if ok:
            self._plan = xo[:nb].copy()
            self._x_opt = xo
            self._lam_x = np.asarray(sol["lam_x"]).ravel()
            self._lam_a = np.asarray(sol["lam_a"]).ravel()
            self._max_slack = max(self._max_slack, float(xo[nb]))
            du = float(self._plan[0])
        else:
            self._failures += 1
            self._failed_at.append(float(self._t[k]))
            du = float(self._plan[1]) if nb > 1 and self.blocks[0] == 1 else float(self._plan[0])
            self._plan = np.append(self._plan[1:], self._plan[-1])
            Tb = self._torque_bound                        # the fallback holds the torque bound too
            du = min(max(du, -Tb - float(self._uff[k])), Tb - float(self._uff[k]))
        self._du_plan, self._factor = du, self._fade(float(self._t[k]))
        du *= self._factor
        self._times.append(time.perf_counter() - start)
        self._cpu.append(time.process_time() - cpu)
        return float(self._uff[k]) + du

    def _fade(self, t: float) -> float:
        """The feedback's factor at time t: 1, then a raised cosine from ``fade_start`` to 0 over ``fade_duration``."""
        if self.fade_start is None or t <= self.fade_start:
            return 1.0
        s = (t - self.fade_start) / self.fade_duration
        return 0.0 if s >= 1.0 else 0.5 * (1.0 + math.cos(math.pi * s))

    def applied(self, k: int, torque: float) -> None:
        """The filter's prediction with the torque the saturation let through.

        Parameters
        ----------
        k : int
            The sample's index.
        torque : float
            The applied torque [N m].
        """
        du = float(torque) - float(self._uff[k])
        # the next plan's rate row and rate cost start from this move as the plan made it (the applied one, saturation
        # included, before the fade), so that the plan stays one sequence whose steps the rate bound holds and the fade
        # scales it: faded twice, the rate row would chase its own faded moves (factors multiplying sample by sample)
        self._du_prev = du / self._factor if self._factor > 0.0 else self._du_plan
        Ba = np.concatenate([self.B_d, [0.0, 0.0]])
        self._zbar = self._Aa @ self._zhat + Ba * du

    def controller_system(self, samples_to_end: int = 0) -> control.StateSpace:
        """The controller while no bound is active, as a discrete linear system from the measured error to dT.

        With no bound active the QP's answer is linear in the estimate: this is the filter and the first move of
        the plan, closed on itself, with ``samples_to_end`` samples left to the manoeuvre's end (0: after it, where
        the plan is the rest weights' LQR). Closed on a plant's linearisation it gives the loop's poles. It is the
        loop before ``fade_start``; once the fade has ended the controller's output is 0.

        Parameters
        ----------
        samples_to_end : int
            Samples left to the end of the manoeuvre, >= 0 (more than the horizon: all of it before the end).

        Returns
        -------
        control.StateSpace
            Discrete (dt = ``sample_time``); inputs the sensors' errors (their units), output dT [N m]; states the
            filter's prediction (those of ``estimate_names`` it has) and the last move [N m].

        Raises
        ------
        InvalidArgument
            ``samples_to_end`` not an integer >= 0.
        """
        m = min(_validate.integer("samples_to_end", samples_to_end, low=0), len(self._H_all) - 1)
        n = self.A_d.shape[0]
        Hinv = np.linalg.inv(self._H_all[m])
        Fz = np.zeros(n + 2)
        Fz[:n], Fz[n] = (Hinv @ self._gx_all[m])[0], (Hinv @ self._gd_all[m])[0]
        Fp = float((Hinv @ self._g_prev)[0])
        keep = self._keep                               # the states the filter has (the others stay 0)
        M, Aa, Ca = self.estimator_gain[keep], self._Aa[np.ix_(keep, keep)], self._Ca[:, keep]
        Ba, Fz = np.concatenate([self.B_d, [0.0, 0.0]])[keep], Fz[keep]
        nk = len(keep)
        E = np.eye(nk) - M @ Ca
        Cc = np.concatenate([-Fz @ E, [-Fp]])[None, :]
        Dc = (-Fz @ M)[None, :]
        Ac = np.block([[Aa @ E + np.outer(Ba, Cc[0, :nk]), -Fp * Ba[:, None]], [Cc]])
        Bc = np.vstack([Aa @ M + np.outer(Ba, Dc[0]), Dc])
        names = [f"{self.estimate_names[i]}_bar" for i in keep] + ["dT_prev"]
        return control.ss(Ac, Bc, Cc, Dc, self.sample_time, inputs=list(self.sensors), outputs=["dT"], states=names,
                          name="mpc_unconstrained")

    def estimate(self) -> NDArray[np.float64]:
        """The filter's estimate after the last command.

        Returns
        -------
        ndarray, shape (n + 1,)
            dx_hat (``state_names``) and the disturbance d_hat [N m].
        """
        return self._zhat.copy()

    def stats(self) -> dict[str, Any]:
        """Each step's solve time, the QP iterations and the failures.

        Returns
        -------
        dict
            ``solver``; ``steps``; ``solve_time_median``, ``solve_time_max`` [s] (wall, the filter and the QP);
            ``cpu_time_median``, ``cpu_time_max`` [s] (process time); ``iterations_median``, ``iterations_max``;
            ``failures`` (QPs that failed: the previous plan's next move was applied) and ``failed_at`` [s];
            ``max_slack`` (the largest violation of a state bound the plan accepted, relative to the bound);
            ``sample_time`` [s].
        """
        times = np.asarray(self._times) if self._t is not None else np.zeros(0)
        cpu = np.asarray(self._cpu) if self._t is not None else np.zeros(0)
        its = np.asarray(self._iters) if self._t is not None else np.zeros(0)

        def med(a: NDArray) -> float:
            return float(np.median(a)) if a.size else math.nan

        def top(a: NDArray) -> float:
            return float(a.max()) if a.size else math.nan

        return {"solver": self.solver, "steps": int(times.size), "solve_time_median": med(times),
                "solve_time_max": top(times), "cpu_time_median": med(cpu), "cpu_time_max": top(cpu),
                "iterations_median": med(its), "iterations_max": top(its),
                "failures": 0 if self._t is None else self._failures,
                "failed_at": [] if self._t is None else list(self._failed_at),
                "max_slack": 0.0 if self._t is None else self._max_slack, "sample_time": self.sample_time}


def tip_force_input(model: ArmModel, sample_time: float, *, damping_ratio: float | None = None) -> NDArray[np.float64]:
    """The input vector of a transverse force at the tip in :func:`~armocp.closed_loop.design_linear_model`'s states,
    held over a sample (zero-order hold).

    A force F normal to the undeformed arm at its tip does the virtual work F (l dY_bar + (R_H + l) dtheta +
    l sum_i Phi_i(1) dq_i) at rest (Phi_i(1) = 1; setting angle 0): its generalised force is F times that row, the
    accelerations M^-1 of it (M the model's mass matrix at rest). The base coordinates are residualised as the design
    model's are (the static gain matched). A tip payload's inertia error acts on the arm as such a force.

    Parameters
    ----------
    model : ArmModel
        The design model (setting angle 0).
    sample_time : float
        [s], > 0.
    damping_ratio : float or None
        As :func:`~armocp.closed_loop.design_linear_model`'s.

    Returns
    -------
    ndarray, shape (n,)
        The change of the sampled state over one sample per newton held [state units / N].

    Raises
    ------
    InvalidArgument
        A setting angle other than 0.
    """
    from ..linear import linearize

    params = model.params
    if params.setting_angle != 0.0:
        raise InvalidArgument(f"setting_angle={params.setting_angle!r}: the tip-force disturbance is derived at "
                              "setting angle 0; allowed: 0, or disturbance='torque'")
    source = model
    if damping_ratio is not None and damping_ratio != model.params.damping_ratio:
        from .controller import _model_like
        source = _model_like(model, model.params.replace(damping_ratio=damping_ratio))
    full = linearize(source, 0.0, hub="free")
    names = list(full.state_labels)
    coords = list(model.state_names[:len(model.state_names) // 2])
    l, R_h = params.length, params.hub_radius
    work = {"X": 0.0, "Y": l, "theta": R_h + l}
    Q = np.array([work.get(c, l) for c in coords])                 # q_i: l Phi_i(1) = l
    M = np.asarray(model.mass_matrix(np.zeros(len(coords))))
    acc = np.linalg.solve(M, Q)
    # the linearisation's coordinates (r, s, phi, q..) are the model's (X, Y, theta, q..) at rest in hub axes
    e = np.zeros(len(names))
    nc = len(coords)
    e[nc:] = acc
    B2 = np.column_stack([np.asarray(full.B).ravel(), e])
    rows = [list(full.output_labels).index(o) for o in ("tip_deflection", "hub_angle", "root_moment")]
    two = control.ss(full.A, B2, np.asarray(full.C)[rows], np.zeros((3, 2)), states=names)
    base = [i for i, nm in enumerate(names) if nm in ("r", "s", "r_dot", "s_dot")]
    if base:
        two = control.modred(two, base, method="matchdc", warn_unstable=False)
    d = control.c2d(control.ss(two.A, two.B, two.C, two.D), sample_time, "zoh")
    return np.asarray(d.B)[:, 1].copy()


def _modal_projector(A: NDArray, band: float) -> NDArray[np.float64]:
    """The projector onto the invariant subspace of A's eigenvalues below ``band`` in magnitude, along the rest's.

    From the ordered real Schur form A = U [[T11, T12], [0, T22]] U' (T11 the eigenvalues below the band) and X with
    T11 X - X T22 = -T12, which block-diagonalises it: P = U[:, :k] [I, -X] U'. It commutes with A.
    """
    T, U, k = scipy.linalg.schur(A, output="real", sort=lambda re, im: math.hypot(re, im) < band)
    n = A.shape[0]
    size = np.abs(np.linalg.eigvals(A))
    if not np.any((size < band) & (size > 1e-6 * size.max())):      # the rigid hub's eigenvalues (0) do not count
        raise InvalidArgument(f"tip_band={band!r} rad/s lies below every mode of the design model; allowed: a band "
                              f"above its first flexible mode, {np.sort(size[size > 1e-6 * size.max()])[0]:.4g} rad/s")
    if k == n:
        return np.eye(n)
    X = scipy.linalg.solve_sylvester(T[:k, :k], -T[k:, k:], -T[:k, k:])
    return U[:, :k] @ np.hstack([np.eye(k), -X]) @ U.T


def _dare(what: str, A: NDArray, B: NDArray, Q: NDArray, R: NDArray) -> NDArray:
    """scipy's discrete Riccati solution, or an AnalysisError naming what it was for."""
    try:
        return scipy.linalg.solve_discrete_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError, OverflowError) as exc:
        raise AnalysisError(f"no predictive controller: {what}'s Riccati equation has no finite solution ({exc}); "
                            "allowed: weights and noise levels closer to design_mpc's defaults") from exc


def _bound(name: str, value: float | None, unit: str) -> float:
    return math.inf if value is None else _validate.positive(name, value, unit=unit, allow_inf=True)


def design_mpc(model: ArmModel, *, sample_time: float = 0.005, sensors: Sequence[str] = ("hub_angle", "root_moment"),
               noise_std: Mapping[str, float] | None = None, blocks: Sequence[int] = DEFAULT_BLOCKS,
               torque_bound: float | None = None, tip_bound: float | None = None,
               hub_speed_bound: float | None = None, torque_rate_bound: float | None = None,
               tip_error: float = 2.5e-4, angle_error: float = 0.15, tip_rate_error: float | None = 0.17,
               torque_weight: float = 0.17, moving_tip_error: float | None = None,
               moving_angle_error: float | None = None, t_end: float | None = None,
               torque_rate_weight: float | None = None, torque_noise: float = 0.075,
               state_noise: float = 1e-2, disturbance_noise: float = 0.0, bias_noise: float = 0.0,
               design_damping: float | None = None, disturbance: str = "torque",
               filter_switch: float | None = None, rest_state_noise: float | None = None,
               rest_torque_noise: float | None = None, rest_noise_std: Mapping[str, float] | None = None,
               scenarios: Sequence[ArmModel] = (), tip_band: float | None = None,
               fade_start: float | None = None, fade_duration: float = 0.5,
               solver: str = "qpoases") -> PredictiveController:
    """A predictive controller on the design model's tracking error, for :func:`~armocp.closed_loop.simulate_closed_loop`.

    Parameters
    ----------
    model : ArmModel
        The design model (its free-hub linearisation at rest, base residualised).
    sample_time : float
        [s], > 0.
    sensors : sequence of str
        Measurements from :data:`~armocp.closed_loop.SENSORS`.
    noise_std : mapping of str to float, optional
        Each sensor's noise standard deviation (rad, N m); default :data:`~armocp.closed_loop.SENSORS`'.
    blocks : sequence of int
        How many samples each move of the plan is held (each >= 1); the horizon is ``sum(blocks)`` samples.
    torque_bound, tip_bound, hub_speed_bound, torque_rate_bound : float or None
        |T| [N m], |tip deflection| [m], |hub speed| [rad/s], |dT/dt| [N m/s], each > 0; None (or inf): none.
        The loop's saturation also bounds the plan's torque.
    tip_error, angle_error, tip_rate_error, torque_weight : float
        Bryson values of the stage cost: Q = C_tip' C_tip / tip_error^2 + C_phi' C_phi / angle_error^2
        (+ the tip rate's / tip_rate_error^2; None: no such term), R = 1 / torque_weight^2 [m, rad, m/s, N m];
        the defaults are :data:`~armocp.closed_loop.DAMPING_FIRST`'s.
    moving_tip_error, moving_angle_error : float or None
        Bryson values [m, rad] of the stage cost at the predicted samples before the manoeuvre's end (the tip rate's
        term is the same throughout); None: ``tip_error`` / ``angle_error`` (one set of weights throughout).
    t_end : float or None
        Where the stage weights change from the moving ones to the rest ones [s]; None: the manoeuvre's end, after
        the last sample with a nonzero feedforward. A later time keeps the moving weights on after the end.
    torque_rate_weight : float or None
        Bryson value [N m/s] of a penalty on the plan's torque rate; None: none.
    torque_noise, state_noise : float
        The Kalman filter's process noise: a torque held over a sample [N m] and every state per sample, >= 0.
    disturbance_noise : float
        The random walk of the input-disturbance state per sample [N m], >= 0; 0 leaves the disturbance at 0.
    bias_noise : float
        The random walk of a bias state of the root-moment sensor per sample [N m], >= 0; 0: none.
    design_damping : float or None
        Modal damping ratio of the linear model, in [0, 1); None: the design model's own.
    disturbance : {"torque", "tip_force"}
        Where the disturbance state acts: on the motor torque [N m] (the plan then cancels it) or as a transverse
        force at the tip [N] (:func:`tip_force_input`: a payload's inertia error; the plan predicts its deflection
        and does not cancel it); ``disturbance_noise`` is in its unit.
    filter_switch : float or None
        From this time on [s] the filter's gain varies: its covariance follows the Kalman recursion with
        ``rest_state_noise``, ``rest_torque_noise`` and ``rest_noise_std`` (each None: the design filter's), from the
        design filter's steady state towards the rest filter's; None: one steady-state gain throughout.
    rest_state_noise, rest_torque_noise : float or None
        The rest filter's process noise (as ``state_noise``, ``torque_noise``), >= 0; only with ``filter_switch``.
    rest_noise_std : mapping of str to float, optional
        The rest filter's noise standard deviation per sensor (a sensor left out: its ``noise_std``); only with
        ``filter_switch``. The loop's noise is not changed: a larger value makes the filter rely less on that sensor.
    scenarios : sequence of ArmModel
        Variants of the design model (other EI, payload, ...; the design model's modes) whose predictions join the
        plan's cost: one move sequence minimises the mean of the cost over the design model and each scenario, each
        predicted from the one estimate (the filter and the state bounds stay the design model's). Empty: the design
        model alone.
    tip_band : float or None
        A frequency [rad/s], > 0: the cost's tip and tip-rate terms weigh only the part of the tip that the design
        model's modes below it make (the tip row projected onto their invariant subspace), so that the plan does not
        act on its estimate of the higher modes; None: the whole tip.
    fade_start : float or None
        From this time [s] on, the feedback dT is multiplied by a raised cosine that goes from 1 to 0 over
        ``fade_duration``, after which the torque is the feedforward alone (the filter keeps running on the applied
        torque): once the vibration is damped, the loop stops putting the sensors' noise on the arm. The torque bound
        still holds (a convex combination of the feedforward and the plan's torque); the rate bound holds up to the
        fade's own rate, |dT| pi / (2 ``fade_duration``). None: no fade.
    fade_duration : float
        [s], > 0.
    solver : str
        A key of :data:`QP_SOLVERS`.

    Returns
    -------
    PredictiveController

    Raises
    ------
    InvalidArgument
        A value out of its range (named, with what is allowed), an unknown solver or sensor, an empty or
        non-integer ``blocks``.
    InvalidType
        ``model`` is not an ArmModel.
    AnalysisError
        The filter's or the cost's Riccati equation has no finite solution (weights or noise levels many decades
        apart).
    """
    model = _validate.instance("model", model, ArmModel)
    Ts = _validate.positive("sample_time", sample_time, unit="s")
    names = _check_sensors(sensors)
    sigma = _check_noise(noise_std, names)
    if isinstance(blocks, (str, bytes)) or not isinstance(blocks, Sequence) or len(blocks) == 0:
        raise InvalidArgument(f"blocks={blocks!r} is not a non-empty sequence of sample counts; allowed: e.g. "
                              f"{DEFAULT_BLOCKS[:3]} (each an integer >= 1)")
    blk = tuple(_validate.integer(f"blocks[{i}]", b, low=1) for i, b in enumerate(blocks))
    if sum(blk) > 2000:
        raise InvalidArgument(f"blocks sum to {sum(blk)} samples; allowed: a horizon of at most 2000 samples")
    bounds = {"torque": _bound("torque_bound", torque_bound, "N m"), "tip": _bound("tip_bound", tip_bound, "m"),
              "hub_speed": _bound("hub_speed_bound", hub_speed_bound, "rad/s"),
              "torque_rate": _bound("torque_rate_bound", torque_rate_bound, "N m/s")}
    tip_error = _validate.positive("tip_error", tip_error, unit="m")
    angle_error = _validate.positive("angle_error", angle_error, unit="rad")
    if tip_rate_error is not None:
        tip_rate_error = _validate.positive("tip_rate_error", tip_rate_error, unit="m/s")
    torque_weight = _validate.positive("torque_weight", torque_weight, unit="N m")
    if moving_tip_error is not None:
        moving_tip_error = _validate.positive("moving_tip_error", moving_tip_error, unit="m")
    if moving_angle_error is not None:
        moving_angle_error = _validate.positive("moving_angle_error", moving_angle_error, unit="rad")
    if t_end is not None:
        t_end = _validate.real("t_end", t_end, low=0.0, unit="s")
    rate_w = 0.0 if torque_rate_weight is None else \
        1.0 / _validate.positive("torque_rate_weight", torque_rate_weight, unit="N m/s") ** 2
    torque_noise = _validate.real("torque_noise", torque_noise, low=0.0, unit="N m")
    state_noise = _validate.real("state_noise", state_noise, low=0.0)
    if torque_noise == 0.0 and state_noise == 0.0:
        raise InvalidArgument("torque_noise=0 and state_noise=0: the Kalman filter would ignore the measurements; "
                              "allowed: either > 0")
    disturbance_noise = _validate.real("disturbance_noise", disturbance_noise, low=0.0, unit="N m")
    bias_noise = _validate.real("bias_noise", bias_noise, low=0.0, unit="N m")
    if design_damping is not None:
        design_damping = _validate.real("design_damping", design_damping, low=0.0, high=1.0, high_open=True)
    rest = {"rest_state_noise": rest_state_noise, "rest_torque_noise": rest_torque_noise,
            "rest_noise_std": rest_noise_std}
    rest_sigma = None
    if filter_switch is None:
        given = [k for k, v in rest.items() if v is not None]
        if given:
            raise InvalidArgument(f"{given[0]}={rest[given[0]]!r} without filter_switch; allowed: a filter_switch "
                                  "time [s] with it, or None")
    else:
        filter_switch = _validate.real("filter_switch", filter_switch, low=0.0, unit="s")
        if rest_state_noise is not None:
            rest_state_noise = _validate.real("rest_state_noise", rest_state_noise, low=0.0)
        if rest_torque_noise is not None:
            rest_torque_noise = _validate.real("rest_torque_noise", rest_torque_noise, low=0.0, unit="N m")
        if (state_noise if rest_state_noise is None else rest_state_noise) == 0.0 and \
                (torque_noise if rest_torque_noise is None else rest_torque_noise) == 0.0:
            raise InvalidArgument("rest_state_noise=0 and rest_torque_noise=0: the rest filter would ignore the "
                                  "measurements; allowed: either > 0")
        if rest_noise_std is not None:
            if not isinstance(rest_noise_std, Mapping) or not set(rest_noise_std) <= set(names):
                raise InvalidArgument(f"rest_noise_std={rest_noise_std!r}; allowed: a mapping of sensor names from "
                                      f"{names!r} to standard deviations")
            rest_sigma = _check_noise({**dict(zip(names, sigma)), **dict(rest_noise_std)}, names)
    if isinstance(scenarios, ArmModel) or not isinstance(scenarios, Sequence):
        raise InvalidArgument(f"scenarios={scenarios!r}; allowed: a sequence of ArmModel (possibly empty)")
    scen = tuple(_validate.instance(f"scenarios[{i}]", sm, ArmModel) for i, sm in enumerate(scenarios))
    for i, sm in enumerate(scen):
        if tuple(sm.modes) != tuple(model.modes) or len(sm.state_names) != len(model.state_names):
            raise InvalidArgument(f"scenarios[{i}] has modes {tuple(sm.modes)} and states {len(sm.state_names)}; "
                                  f"allowed: the design model's modes {tuple(model.modes)} and base")
    solver = _validate.choice("solver", solver, tuple(QP_SOLVERS))
    disturbance = _validate.choice("disturbance", disturbance, ("torque", "tip_force"))
    if tip_band is not None:
        tip_band = _validate.positive("tip_band", tip_band, unit="rad/s")
    if fade_start is not None:
        fade_start = _validate.real("fade_start", fade_start, low=0.0, unit="s")
    fade_duration = _validate.positive("fade_duration", fade_duration, unit="s")
    sys = design_linear_model(model, damping_ratio=design_damping)
    C, A = np.asarray(sys.C).copy(), np.asarray(sys.A)
    if tip_band is not None:
        C[0] = C[0] @ _modal_projector(A, tip_band)
    Q = np.outer(C[0], C[0]) / tip_error**2 + np.outer(C[1], C[1]) / angle_error**2
    if tip_rate_error is not None:
        cv = C[0] @ A
        Q = Q + np.outer(cv, cv) / tip_rate_error**2
    Q_moving = Q if moving_tip_error is None and moving_angle_error is None else \
        np.outer(C[0], C[0]) / (tip_error if moving_tip_error is None else moving_tip_error)**2 + \
        np.outer(C[1], C[1]) / (angle_error if moving_angle_error is None else moving_angle_error)**2 + (Q - \
        np.outer(C[0], C[0]) / tip_error**2 - np.outer(C[1], C[1]) / angle_error**2)     # the tip rate's term too
    return PredictiveController(model, sample_time=Ts, sensors=names, noise_std=sigma, blocks=blk, solver=solver,
                                bounds=bounds, Q=Q, Q_moving=Q_moving, t_end=t_end, R=1.0 / torque_weight**2, rate_weight=rate_w,
                                torque_noise=torque_noise, state_noise=state_noise,
                                disturbance_noise=disturbance_noise, bias_noise=bias_noise, design_damping=design_damping,
                                disturbance=disturbance, filter_switch=filter_switch,
                                rest_torque_noise=rest_torque_noise, rest_state_noise=rest_state_noise,
                                rest_noise_std=rest_sigma, scenarios=scen, fade_start=fade_start,
                                fade_duration=fade_duration)
