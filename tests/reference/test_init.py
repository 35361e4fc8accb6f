"""gymlab's MLP init has the distribution of torch's nn.Linear default (kaiming_uniform_(a=sqrt(5))
weights and uniform(+-1/sqrt(fan_in)) biases, i.e. both uniform in +-1/sqrt(fan_in))."""

from __future__ import annotations

import jax
import numpy as np
import pytest
import scipy.stats
import torch

from gymlab.agents.core import networks


@pytest.mark.parametrize("fan_in,fan_out", [(4, 64), (64, 64), (6, 128), (128, 128), (128, 3)])
def test_layer_init_has_nn_linear_distribution(fan_in, fan_out):
    torch.manual_seed(0)
    theirs = [torch.nn.Linear(fan_in, fan_out) for _ in range(20)]
    ours = [networks.mlp_init(jax.random.PRNGKey(i), (fan_in, fan_out))["layer_0"] for i in range(20)]
    bound = 1.0 / np.sqrt(fan_in)
    for name, attr in (("w", "weight"), ("b", "bias")):
        a = np.concatenate([np.asarray(p[name]).ravel() for p in ours])
        b = np.concatenate([getattr(m, attr).detach().numpy().ravel() for m in theirs])
        assert np.abs(a).max() <= bound and np.abs(b).max() <= bound
        assert scipy.stats.ks_2samp(a, b).pvalue > 1e-3, name
        assert abs(a.std() - bound / np.sqrt(3)) < 0.05 * bound  # uniform(-c, c) has sd c/sqrt(3)
