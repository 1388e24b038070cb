"""The paper's full case: the numbers the README reports, reproduced."""

import pytest

from ridecontrol import Config, amplitude_reduction, modes


@pytest.fixture(scope="module")
def solved():
    config = Config()
    problem = config.problem()
    return config, problem, problem.simulate(), problem.solve()


def test_modes(solved):
    config, *_ = solved
    found = modes(config.model())
    assert [round(m.frequency_hz, 4) for m in found] == [0.9716, 9.7552]
    assert [round(m.damping_ratio, 4) for m in found] == [0.1870, 0.1826]


def test_optimum_and_reductions(solved):
    config, problem, uncontrolled, result = solved
    assert result.method == "gn" and result.success
    assert problem.cost(None) == pytest.approx(267354.5647, rel=1e-9)
    # IPOPT on the identical discretisation finds 10405.8187969 (benchmarks/bench_solver.py)
    assert result.cost == pytest.approx(10405.8188, rel=1e-7)
    x1 = amplitude_reduction(uncontrolled, result.trajectory, "x1", config.t_ss)
    x2 = amplitude_reduction(uncontrolled, result.trajectory, "x2", config.t_ss)
    assert [round(v, 5) for v in x1[:2]] == [0.19335, 0.12109] and round(x1[2], 2) == 37.38
    assert [round(v, 5) for v in x2[:2]] == [0.13004, 0.01453] and round(x2[2], 2) == 88.83
