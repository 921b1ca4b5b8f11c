"""Rest-to-rest optimal control by direct collocation (first part of the OCP capability).

Declare, transcribe, solve, inspect:

    problem = RestToRest(model, angle, duration, torque_bound=..., objective={"jerk": 1.0})
    result = solve_rest_to_rest(problem, Collocation(intervals=60, degree=5, scheme="radau"))
    result.torque(t); result.verification

The torque is a state: T and T' are states and the jerk T'' is piecewise constant on the mesh, so
T is a C1 piecewise quadratic that :class:`PiecewiseQuadraticTorque` replays *exactly* in
:func:`armocp.simulate` (which restarts at every knot). The dynamics are collocated in the implicit
form M(g) a = f(g, g') + B T with the accelerations a as algebraic unknowns at the collocation
points (no symbolic inverse of M), the per-interval constraints built once and applied with
CasADi ``map`` so the NLP grows linearly with the number of intervals. Every result is verified by
re-simulating the replayed torque with CVODES at rtol 1e-10 over the manoeuvre and a coast.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any, Literal

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import PPoly

from .inputs import PiecewisePolynomialTorque, TorqueInput, cycloidal_torque
from .model import ArmModel
from .simulate import Trajectory, simulate

__all__ = ["RestToRest", "Collocation", "OcpResult", "Verification", "PiecewiseQuadraticTorque", "solve_refined",
           "solve_multiple_shooting",
           "solve_rest_to_rest", "verify"]

OBJECTIVES = ("effort", "rate", "jerk", "time")


class PiecewiseQuadraticTorque(PiecewisePolynomialTorque):
    """C1 piecewise-quadratic torque on [t_0, t_n], zero outside: the exact torque an OCP optimised.

    Built from knot times, the torque and its rate at the first knot, and the constant second
    derivative (jerk) on each interval; ``simulate`` restarts at every knot.
    """

    def __init__(self, knots: ArrayLike, T0: float, dT0: float, jerk: ArrayLike) -> None:
        knots = np.asarray(knots, dtype=float)
        jerk = np.asarray(jerk, dtype=float)
        if knots.ndim != 1 or knots.size != jerk.size + 1 or np.any(np.diff(knots) <= 0):
            raise ValueError("knots must be increasing with one more entry than jerk")
        h = np.diff(knots)
        c = np.zeros((3, jerk.size))
        T, dT = float(T0), float(dT0)
        for k in range(jerk.size):
            c[:, k] = (0.5 * jerk[k], dT, T)
            T, dT = T + dT * h[k] + 0.5 * jerk[k] * h[k] ** 2, dT + jerk[k] * h[k]
        super().__init__(PPoly(c, knots))
        self.knots, self.jerk = knots, jerk
        self.end_torque, self.end_rate = T, dT

    def rate(self, t: ArrayLike) -> NDArray[np.float64]:
        """T' [N m/s] at t."""
        t = np.asarray(t, dtype=float)
        inside = (t >= self.knots[0]) & (t < self.knots[-1])
        return np.where(inside, self._pp.derivative()(np.where(inside, t, self.knots[0])), 0.0)

    def __repr__(self) -> str:
        return f"PiecewiseQuadraticTorque({self.jerk.size} pieces on [{self.knots[0]:g}, {self.knots[-1]:g}] s)"


@dataclasses.dataclass(frozen=True)
class RestToRest:
    """Turn the arm from rest at theta = 0 to rest at theta = angle in ``duration`` seconds.

    Parameters
    ----------
    model : ArmModel
    angle : float
        Rotation [rad].
    duration : float
        Manoeuvre time [s].
    torque_bound : float
        |T| <= torque_bound [N m] (inf: none).
    rate_bound : float
        |T'| <= rate_bound [N m/s] (inf: none).
    zero_end_torque : bool
        T = T' = 0 at both ends (default), so the torque is continuous with zero outside.
    objective : dict
        Weights of "effort" (int T^2 dt), "rate" (int T'^2 dt), "jerk" (int T''^2 dt) and, with
        ``free_time``, "time" (t_f / duration). The rest conditions (all modal coordinates, base
        displacements and velocities zero at the end) are constraints.
    free_time : bool
        The final time is a decision variable (``duration`` is the initial guess); with a "time"
        weight and a torque bound this is the minimum-time problem.
    """

    model: ArmModel
    angle: float
    duration: float
    torque_bound: float = math.inf
    rate_bound: float = math.inf
    zero_end_torque: bool = True
    objective: dict[str, float] = dataclasses.field(default_factory=lambda: {"jerk": 1.0})
    free_time: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.model, ArmModel):
            raise TypeError(f"model must be an ArmModel, got {type(self.model).__name__}")
        for name in ("angle", "duration"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"{name}={v!r} must be a finite number")
        if self.duration <= 0:
            raise ValueError(f"duration={self.duration!r} must be > 0 [s]")
        for name in ("torque_bound", "rate_bound"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v) or v <= 0:
                raise ValueError(f"{name}={v!r} must be > 0 (math.inf for no bound)")
        if "time" in self.objective and not self.free_time:
            raise ValueError("objective 'time' needs free_time=True")
        if self.free_time and "time" in self.objective and math.isinf(self.torque_bound):
            raise ValueError("a minimum-time problem needs a finite torque_bound (the time can shrink without limit)")
        if not self.objective or any(k not in OBJECTIVES for k in self.objective):
            raise ValueError(f"objective={self.objective!r}: give weights for {', '.join(OBJECTIVES)}")
        if any(not (isinstance(w, (int, float)) and math.isfinite(w) and w >= 0) for w in self.objective.values()) \
                or not any(w > 0 for w in self.objective.values()):
            raise ValueError(f"objective={self.objective!r}: weights must be finite, >= 0, not all zero")


@dataclasses.dataclass(frozen=True)
class Collocation:
    """Direct collocation on ``intervals`` equal intervals with ``degree`` points (Radau IIA or Legendre)."""

    intervals: int = 60
    degree: int = 5
    scheme: Literal["radau", "legendre"] = "radau"

    def __post_init__(self) -> None:
        if isinstance(self.intervals, bool) or not isinstance(self.intervals, int) or self.intervals < 2:
            raise ValueError(f"intervals={self.intervals!r} must be an integer >= 2")
        if isinstance(self.degree, bool) or not isinstance(self.degree, int) or not 1 <= self.degree <= 7:
            raise ValueError(f"degree={self.degree!r} must be an integer in 1..7")
        if self.scheme not in ("radau", "legendre"):
            raise ValueError(f"scheme={self.scheme!r}: allowed 'radau', 'legendre'")


@dataclasses.dataclass(frozen=True)
class Verification:
    """The optimal torque re-simulated by CVODES (rtol 1e-10) over the manoeuvre and a coast.

    residual_tip_amplitude [m] and residual_base_amplitude [m] over the coast, final_angle_error
    [rad] at the end of the manoeuvre, state_mismatch: largest |x_collocation - x_simulated| at the
    mesh points, each state scaled by its largest magnitude along the manoeuvre (dimensionless).
    """

    residual_tip_amplitude: float
    residual_base_amplitude: float
    final_angle_error: float
    state_mismatch: float
    coast: float
    trajectory: Trajectory


@dataclasses.dataclass(frozen=True)
class OcpResult:
    """Result of :func:`solve_rest_to_rest`: status, cost, statistics, the torque and its verification."""

    status: str                    # "solved", "infeasible", "iteration_limit", "time_limit", "failed", "not_converged"
    message: str
    cost: float
    torque: PiecewiseQuadraticTorque
    t: NDArray[np.float64]          # mesh times (n_intervals + 1,)
    x: NDArray[np.float64]          # model states at the mesh times (n_states, n_intervals + 1)
    stats: dict[str, Any]
    verification: Verification | None

    @property
    def success(self) -> bool:
        return self.status == "solved"


def _transcribe(problem: RestToRest, method: Collocation, nominal: NDArray[np.float64],
                nominal_acc: NDArray[np.float64], row_scale: NDArray[np.float64]):
    """The NLP: variables, bounds, constraints (with scaling), objective."""
    model = problem.model
    n, nd = model.n_states, model.n_dof
    N, d = method.intervals, method.degree
    h = ca.SX.sym("h")                               # interval length (tf / N; tf may be a variable)
    tau = np.array([0.0] + ca.collocation_points(d, method.scheme))
    # Lagrange basis on tau: C[j, r] = d l_j / dtau at tau_r, D[j] = l_j(1), B[j] = int_0^1 l_j
    C = np.zeros((d + 1, d + 1))
    D = np.zeros(d + 1)
    Bq = np.zeros(d + 1)
    for j in range(d + 1):
        p = np.poly1d([1.0])
        for r in range(d + 1):
            if r != j:
                p *= np.poly1d([1.0, -tau[r]]) / (tau[j] - tau[r])
        D[j] = p(1.0)
        dp = np.polyder(p)
        C[j] = dp(tau)
        Bq[j] = np.polyint(p)(1.0)

    # augmented state y = (x, T, T'), control u = T'' on each interval; scaled variables
    ny = n + 2
    ys = np.r_[nominal, 1.0, 1.0]                  # nominal magnitudes of y
    Tn = max(1.0, problem.model.params.rigid_inertia * abs(problem.angle) / problem.duration**2 * 2 * math.pi)
    ys[n], ys[n + 1] = Tn, Tn / problem.duration * 2 * math.pi
    us = ys[n + 1] / problem.duration * 2 * math.pi
    an = nominal_acc                                                  # acceleration nominal

    Y0 = ca.SX.sym("Y0", ny)                        # scaled state at the interval start
    Yc = ca.SX.sym("Yc", ny, d)                     # scaled state at collocation points
    Ac = ca.SX.sym("Ac", nd, d)                     # scaled accelerations at collocation points
    U = ca.SX.sym("U")                              # scaled jerk
    y0 = Y0 * ys
    yc = Yc * ys[:, None]
    ac = Ac * an[:, None]
    u = U * us
    eqs = []
    M_fun, f_fun = model.mass_matrix, model.forces
    force_scale = row_scale
    yall = ca.horzcat(y0, yc)
    for r in range(1, d + 1):
        ydot = ca.mtimes(yall, C[:, r]) / h
        x_r = yc[:n, r - 1]
        g, gd = x_r[:nd], x_r[nd:]
        a_r = ac[:, r - 1]
        T_r, dT_r = yc[n, r - 1], yc[n + 1, r - 1]
        rhs = ca.vertcat(gd, a_r, dT_r, u)
        eqs.append((ydot - rhs) / ys)                                   # collocation, scaled
        eqs.append((ca.mtimes(M_fun(g), a_r) - f_fun(g, gd) - model.input_matrix * T_r) / force_scale)
    y_end = ca.mtimes(yall, D)
    w = problem.objective
    integrand = []
    for r in range(1, d + 1):
        T_r, dT_r = yc[n, r - 1], yc[n + 1, r - 1]
        integrand.append(w.get("effort", 0.0) * (T_r / Tn) ** 2 + w.get("rate", 0.0) * (dT_r / ys[n + 1]) ** 2
                         + w.get("jerk", 0.0) * (u / us) ** 2)
    L0 = w.get("effort", 0.0) * (y0[n] / Tn) ** 2 + w.get("rate", 0.0) * (y0[n + 1] / ys[n + 1]) ** 2
    L0 = L0 + w.get("jerk", 0.0) * (u / us) ** 2
    quad = h * (Bq[0] * L0 + sum(Bq[r] * integrand[r - 1] for r in range(1, d + 1)))   # exact to degree d
    interval = ca.Function("interval", [Y0, Yc, Ac, U, h], [ca.vertcat(*eqs), y_end / ys, quad])
    mapped = interval.map(N)

    Ys = ca.MX.sym("Ys", ny, N + 1)
    Ycs = ca.MX.sym("Ycs", ny, N * d)
    Acs = ca.MX.sym("Acs", nd, N * d)
    Us = ca.MX.sym("Us", 1, N)
    tfs = ca.MX.sym("tf")                                       # final time / duration (scaled)
    tf = tfs * problem.duration if problem.free_time else problem.duration
    ceq, yend, q = mapped(Ys[:, :N], Ycs, Acs, Us, ca.repmat(tf / N, 1, N))
    g_cont = ca.vec(yend - Ys[:, 1:])
    g_all = ca.vertcat(ca.vec(ceq), g_cont)
    cost = ca.sum2(q) + (w.get("time", 0.0) * tfs if problem.free_time else 0)
    parts = [ca.vec(Ys), ca.vec(Ycs), ca.vec(Acs), ca.vec(Us)] + ([tfs] if problem.free_time else [])
    z = ca.vertcat(*parts)
    sizes = dict(Ys=(ny, N + 1), Ycs=(ny, N * d), Acs=(nd, N * d), Us=(1, N), tf=(1, 1 if problem.free_time else 0))
    info = dict(scale_y=ys, scale_a=an, scale_u=us, h=problem.duration / N, tau=tau, n_eq_interval=ceq.shape[0],
                n_colloc=ny, n_alg=nd)
    return z, g_all, cost, sizes, info


def _bounds(problem: RestToRest, sizes: dict, info: dict) -> tuple[NDArray, NDArray]:
    model = problem.model
    n = model.n_states
    ys = info["scale_y"]
    lo, hi = {}, {}
    ny, N1 = sizes["Ys"]
    lo["Ys"] = np.full((ny, N1), -np.inf)
    hi["Ys"] = np.full((ny, N1), np.inf)
    lo["Ycs"] = np.full(sizes["Ycs"], -np.inf)
    hi["Ycs"] = np.full(sizes["Ycs"], np.inf)
    for key in ("Ys", "Ycs"):
        lo[key][n] = -problem.torque_bound / ys[n]
        hi[key][n] = problem.torque_bound / ys[n]
        lo[key][n + 1] = -problem.rate_bound / ys[n + 1]
        hi[key][n + 1] = problem.rate_bound / ys[n + 1]
    start = np.zeros(ny)
    end = np.zeros(ny)
    end[model.i_theta] = problem.angle / ys[model.i_theta]
    fix = list(range(n)) + ([n, n + 1] if problem.zero_end_torque else [])
    for i in fix:
        lo["Ys"][i, 0] = hi["Ys"][i, 0] = start[i]
        lo["Ys"][i, -1] = hi["Ys"][i, -1] = end[i]
    lo["Acs"] = np.full(sizes["Acs"], -np.inf)
    hi["Acs"] = np.full(sizes["Acs"], np.inf)
    lo["Us"] = np.full(sizes["Us"], -np.inf)
    hi["Us"] = np.full(sizes["Us"], np.inf)
    lo["tf"] = np.full(sizes["tf"], 0.05)          # t_f in [0.05, 10] x duration
    hi["tf"] = np.full(sizes["tf"], 10.0)
    order = ("Ys", "Ycs", "Acs", "Us", "tf")
    return (np.concatenate([lo[k].ravel(order="F") for k in order]),
            np.concatenate([hi[k].ravel(order="F") for k in order]))


def _initial_guess(problem: RestToRest, sizes: dict, info: dict, traj: Trajectory, torque: TorqueInput) -> NDArray:
    model = problem.model
    N = sizes["Us"][1]
    h, tau = info["h"], info["tau"]
    ys, an, us = info["scale_y"], info["scale_a"], info["scale_u"]
    tm = np.arange(N + 1) * h
    tc = (np.arange(N)[:, None] * h + tau[None, 1:] * h).ravel()

    def aug(t):
        x = np.array([np.interp(t, traj.t, traj.x[i]) for i in range(model.n_states)])
        T = torque(t)
        dt = 1e-6
        dT = (torque(np.minimum(t + dt, problem.duration - 1e-12)) - torque(np.maximum(t - dt, 0.0))) / (2 * dt)
        return np.vstack([x, T, dT])

    Y = aug(tm) / ys[:, None]
    Yc = aug(tc) / ys[:, None]
    acc = np.array([np.gradient(traj.x[model.n_dof + i], traj.t) for i in range(model.n_dof)])
    Ac = np.array([np.interp(tc, traj.t, acc[i]) for i in range(model.n_dof)]) / an[:, None]
    # the base ringing of the warm start (hundreds of rad/s) is not something the mesh can carry:
    # start the base at rest and let the solver find its quasi-static response
    nb = model.i_base.stop
    for arr in (Y, Yc):
        arr[:nb] = 0.0
        arr[model.n_dof:model.n_dof + nb] = 0.0
    Ac[:nb] = 0.0
    Tm = torque(tm)
    jerk = np.gradient(np.gradient(Tm, tm), tm)[:N] / us
    return np.concatenate([Y.ravel(order="F"), Yc.ravel(order="F"), Ac.ravel(order="F"), jerk.ravel(),
                           np.ones(sizes["tf"][1])])


#: a base mode with omega h above this is not resolved by the mesh (see _transcription_problem)
UNRESOLVED_OMEGA_H = 10.0


def _transcription_problem(problem: RestToRest, method: Collocation) -> tuple[RestToRest, str]:
    """The problem the NLP is built on, and a note on how the base is treated.

    Base modes far above what the mesh resolves (omega h > 10; with S = 1e6 they sit near
    700 rad/s) make the collocation equations stiff to the point where IPOPT stalls, and the
    optimiser could only exploit them wrongly. For such a base the transcription uses the rigid
    base; the verification always re-simulates the full model, so what the base does is measured.
    """
    model = problem.model
    if model.rigid_base:
        return problem, "rigid"
    p = model.params
    # the softest direction decides: with one direction resolved (e.g. S1 = 100, S2 = 1e6) IPOPT
    # converges on the full model (5-6 iterations measured); with both far above the mesh it stalls
    omega = math.sqrt(min(p.K_X, p.K_Y) / (p.arm_mass + p.hub_mass))
    wh = omega * problem.duration / method.intervals
    if wh <= UNRESOLVED_OMEGA_H:
        return problem, f"flexible (softest base frequency {omega:.4g} rad/s, omega h = {wh:.3g})"
    rigid = ArmModel(p.replace(S1=math.inf, S2=math.inf), model.modes, model.formulation, nodes=model.nodes)
    note = (f"rigid in the transcription: base frequency {omega:.4g} rad/s, omega h = {wh:.3g} > "
            f"{UNRESOLVED_OMEGA_H:g} is not resolved by the mesh; the verification re-simulates the flexible base")
    return dataclasses.replace(problem, model=rigid), note


def solve_rest_to_rest(problem: RestToRest, method: Collocation | None = None, *, coast: float = 5.0,
                       max_iter: int = 500, tol: float = 1e-9, max_time: float = 120.0, verbose: bool = False,
                       verify_result: bool = True) -> OcpResult:
    """Solve the rest-to-rest problem by direct collocation with IPOPT, then verify by re-simulation.

    Never raises for solver failures: the status says what happened and the last iterate is returned.
    """
    if not isinstance(problem, RestToRest):
        raise TypeError(f"problem must be a RestToRest, got {type(problem).__name__}")
    method = method or Collocation()
    t0 = time.perf_counter()
    full = problem
    problem, base_note = _transcription_problem(problem, method)
    model = problem.model
    guess_torque = cycloidal_torque(model, problem.angle, problem.duration)
    warm = simulate(model, guess_torque, problem.duration, t_eval=np.linspace(0, problem.duration, 20 * method.intervals + 1),
                    rtol=1e-8, atol=1e-11)
    # variables and constraints scaled by the magnitudes of the warm start (cycloidal torque)
    nominal = np.maximum(np.abs(warm.x).max(axis=1), 1e-12)
    nominal[model.i_theta] = max(nominal[model.i_theta], abs(problem.angle))
    xdot = np.array(model.ode.map(warm.t.size)(warm.x, warm.u))
    nominal_acc = np.maximum(np.abs(xdot[model.n_dof:]).max(axis=1), 1e-12)
    # equation-of-motion rows scaled by the largest of their inertia, force and torque terms
    nd = model.n_dof
    Ma = np.array([np.array(model.mass_matrix(x[:nd])) @ a for x, a in zip(warm.x.T, xdot[nd:].T)]).T
    fr = np.array(model.forces.map(warm.t.size)(warm.x[:nd], warm.x[nd:]))
    row_scale = np.maximum(np.maximum(np.abs(Ma).max(axis=1), np.abs(fr).max(axis=1)),
                           np.abs(np.outer(model.input_matrix, warm.u)).max(axis=1))
    row_scale = np.maximum(row_scale, 1e-12 * row_scale.max())
    z, g, cost, sizes, info = _transcribe(problem, method, nominal, nominal_acc, row_scale)
    lbz, ubz = _bounds(problem, sizes, info)
    z0 = _initial_guess(problem, sizes, info, warm, guess_torque)
    nlp = {"x": z, "f": cost, "g": g}
    opts = {"ipopt.max_iter": max_iter, "ipopt.tol": tol, "ipopt.constr_viol_tol": tol,
            "ipopt.mu_strategy": "adaptive", "ipopt.max_cpu_time": float(max_time),
            "ipopt.print_level": 5 if verbose else 0, "print_time": False,
            "ipopt.linear_solver": "mumps", "ipopt.hessian_approximation": "exact"}
    solver = ca.nlpsol("rest_to_rest", "ipopt", nlp, opts)
    t_build = time.perf_counter() - t0
    t1 = time.perf_counter()
    try:
        sol = solver(x0=np.clip(z0, lbz, ubz), lbx=lbz, ubx=ubz, lbg=0.0, ubg=0.0)
    except RuntimeError as err:      # an evaluation error IPOPT could not recover from: report, keep the guess
        sol = {"x": np.clip(z0, lbz, ubz), "f": np.nan, "g": np.full(g.shape[0], np.nan)}
        solver_error = str(err).strip().splitlines()[-1]
    else:
        solver_error = ""
    t_solve = time.perf_counter() - t1
    st = solver.stats()
    ret = st.get("return_status", "") if not solver_error else f"evaluation error: {solver_error}"
    status = {"Solve_Succeeded": "solved", "Solved_To_Acceptable_Level": "solved",
              "Infeasible_Problem_Detected": "infeasible", "Maximum_Iterations_Exceeded": "iteration_limit",
              "Maximum_CpuTime_Exceeded": "time_limit",
              "Restoration_Failed": "failed"}.get(ret, "failed")
    zs = np.array(sol["x"]).ravel()
    ny, N1 = sizes["Ys"]
    N = N1 - 1
    Y = zs[: ny * N1].reshape((ny, N1), order="F") * info["scale_y"][:, None]
    off = ny * N1 + ny * N * method.degree + model.n_dof * N * method.degree
    jerk = zs[off: off + N] * info["scale_u"]
    tf = zs[off + N] * problem.duration if problem.free_time else problem.duration
    tm = np.linspace(0.0, tf, N1)
    torque = PiecewiseQuadraticTorque(tm, Y[model.n_states, 0], Y[model.n_states + 1, 0], jerk)
    message = _message(status, ret, np.array(sol["g"]).ravel(), info, sizes, problem)
    stats = {"ipopt_status": ret, "iterations": int(st.get("iter_count", -1)), "construction_time": t_build,
             "solve_time": t_solve, "n_variables": int(z.shape[0]), "n_constraints": int(g.shape[0]),
             "intervals": N, "degree": method.degree, "scheme": method.scheme}
    stats["transcription_base"] = base_note
    w_arm = _highest_arm_frequency(model)
    stats["arm_omega_h"] = w_arm * info["h"]
    if status != "solved" and w_arm * info["h"] > UNRESOLVED_OMEGA_H:
        message += (f"; the arm's highest mode ({w_arm:.4g} rad/s) is not resolved by the mesh (omega h = "
                    f"{w_arm * info['h']:.3g}): use at least {resolving_intervals(problem):d} intervals")
    stats["final_time"] = tf
    full_tf = dataclasses.replace(full, duration=tf) if problem.free_time else full
    ver = verify(full_tf, torque, Y[: model.n_states], tm, coast=coast, state_names=model.state_names) \
        if verify_result else None
    return OcpResult(status=status, message=message, cost=float(sol["f"]), torque=torque, t=tm,
                     x=Y[: model.n_states], stats=stats, verification=ver)


def _message(status: str, ret: str, gval: NDArray, info: dict, sizes: dict, problem: RestToRest) -> str:
    if status == "solved":
        return "optimal solution found"
    N = sizes["Us"][1]
    per = info["n_eq_interval"]
    ceq = gval[: per * N].reshape((per, N), order="F")
    worst = np.unravel_index(np.argmax(np.abs(ceq)), ceq.shape)
    block = info["n_colloc"] + info["n_alg"]
    kind = "collocation (state continuity inside an interval)" if worst[0] % block < info["n_colloc"] \
        else "equations of motion"
    t_worst = worst[1] * info["h"]
    what = (f"the largest remaining violation is in the {kind} on interval {worst[1]} (t = {t_worst:.3g} s)")
    hint = ""
    if status == "infeasible":
        hint = (f": turning {math.degrees(problem.angle):.4g} deg in {problem.duration:g} s at rest at both ends is not "
                f"possible within |T| <= {problem.torque_bound:g} N m, |T'| <= {problem.rate_bound:g} N m/s; "
                "raise the bounds or the duration")
    return f"IPOPT: {ret}{hint}; {what}"


def verify(problem: RestToRest, torque: PiecewiseQuadraticTorque, x_mesh: NDArray | None = None,
           t_mesh: NDArray | None = None, *, coast: float = 5.0,
           state_names: tuple[str, ...] | None = None) -> Verification:
    """Re-simulate ``torque`` at rtol 1e-10 to t = duration + coast and measure what it leaves."""
    model = problem.model
    tf = problem.duration
    t_eval = np.union1d(np.linspace(0.0, tf + coast, int(200 * (tf + coast)) + 1),
                        t_mesh if t_mesh is not None else [])
    traj = simulate(model, torque, tf + coast, t_eval=t_eval, rtol=1e-10, atol=1e-13)
    after = traj.t >= tf
    tip = traj.tip_deflection[after]
    base = np.hypot(traj.outputs["base_X"][after], traj.outputs["base_Y"][after])
    i_end = int(np.argmin(np.abs(traj.t - tf)))
    angle_error = abs(float(traj.hub_angle[i_end]) - problem.angle)
    mismatch = float("nan")
    if x_mesh is not None and t_mesh is not None:
        names = state_names or model.state_names
        sim = np.array([np.interp(t_mesh, traj.t, traj.state(nm)) for nm in names])
        scale = np.maximum(np.abs(sim).max(axis=1, keepdims=True), 1e-300)
        mismatch = float(np.abs((x_mesh - sim) / scale).max())
    return Verification(residual_tip_amplitude=float(np.abs(tip).max()), residual_base_amplitude=float(base.max()),
                        final_angle_error=angle_error, state_mismatch=mismatch, coast=coast, trajectory=traj)


def _highest_arm_frequency(model: ArmModel) -> float:
    """Largest free-hub arm frequency at rest, rigid base [rad/s] (what the mesh must resolve)."""
    cache = model.__dict__
    if "_highest_arm_frequency" not in cache:
        from .linear import campbell
        rigid = model if model.rigid_base else ArmModel(model.params.replace(S1=math.inf, S2=math.inf), model.modes,
                                                        model.formulation, nodes=model.nodes)
        cache["_highest_arm_frequency"] = float(np.nanmax(campbell(rigid, [0.0], hub="free").frequencies))
    return cache["_highest_arm_frequency"]


def resolving_intervals(problem: RestToRest, omega_h: float = 8.0) -> int:
    """Intervals for which the arm's highest mode has omega h <= omega_h (IPOPT stalls on unresolved modes)."""
    return max(2, math.ceil(_highest_arm_frequency(problem.model) * problem.duration / omega_h))


def solve_refined(problem: RestToRest, method: Collocation | None = None, *, residual_tol: float = 1e-6,
                  max_intervals: int = 640, **kwargs: Any) -> OcpResult:
    """Solve, verify, and double the number of intervals until the verified residual tip amplitude
    is below ``residual_tol`` [m] (or ``max_intervals`` is reached; then the status says so).

    The first mesh has at least :func:`resolving_intervals` intervals (omega h <= 8 for the arm's
    highest free-hub mode): on coarser meshes unresolved arm modes make IPOPT stall.

    ``result.stats["refinement"]`` lists (intervals, verified residual [m]) for every mesh tried.
    """
    method = method or Collocation(intervals=20)
    start = resolving_intervals(problem)
    if method.intervals < start:            # never start on a mesh that cannot carry the arm's modes
        method = dataclasses.replace(method, intervals=start)
    history = []
    while True:
        res = solve_rest_to_rest(problem, method, **kwargs)
        resid = res.verification.residual_tip_amplitude if res.verification else math.inf
        history.append((method.intervals, resid))
        if (res.success and resid <= residual_tol) or 2 * method.intervals > max_intervals:
            break
        method = dataclasses.replace(method, intervals=2 * method.intervals)
    stats = {**res.stats, "refinement": history}
    status, message = res.status, res.message
    if res.success and resid > residual_tol:
        status = "not_converged"
        message = (f"verified residual {resid:.3g} m is above residual_tol = {residual_tol:g} m at the largest mesh "
                   f"({method.intervals} intervals); raise max_intervals or the degree")
    return dataclasses.replace(res, status=status, message=message, stats=stats)


def solve_multiple_shooting(problem: RestToRest, intervals: int = 40, *, rtol: float = 1e-10, atol: float = 1e-12,
                            max_iter: int = 200, max_time: float = 120.0, coast: float = 5.0,
                            verify_result: bool = True) -> OcpResult:
    """The same problem by multiple shooting with CVODES on each interval: the cross-check route.

    Same torque parametrisation as the collocation (T, T' states, jerk constant per interval), so
    both converge to the same optimum; the integrator resolves every mode, the stiff base included.
    IPOPT uses a limited-memory Hessian (second-order integrator sensitivities are costly).
    Demonstrated on a rigid base; on the paper's stiff base the iterates wander until the
    integrator fails (status "failed"), which is not solved yet.
    """
    if not isinstance(problem, RestToRest):
        raise TypeError(f"problem must be a RestToRest, got {type(problem).__name__}")
    if isinstance(intervals, bool) or not isinstance(intervals, int) or intervals < 2:
        raise ValueError(f"intervals={intervals!r} must be an integer >= 2")
    model = problem.model
    n = model.n_states
    N = intervals
    h = problem.duration / N
    t0 = time.perf_counter()
    x = ca.SX.sym("x", n + 2)
    u = ca.SX.sym("u")
    w = problem.objective
    Tn = max(1.0, model.params.rigid_inertia * abs(problem.angle) / problem.duration**2 * 2 * math.pi)
    dTn = Tn / problem.duration * 2 * math.pi
    un = dTn / problem.duration * 2 * math.pi
    ode = ca.vertcat(model.ode(x[:n], x[n]), x[n + 1], u)
    quad = (w.get("effort", 0.0) * (x[n] / Tn) ** 2 + w.get("rate", 0.0) * (x[n + 1] / dTn) ** 2
            + w.get("jerk", 0.0) * (u / un) ** 2)
    F = ca.integrator("shoot", "cvodes", {"x": x, "p": u, "ode": ode, "quad": quad}, 0.0, h,
                      {"reltol": rtol, "abstol": atol, "max_num_steps": 10**6})
    warm = simulate(model, cycloidal_torque(model, problem.angle, problem.duration), problem.duration,
                    t_eval=np.linspace(0, problem.duration, N + 1), rtol=1e-8, atol=1e-11)
    scale = np.r_[np.maximum(np.abs(warm.x).max(axis=1), 1e-12), Tn, dTn]
    scale[model.i_theta] = max(scale[model.i_theta], abs(problem.angle))
    Xs = ca.MX.sym("X", n + 2, N + 1)
    Us = ca.MX.sym("U", N)
    res = F.map(N, "serial")(x0=Xs[:, :N] * scale[:, None], p=Us.T * un)
    gap = (res["xf"] - Xs[:, 1:] * scale[:, None]) / scale[:, None]
    cost = ca.sum2(res["qf"])
    nlp = {"x": ca.vertcat(ca.vec(Xs), Us), "f": cost, "g": ca.vec(gap)}
    solver = ca.nlpsol("shooting", "ipopt", nlp, {
        "ipopt.max_iter": max_iter, "ipopt.tol": 1e-10, "ipopt.print_level": 0, "print_time": False,
        "ipopt.hessian_approximation": "limited-memory", "ipopt.max_cpu_time": float(max_time)})
    lb = np.full((n + 2, N + 1), -np.inf)
    ub = np.full((n + 2, N + 1), np.inf)
    lb[n], ub[n] = -problem.torque_bound / Tn, problem.torque_bound / Tn
    lb[n + 1], ub[n + 1] = -problem.rate_bound / dTn, problem.rate_bound / dTn
    fix = list(range(n)) + ([n, n + 1] if problem.zero_end_torque else [])
    end = np.zeros(n + 2)
    end[model.i_theta] = problem.angle / scale[model.i_theta]
    for i in fix:
        lb[i, 0] = ub[i, 0] = 0.0
        lb[i, -1] = ub[i, -1] = end[i]
    X0 = np.vstack([warm.x, warm.u, np.gradient(warm.u, warm.t)]) / scale[:, None]
    X0[n + 1, -1] = 0.0
    t_build = time.perf_counter() - t0
    t1 = time.perf_counter()
    z0 = np.r_[np.clip(X0, lb, ub).ravel(order="F"), np.zeros(N)]
    try:
        sol = solver(x0=z0, lbx=np.r_[lb.ravel(order="F"), np.full(N, -np.inf)],
                     ubx=np.r_[ub.ravel(order="F"), np.full(N, np.inf)], lbg=0.0, ubg=0.0)
        ret = solver.stats().get("return_status", "")
    except RuntimeError as err:      # e.g. the integrator failing at a wild iterate: report, keep the guess
        sol = {"x": z0, "f": np.nan}
        ret = "evaluation error: " + str(err).strip().splitlines()[-1]
    t_solve = time.perf_counter() - t1
    st = solver.stats()
    status = {"Solve_Succeeded": "solved", "Solved_To_Acceptable_Level": "solved",
              "Infeasible_Problem_Detected": "infeasible", "Maximum_Iterations_Exceeded": "iteration_limit",
              "Maximum_CpuTime_Exceeded": "time_limit"}.get(ret, "failed")
    z = np.array(sol["x"]).ravel()
    X = z[: (n + 2) * (N + 1)].reshape((n + 2, N + 1), order="F") * scale[:, None]
    jerk = z[(n + 2) * (N + 1):] * un
    tm = np.arange(N + 1) * h
    torque = PiecewiseQuadraticTorque(tm, X[n, 0], X[n + 1, 0], jerk)
    stats = {"ipopt_status": ret, "iterations": int(st.get("iter_count", -1)), "construction_time": t_build,
             "solve_time": t_solve, "intervals": N, "method": "multiple shooting (CVODES)"}
    ver = verify(problem, torque, X[:n], tm, coast=coast) if verify_result else None
    return OcpResult(status=status, message="optimal solution found" if status == "solved" else f"IPOPT: {ret}",
                     cost=float(sol["f"]), torque=torque, t=tm, x=X[:n], stats=stats, verification=ver)
