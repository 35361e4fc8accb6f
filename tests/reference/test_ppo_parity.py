"""gymlab's PPO update against CleanRL's ppo.py in PyTorch (gymlab.reference.ppo): the same initial weights,
the same 50 random rollouts and minibatch orders give the same actor and critic (float32 within 1e-5,
float64 within 1e-10) for CleanRL's defaults (shrunk) and each option that changes the update; the GAE of
both against a plain loop; and the reference's whole runs (gymlab.faithfulness.parity holds the cases)."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import torch

from gymlab import reference
from gymlab.agents.ppo import losses
from gymlab.agents.ppo.config import Config
from gymlab.faithfulness import parity
from gymlab.reference import ppo as ref_ppo

CASES = parity.ppo_cases()
IDS = [f"{c.env_id}-{c.label}" for c in CASES]
TOL64 = 1e-10  # measured: <= 2.8e-16 in every case


def check(diff: dict, tol: float, loss_tol: float) -> None:
    assert diff["loss_rel"] <= loss_tol, diff
    assert diff["actor"] <= tol and diff["critic"] <= tol and diff["gae"] <= 10 * tol, diff


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_update_matches_cleanrl(case):
    check(parity.ppo_parity(case.config, case.env_id), parity.TOL, 1e-4)  # measured: params <= 6e-7


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_update_matches_cleanrl_in_float64(case):
    check(parity.ppo_parity(case.config, case.env_id, dtype=np.float64), TOL64, 1e-10)


def test_cases_cover_every_option_of_the_update():
    configs = [c.config for c in CASES]
    assert {c.env_id for c in CASES} == {"CartPole-v1", "Acrobot-v1"}
    for name in ("clip_vloss", "norm_adv", "anneal_clip", "anneal_lr"):
        assert {getattr(c, name) for c in configs} == {True, False}, name
    assert max(c.num_minibatches for c in configs) > 2 and max(c.update_epochs for c in configs) > 2
    # the lr reaches 0 within the updates in one case (CleanRL's floor-free fraction is floored here)
    assert min(c.anneal_timesteps // c.batch_size for c in configs) < parity.PPO_UPDATES


@pytest.mark.slow
def test_the_parity_check_detects_a_perturbed_lr(monkeypatch):
    """1 % more lr on the torch side parts the parameters by far more than the bound (0.1 %: 1.3e-5)."""
    fraction = ref_ppo.anneal_fraction
    monkeypatch.setattr(ref_ppo, "anneal_fraction", lambda c, i: 1.01 * fraction(c, i))
    case = CASES[0]
    assert parity.ppo_parity(case.config, case.env_id)["actor"] > 10 * parity.TOL


def gae_loop(reward, value, done, next_value, gamma, lam):
    """GAE(λ) by its definition: A_t = sum_k (γλ)^k δ_{t+k} within the episode, done[t] ending it after t."""
    T, N = reward.shape
    adv = np.zeros((T, N))
    for n in range(N):
        for t in range(T):
            total, weight = 0.0, 1.0
            for k in range(t, T):
                v_next = next_value[n] if k == T - 1 else value[k + 1, n]
                delta = reward[k, n] + gamma * v_next * (1.0 - done[k, n]) - value[k, n]
                total += weight * delta
                if done[k, n]:
                    break
                weight *= gamma * lam
            adv[t, n] = total
    return adv, adv + value


def test_gae_of_gymlab_and_of_the_reference_match_a_plain_loop():
    rng = np.random.default_rng(3)
    T, N, gamma, lam = 12, 3, 0.97, 0.9
    reward, value = rng.normal(size=(T, N)), rng.normal(size=(T, N))
    done, next_value = rng.random((T, N)) < 0.25, rng.normal(size=N)
    done[-1, 0] = True  # an episode ending on the last step: next_value unused there
    want_adv, want_ret = gae_loop(reward, value, done, next_value, gamma, lam)
    with jax.enable_x64(True):  # gamma, lambda as arrays, as carry["hp"] holds them (a Python float would be
        # weakly typed: gamma * lambda * (1 - done) is then float32, since done is cast to float32)
        adv, ret = losses.gae(jnp.asarray(reward), jnp.asarray(value), jnp.asarray(done), jnp.asarray(next_value),
                              np.float64(gamma), np.float64(lam))
        np.testing.assert_allclose(np.asarray(adv), want_adv, rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.asarray(ret), want_ret, rtol=0, atol=1e-12)
    d = torch.as_tensor(done, dtype=torch.float64)
    dones = torch.cat([torch.zeros_like(d[:1]), d[:-1]])  # CleanRL's: obs[t] begins an episode
    adv, ret = ref_ppo.gae(torch.as_tensor(reward), torch.as_tensor(value), dones, torch.as_tensor(next_value),
                           d[-1], gamma, lam)
    np.testing.assert_allclose(adv.numpy(), want_adv, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ret.numpy(), want_ret, rtol=0, atol=1e-12)


def test_the_agent_is_cleanrls_layer_init():
    """Orthogonal weights (gain sqrt 2 hidden, 0.01 actor output, 1 critic output), zero biases."""
    torch.manual_seed(0)
    agent = ref_ppo.Agent(Config(), 4, 2)
    for net, out_gain in ((agent.actor, 0.01), (agent.critic, 1.0)):
        for i, layer in enumerate(net.layers):
            w = layer.weight.detach().double()
            gain = out_gain if i == len(net.layers) - 1 else 2**0.5
            small = w @ w.T if w.shape[0] <= w.shape[1] else w.T @ w  # gain^2 I on the smaller side
            np.testing.assert_allclose(small.numpy(), gain**2 * np.eye(min(w.shape)), atol=1e-5)
            assert not layer.bias.detach().any()


SMALL = Config(num_envs=4, num_steps=32, update_epochs=2, num_minibatches=4)


@pytest.mark.slow
def test_train_run_records_the_episodes_in_order_and_is_seeded():
    records, params = reference.train_run("ppo", SMALL, "CartPole-v1", episodes=20, seed=0)
    assert set(records) == {"length", "return", "cum_steps", "loss", "value_mean", "finite", "entropy", "approx_kl",
                            "clip_frac"}
    assert all(v.shape == (20,) for v in records.values())
    assert (records["cum_steps"] % SMALL.num_envs == 0).all() and (np.diff(records["cum_steps"]) >= 0).all()
    assert (records["return"] == records["length"]).all() and records["finite"].all()
    assert params["actor"]["layer_2"]["w"].shape == (64, 2) and params["critic"]["layer_2"]["w"].shape == (64, 1)
    again, _ = reference.train_run("ppo", SMALL, "CartPole-v1", episodes=20, seed=0)
    other, _ = reference.train_run("ppo", SMALL, "CartPole-v1", episodes=20, seed=1)
    for k in records:
        np.testing.assert_array_equal(records[k], again[k], err_msg=k)
    assert not np.array_equal(records["length"], other["length"])


@pytest.mark.slow
def test_bootstrap_on_truncation_changes_only_the_learning(monkeypatch):
    """With a 10-step time limit (every episode truncated) the first rollout's episodes are the same with and
    without bootstrapping, the first update's loss is not: the reward learned from gains gamma V(final obs)."""
    import gymnasium

    monkeypatch.setattr(ref_ppo, "make_envs", lambda env_id, n: gymnasium.vector.SyncVectorEnv(
        [lambda: gymnasium.make(env_id, max_episode_steps=10) for _ in range(n)],
        autoreset_mode=gymnasium.vector.AutoresetMode.SAME_STEP))
    runs = [reference.train_run("ppo", dataclasses.replace(SMALL, bootstrap_on_truncation=b), "CartPole-v1",
                                episodes=8, seed=0)[0] for b in (False, True)]
    first = runs[0]["cum_steps"] <= SMALL.batch_size
    assert first.sum() >= 4 and (runs[0]["length"] == 10).any()
    for key in ("length", "return", "cum_steps", "value_mean"):
        np.testing.assert_array_equal(runs[0][key][first], runs[1][key][first], err_msg=key)
    assert (runs[0]["loss"][first] != runs[1]["loss"][first]).all()
