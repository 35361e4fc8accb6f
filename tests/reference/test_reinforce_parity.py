"""gymlab's REINFORCE update against the PyTorch reference's: the same initial weights and the same 200
episodes give the same policy and value parameters (within 1e-5), for both envs' widths, Adam and SGD,
and the gamma^t factor on and off."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gymlab.agents import networks, reinforce
from gymlab.experiments.presets import get_preset
from gymlab.reference import reinforce as ref_reinforce
from parity_helpers import as_dtype, max_abs_diff, torch_net_like

UPDATES = 200
TOL = 1e-5
# Episodes of at most 40 steps: Adam turns one ReLU pre-activation that rounds to opposite signs in the
# two frameworks into a weight step of ~lr, so longer episodes (more pre-activations) make such a flip
# likely within 200 updates (measured: 3e-4 after 200 episodes of up to 200 steps; 1.5e-6 with <= 40).
MAX_LENGTH = 40


def episodes(rng: np.random.Generator, obs_dim: int, num_actions: int, reward: float, max_length: int = MAX_LENGTH,
             dtype=np.float32):
    """Random episodes of random lengths (the first 5 short and with 10x rewards: large early gradients)."""
    for i in range(UPDATES):
        length = int(rng.integers(5, 20)) if i < 5 else int(rng.integers(5, max_length + 1))
        scale = 10.0 if i < 5 else 1.0
        yield (rng.normal(size=(length, obs_dim)).astype(dtype),
               rng.integers(0, num_actions, length).astype(np.int32),
               np.full(length, scale * reward, dtype))


def padded(obs, action, reward, max_steps: int):
    """gymlab's rollout layout: arrays of max_steps steps and the mask of the valid ones."""
    pad = max_steps - len(action)
    return (jnp.asarray(np.pad(obs, ((0, pad), (0, 0)))), jnp.asarray(np.pad(action, (0, pad))),
            jnp.asarray(np.pad(reward, (0, pad))), jnp.asarray(np.arange(max_steps) < len(action)))


def run_both(config: reinforce.Config, env_id: str, reward: float, seed: int = 0, max_length: int = MAX_LENGTH,
             dtype=np.float32) -> float:
    """Largest parameter difference of both networks after UPDATES updates on the same episodes of up to
    `max_length` steps; float64 (`dtype`, under jax.enable_x64) for weights, episodes and hyperparameters."""
    trainer = reinforce.ReinforceTrainer(config, env_id)
    kp, kv = jax.random.split(jax.random.PRNGKey(seed))
    policy = as_dtype(networks.mlp_init(kp, trainer.policy_sizes), dtype)
    value = as_dtype(networks.mlp_init(kv, trainer.value_sizes), dtype)
    hp = {k: np.asarray(getattr(config, k, v), dtype) for k, v in trainer.hp_values().items()}
    carry = {"policy": policy, "value": value, "opt_policy": trainer.opt_policy.init(policy),
             "opt_value": trainer.opt_value.init(value), "finite": jnp.array(True), "hp": hp}
    agent = ref_reinforce.Agent(config, trainer.obs_dim, trainer.num_actions)
    agent.policy, agent.value = torch_net_like(policy), torch_net_like(value)
    agent.opt_policy = type(agent.opt_policy)(agent.policy.parameters(), lr=config.lr_policy)
    agent.opt_value = type(agent.opt_value)(agent.value.parameters(), lr=config.lr_value)
    update = jax.jit(trainer.update)
    rng = np.random.default_rng(seed)
    for obs, action, rew in episodes(rng, trainer.obs_dim, trainer.num_actions, reward, max_length, dtype):
        carry, loss, _ = update(carry, padded(obs, action, rew, trainer.max_steps))
        ref_loss, _ = agent.update(obs, action, rew)
        assert abs(float(loss) - ref_loss) <= 1e-3 * max(1.0, abs(ref_loss))
    return max(max_abs_diff(carry["policy"], agent.policy), max_abs_diff(carry["value"], agent.value))


@pytest.mark.parametrize("env_id,reward", [("CartPole-v0", 1.0), ("Acrobot-v1", -1.0)])
@pytest.mark.parametrize("optimizer,lr", [("adam", None), ("sgd", 1e-5)])
def test_update_matches_the_reference(env_id, reward, optimizer, lr):
    """The study preset (Adam); SGD with a step small enough not to diverge on these sums of squares."""
    config = get_preset("reinforce", env_id)
    lrs = {} if lr is None else {"lr_policy": lr, "lr_value": lr}
    config = dataclasses.replace(config, optimizer=optimizer, **lrs)
    assert run_both(config, env_id, reward) <= TOL


@pytest.mark.parametrize("discount", [True, False])
def test_update_matches_with_discounting(discount):
    config = dataclasses.replace(get_preset("reinforce", "CartPole-v0"), gamma=0.99, discount_policy_gradient=discount)
    assert run_both(config, "CartPole-v0", 1.0) <= TOL


def test_discounted_returns_match_gymlab():
    from gymlab.agents import losses

    rewards = np.random.default_rng(1).normal(size=50).astype(np.float32)
    ours = losses.discounted_returns(jnp.asarray(rewards), jnp.ones(50, bool), 0.97)
    # not bit-equal: XLA fuses r + gamma * g into one multiply-add
    np.testing.assert_allclose(np.asarray(ours), ref_reinforce.discounted_returns(rewards, 0.97), rtol=1e-5, atol=1e-6)
