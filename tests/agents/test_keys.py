"""The numpy run keys are JAX's fold_in(PRNGKey(seed), i), bit for bit, with and without x64."""

from __future__ import annotations

import jax
import numpy as np
import pytest

from gymlab import agents
from gymlab.agents.core import keys
from gymlab.configs import algorithms

SEEDS = [0, 1, 7, 12345, 2**31 - 1, 2**31, 2**32 - 1, 2**32, 2**40 + 5, 2**63 - 1]


@pytest.mark.parametrize("x64", [False, True])
def test_numpy_run_keys_equal_jax_fold_in(x64):
    runs = [0, 1, 2, 19, 20, 1000, 2**31 - 1]
    with jax.enable_x64(x64):
        for seed in SEEDS:
            want = np.stack([np.asarray(agents.run_key(seed, i)) for i in runs])
            got = keys.run_keys(seed, runs, x64=x64)
            assert got.dtype == np.uint32 and np.array_equal(got, want), (seed, x64)


def test_backend_run_keys_are_the_agents_run_keys():
    got = np.asarray(algorithms.run_keys(3, 20))
    assert np.array_equal(got, np.stack([np.asarray(agents.run_key(3, i)) for i in range(20)]))
    assert np.array_equal(np.asarray(algorithms.run_keys(3, [5, 2])), got[[5, 2]])
    assert len({tuple(k) for k in got}) == 20


def test_run_indices_out_of_range_are_refused():
    with pytest.raises(ValueError, match="run indices"):
        keys.run_keys(0, [-1])
