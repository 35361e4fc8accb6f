"""gymlab's DQN update against the PyTorch tutorial's optimize_model + soft update: the same initial
weights and the same 200 mini-batches give the same online and target parameters (within 1e-5), for
both envs' widths, AMSGrad on and off, and every gradient clipping mode (the cases and the comparison:
gymlab.faithfulness.parity, which the reproduction's faithfulness record also measures)."""

from __future__ import annotations

import dataclasses

import pytest

from gymlab.agents.dqn import loop as dqn
from gymlab.configs.presets import get_preset
from gymlab.faithfulness import parity
from gymlab.reference import dqn as ref_dqn

CASES = parity.dqn_cases()


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES, ids=[f"{c.env_id}-{c.label}" for c in CASES])
def test_update_matches_the_tutorial(case, request):
    if case.note:
        request.applymarker(pytest.mark.xfail(reason=case.note, strict=False))
    diff = parity.dqn_parity(case.config, case.env_id)
    assert diff["loss_rel"] <= 1e-4, diff
    assert diff["online"] <= parity.TOL and diff["target"] <= parity.TOL, diff


def test_every_option_is_a_case():
    """Both widths x AMSGrad on/off x each clipping mode, plus Adam and SGD."""
    seen = {(c.env_id, c.config.optimizer, c.config.amsgrad, c.config.grad_clip) for c in CASES}
    assert {(e, "adamw", a, clip) for e in ("CartPole-v0", "Acrobot-v1") for a in (True, False)
            for clip in ("value", "norm", "none")} <= seen
    assert {("CartPole-v0", "adam"), ("CartPole-v0", "sgd")} <= {(e, o) for e, o, _, _ in seen}


def test_the_study_widths_are_tested():
    """The parity cases above use the study's networks: 4-64-64-2 and 6-128-128-3."""
    assert dqn.DQNTrainer(get_preset("dqn", "CartPole-v0"), "CartPole-v0").sizes == (4, 64, 64, 2)
    assert dqn.DQNTrainer(get_preset("dqn", "Acrobot-v1"), "Acrobot-v1").sizes == (6, 128, 128, 3)


@pytest.mark.parametrize("name,value", [("double_q", True), ("lr_decay_updates", 1000), ("loss", "mse"),
                                        ("sample_replacement", True)])
def test_unsupported_options_are_refused(name, value):
    config = dataclasses.replace(get_preset("dqn", "CartPole-v0"), **{name: value})
    with pytest.raises(ValueError, match=f"does not support {name}"):
        ref_dqn.Agent(config, 4, 2)
