"""agents/core/torch_optim.py against torch.optim's own trajectories (src/gymlab/faithfulness/data/torch_optim.npz,
made by tests/fixtures/make_torch_optim_fixtures.py with torch 2.13 CPU, read by faithfulness.optim_check):
<= 1e-6 absolute over all 405 steps of a gradient sequence whose scale changes (5 steps of 3, 200 of 0.3,
200 of 1), for every option."""

import jax
import jax.numpy as jnp
import numpy as np
import optax
import pytest

from gymlab.agents.core import torch_optim
from gymlab.agents.core import trainer as base
from gymlab.faithfulness import optim_check
from gymlab.faithfulness.optim_check import build, max_error, run

DATA = optim_check.fixture()["arrays"]
OPTIONS = optim_check.fixture()["options"]
LEAVES = optim_check.fixture()["leaves"]
expected = optim_check.leaf_arrays


@pytest.mark.parametrize("name", sorted(OPTIONS))
def test_matches_torch_over_every_step(name):
    assert max_error(jax.jit(lambda: run(build(OPTIONS[name])))(), expected(name)) <= 1e-6


@pytest.mark.parametrize("name", ["adam_wd", "adamw_amsgrad_wd", "clip_norm_adamw_amsgrad", "lr_decay_adamw_amsgrad",
                                  "sgd_wd", "clip_value_sgd", "tutorial"])
def test_make_optimizer_is_torchs(name):
    s = OPTIONS[name]
    opt = base.make_optimizer(s["optimizer"], s["lr"], lr_end=s["lr_end"], lr_decay_updates=s["lr_decay_updates"],
                              amsgrad=s.get("amsgrad", False), weight_decay=s["weight_decay"], clip=s["clip"],
                              clip_max=s["clip_max"])
    assert max_error(jax.jit(lambda: run(opt))(), expected(name)) <= 1e-6


def test_hyperparameters_may_be_traced_per_run():
    """A sweep builds the optimizer inside jit from per-run arrays: vmap over (lr, wd, clip bound, decay)."""
    names = ["clip_value_adamw_amsgrad", "lr_decay_adamw_amsgrad", "adamw_amsgrad_wd"]
    specs = [OPTIONS[n] | {"clip": "value", "clip_max": OPTIONS[n]["clip_max"] or 1e9} for n in names]
    fields = ("lr", "lr_end", "lr_decay_updates", "weight_decay", "clip_max")
    numbers = {f: jnp.asarray([s[f] for s in specs], jnp.float32) for f in fields}

    @jax.jit
    @jax.vmap
    def sweep(numbers):
        return run(build(specs[0], **numbers))

    out = sweep(numbers)
    for i, name in enumerate(names):
        assert max_error({k: v[i] for k, v in out.items()}, expected(name)) <= 1e-6, name


def test_optax_amsgrad_is_not_torchs():
    """Why this module exists: optax's AMSGrad keeps the max of the bias-corrected second moment, so after
    the large first gradients its steps stay smaller and it ends far from torch's."""
    optax_amsgrad = optax.chain(optax.scale_by_amsgrad(), optax.scale(-OPTIONS["adam_amsgrad"]["lr"]))
    got, want = jax.jit(lambda: run(optax_amsgrad))(), expected("adam_amsgrad")
    assert max_error(got, want) > 1e-3
    travelled = lambda traj: sum(float(np.abs(np.asarray(traj[k][-1]) - DATA[f"init/{k}"]).sum()) for k in LEAVES)  # noqa: E731
    assert travelled(got) < 0.7 * travelled(want)


def test_the_issues_example():
    """Issue 9's example: 5 gradients of scale 3, 200 of 0.3, 200 of 1 (numpy default_rng(0) normals, 5 per
    step), AMSGrad at lr 1e-3 without weight decay, 5 parameters from 0. The issue prints 4 decimals."""
    rng = np.random.default_rng(0)
    scales = [3.0] * 5 + [0.3] * 200 + [1.0] * 200
    grads = jnp.asarray(np.stack([s * rng.standard_normal(5) for s in scales]), jnp.float32)
    params = jnp.zeros(5)
    ours = run(torch_optim.adamw(1e-3, weight_decay=0.0, amsgrad=True), params, grads)[-1]
    np.testing.assert_allclose(ours, [0.0324, 0.0201, -0.0228, 0.0211, -0.0041], atol=5e-5)
    theirs = run(optax.chain(optax.scale_by_amsgrad(), optax.scale(-1e-3)), params, grads)[-1]
    np.testing.assert_allclose(theirs, [0.0125, 0.0030, -0.0046, 0.0095, 0.0019], atol=5e-5)
