"""PELT with the least-squares cost (granpipe.analysis.steady.pelt_l2) against
ruptures.KernelCPD(kernel="linear"), the independent implementation it follows."""

import numpy as np
import pytest
import ruptures

from granpipe.analysis.steady import pelt_l2


def signal(rng, periods, dims, jumps):
    y = rng.standard_normal((periods, dims)) * rng.uniform(0.05, 1.0, dims)
    for at in rng.choice(np.arange(20, periods - 20), size=jumps, replace=False):
        y[at:] += rng.normal(0.0, 2.0, dims)
    return y


@pytest.mark.parametrize("seed", range(12))
def test_same_change_points_as_ruptures(seed):
    rng = np.random.default_rng(seed)
    periods = int(rng.integers(40, 700))
    y = signal(rng, periods, int(rng.integers(1, 6)), int(rng.integers(0, 5)))
    min_size = int(rng.integers(2, 15))
    if periods < 2 * min_size:
        pytest.skip("too short for two segments")
    for penalty in (0.5, 5.0, 50.0):
        expected = ruptures.KernelCPD(kernel="linear", min_size=min_size).fit(y).predict(pen=penalty)[:-1]
        assert pelt_l2(y, penalty, min_size).tolist() == expected


def test_finds_planted_switches():
    rng = np.random.default_rng(3)
    y = np.r_[np.zeros(200), np.ones(150) * 3.0, np.ones(150) * 1.0][:, None] + 0.1 * rng.standard_normal((500, 1))
    assert pelt_l2(y, 5.0, 10).tolist() == [200, 350]
    assert pelt_l2(np.zeros((100, 2)), 1.0, 10).tolist() == []
