"""The case table of benchmarks/bench_identify.py (issue 34's identification matrix; the runs themselves:
python benchmarks/bench_identify.py)."""

import importlib.util
import math
import sys
from pathlib import Path

import pytest

_spec = importlib.util.spec_from_file_location("bench_identify",
                                               Path(__file__).parents[1] / "benchmarks" / "bench_identify.py")
bench = importlib.util.module_from_spec(_spec)
sys.modules["bench_identify"] = bench
_spec.loader.exec_module(bench)


def test_the_cases_span_the_acceptance_ranges():
    ei = {c[0] for c in bench.CASES.values()}
    payload = {c[1] / bench.ARM_MASS for c in bench.CASES.values()}
    zeta = {c[2] for c in bench.CASES.values()}
    assert min(ei) == 0.8 and max(ei) == 1.2
    assert min(payload) == 0.0 and max(payload) == 2.0
    assert min(zeta) == 0.001 and max(zeta) == 0.02
    aniso = {c[4] for c in bench.CASES.values() if c[3] != 1.0}
    assert aniso == {"known", "recorded", "unrecorded"}
    assert set(bench.DEFAULT_CASES) == set(bench.CASES) - {"aniso_unrecorded"}


@pytest.mark.parametrize("case", list(bench.CASES))
def test_the_plant_and_the_fit_start_share_a_physical_base(case):
    ei, m_t, zeta, ratio, base = bench.CASES[case]
    truth, start = bench.case_parameters(case)
    nominal = bench.NOMINAL
    # the plant: EI x ei, the payload and damping of the case, K_X nominal and K_Y = ratio K_X, whatever EI
    assert truth.flexural_rigidity == pytest.approx(ei * nominal.flexural_rigidity, rel=1e-14)
    assert (truth.tip_mass, truth.damping_ratio) == (m_t, zeta)
    assert truth.K_X == pytest.approx(nominal.K_X, rel=1e-14)
    assert truth.K_Y == pytest.approx(ratio * nominal.K_X, rel=1e-14)
    # the start: the nominal arm, on the plant's base where it is known, on the nominal base where it is fitted
    assert start.flexural_rigidity == nominal.flexural_rigidity and start.tip_mass == nominal.tip_mass
    assert start.damping_ratio == nominal.damping_ratio
    want = (truth.K_X, truth.K_Y) if base == "known" else (nominal.K_X, nominal.K_Y)
    assert (start.K_X, start.K_Y) == pytest.approx(want, rel=1e-14)


def test_seeds_parse_ranges_and_lists():
    assert bench.seeds_of("0-3,7") == [0, 1, 2, 3, 7]
    assert bench.seeds_of("5") == [5]
    assert math.isfinite(bench.BASE_NOISE) and bench.BASE_NOISE > 0
