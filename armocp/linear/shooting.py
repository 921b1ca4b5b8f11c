"""Periodic steady rotation on an anisotropic base by Newton shooting: the integrators over one period,
the starting guesses and the Newton iterations that :func:`armocp.linear.floquet` uses."""

from __future__ import annotations

from typing import Literal

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from .._compiled import compiled
from ..errors import AnalysisError
from .frame import RotatingFrame, _solve_equilibrium


def _frozen_equilibrium(fr: RotatingFrame, Om: float) -> NDArray:
    """Equilibrium of the rotating-frame equations frozen at t = 0 (a starting guess for shooting)."""
    try:
        return _solve_equilibrium(fr, Om, np.zeros(fr.n))
    except AnalysisError:
        return np.zeros(fr.n)


#: the quasi-static start is used when the base forcing 2 Omega is this many times slower than the frozen system
_QUASI_STATIC_SEPARATION = 3.0


def _quasi_static_start(fr: RotatingFrame, Om: float, h0: NDArray) -> NDArray | None:
    """z(0) = (h, h') of the quasi-static motion, or None where the forcing is not slow.

    At a low speed the base, forced at 2 Omega, follows the equilibrium of the equations frozen at
    each instant (the springs turned to that instant's angle): h(t) ~ h_eq(t). When 2 Omega is
    below a third of every frequency of the frozen linearisation at t = 0 (all of them oscillatory),
    this returns h_eq(0) and its rate (a central difference over +-1e-3 / Omega): a start on the
    periodic orbit up to O((2 Omega / omega)^2), where the frozen equilibrium at rest (h' = 0) is a
    start that sets the base ringing at every shot. None otherwise (near and above the base's
    frequencies the motion is not quasi-static).
    """
    n = fr.n
    keep = [i for i in range(n) if i != fr.i_phi]

    def build() -> ca.Function:
        h, z, Om_s, t = ca.SX.sym("h", n), ca.SX.sym("z", 2 * n), ca.SX.sym("Omega"), ca.SX.sym("t")
        zd = fr.ode(z, 0.0, Om_s, t)
        A = ca.Function("A", [z, Om_s, t], [ca.jacobian(zd, z)])(ca.vertcat(h, ca.SX.zeros(n)), Om_s, t)
        acc = fr.ode(ca.vertcat(h, ca.SX.zeros(n)), 0.0, Om_s, t)[n:][keep]
        return ca.Function("floquet_frozen", [h, Om_s, t], [acc, ca.jacobian(acc, h)[:, keep], A])

    f = fr.model.cached(f"linear.floquet_frozen.{fr.hub}", build)

    def equilibrium(t: float) -> NDArray | None:
        h = h0.copy()
        for _ in range(30):
            r, J, _A = (np.array(v) for v in f(h, Om, t))
            try:
                step = np.linalg.solve(J, r.ravel())
            except np.linalg.LinAlgError:
                return None
            h[keep] -= step
            if np.abs(step).max() <= 1e-14 * max(_ORBIT_SCALE, float(np.abs(h).max())):
                return h
        return None

    A = np.array(f(h0, Om, 0.0)[2])
    lam = np.linalg.eigvals(A)
    lam = lam[np.abs(lam) > 1e-9 * max(1.0, float(np.abs(lam).max()))]      # phi's double zero aside
    if lam.size == 0 or np.any(np.abs(lam.real) > 1e-6 * np.abs(lam)) or 2 * Om * _QUASI_STATIC_SEPARATION > np.abs(lam).min():
        return None
    d = 1e-3 / Om
    h, hp, hm = equilibrium(0.0), equilibrium(d), equilibrium(-d)
    if h is None or hp is None or hm is None:
        return None
    return np.r_[h, (hp - hm) / (2 * d)]


Method = Literal["adams", "bdf"]

#: samples per period of an orbit's path (its amplitudes: :attr:`armocp.linear.FloquetResult.tip_amplitude`)
PATH_SAMPLES = 256
#: tolerances (relative, absolute) of the state shots whose residuals Newton drives to zero
_STATE_TOL = (1e-13, 1e-15)
#: tolerances of the Newton Jacobians (a step's direction, not the answer): far from the orbit, near it
_JACOBIAN_TOL = ((1e-4, 1e-6), (1e-6, 1e-8))
#: a periodic orbit: max |z(T) - z(0)| <= _ORBIT_TOL * max(_ORBIT_SCALE, max |z(0)|)
_ORBIT_TOL, _ORBIT_SCALE = 1e-10, 1e-3


#: how much tighter functional iteration's tolerances are than the Newton route's (measured: its monodromy is more accurate)
_FUNCTIONAL_TIGHTER = 100.0


def _compiled_dae(name: str, dae: dict) -> tuple[dict, bool]:
    """The DAE with its right-hand side compiled (an MX call of the compiled function), if a compiler works."""
    f, ok = compiled(f"{name}_rhs", [dae["t"], dae["x"], dae["p"]], [dae["ode"]])
    if not ok:
        return dae, False
    t, x, p = (ca.MX.sym(k, dae[k].sparsity()) for k in ("t", "x", "p"))
    return {"x": x, "p": p, "t": t, "ode": f(t, x, p)}, True


class _ShotFailed(Exception):
    """A shooting integration stopped (CVODES failure): the trial point is rejected."""


class _Shooting:
    """The integrators of Newton shooting over one period, for every hub speed of one rotating frame.

    Time is scaled by the period, tau = t / T with T = pi / Omega, and the state by a length c,
    z = c y (the size of the orbit, so that the tolerances are relative to it: at low speed the orbit
    is small, r ~ Omega^2); Omega and c are the integrators' parameters, so one set serves all speeds
    (built once per model, hub, method and tolerances):

    * ``state``: the state alone, z(0) -> z(T), at rtol 1e-13 (cheap: the orbit is smooth), for the
      shooting residuals;
    * ``jacobians``: the state and the variational equations Z' = A(t) Z, Z(0) = I at rtol 1e-4 far
      from the orbit and 1e-6 near it, for the directions of Newton steps;
    * ``monodromy``: the same at the requested tolerance, once, on the converged orbit.
    """

    def __init__(self, fr: RotatingFrame, method: Method, rtol: float, atol: float) -> None:
        n2 = 2 * fr.n
        y, tau, Om, c = ca.SX.sym("y", n2), ca.SX.sym("tau"), ca.SX.sym("Omega"), ca.SX.sym("c")
        T = ca.pi / Om
        z = ca.SX.sym("z", n2)
        zd = fr.ode(z, 0.0, Om, T * tau)
        f = ca.Function("floquet_rhs", [z, Om, tau], [zd, ca.jacobian(zd, z)])
        zd_y, A_y = f(c * y, Om, tau)
        Z = ca.SX.sym("Z", n2, n2)
        p = ca.vertcat(Om, c)
        yd = T * zd_y / c
        variational = {"x": ca.vertcat(y, ca.vec(Z)), "p": p, "t": tau, "ode": ca.vertcat(yd, ca.vec(T * ca.mtimes(A_y, Z)))}
        self.n = n2
        self.method = method
        self.compiled = False
        if method == "adams":
            variational, self.compiled = _compiled_dae("floquet_variational", variational)
        # the state shots stay interpreted, with Newton iterations: compiled they took as long (measured)
        self._state_dae = {"x": y, "p": p, "t": tau, "ode": yd}
        self._path: ca.Function | None = None
        self.state = self._integrator("floquet_state", self._state_dae, *_STATE_TOL, 10**6, False)
        # compiled, the variational equations are solved by functional iteration, which needs no
        # Jacobian (CasADi's of a compiled function is interpreted), at 100 times tighter tolerances:
        # a monodromy matrix more accurate than Newton's at rtol (docs/guide/linear.md, "How `floquet` computes")
        tighten = _FUNCTIONAL_TIGHTER if self.compiled else 1.0
        self.jacobians = tuple(self._integrator(f"floquet_jacobian_{k}", variational, max(rtol, tol[0]) / tighten,
                                                max(atol, tol[1]) / tighten, 10**7, self.compiled)
                               for k, tol in enumerate(_JACOBIAN_TOL))
        self.monodromy = self._integrator("floquet_monodromy", variational, rtol / tighten, atol / tighten, 10**7,
                                          self.compiled)

    def _integrator(self, name: str, dae: dict, rtol: float, atol: float, max_steps: int, functional: bool,
                    grid: float | list[float] = 1.0) -> ca.Function:
        options = {"reltol": rtol, "abstol": atol, "max_num_steps": max_steps, "linear_multistep_method": self.method}
        if functional:
            options["nonlinear_solver_iteration"] = "functional"
        return ca.integrator(name, "cvodes", dae, 0.0, grid, options)

    def _call(self, F: ca.Function, y0: NDArray, Om: float, c: float) -> NDArray:
        try:
            return np.array(F(x0=y0, p=[Om, c])["xf"]).ravel()
        except RuntimeError as e:                 # CVODES stopped (too much work, step size underflow)
            raise _ShotFailed(str(e).strip().splitlines()[-1]) from None

    def path(self, x: NDArray, Om: float, c: float) -> NDArray:
        """z at :data:`PATH_SAMPLES` + 1 equally spaced times over one period from z(0) = x, shape (2n, samples + 1)
        (the state shot's tolerances; its integrator built on first use)."""
        if self._path is None:
            self._path = self._integrator("floquet_path", self._state_dae, *_STATE_TOL, 10**6, False,
                                          [k / PATH_SAMPLES for k in range(1, PATH_SAMPLES + 1)])
        return np.hstack([x[:, None], c * self._call(self._path, x / c, Om, c).reshape(self.n, PATH_SAMPLES)])

    def residual(self, x: NDArray, Om: float, c: float) -> NDArray:
        """z(T) - z(0) from the state shot, z(0) = x, state scale c."""
        return c * self._call(self.state, x / c, Om, c) - x

    def fundamental(self, F: ca.Function, x: NDArray, Om: float, c: float) -> tuple[NDArray, NDArray]:
        """(z(T) - z(0), Z(T)) from the variational integrator F."""
        out = self._call(F, np.r_[x / c, np.eye(self.n).ravel(order="F")], Om, c)
        return c * out[:self.n] - x, out[self.n:].reshape((self.n, self.n), order="F")


def _shooting(fr: RotatingFrame, method: Method, rtol: float, atol: float) -> _Shooting:
    return fr.model.cached(f"linear.floquet_shooting.{fr.hub}.{method}.{rtol!r}.{atol!r}",
                           lambda: _Shooting(fr, method, rtol, atol))


def _periodic_orbit(shots: _Shooting, Om: float, x: NDArray, free: list[int], max_newton: int,
                    halvings: int | None = None) -> tuple[NDArray, int]:
    """Newton shooting for z(0) of the periodic orbit from the guess x; (z(0), steps taken).

    A Newton step (its Jacobian integrated from the variational equations) is halved, up to 20 times,
    until the largest residual decreases (with ``halvings``, up to that many times, and AnalysisError if
    the residual has not decreased then: a continuation step's start too far off). While full steps
    divide the residual by ten or more (Newton's local convergence), the Jacobian is updated by rank one
    (Broyden) from the step and the change of the residual instead of being integrated again; a Broyden
    step must at least halve the residual, or the Jacobian is integrated again for it. (Broyden steps
    used farther from the orbit led to no orbit with three modes, where Newton finds one.)
    ``max_newton`` bounds the Jacobians integrated.
    """
    n2 = x.size
    c = max(_ORBIT_SCALE, float(np.abs(x).max()))       # the state scale of the integrations
    r = shots.residual(x, Om, c)
    G = None                         # d residual / d z(0)[free], (n2, n_free)
    jacobians = steps = 0
    while np.abs(r).max() > _ORBIT_TOL * max(_ORBIT_SCALE, np.abs(x).max()):
        size = np.abs(r).max()
        step = np.zeros(n2)
        if G is not None:                        # a quasi-Newton step: full, and it must halve the residual
            step[free] = np.linalg.lstsq(G, -r, rcond=None)[0]
            try:
                r_new = shots.residual(x + step, Om, c)
            except _ShotFailed:
                r_new = np.full(n2, np.inf)
            if not np.abs(r_new).max() <= 0.5 * size:
                G = None
                continue
            full = True
        else:
            if jacobians == max_newton:
                raise AnalysisError(f"no periodic steady rotation found at hub_speed={Om:g} rad/s (shooting did not "
                                    f"converge; residual {size:.2e})")
            near = size <= 1e-2 * max(_ORBIT_SCALE, np.abs(x).max())
            G = (shots.fundamental(shots.jacobians[1 if near else 0], x, Om, c)[1] - np.eye(n2))[:, free]
            jacobians += 1
            step[free] = np.linalg.lstsq(G, -r, rcond=None)[0]
            full = True
            for _ in range(20 if halvings is None else halvings + 1):
                try:
                    r_new = shots.residual(x + step, Om, c)
                except _ShotFailed:
                    r_new = np.full(n2, np.inf)
                if np.abs(r_new).max() < size:
                    break
                step *= 0.5
                full = False
            else:
                if halvings is not None:
                    raise AnalysisError(f"no decrease of the shooting residual at hub_speed={Om:g} rad/s within "
                                        f"{halvings} halvings of a Newton step (residual {size:.2e})")
            if not np.all(np.isfinite(r_new)):
                raise _ShotFailed("every trial step of a Newton iteration failed to integrate")
        if full and np.abs(r_new).max() <= 0.1 * size:      # converging fast: update the Jacobian by rank one
            s = step[free]
            G = G + np.outer(r_new - r - G @ s, s) / (s @ s)
        else:
            G = None
        x, r = x + step, r_new
        steps += 1
    return x, steps
