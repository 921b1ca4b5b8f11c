"""Problem files: validation messages (file, key, value, what is allowed), the rules left to the objects
that own them, degrees in _deg keys, finding bundled problems, sweeps validated once."""

import dataclasses
import math
import pickle
import tomllib
from pathlib import Path

import pytest

from armocp import ArmModel
from armocp.parameters import LIMITS
from armocp.problems import (
    Problem,
    ProblemError,
    bundled_problems_dir,
    find_problem,
    load_problem,
    parse_problem,
)

ROOT = Path(__file__).resolve().parent.parent
PROBLEMS = sorted((ROOT / "problems").glob("*.toml"))

R2R = "[problem]\ntask = \"rest_to_rest\"\n"
# (document, the key the message must name, a piece of what it must say)
BAD = [
    ("[model]\nnodes = 30.0\n[simulate]\nt_final = 1.0\n", "model.nodes", "nodes=30.0 is not an integer; allowed: an "
     "integer (write 30, not 30.0)"),
    ("[model]\nnodes = 200000\n[simulate]\nt_final = 1.0\n", "model.nodes", "nodes=200000 is out of range; allowed: an "
     "integer in [8, 5000]"),
    ("[problem]\ntask = \"rest_to_rest\"\n[ocp]\nduration = 1e6\n", "ocp.duration", "allowed: (0, 10000] s"),
    ("[parameters]\nlenght = 3.0\n[simulate]\nt_final = 1.0\n", "parameters.lenght", "did you mean 'length'"),
    ("[paramters]\n", "paramters", "did you mean 'parameters'"),
    ("[parameters]\nlength = -1.0\n[simulate]\nt_final = 1.0\n", "parameters.length", "length=-1.0 is out of range; "
     "allowed: (0, inf)"),
    ("[parameters]\nsetting_angle_deg = 120.0\n[simulate]\nt_final = 1.0\n", "parameters.setting_angle_deg=120.0",
     "allowed: [0, 90] deg"),
    ("[parameters]\nsetting_angle_deg = nan\n[simulate]\nt_final = 1.0\n", "parameters.setting_angle_deg=nan",
     "allowed: [0, 90] deg"),
    ("[parameters]\nsetting_angle = 2.0\n[simulate]\nt_final = 1.0\n", "parameters.setting_angle",
     "allowed: [0, 1.570796327]"),
    ("[parameters]\nS1 = inf\n[simulate]\nt_final = 1.0\n", "parameters.S1", "rigid base needs both"),
    ("[parameters]\nK_X = -5.0\n[simulate]\nt_final = 1.0\n", "parameters.K_X=-5.0", "allowed: (0, inf] N/m"),
    ("[parameters]\nK_X = inf\n[simulate]\nt_final = 1.0\n", "parameters.K_X", "rigid base needs both"),
    ("[parameters]\npreset = \"none\"\nlength = 3.0\n[simulate]\nt_final = 1.0\n", "parameters", "needs flexural_rigidity"),
    ("[model]\nmodes = [1, 1]\n[simulate]\nt_final = 1.0\n", "model.modes", "names a mode twice; allowed: each mode number once"),
    ("[model]\nmodes = \"1\"\n[simulate]\nt_final = 1.0\n", "model.modes='1'", "must be list"),
    ("[model]\nformulation = \"paper\"\nmodes = [1, 2]\n[simulate]\nt_final = 1.0\n", "model.formulation", "one mode"),
    ("[model]\nformulation = \"printed\"\n[simulate]\nt_final = 1.0\n", "model.formulation", "allowed: 'derived', 'paper'"),
    ("[model]\nnodes = 3\n[simulate]\nt_final = 1.0\n", "model.nodes", "nodes=3 is out of range"),
    ("[torque]\nkind = \"step\"\n[simulate]\nt_final = 1.0\n", "torque.kind='step'", "allowed: 'cycloidal'"),
    ("[torque]\nkind = \"cycloidal\"\nvalue = 2.0\n[simulate]\nt_final = 1.0\n", "torque.value", "not used"),
    ("[torque]\nkind = \"cycloidal\"\nduration = 0.0\n[simulate]\nt_final = 1.0\n", "torque.duration",
     "is out of range; allowed: (0, inf) s"),
    ("[torque]\nkind = \"cycloidal\"\nangle_deg = inf\n[simulate]\nt_final = 1.0\n", "torque.angle_deg=inf",
     "allowed: (-inf, inf) deg"),
    ("[torque]\nkind = \"tabulated\"\nt = [0.0, 1.0]\ntorque = [0.0, \"a\"]\n[simulate]\nt_final = 2.0\n",
     "torque.torque[1]='a'", "not a real number"),
    ("[torque]\nkind = \"tabulated\"\nt = [1.0, 0.0]\ntorque = [0.0, 1.0]\n[simulate]\nt_final = 2.0\n", "torque",
     "strictly increasing"),
    ("[torque]\nkind = \"tabulated\"\nt = [0.0, 1.0]\ntorque = [0.0, 1.0]\ninterpolation = \"spline\"\n"
     "[simulate]\nt_final = 2.0\n", "torque.interpolation='spline'", "is not a choice; allowed: 'linear', 'cubic'"),
    ("[torque]\nkind = \"tabulated\"\nt = [0.0, 1.0]\ntorque = [0.0, nan]\n[simulate]\nt_final = 2.0\n",
     "torque.torque[1]=nan", "is not finite"),
    ("[torque]\nkind = \"tabulated\"\nt = [0.0, inf]\ntorque = [0.0, 1.0]\n[simulate]\nt_final = 2.0\n",
     "torque.t[1]=inf", "is not finite"),
    ("[torque]\nkind = \"constant\"\nvalue = nan\n[simulate]\nt_final = 1.0\n", "torque.value",
     "is not finite; allowed: (-inf, inf) N m"),
    ("[simulate]\nrtol = 1e-8\n", "simulate.t_final", "required"),
    ("[simulate]\nt_final = 1.0\nmethod = \"rk4\"\n", "simulate.method='rk4'", "'cvodes'"),
    ("[simulate]\nt_final = 1.0\njacobian = \"numeric\"\n", "simulate.jacobian='numeric'", "'rest'"),
    ("[simulate]\nt_final = 1.0\nmethod = \"idas_implicit\"\njacobian = \"rest\"\n", "simulate.jacobian",
     "explicit ODE"),
    ("[simulate]\nt_final = 1.0\ninitial = {q3 = 0.1}\n", "simulate.initial.q3", "unknown state"),
    ("[simulate]\nt_final = \"10\"\n", "simulate.t_final='10'", "not a real number"),
    ("[simulate]\nt_final = 2e4\n", "simulate.t_final=20000.0", "allowed: (0, 10000] s"),
    ("[problem]\ntask = \"rest_to_rest\"\n[simulate]\nt_final = 1.0\n", "simulate", "not used by task"),
    ("[problem]\ntask = \"rest2rest\"\n", "problem.task", "did you mean 'rest_to_rest'"),
    ("[problem]\ntask = \"rest_to_rest\"\n[ocp]\nduration = -1.0\n", "ocp.duration",
     "duration=-1.0 is out of range; allowed: (0, 10000] s"),
    ("[problem]\ntask = \"rest_to_rest\"\n[ocp]\nangle_deg = 0.0\n", "ocp.angle_deg", "not a manoeuvre"),
    ("[problem]\ntask = \"rest_to_rest\"\n[ocp]\nobjective = {jerks = 1.0}\n", "ocp.objective.jerks", "did you mean"),
    ("[problem]\ntask = \"rest_to_rest\"\n[ocp]\nobjective = {jerk = 0.0}\n", "ocp.objective", "not all zero"),
    ("[problem]\ntask = \"rest_to_rest\"\n[ocp]\ndegree = 9\n", "ocp.degree",
     "degree=9 is out of range; allowed: an integer in [1, 7]"),
    ("[problem]\ntask = \"rest_to_rest\"\n[ocp]\nintervals = 1\nmethod = \"collocation\"\n", "ocp.intervals",
     "intervals=1 is out of range; allowed: an integer in [2, inf]"),
    ("[problem]\ntask = \"rest_to_rest\"\n[ocp]\nintervals = 1\nmethod = \"shooting\"\n", "ocp.intervals",
     "allowed: an integer in [4, 5000]"),
    ("[problem]\ntask = \"rest_to_rest\"\n[ocp]\ndegree = 5\nmethod = \"shooting\"\n", "ocp.degree",
     "is a collocation setting"),
    ("[problem]\ntask = \"rest_to_rest\"\n[ocp]\nmethod = \"newton\"\n", "ocp.method", "'auto', 'collocation', 'shooting'"),
    ("[problem]\ntask = \"minimum_time\"\n[ocp]\ntorque_bound = 5.0\nconverged = true\n", "ocp.converged",
     "'rest_to_rest' only"),
    ("[problem]\ntask = \"rest_to_rest\"\n[ocp]\nscheme = \"gauss\"\n", "ocp.scheme", "allowed: 'radau', 'legendre'"),
    ("[problem]\ntask = \"rest_to_rest\"\n[ocp]\nrate_bound = 0.0\n", "ocp.rate_bound",
     "rate_bound=0.0 is out of range; allowed: (0, inf] N m/s"),
    ("[problem]\ntask = \"rest_to_rest\"\n[ocp]\nmax_time = -1.0\n", "ocp.max_time", "max_time=-1.0 is out of range"),
    ("[problem]\ntask = \"rest_to_rest\"\n[ocp]\ncompare = [\"zz\"]\n", "ocp.compare[0]='zz'", "allowed"),
    ("[problem]\ntask = \"rest_to_rest\"\n[ocp]\nbase = \"soft\"\n", "ocp.base='soft'", "allowed: 'auto'"),
    ("[problem]\ntask = \"rest_to_rest\"\n[robust]\nrigidity_factors = []\n", "robust.rigidity_factors", "non-empty"),
    ("[problem]\ntask = \"rest_to_rest\"\n[robust]\nrigidity_factors = [0.0]\n", "robust.rigidity_factors[0]",
     "factor=0.0 is out of range"),
    ("[problem]\ntask = \"rest_to_rest\"\n[robust]\nrigidity_factors = [0.9]\nmeasure = \"mean\"\n", "robust.measure",
     "allowed: 'worst', 'sum'"),
    ("[problem]\ntask = \"rest_to_rest\"\n[robust]\nmeasure = \"sum\"\n", "robust",
     "needs at least one of rigidity_factors, base_stiffness_factors, tip_masses"),
    ("[problem]\ntask = \"rest_to_rest\"\n[robust]\ntip_masses = []\n", "robust.tip_masses", "non-empty list (e.g. [0.5, 2.0])"),
    ("[problem]\ntask = \"rest_to_rest\"\n[robust]\ntip_masses = [-0.5]\n", "robust.tip_masses[0]",
     "tip_masses[0]=-0.5 is out of range; allowed: [0, inf) kg"),
    ("[problem]\ntask = \"rest_to_rest\"\n[robust]\ntip_masses = [\"heavy\"]\n", "robust.tip_masses[0]", "is not a real number"),
    ("[problem]\ntask = \"rest_to_rest\"\n[robust]\nbase_stiffness_factors = [0.0]\n", "robust.base_stiffness_factors[0]",
     "out of range"),
    ("[problem]\ntask = \"rest_to_rest\"\n[parameters]\nS1 = inf\nS2 = inf\n[robust]\nbase_stiffness_factors = [2.0]\n",
     "robust.base_stiffness_factors[0]", "nothing to scale: the base is rigid"),
    # [robust] ranges: two numbers lo < hi within the parameter's limits, the nominal model's value inside
    (R2R + "[robust]\nrigidity_range = [0.8]\n", "robust.rigidity_range=[0.8]",
     "has 1 entry; allowed: two numbers [lo, hi] with lo < hi"),
    (R2R + "[robust]\nrigidity_range = []\n", "robust.rigidity_range=[]", "has 0 entries"),
    (R2R + "[robust]\nrigidity_range = [1.2, 0.8]\n", "robust.rigidity_range=[1.2, 0.8]",
     "is reversed; allowed: [lo, hi] with lo < hi (one value: rigidity_factors = [f])"),
    (R2R + "[robust]\nrigidity_range = [1.0, 1.0]\n", "robust.rigidity_range=[1.0, 1.0]", "is empty"),
    (R2R + "[robust]\nrigidity_range = [nan, 1.2]\n", "robust.rigidity_range[0]=nan", "is not finite; allowed: (0, 10]"),
    (R2R + "[robust]\nrigidity_range = [0.0, 1.2]\n", "robust.rigidity_range[0]=0.0", "is out of range; allowed: (0, 10]"),
    (R2R + "[robust]\nrigidity_range = [0.8, \"x\"]\n", "robust.rigidity_range[1]='x'", "is not a real number"),
    (R2R + "[robust]\nrigidity_range = 0.2\n", "robust.rigidity_range", "must be list"),
    (R2R + "[robust]\nrigidity_range = [1.05, 1.2]\n", "robust.rigidity_range=[1.05, 1.2]",
     "leaves out the nominal model (EI factor 1); allowed: a range that holds it"),
    (R2R + "[robust]\ntip_mass_range = [-1.0, 24.08]\n", "robust.tip_mass_range[0]=-1.0",
     "is out of range; allowed: [0, inf) kg"),
    (R2R + "[parameters]\ntip_mass = 5.0\n[robust]\ntip_mass_range = [10.0, 24.08]\n",
     "robust.tip_mass_range=[10.0, 24.08]", "leaves out the nominal model ([parameters] tip_mass = 5 kg)"),
    (R2R + "[parameters]\nS1 = inf\nS2 = inf\n[robust]\nbase_stiffness_range = [0.5, 2.0]\n",
     "robust.base_stiffness_range=[0.5, 2.0]", "has nothing to scale: the base is rigid"),
    (R2R + "[robust]\nbase_stiffness_range = [0.0, 2.0]\n", "robust.base_stiffness_range[0]=0.0", "out of range"),
    (R2R + "[robust]\nsetting_angle_range = [0.0, 2.0]\n", "robust.setting_angle_range[1]=2.0",
     "is out of range; allowed: [0, 1.570796327] rad"),
    (R2R + "[robust]\nsetting_angle_range = [0.1, 0.2]\n", "robust.setting_angle_range=[0.1, 0.2]",
     "leaves out the nominal model ([parameters] setting_angle = 0 rad)"),
    (R2R + "[robust]\ndamping_range = [0.0, 1.0]\n", "robust.damping_range[1]=1.0", "is out of range; allowed: [0, "),
    (R2R + "[robust]\nrange_tolerance = 1e-7\n", "robust.range_tolerance=1e-07",
     "is given without a range; allowed: beside one of rigidity_range, tip_mass_range"),
    (R2R + "[robust]\nrigidity_range = [0.8, 1.2]\nrange_tolerance = 0.0\n", "robust.range_tolerance=0.0",
     "is out of range; allowed: (0, 1] m"),
    (R2R + "[robust]\nrigidity_ranges = [0.8, 1.2]\n", "robust.rigidity_ranges", "did you mean 'rigidity_range'"),
    (R2R + "[robust]\nrigidity_range = [0.8, 1.2]\nrange_points = 1\n", "robust.range_points=1",
     "allowed: an integer in [2, 1001]"),
    (R2R + "[robust]\nrange_points = 11\n", "robust.range_points=11", "is given without a range"),
    # what a range design does not take: said when the file is read
    (R2R + "[ocp]\nmethod = \"collocation\"\n[robust]\nrigidity_range = [0.8, 1.2]\n", "ocp.method",
     "'collocation' beside robust.rigidity_range: a range design takes single shooting's torque grid and step; "
     "allowed: 'auto', 'shooting'"),
    (R2R + "[ocp]\ndegree = 3\n[robust]\ntip_mass_range = [0.0, 5.0]\n", "ocp.degree",
     "is a collocation setting; a range design (robust.tip_mass_range) takes single shooting"),
    (R2R + "[robust]\nrigidity_range = [0.8, 1.2]\nmeasure = \"worst\"\n", "robust.measure",
     "not used by a range design (robust.rigidity_range)"),
    (R2R + "[robust]\nrigidity_range = [0.8, 1.2]\ntarget = 1e-7\n", "robust.target",
     "not used by a range design (robust.rigidity_range)"),
    (R2R + "[robust]\nrigidity_factors = [0.9]\ntarget = 0.0\n", "robust.target=0.0", "is out of range; allowed: (0, inf) m"),
    (R2R + "[robust]\nrigidity_factors = [0.9]\ntarget = nan\n", "robust.target=nan", "is not finite"),
    (R2R + "[robust]\nrigidity_factors = [0.9]\nmeasure = \"sum\"\ntarget = 1e-7\n", "robust.target",
     "is single shooting's by the worst case"),
    (R2R + "[ocp]\nmethod = \"collocation\"\n[robust]\nrigidity_factors = [0.9]\ntarget = 1e-7\n", "robust.target",
     "collocation and the sum weigh by weight alone"),
    (R2R + "[ocp]\nconverged = true\n[robust]\nrigidity_range = [0.8, 1.2]\n", "ocp.converged",
     "true beside robust.rigidity_range"),
    (R2R + "[ocp]\nzero_end_torque = false\n[robust]\nrigidity_range = [0.8, 1.2]\n", "ocp.zero_end_torque",
     "false beside robust.rigidity_range: a range design's torque is zero with zero rate at both ends"),
    (R2R + "[constraints]\ntip_deflection = 0.01\n[robust]\nrigidity_range = [0.8, 1.2]\n", "robust.rigidity_range",
     "with path constraints: a range design takes a fixed-time manoeuvre from rest to rest"),
    (R2R + "[ocp]\nfinal_state = {q1 = 0.001}\n[robust]\nrigidity_range = [0.8, 1.2]\n", "robust.rigidity_range",
     "with a start or an end other than rest"),
    ("[problem]\ntask = \"minimum_time\"\n[ocp]\nangle_deg = 10.0\n", "ocp.torque_bound", "required"),
    ("[problem]\ntask = \"minimum_time\"\n[ocp]\ntorque_bound = 5.0\nduration = 3.0\n", "ocp.duration", "finds"),
    ("[problem]\ntask = \"minimum_time\"\n[ocp]\ntorque_bound = inf\n", "ocp.torque_bound", "needs a finite torque_bound"),
    ("[problem]\ntask = \"minimum_time\"\n[ocp]\ntorque_bound = -2.0\n", "ocp.torque_bound",
     "torque_bound=-2.0 is out of range; allowed: (0, inf] N m"),
    ("[problem]\ntask = \"minimum_time\"\n[ocp]\ntorque_bound = 5.0\nsmoothing = [0.0]\n", "ocp.smoothing[0]=0.0",
     "allowed: (0, inf)"),
    ("[problem]\ntask = \"minimum_time\"\n[ocp]\ntorque_bound = 5.0\nmax_intervals = 100\n", "ocp.max_intervals",
     "not used"),
    ("[problem]\ntask = \"campbell\"\n[campbell]\nn_speeds = 10\n", "campbell.speed_max", "required"),
    ("[problem]\ntask = \"campbell\"\n[campbell]\nspeed_max = 10.0\nhub = \"fixed\"\n", "campbell.hub='fixed'",
     "allowed: 'prescribed', 'free'"),
    ("[problem]\ntask = \"floquet\"\n[floquet]\nspeeds = [0.0]\n", "floquet.speeds[0]=0.0", "allowed: (0, 10000] rad/s"),
    ("[problem]\ntask = \"floquet\"\n[floquet]\nhub = \"free\"\n", "floquet.speeds", "required"),
    ("[problem]\ntask = \"floquet\"\n[floquet]\nspeeds = [5.0]\ncontinuation = \"yes\"\n", "floquet.continuation",
     "is not a bool; allowed: true, false"),                              # TOML's spelling, not Python's
    ("[output]\nplots = 1\n[simulate]\nt_final = 1.0\n", "output.plots=1", "is not a bool; allowed: true, false"),
    ("[simulate]\nt_final = 1e4\nsamples_per_second = 1e5\n", "simulate.samples_per_second", "2e6"),
    ("[problem]\ntask = \"sweep\"\n[sweep]\nparameter = \"parameters.setting_angel_deg\"\nvalues = [1.0]\n"
     "[simulate]\nt_final = 1.0\n", "sweep.parameter", "did you mean 'parameters.setting_angle_deg'"),
    ("[problem]\ntask = \"sweep\"\n[sweep]\nparameter = \"parameters.setting_angle_deg\"\nvalues = [0.0, 120.0]\n"
     "[simulate]\nt_final = 1.0\n", "sweep case 1: parameters.setting_angle_deg = 120.0", "allowed: [0, 90] deg"),
    ("[problem]\ntask = \"sweep\"\n[sweep]\ntask = \"campbell\"\nparameter = \"campbell.speed_max\"\nvalues = [1.0]\n"
     "[simulate]\nt_final = 1.0\n", "simulate", "not used by task"),
    ("[problem]\ntask = \"sweep\"\n[sweep]\ntask = \"sweep\"\nparameter = \"model.modes\"\nvalues = [[1]]\n",
     "sweep.task='sweep'", "allowed: 'simulate'"),
    # [constraints]: a bound of the wrong sign, nan, an output the model lacks, an unknown output
    (R2R + "[constraints]\ntip_deflection = -0.01\n", "constraints.tip_deflection=-0.01",
     "is out of range; allowed: (0, inf) m"),
    (R2R + "[constraints]\nroot_moment = nan\n", "constraints.root_moment=nan", "is not finite; allowed: (0, inf) N m"),
    (R2R + "[constraints]\nhub_speed = [nan, 0.1]\n", "constraints.hub_speed", "[0]=nan is not a number; allowed: a "
     "bound b > 0 (|y| <= b) [rad/s], or a pair [lower, upper]"),
    (R2R + "[constraints]\nhub_speed = [0.2, 0.1]\n", "constraints.hub_speed", "lower=0.2 > upper=0.1"),
    (R2R + "[constraints]\nhub_speed = [0.1]\n", "constraints.hub_speed", "has 1 entries"),
    (R2R + "[constraints]\nhub_speed = \"fast\"\n", "constraints.hub_speed='fast'", "is not a real number"),
    (R2R + "[constraints]\ntip_deflexion = 0.01\n", "constraints.tip_deflexion", "unknown key (did you mean "
     "'tip_deflection'?); allowed: tip_deflection, hub_speed, hub_acceleration, root_moment, base_X, base_Y, "
     "base_displacement, torque, torque_rate"),
    (R2R + "[parameters]\nS1 = inf\nS2 = inf\n[constraints]\nbase_X = 0.001\n", "constraints.base_X",
     "bounds the base, but the base is rigid (S1 = S2 = inf in [parameters]); allowed on a rigid base: tip_deflection"),
    (R2R + "[constraints]\nbase_displacement = [-1.0, 1.0]\n", "constraints.base_displacement", "an upper bound > 0 only"),
    (R2R + "[ocp]\ntorque_bound = 5.0\n[constraints]\ntorque = 4.0\n", "constraints.torque",
     "give ocp.torque_bound or constraints.torque, not both"),
    (R2R + "[constraints]\ntorque_rate = [-1.0, 2.0]\n", "constraints.torque_rate", "allowed: a symmetric bound b > 0"),
    ("[problem]\ntask = \"minimum_time\"\n[ocp]\ntorque_bound = 5.0\n[constraints]\ntip_deflection = 0.01\n",
     "constraints", "not used by task 'minimum_time'"),
    # boundary states: the wrong length, an unknown name, a start given twice, tasks that start at rest
    (R2R + "[ocp]\ninitial_state = [0.0, 0.1]\n", "ocp.initial_state", "has 2 entries; allowed: 8, one per state of "
     "the model (X, Y, theta, q1, X_dot, Y_dot, theta_dot, q1_dot)"),
    (R2R + "[ocp]\ninitial_state = {tehta = 0.1}\n", "ocp.initial_state.tehta", "unknown state (did you mean "
     "'theta'?)"),
    (R2R + "[parameters]\nS1 = inf\nS2 = inf\n[ocp]\ninitial_state = {X = 0.1}\n", "ocp.initial_state.X",
     "(the base is rigid: no X, Y)"),
    (R2R + "[ocp]\ninitial_state = 0.1\n", "ocp.initial_state=0.1", "must be a table of state name -> value"),
    (R2R + "[ocp]\ninitial_state = {q1 = inf}\n", "ocp.initial_state.q1=inf", "is not finite"),
    (R2R + "[ocp]\ninitial_torque = [1.0]\n", "ocp.initial_torque", "allowed: [T(0) [N m], T'(0) [N m/s]]"),
    (R2R + "[ocp]\ntorque_bound = 1.0\ninitial_torque = [2.0, 0.0]\n", "ocp.initial_torque", "outside |T| <= 1"),
    (R2R + "[ocp]\nfinal_state = {theta = 0.1}\n", "ocp.final_state.theta", "leave theta out of final_state"),
    (R2R + "[ocp]\ninitial_state = {theta = 0.1}\n[ocp.start]\ntime = 1.0\n", "ocp.initial_state",
     "give ocp.start (a state a torque reaches) or ocp.initial_state / initial_torque, not both"),
    (R2R + "[ocp.start]\ntme = 1.0\n", "ocp.start.tme", "did you mean 'time'"),
    (R2R + "[ocp.start]\ntorque = \"paper\"\n", "ocp.start.time", "required"),
    (R2R + "[ocp.start]\ntime = 1.0\ntorque = \"zz\"\n", "ocp.start.torque='zz'", "allowed: 'paper', 'zv'"),
    (R2R + "[ocp.start]\ntime = 1.0\n[ocp.start.torque]\nkind = \"cycloidal\"\nduration = -1.0\n",
     "ocp.start.torque.duration", "out of range"),
    (R2R + "[ocp.start]\ntime = 1.0\n[ocp.start.torque]\nkind = \"tabulated\"\nt = 1.0\n", "ocp.start.torque.t=1.0",
     "must be list"),
    (R2R + "[ocp]\ninitial_state = {theta = 0.1}\ncompare = [\"paper\"]\n", "ocp.compare",
     "the baselines turn the arm from rest to rest"),
    (R2R + "[ocp]\ninitial_state = {theta = 0.1}\nconverged = true\n", "ocp.converged", "changes the model's states"),
    ("[problem]\ntask = \"minimum_time\"\n[ocp]\ntorque_bound = 5.0\ninitial_torque = [1.0, 0.0]\n",
     "ocp.initial_torque", "not used by task 'minimum_time'"),
    ("[problem]\ntask = \"closed_loop\"\n[ocp]\nfinal_state = {q1 = 0.0}\n", "ocp.final_state",
     "not used by task 'closed_loop'"),
    (R2R + "[ocp]\nmethod = \"shooting\"\nobjective = {motor_energy = 1.0}\n", "ocp.objective.motor_energy",
     "needs method 'collocation'"),
]


@pytest.mark.parametrize("text,key,msg", BAD)
def test_a_bad_problem_file_is_one_line_naming_file_key_and_what_is_allowed(text, key, msg, tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ProblemError) as info:
        load_problem(f)
    err = str(info.value)
    assert err.startswith(str(f)) and len(err.splitlines()) == 1
    assert key in err and msg in err, err


def test_a_deg_key_is_checked_in_degrees_from_the_parameters_own_rule(tmp_path):
    # the range comes from ArmParameters' rule for setting_angle, converted (not written twice)
    rule = LIMITS["setting_angle"]
    with pytest.raises(ProblemError) as info:
        parse_problem({"parameters": {"setting_angle_deg": 90.5}, "simulate": {"t_final": 1.0}}, source="f.toml")
    assert f"allowed: [{math.degrees(rule['low']):g}, {math.degrees(rule['high']):.10g}] deg" in str(info.value)
    assert "rad" not in str(info.value)
    # the ends are allowed: 90 deg is pi/2 exactly
    p = parse_problem({"parameters": {"setting_angle_deg": 90.0}, "simulate": {"t_final": 1.0}})
    assert p.params.setting_angle == math.pi / 2


def test_parse_problem_rigid_and_stiffness_keys():
    p = parse_problem({"parameters": {"S1": math.inf, "S2": math.inf, "setting_angle_deg": 90.0},
                       "simulate": {"t_final": 1.0}})
    assert p.params.rigid_base and p.params.setting_angle == pytest.approx(math.pi / 2)
    q = parse_problem({"parameters": {"K_X": 2.8e7, "K_Y": 2.8e7}, "simulate": {"t_final": 1.0}})
    assert q.params.S1 == pytest.approx(2.8e7 * 27 / 756) and q.params.K_X == pytest.approx(2.8e7)
    r = parse_problem({"parameters": {"K_X": 2.8e7}, "simulate": {"t_final": 1.0}})
    assert r.params.S2 == 1e6                      # the other direction keeps the preset's S2 exactly
    with pytest.raises(ProblemError, match="not both"):
        parse_problem({"parameters": {"K_X": 1.0, "S1": 1.0}, "simulate": {"t_final": 1.0}})


def test_bundled_problems_cover_the_paper_and_the_tasks():
    problems = [load_problem(p) for p in PROBLEMS]
    assert {p.task for p in problems} == {"simulate", "rest_to_rest", "minimum_time", "campbell", "floquet", "closed_loop",
                                         "mpc", "sweep"}
    sims = [p for p in problems if p.task == "simulate"]
    cases = {(round(math.degrees(p.params.setting_angle)), p.modes, p.params.S1, p.params.S2) for p in sims}
    for psi in (0, 90):
        for mode in ((1,), (3,)):
            for base in ((1e6, 1e6), (100.0, 100.0), (100.0, 1e6)):     # the paper's, "low" (our choice), S1 = 100
                assert (psi, mode, *base) in cases, (psi, mode, base)
    assert (45, (1,), 1e6, 1e6) in cases and (45, (3,), 1e6, 1e6) in cases
    assert any(p.params.rigid_base for p in sims)


# --------------------------------------------------------------------------- finding problem files
def test_a_bundled_problem_is_found_by_its_name_from_any_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("ARMOCP_PROBLEMS", raising=False)
    assert find_problem("rest_to_rest") == bundled_problems_dir() / "rest_to_rest.toml"
    assert find_problem("rest_to_rest.toml") == bundled_problems_dir() / "rest_to_rest.toml"
    assert load_problem("paper_case").name == "paper_case"


def test_an_explicit_path_wins_over_a_bundled_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "paper_case.toml").write_text('[problem]\nname = "mine"\n[simulate]\nt_final = 1.0\n')
    assert find_problem("paper_case.toml") == Path("paper_case.toml")
    assert load_problem("paper_case.toml").name == "mine"
    assert load_problem("paper_case").name == "paper_case"          # no such file here: the bundled one


def test_unknown_name_lists_the_bundled_problems(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ProblemError) as info:
        find_problem("rest_to_rst")
    err = str(info.value)
    assert err.startswith("rest_to_rst: no such problem file") and "did you mean 'rest_to_rest'" in err
    assert "paper_case" in err and "sweep_setting_angle" in err
    with pytest.raises(ProblemError, match=r"^sub/x.toml: no such problem file$"):
        find_problem("sub/x.toml")


def test_a_directory_is_not_a_problem_file_but_does_not_hide_a_bundled_name(tmp_path, monkeypatch):
    with pytest.raises(ProblemError, match=r"is a directory, not a problem file; give a .toml file$"):
        load_problem(tmp_path)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "rest_to_rest").mkdir()          # an earlier run's output, say: the bare name is still the bundled problem
    assert find_problem("rest_to_rest") == bundled_problems_dir() / "rest_to_rest.toml"
    (tmp_path / "sub" / "rest_to_rest").mkdir(parents=True)
    with pytest.raises(ProblemError, match=r"^sub/rest_to_rest: is a directory, not a problem file; give a .toml file$"):
        find_problem("sub/rest_to_rest")


def test_bundled_problems_dir_follows_the_environment(tmp_path, monkeypatch):
    (tmp_path / "paper_case.toml").write_text((ROOT / "problems" / "paper_case.toml").read_text())
    monkeypatch.setenv("ARMOCP_PROBLEMS", str(tmp_path))
    assert bundled_problems_dir() == tmp_path
    monkeypatch.setenv("ARMOCP_PROBLEMS", str(tmp_path / "nowhere"))
    monkeypatch.chdir(tmp_path.parent)
    assert (bundled_problems_dir() / "paper_case.toml").is_file()      # falls back to the installed copy


# --------------------------------------------------------------------------- validated once
SWEEP = {"problem": {"task": "sweep"}, "sweep": {"parameter": "ocp.duration", "values": [4.0, 5.0]},
         "ocp": {"intervals": 30}}


def test_a_sweep_holds_its_validated_cases_and_they_share_one_model():
    sw = parse_problem({**SWEEP, "sweep": {**SWEEP["sweep"], "task": "rest_to_rest"}}, source="s.toml")
    cases = sw.options["cases"]
    assert [c.options["duration"] for c in cases] == [4.0, 5.0] and all(isinstance(c, Problem) for c in cases)
    assert cases[0].source == "s.toml (sweep case 0: ocp.duration = 4.0)"
    assert cases[0].model() is cases[1].model()            # one model for the cases that share its parameters
    assert isinstance(cases[0].model(), ArmModel)


def test_a_problem_travels_to_a_worker_without_its_model():
    p = load_problem(ROOT / "problems" / "paper_case.toml")
    back = pickle.loads(pickle.dumps(p))
    assert not back._built and repr(back.torque) == repr(p.torque)
    assert dataclasses.replace(back, torque=p.torque) == p
    assert back.model().state_names == p.model().state_names


def test_the_ocp_options_are_the_solvers_own_objects():
    from armocp.ocp import SingleShooting, SolverOptions
    p = load_problem(ROOT / "problems" / "rest_to_rest.toml")
    assert p.options["method"] == SingleShooting()              # method = "auto" on five modes
    assert load_problem(ROOT / "problems" / "payload_robust.toml").options["method"] == SingleShooting(120)
    assert p.options["solver"] == SolverOptions(max_time=120.0)


def test_the_key_table_of_docs_problems_md_names_every_key_a_problem_file_accepts():
    """docs/guide/problems.md's table lists each table with every key the loader takes (and the closed-loop sub-tables')."""
    from armocp.problems import SCHEMA
    from armocp.problems.closed_loop import _DISTURBANCE_KEYS, _PLANT_KEYS
    text = (ROOT / "docs" / "guide" / "problems.md").read_text(encoding="utf-8")
    rows = {line.split("|")[1].strip(): line for line in text.splitlines() if line.startswith("| `[")}
    expected = {table: set(keys) for table, keys in SCHEMA.items()}
    expected["closed_loop"] |= set(_PLANT_KEYS) | set(_DISTURBANCE_KEYS)
    missing = {}
    for table, keys in expected.items():
        row = rows.get(f"`[{table}]`", "")
        absent = sorted(k for k in keys if f"`{k}`" not in row and f"`[{table}.{k}]`" not in row)
        if absent or not row:
            missing[table] = absent or ["the whole table"]
    assert not missing, f"docs/guide/problems.md's key table does not name: {missing}"


# --------------------------------------------------------------------------- constraints and boundary states
def test_the_constraint_keys_are_the_librarys_outputs():
    from armocp.ocp.constraints import OUTPUTS, TORQUE_OUTPUTS
    from armocp.problems import SCHEMA
    from armocp.problems.schema import CONSTRAINT_KEYS
    assert CONSTRAINT_KEYS == (*OUTPUTS, *TORQUE_OUTPUTS) and tuple(SCHEMA["constraints"]) == CONSTRAINT_KEYS


def test_a_constraints_table_is_the_problems_constraints_and_torque_bounds():
    from armocp.ocp import RestToRest
    p = parse_problem({"problem": {"task": "rest_to_rest"}, "constraints": {
        "tip_deflection": 0.01, "hub_speed": [-0.05, 0.12], "base_displacement": 1e-4, "torque": 6.0,
        "torque_rate": [-20.0, 20.0]}})
    o = p.options
    assert o["constraints"] == {"tip_deflection": (-0.01, 0.01), "hub_speed": (-0.05, 0.12),
                                "base_displacement": (-math.inf, 1e-4)}
    assert (o["torque_bound"], o["rate_bound"]) == (6.0, 20.0)
    pr = RestToRest(p.model(), o["angle"], o["duration"], constraints=o["constraints"])
    assert [(c.name, c.lower, c.upper) for c in pr.constraints] == [(k, *b) for k, b in o["constraints"].items()]
    sw = parse_problem({"problem": {"task": "sweep"}, "sweep": {"task": "rest_to_rest", "parameter":
                        "constraints.tip_deflection", "values": [0.01, 0.02]}})
    assert [c.options["constraints"]["tip_deflection"] for c in sw.options["cases"]] == [(-0.01, 0.01), (-0.02, 0.02)]


def test_states_by_name_are_the_models_states_the_rest_zero():
    p = parse_problem({"problem": {"task": "rest_to_rest"}, "model": {"modes": [1, 2]}, "ocp": {
        "initial_state": {"theta": 0.1, "q1": 0.001, "theta_dot": 0.05}, "initial_torque": [1.5, 0.2],
        "final_state": {"q2_dot": 1e-4}, "angle": 0.5}})
    names = p.model().state_names
    b = p.options["boundary"]
    x0, xf = dict(zip(names, b["initial_state"])), dict(zip(names, b["final_state"]))
    assert {k: v for k, v in x0.items() if v} == {"theta": 0.1, "q1": 0.001, "theta_dot": 0.05}
    assert {k: v for k, v in xf.items() if v} == {"theta": 0.5, "q2_dot": 1e-4}        # theta: the angle
    assert b["initial_torque"] == (1.5, 0.2) and p.options["compare"] == ()            # no baselines from elsewhere
    full = parse_problem({"problem": {"task": "rest_to_rest"}, "model": {"modes": [1, 2]},
                          "ocp": {"initial_state": list(b["initial_state"]), "angle": 0.5}})
    assert full.options["boundary"]["initial_state"] == b["initial_state"]


def test_a_simulated_start_is_where_the_torque_brings_the_arm():
    """[ocp.start]: the paper's torque (named, or as a [torque]-style table) simulated to the start time on the
    design model; the torque's value and rate there. Against armocp.simulate on its own grid and a finite difference."""
    from armocp import cycloidal_torque, simulate
    base = {"problem": {"task": "rest_to_rest"}, "model": {"modes": [1, 2]}}
    named = parse_problem({**base, "ocp": {"duration": 2.0, "start": {"torque": "paper", "time": 3.0}}})
    table = parse_problem({**base, "ocp": {"duration": 2.0, "start": {"time": 3.0, "torque": {
        "kind": "cycloidal", "angle_deg": 22.5, "duration": 5.0}}}})
    b = named.options["boundary"]
    other = table.options["boundary"]
    assert {k: v for k, v in b.items() if k != "start"} == {k: v for k, v in other.items() if k != "start"}
    assert named.options["start"] == {"torque": "paper", "time_s": 3.0}
    assert b["start"][1] == other["start"][1] == 3.0 and b["start"][0].duration == other["start"][0].duration == 5.0
    model = named.model()
    torque = cycloidal_torque(model, math.radians(22.5), 5.0)
    traj = simulate(model, torque, 3.0, rtol=1e-10, atol=1e-13)
    x_ref = traj.x[:, -1]
    for name, x, ref in zip(model.state_names, b["initial_state"], x_ref):
        assert abs(x - ref) <= 1e-7 * max(1e-3, abs(x_ref).max()), name
    h = 1e-5
    T0, dT0 = b["initial_torque"]
    assert T0 == pytest.approx(float(torque(3.0)), abs=1e-12)
    assert dT0 == pytest.approx((float(torque(3.0 + h)) - float(torque(3.0 - h))) / (2 * h), rel=1e-6)


def test_robust_ranges_are_the_librarys_keys_and_the_bar_defaults_to_the_residual_tolerance():
    from armocp.ocp import RANGE_KEYS, RestToRest, SingleShooting
    from armocp.problems.ocp import ROBUST_RANGES

    assert [name for name, *_ in ROBUST_RANGES.values()] == list(RANGE_KEYS)       # every range the library has
    p = parse_problem({"problem": {"task": "rest_to_rest"}, "parameters": {"tip_mass": 2.0},
                       "ocp": {"residual_tol": 3e-6},
                       "robust": {"tip_mass_range": [0.0, 24.08], "rigidity_range": [0.8, 1.2]}})
    robust = p.options["robust"]
    assert robust["ranges"] == {"rigidity": (0.8, 1.2), "tip_mass": (0.0, 24.08)} and robust["variants"] == ()
    assert robust["range_tolerance"] == 3e-6
    pr = RestToRest(p.model(), p.options["angle"], p.options["duration"], robust_ranges=robust["ranges"])
    assert pr.range_model({"tip_mass": 24.08}).params.tip_mass == 24.08
    given = parse_problem({"problem": {"task": "rest_to_rest"}, "model": {"modes": [1, 2]},
                           "robust": {"rigidity_range": [0.8, 1.2], "range_tolerance": 1e-7, "rigidity_factors": [1.3]}})
    assert given.options["robust"]["range_tolerance"] == 1e-7 and len(given.options["robust"]["variants"]) == 1
    # single shooting, the method a range design takes, whatever "auto" would choose for the listed models
    assert given.options["method"] == SingleShooting() and p.options["method"] == SingleShooting()


@pytest.mark.parametrize("extra, expected", [("", None), ("target = 2e-7\n", 2e-7)])
def test_the_robust_target_of_a_file_reaches_the_problem_the_task_solves(tmp_path, monkeypatch, extra, expected):
    """[robust] target (metres) becomes RestToRest.robust_target; left out, RestToRest's own default."""
    import armocp.ocp
    from armocp.ocp import RestToRest
    from armocp.tasks import run

    built = []

    class Stop(Exception):
        pass

    def capture(*args, **kwargs):
        built.append(RestToRest(*args, **kwargs))
        raise Stop

    monkeypatch.setattr(armocp.ocp, "RestToRest", capture)
    p = parse_problem(tomllib.loads(R2R + "[model]\nmodes = [1]\n[robust]\nrigidity_factors = [0.9]\n" + extra))
    with pytest.raises(Stop):
        run(p, tmp_path / "o")
    default = RestToRest.__dataclass_fields__["robust_target"].default
    assert built[0].robust_target == (default if expected is None else expected)
