"""Problem files (TOML): schema, validation and loading.

A problem file has these tables (every key optional unless marked):

``[problem]``    ``name`` (str), ``description`` (str), ``task`` = "simulate" (default) |
                 "rest_to_rest" | "minimum_time" | "campbell" | "floquet" | "closed_loop" | "identify" | "sweep"
``[parameters]`` ``preset`` = "paper" (Table 1, Psi = 0, S1 = S2 = 1e6) or "none" (then give
                 all of length, flexural_rigidity, mass_per_length, hub_radius, hub_mass);
                 any ArmParameters field in SI, ``setting_angle_deg`` in degrees, ``K_X``/``K_Y`` [N/m]
                 instead of S1/S2, ``inf`` for a rigid base; a payload: ``tip_mass`` [kg], ``tip_inertia`` [kg m^2]
``[model]``      ``modes`` (list of int, default [1]), ``formulation`` ("derived" | "paper"),
                 ``nodes`` (int), ``basis`` ("auto" | "clamped_free" | "payload")
``[torque]``     ``kind`` = "cycloidal" (``angle_deg`` or ``angle`` [rad], ``duration`` [s]),
                 "tabulated" (``t`` [s], ``torque`` [N m], ``interpolation`` "linear" | "cubic"),
                 or "constant" (``value`` [N m])
``[simulate]``   ``t_final`` [s] (required), ``rtol``, ``atol``, ``method``, ``jacobian`` (the Newton
                 Jacobian: "auto" | "exact" | "rest"), ``samples_per_second``,
                 ``initial`` (table of state name -> value, e.g. {q1 = 0.01})
``[ocp]``        (tasks rest_to_rest, minimum_time) ``angle_deg`` or ``angle`` [rad] (default 22.5 deg; the
                 hub angle at the end), ``duration`` [s] (rest_to_rest; default 5), ``torque_bound`` [N m]
                 (required by minimum_time), ``rate_bound`` [N m/s], ``zero_end_torque`` (bool), ``objective``
                 (table of weights: effort, rate, jerk, vibration, motor_energy), ``method`` ("auto" | "collocation" |
                 "shooting"; auto: the library's default, see docs/guide/ocp.md), ``intervals`` (collocation
                 mesh or shooting torque pieces), ``degree`` (1..7), ``scheme`` ("radau" | "legendre"),
                 ``residual_tol`` [m] (default 1e-6: collocation's mesh is refined until the verified
                 residual is below it), ``max_intervals``, ``coast`` [s] (>= 5), ``richer_modes``
                 (default 2: the torque is also verified on the design modes plus these), ``converged``
                 (bool: add modes until the richer model's residual settles), ``max_modes`` (default 8),
                 ``max_time`` [s] (wall-clock limit per NLP), ``smoothing`` (minimum_time: list of jerk
                 weights tried in turn), ``compare`` (list of "paper", "zv", "zvd", "ei": baselines
                 simulated beside the optimal torque; default ["paper"]); rest_to_rest only:
                 ``initial_state``, ``final_state`` (a table of state name -> value, the others zero, or a
                 list of every state), ``initial_torque`` ([T(0) N m, T'(0) N m/s]) or ``[ocp.start]``
                 (``torque``: "paper", "zv", "zvd", "ei" or a table like [torque]; ``time`` [s]: start where
                 that torque has brought the arm): see :mod:`armocp.problems.boundary`
``[constraints]`` (rest_to_rest) bounds on outputs along the manoeuvre, SI: ``tip_deflection`` [m],
                 ``hub_speed`` [rad/s], ``hub_acceleration`` [rad/s^2], ``root_moment`` [N m], ``base_X``,
                 ``base_Y``, ``base_displacement`` [m], ``torque`` [N m], ``torque_rate`` [N m/s]; a bound
                 b > 0 (|y| <= b) or a pair [lower, upper]: see :mod:`armocp.problems.constraints`
``[robust]``     (rest_to_rest) the extra models, one per value, each changing one thing of the nominal
                 arm: ``rigidity_factors`` (EI factors, the base stiffness kept), ``base_stiffness_factors``
                 (K_X and K_Y factors), ``tip_masses`` [kg] (the payload's mass, its inertia kept); at least
                 one of the three; ``measure`` ("worst" | "sum"), ``weight``
``[campbell]``   ``speed_max`` [rad/s] (required), ``n_speeds`` (default 101), ``hub``
                 ("prescribed" | "free")
``[floquet]``    ``speeds`` (list of hub speeds [rad/s], required), ``hub`` ("prescribed" | "free"),
                 ``continuation`` (default true: each orbit followed from the previous speed's):
                 Floquet stability of steady rotation (any base, anisotropic included)
``[closed_loop]`` (task closed_loop, with ``[ocp]`` for the feedforward) the loop, the true plant
                 (``[closed_loop.plant]``) and a disturbance pulse: see :mod:`armocp.problems.closed_loop`
``[identify]``   (task identify) ``recording`` (CSV or NPZ, relative to the file; required), ``parameters``,
                 ``noise_std``, ``initial``, ``max_time``, ``rtol``; with an optional ``[ocp]`` for the re-design:
                 see :mod:`armocp.problems.identify`
``[sweep]``      (task sweep) ``task`` (the task run per case, default "simulate"), ``parameter``
                 (a dotted key of the other tables, e.g. "parameters.setting_angle_deg"), ``values``
                 (list), ``outputs`` (dotted summary.json keys recorded per case), ``executor``
                 ("process" | "serial"); the other tables are the base problem

``[output]``     ``plots``, ``csv``, ``npz`` (bool)

Tables that the task does not use are errors (``[ocp]`` in a simulate problem, ...).

Validation happens here, once: the values go through :mod:`armocp._validate` and through the
objects that own the rules (:class:`~armocp.ArmParameters`, :class:`~armocp.ArmModel`,
:class:`~armocp.ocp.RestToRest`, :class:`~armocp.ocp.Collocation`,
:class:`~armocp.ocp.SolverOptions`, the torques), whose errors come back as :class:`ProblemError`
naming the file, the key, the value and what is allowed, with the closest valid key suggested for a
misspelt one. A key ending in ``_deg`` is checked and reported in degrees.

The package keeps one concept per module: :mod:`.schema` (the tables, their keys and types, the tasks),
:mod:`.parse` (reading a file: ``[problem]``, ``[parameters]``, ``[model]``, ``[output]``), one module per
task's tables (:mod:`.simulate`, :mod:`.ocp` with :mod:`.boundary` and :mod:`.constraints`, :mod:`.linear`,
:mod:`.closed_loop`, :mod:`.sweep`),
:mod:`.problem` (the validated :class:`Problem`), :mod:`.check` (how a value is checked and reported) and
:mod:`.files` (which file a name means: a path, or a bundled problem's name). The tasks that run a problem
are :mod:`armocp.tasks`.
"""


from ..errors import ProblemError as ProblemError
from .files import bundled_problems_dir as bundled_problems_dir
from .files import find_problem as find_problem
from .parse import load_problem as load_problem
from .parse import parse_problem as parse_problem
from .problem import Problem as Problem
from .schema import PARAMETER_FIELDS as PARAMETER_FIELDS
from .schema import SCHEMA as SCHEMA
from .schema import SUMMARY_SECTIONS as SUMMARY_SECTIONS
from .schema import SWEEP_OUTPUTS as SWEEP_OUTPUTS
from .schema import TASKS as TASKS

__all__ = ["Problem", "ProblemError", "bundled_problems_dir", "find_problem", "load_problem", "parse_problem",
           "PARAMETER_FIELDS", "SCHEMA", "SUMMARY_SECTIONS", "SWEEP_OUTPUTS", "TASKS"]
