"""The recorded outputs of the nonlinear model and their derivatives in the fitted parameters, from one integrator.

:class:`Sensitivities` builds, once per fit, the forward sensitivity equations of the model whose parameters are
inputs (:class:`armocp.parametric.ParametricArm`): the state x and its derivatives S = dx/dtheta, shape
(n_states, k), integrated together, x' = f(x, T, theta), S' = df/dx S + df/dtheta (CasADi's forward derivative of
f, k directions), by one CVODES integrator over the recording's samples with the torque held between its own
samples (CasADi's piecewise-constant input), Adams-Moulton (:data:`MULTISTEP`, as :func:`armocp.simulate`'s
default). Error control covers S as it covers x, so the sensitivities are those of the trajectory to the
integrator's tolerance, not a difference of two simulations. The Newton matrix of the implicit steps is that of the
arm at rest at the current values, turned to the hub angle, for x and each column of S alike (as
:func:`armocp.simulate` takes it): it sets only how fast Newton converges, not the answer.

Adams rather than BDF: the integrator restarts at every torque sample (every 5 ms on a loop's recording), and on
this oscillatory arm Adams gets back to its step size in fewer steps after each restart. Measured on
``benchmarks/bench_identify.py``'s payload1 recording (five fit modes, three parameters, 2001 samples, rtol 1e-8,
atol 1e-10): 35,711 right-hand-side evaluations against BDF's 55,275, and closer to a reference at rtol 1e-11
(where Adams and BDF agree to 6e-7 of the noise): the outputs within 0.0012 of the noise standard deviation
against BDF's 0.0069, the sensitivities within 1.7e-4 of their largest value against 2.5e-4.

With a model in its payload's own modes (an ArmModel of basis "auto"), the mode tables and clamped frequencies b
follow the parameters (``ParametricArm(basis="payload")``): each evaluation takes them exact at its own values,
b0 = b(theta0), and their derivative db/dtheta (central differences of
:meth:`~armocp.parametric.ParametricArm.basis_at`, an analytic function of the payload) enters the sensitivities
through b = b0 + db/dtheta (theta - theta0), so that the outputs are those of the ArmModel at theta and their
derivatives include the change of the mode shapes with the payload.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from .._compiled import library
from .._quiet import captured_stderr
from ..errors import IntegrationError
from ..model import ArmModel
from ..parametric import ParametricArm

__all__ = ["Sensitivities"]

#: the CVODES multistep method of the sensitivity integrator ("adams": Adams-Moulton, Newton iterations on the rest
#: Jacobian; "bdf" the alternative)
MULTISTEP = "adams"


class Sensitivities:
    """Outputs and their parameter derivatives of one model family on one recording's grid.

    Parameters
    ----------
    model : ArmModel
        The fit model (formulation "derived").
    names : tuple of str
        The parameters (:data:`armocp.parametric.PARAMETRIC_NAMES`).
    outputs : tuple of str
        The recorded outputs (:attr:`ArmModel.output_names`).
    rtol, atol : float
        CVODES tolerances (on x and S).
    derivatives : bool
        Integrate the sensitivities S too (default); False: the state alone (a plain simulation of the same
        model, the same held torque and grid; :meth:`evaluate` gives dY as NaN).
    """

    def __init__(self, model: ArmModel, names: tuple[str, ...], outputs: tuple[str, ...], rtol: float,
                 atol: float, *, derivatives: bool = True) -> None:
        own = "payload" if model.params.has_payload else "clamped_free"
        basis = "payload" if model.basis == own and model.requested_basis == "auto" else "model"
        self.fam = fam = ParametricArm(model, names, basis=basis)
        self.rtol, self.atol = rtol, atol
        self.k, self.nb, self.ns, self.nd = k, nb, ns, nd = fam.n_p, fam.n_b, fam.n_states, fam.n_dof
        self.derivatives = derivatives
        m = k if derivatives else 0          # the sensitivity directions integrated beside the state
        self.rows = [model.output_names.index(o) for o in outputs]
        x, T, th = ca.MX.sym("x", ns), ca.MX.sym("T"), ca.MX.sym("theta", k)
        b0, Db, th0 = ca.MX.sym("b0", nb), ca.MX.sym("Db", nb, k), ca.MX.sym("theta0", k)
        b = b0 + ca.mtimes(Db, th - th0)
        f = fam.ode(x, T, th, b) if basis == "payload" else fam.ode(x, T, th)
        y = (fam.outputs(x, th, b) if basis == "payload" else fam.outputs(x, th))[self.rows]
        ext = [b0, Db, th0]
        g = ca.Function("identify_f", [x, T, th, *ext], [f])
        # the augmented right-hand side: (x, vec S), the parameters (theta, b0, vec Db, theta0, M0^-1, K0, D0)
        z = ca.MX.sym("z", ns * (1 + m))
        n_ext = k + nb + nb * k + k
        pp = ca.MX.sym("pp", n_ext + 3 * nd * nd)
        xz = z[:ns]
        thp, b0p, th0p = pp[:k], pp[k:k + nb], pp[k + nb + nb * k:n_ext]
        Dbp = ca.reshape(pp[k + nb:k + nb + nb * k], nb, k)
        fx = g(xz, T, thp, b0p, Dbp, th0p)
        if derivatives:
            S = ca.reshape(z[ns:], ns, k)
            dS = g.forward(k)(xz, T, thp, b0p, Dbp, th0p, fx, S, ca.DM.zeros(1, k), ca.DM.eye(k),
                              ca.DM.zeros(nb, k), ca.DM.zeros(nb, k * k), ca.DM.zeros(k, k))
            exact, blocks = ca.vertcat(fx, ca.vec(dS)), [xz] + [S[:, j] for j in range(k)]
        else:
            exact, blocks = fx, [xz]
        Minv, K0, D0 = (ca.reshape(pp[n_ext + j * nd * nd:n_ext + (j + 1) * nd * nd], nd, nd) for j in range(3))
        th_hub = ca.no_grad(xz[model.i_theta])
        c, s = ca.cos(th_hub), ca.sin(th_hub)

        def newton(block: Any) -> Any:          # value 0; derivative the arm's at rest (the Newton matrix)
            zero = block - ca.no_grad(block)
            load = -(ca.mtimes(K0, zero[:nd]) + ca.mtimes(D0, zero[nd:]))
            if model.rigid_base:
                acc = ca.mtimes(Minv, load)
            else:
                body = ca.vertcat(c * load[0] + s * load[1], -s * load[0] + c * load[1], load[2:])
                a = ca.mtimes(Minv, body)
                acc = ca.vertcat(c * a[0] - s * a[1], s * a[0] + c * a[1], a[2:])
            return ca.vertcat(zero[nd:], acc)

        approx = ca.vertcat(*[newton(blk) for blk in blocks])
        rhs = ca.Function("armocp_identify_rhs" if derivatives else "armocp_identify_sim", [z, T, pp],
                          [ca.no_grad(exact) + approx], ["x", "u", "p"], ["ode"])
        self._rhs_interpreted = rhs
        self.compiled = False
        for _ in range(3):          # its compile starts now, in the background; interpreted until it is there
            self._use(library(rhs))
        self._n_ext = n_ext
        # the outputs and their derivatives: dy = dy/dx S + dy/dtheta
        Ss = ca.MX.sym("S", ns, k)
        dy = ca.mtimes(ca.jacobian(y, x), Ss) + ca.jacobian(y, th)
        per = ca.Function("identify_outputs_xs", [x, Ss, th, *ext], [y, ca.vec(dy)])
        out = ca.Function("identify_outputs", [z, th, *ext],
                          per(xz, S if derivatives else ca.MX.zeros(ns, k), th, *ext))
        self._out = out
        self._maps: dict[int, ca.Function] = {}
        # the outputs are linear in the state, y = C(theta) x + y0(theta) (hub angle and speed, base, l Phi(1) q, the
        # root moment EI/l Phi''(0) q): then y and dy come from C, dC/dtheta, y0 and dy0/dtheta at theta by two
        # matrix products over the samples, not by a map of the per-sample function built for each window's length
        sx = [ca.SX.sym(n, v.sparsity()) for n, v in zip(("x", "theta", "b0", "Db", "theta0"), (x, th, *ext))]
        ys = ca.Function("identify_y", [x, th, *ext], [y]).expand()(*sx)
        C = ca.jacobian(ys, sx[0])
        self._linear: ca.Function | None = None
        if not ca.depends_on(C, sx[0]):
            y0 = ca.substitute(ys, sx[0], ca.DM.zeros(ns))
            self._linear = ca.Function("identify_outputs_linear", sx[1:],
                                       [C, ca.jacobian(ca.vec(C), sx[1]), y0, ca.jacobian(y0, sx[1])])
        self._integrators: dict[tuple[float, ...], ca.Function] = {}

    def _use(self, found: ca.Function | None) -> None:
        """The augmented right-hand side from its compiled library once it is there (the same values), else
        interpreted; the integrators are built again when it changes."""
        if "_dae" in self.__dict__ and (self.compiled or found is None):
            return
        self.compiled = found is not None
        use = found if found is not None else self._rhs_interpreted
        zs, us, ps = (ca.MX.sym(n, *use.size_in(i)) for i, n in enumerate(("z", "u", "p")))
        ts = ca.MX.sym("t")
        # "zero": an event function, so that CVODES restarts where the held torque jumps (as armocp.simulate does)
        # rather than stepping across the jump (repeated error-test failures down to h_min on a rigid base)
        self._dae = {"x": zs, "t": ts, "u": us, "p": ps, "ode": use(zs, us, ps), "zero": 1 + 0 * ts}
        self._integrators = {}

    def _basis(self, theta: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """b(theta) and db/dtheta (central differences), shape (n_b,), (n_b, k)."""
        fam = self.fam
        if fam.basis == "model":
            return np.zeros(0), np.zeros((0, self.k))
        b0 = fam.basis_at(theta)
        Db = np.zeros((self.nb, self.k))
        for j in range(self.k if self.derivatives else 0):      # b = b0 at theta0 = theta: Db unused without S
            if fam.names[j] not in ("rigidity", "mass_per_length", "tip_mass", "tip_inertia"):
                continue
            h = 1e-5 * max(abs(theta[j]), {"tip_mass": 0.1 * fam.model.params.arm_mass,
                                           "tip_inertia": 0.01 * fam.model.params.arm_mass
                                           * fam.model.params.length**2}.get(fam.names[j], 1.0))
            lo = theta.copy()
            lo[j] = max(theta[j] - h, 0.0)
            hi = theta.copy()
            hi[j] = theta[j] + h
            Db[:, j] = (fam.basis_at(hi) - fam.basis_at(lo)) / (hi[j] - lo[j])
        return b0, Db

    def evaluate(self, theta: NDArray[np.float64], grid: NDArray[np.float64], torque: NDArray[np.float64],
                 take: NDArray[np.bool_], x0: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The outputs at ``grid[take]`` and their derivatives.

        Parameters
        ----------
        theta : ndarray, shape (k,)
            The parameter values (units of :data:`armocp.parametric.PARAMETRIC_NAMES`).
        grid : ndarray, shape (m,)
            Times from 0 [s]: the output samples and the torque's own sample times.
        torque : ndarray, shape (m - 1,)
            The torque held on each interval of ``grid`` [N m].
        take : ndarray of bool, shape (m,)
            The grid points that are output samples.
        x0 : ndarray, shape (n_states,)
            The state at grid[0].

        Returns
        -------
        Y : ndarray, shape (n_outputs, n)
        dY : ndarray, shape (n_outputs, n, k)
            dY / dtheta (NaN without ``derivatives``).

        Raises
        ------
        IntegrationError
            CVODES failed.
        """
        k, ns = self.k, self.ns
        if not self.compiled:
            self._use(library(self._rhs_interpreted))
        key = (float(grid[-1]), grid.size)
        F = self._integrators.get(key)
        if F is None:
            with captured_stderr():            # CasADi's note that events are experimental
                F = ca.integrator("identify_sensitivities", "cvodes", self._dae, 0.0, [float(v) for v in grid[1:]],
                                  {"reltol": self.rtol, "abstol": self.atol, "max_num_steps": 200_000,
                                   "linear_multistep_method": MULTISTEP})
            self._integrators[key] = F
        b0, Db = self._basis(theta)
        M0, D0, K0 = (np.array(a) for a in (self.fam.linear(theta, b0) if self.nb else self.fam.linear(theta)))
        pp = np.concatenate([theta, b0, Db.ravel(order="F"), theta, np.linalg.inv(M0).ravel(order="F"),
                             K0.ravel(order="F"), D0.ravel(order="F")])
        z0 = np.concatenate([x0, np.zeros(ns * k if self.derivatives else 0)])
        with captured_stderr() as noise:
            try:
                zf = np.array(F(x0=z0, u=np.asarray(torque, dtype=float).reshape(1, -1), p=pp)["xf"])
            except RuntimeError as err:
                lines = [ln for ln in noise.lines() if ln.startswith("At t")]
                raise IntegrationError(f"cvodes (sensitivities) failed at {dict(zip(self.fam.names, theta))}: "
                                       f"{str(err).strip().splitlines()[-1] if str(err).strip() else 'failure'}"
                                       + (f" ({lines[-1]})" if lines else ""), float("nan"), None) from None
        Z = np.hstack([z0[:, None], zf])[:, take]
        return self._outputs(Z, theta, b0, Db)

    def _outputs(self, Z: NDArray[np.float64], theta: NDArray[np.float64], b0: NDArray[np.float64],
                 Db: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The outputs and their derivatives at the integrated (x, vec S) samples ``Z``, shape (n_z, n)."""
        k, ns, m, n = self.k, self.ns, len(self.rows), Z.shape[1]
        if self._linear is None:
            if n not in self._maps:
                self._maps[n] = self._out.map(n)
            y, dy = self._maps[n](Z, theta, b0, Db, theta)
            if not self.derivatives:
                return np.array(y), np.full((m, n, k), np.nan)
            return np.array(y), np.array(dy).reshape(m, k, n, order="F").transpose(0, 2, 1)
        C, dC, y0, dy0 = (np.array(a) for a in self._linear(theta, b0, Db, theta))
        X = Z[:ns]
        Y = C @ X + y0
        if not self.derivatives:
            return Y, np.full((m, n, k), np.nan)
        dY = np.empty((m, n, k))
        for j in range(k):           # dy_j = C S_j + dC/dtheta_j x + dy0/dtheta_j
            dY[:, :, j] = C @ Z[ns * (1 + j):ns * (2 + j)] + dC[:, j].reshape(m, ns, order="F") @ X + dy0[:, j:j + 1]
        return Y, dY
