"""gymlab's REINFORCE update against the PyTorch reference's: the same initial weights and the same 200
episodes give the same policy and value parameters (within 1e-5), for both envs' widths, Adam and SGD,
the gamma^t factor on and off, and an entropy bonus (the cases and the comparison: gymlab.faithfulness.parity)."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest

from gymlab.faithfulness import parity
from gymlab.reference import reinforce as ref_reinforce

CASES = parity.reinforce_cases()


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES, ids=[f"{c.env_id}-{c.label}" for c in CASES])
def test_update_matches_the_reference(case):
    diff = parity.reinforce_parity(case.config, case.env_id, case.reward)
    assert diff["loss_rel"] <= 1e-3, diff
    assert diff["policy"] <= parity.TOL and diff["value"] <= parity.TOL, diff


def test_every_option_is_a_case():
    """Adam (the study preset) and SGD on both envs, the gamma^t factor on and off, an entropy bonus."""
    seen = {(c.env_id, c.config.optimizer) for c in CASES}
    assert seen == {(e, o) for e in ("CartPole-v0", "Acrobot-v1") for o in ("adam", "sgd")}
    assert {c.config.discount_policy_gradient for c in CASES if c.config.gamma < 1} == {True, False}
    assert any(c.config.entropy_coef > 0 for c in CASES)


def test_discounted_returns_match_gymlab():
    from gymlab.agents.reinforce import losses

    rewards = np.random.default_rng(1).normal(size=50).astype(np.float32)
    ours = losses.discounted_returns(jnp.asarray(rewards), jnp.ones(50, bool), 0.97)
    # not bit-equal: XLA fuses r + gamma * g into one multiply-add
    np.testing.assert_allclose(np.asarray(ours), ref_reinforce.discounted_returns(rewards, 0.97), rtol=1e-5, atol=1e-6)
