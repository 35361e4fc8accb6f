"""agents/torch_optim.py against torch.optim's own trajectories (tests/fixtures/torch_optim.npz, made by
tests/fixtures/make_torch_optim_fixtures.py with torch 2.13 CPU): <= 1e-6 absolute over all 405 steps of a
gradient sequence whose scale changes (5 steps of 3, 200 of 0.3, 200 of 1), for every option."""

import json
import pathlib

import jax
import jax.numpy as jnp
import numpy as np
import optax
import pytest
from jax import lax

from gymlab.agents import base, torch_optim

FIXTURE = pathlib.Path(__file__).parents[1] / "fixtures" / "torch_optim.npz"
with np.load(FIXTURE, allow_pickle=False) as _data:
    DATA = {k: _data[k] for k in _data.files}
OPTIONS = json.loads(str(DATA["options"]))["options"]
LEAVES = sorted(k.split("/")[1] for k in DATA if k.startswith("init/"))
INIT = {k: jnp.asarray(DATA[f"init/{k}"]) for k in LEAVES}
GRADS = {k: jnp.asarray(DATA[f"grads/{k}"]) for k in LEAVES}


def expected(name: str) -> dict:
    return {k: DATA[f"{name}/{k}"] for k in LEAVES}


def build(spec: dict, **numbers) -> optax.GradientTransformation:
    """The torch_optim optimizer of a fixture spec; `numbers` override its values (may be traced)."""
    s = spec | numbers
    steps = []
    if s["clip"] == "value":
        steps.append(torch_optim.clip_grad_value(s["clip_max"]))
    elif s["clip"] == "norm":
        steps.append(torch_optim.clip_grad_norm(s["clip_max"]))
    lr = torch_optim.linear_lr(s["lr"], s["lr_end"], s["lr_decay_updates"])
    if s["optimizer"] == "sgd":
        steps.append(torch_optim.sgd(lr, s["momentum"], s["dampening"], s["weight_decay"], s["nesterov"]))
    else:
        steps.append(torch_optim.adam(lr, weight_decay=s["weight_decay"], amsgrad=s["amsgrad"],
                                      decoupled=s["optimizer"] == "adamw"))
    return optax.chain(*steps)


def run(opt: optax.GradientTransformation, params=INIT, grads=GRADS) -> dict:
    """The parameters after each step of `opt` fed `grads`: {leaf: [T, *shape]} (one compiled scan)."""

    def step(carry, g):
        p, state = carry
        updates, state = opt.update(g, state, p)
        p = optax.apply_updates(p, updates)
        return (p, state), p

    return lax.scan(step, (params, opt.init(params)), grads)[1]


def max_error(got: dict, want: dict) -> float:
    return max(float(np.max(np.abs(np.asarray(got[k]) - want[k]))) for k in LEAVES)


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
