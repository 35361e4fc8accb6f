"""The update parity at the study's sizes, in float64 on both sides (JAX under `jax.enable_x64`, torch
modules in double): DQN mini-batches of 128 and REINFORCE episodes of the env's full length.

In float32 these sizes cannot be compared over 200 updates: a ReLU pre-activation that rounds to opposite
signs in XLA and in torch becomes a weight step of ~lr (see gymlab.faithfulness.parity). In float64 the
two sides part by ~1e-15 per update, so such a flip is vanishingly rare and the formulas are shown equal
at the study's sizes far below any difference a formula would make (optax's AMSGrad: > 1e-5). The cases
and the comparison are gymlab.faithfulness.parity's, run here at the study's sizes.
"""

from __future__ import annotations

import dataclasses

import jax
import numpy as np
import optax
import pytest

from gymlab.agents.core import trainer as base
from gymlab.agents.reinforce import loop as reinforce
from gymlab.configs.presets import get_preset
from gymlab.faithfulness import parity

TOL = 1e-10  # measured: <= 1.3e-15 in every case below (DQN and REINFORCE, both envs)


@pytest.fixture(autouse=True)
def x64():
    with jax.enable_x64(True):
        yield


def dqn_config(env_id: str, **fields):
    """The study preset at its own batch of 128 (asserted, so a preset change cannot shrink it)."""
    config = dataclasses.replace(get_preset("dqn", env_id), **fields)
    assert config.batch_size == 128
    return config


@pytest.mark.slow
@pytest.mark.parametrize("env_id", ["CartPole-v0", "Acrobot-v1"])
@pytest.mark.parametrize("amsgrad", [True, False])
@pytest.mark.parametrize("clip,clip_max", parity.CLIPS)
def test_dqn_update_matches_the_tutorial_at_batch_128(env_id, amsgrad, clip, clip_max):
    config = dqn_config(env_id, amsgrad=amsgrad, grad_clip=clip, grad_clip_max=clip_max)
    diff = parity.dqn_parity(config, env_id, dtype=np.float64)
    assert diff["loss_rel"] <= 1e-10, diff
    assert diff["online"] <= TOL and diff["target"] <= TOL, diff


@pytest.mark.slow
@pytest.mark.parametrize("env_id,reward", [("CartPole-v0", 1.0), ("Acrobot-v1", -1.0)])
@pytest.mark.parametrize("optimizer,lr", [("adam", None), ("sgd", 1e-5)])
def test_reinforce_update_matches_on_full_length_episodes(env_id, reward, optimizer, lr):
    config = get_preset("reinforce", env_id)
    config = dataclasses.replace(config, optimizer=optimizer,
                                 **({} if lr is None else {"lr_policy": lr, "lr_value": lr}))
    max_steps = reinforce.ReinforceTrainer(config, env_id).max_steps
    diff = parity.reinforce_parity(config, env_id, reward, max_length=max_steps, dtype=np.float64)
    assert diff["loss_rel"] <= 1e-10, diff
    assert diff["policy"] <= TOL and diff["value"] <= TOL, diff


@pytest.mark.slow
@pytest.mark.parametrize("env_id,reward", [("CartPole-v0", 1.0), ("Acrobot-v1", -1.0)])
@pytest.mark.parametrize("scale", [1.0, 1.01])
def test_reinforce_entropy_bonus_matches_and_a_1_percent_other_weight_is_seen(env_id, reward, scale, monkeypatch):
    """gamma 0.99 with an entropy bonus of 0.05 on full-length episodes; with gymlab's weight 1 % off, the
    parameters part by far more than TOL (so the case sees the bonus)."""
    config = dataclasses.replace(get_preset("reinforce", env_id), gamma=0.99, entropy_coef=0.05)
    if scale != 1.0:
        monkeypatch.setattr(parity, "hp_as", lambda trainer, c, dtype: {
            k: np.asarray(getattr(c, k) * (scale if k == "entropy_coef" else 1.0), dtype) for k in trainer.hp_values()})
    max_steps = reinforce.ReinforceTrainer(config, env_id).max_steps
    diff = parity.reinforce_parity(config, env_id, reward, max_length=max_steps, dtype=np.float64)
    if scale == 1.0:
        assert diff["loss_rel"] <= 1e-10, diff
        assert diff["policy"] <= TOL and diff["value"] <= TOL, diff
    else:
        assert diff["policy"] > 1e3 * TOL, diff


def optax_amsgrad_optimizer(name, lr, *, amsgrad=False, weight_decay=0.0, clip="none", clip_max=0.0, **_):
    """gymlab 0.1.0's optimizer: optax's AMSGrad (max of the bias-corrected second moment), decay after it."""
    steps = [optax.clip(clip_max)] if clip == "value" else []
    steps.append(optax.scale_by_amsgrad() if amsgrad else optax.scale_by_adam())
    if name == "adamw":
        steps.append(optax.add_decayed_weights(weight_decay))
    return optax.chain(*steps, optax.scale(-lr))


@pytest.mark.slow
@pytest.mark.parametrize("env_id", ["CartPole-v0", "Acrobot-v1"])
def test_the_batch_128_case_detects_optax_amsgrad(env_id, monkeypatch):
    """The case above fails on 0.1.0's optimizer: its parameters part from torch's by far more than TOL."""
    monkeypatch.setattr(base, "make_optimizer", optax_amsgrad_optimizer)
    diff = parity.dqn_parity(dqn_config(env_id), env_id, dtype=np.float64)
    assert diff["online"] > 1e3 * TOL, diff
