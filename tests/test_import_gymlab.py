"""`import gymlab` registers the Gymnasium envs without JAX, and other RL libraries train on them.

Each check runs in a fresh interpreter, since this test process has imported JAX long ago.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest


def fresh(code: str, timeout: float = 120) -> dict:
    """The JSON a fresh `python -c code` prints on its last line."""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout)
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_import_gymlab_registers_the_envs_without_jax():
    got = fresh(
        "import sys, json, gymlab\n"
        "before = 'gymnasium' in sys.modules\n"
        "import gymnasium\n"
        "gymnasium.register_envs(gymlab)\n"
        "ids = sorted(i for i in gymnasium.registry if i.startswith('gymlab/'))\n"
        "env = gymnasium.make('gymlab/Acrobot-v1'); env.reset(seed=0); env.step(1)\n"
        "print(json.dumps({'ids': ids, 'gymnasium_before': before, 'jax': 'jax' in sys.modules,\n"
        "                  'limit': gymnasium.spec('gymlab/CartPole-v0').max_episode_steps}))")
    assert got["ids"] == ["gymlab/Acrobot-v1", "gymlab/CartPole-v0", "gymlab/CartPole-v1"]
    assert got["jax"] is False and got["gymnasium_before"] is False and got["limit"] == 200


def test_gymnasium_imported_first_then_gymlab_also_registers():
    got = fresh("import json, gymnasium, gymlab; print(json.dumps('gymlab/CartPole-v1' in gymnasium.registry))")
    assert got is True


SB3 = """
import json, sys, warnings
import gymlab  # the only gymlab import: it must be enough for gymnasium.make("gymlab/...")
import gymnasium, torch
from stable_baselines3 import DQN, PPO
from stable_baselines3.common.monitor import Monitor

warnings.filterwarnings("ignore")
torch.set_num_threads(1)
ALGOS = {
    "ppo": (PPO, dict(n_steps=256, batch_size=64, n_epochs=2)),
    "dqn": (DQN, dict(learning_starts=300, buffer_size=5000, train_freq=1, target_update_interval=200,
                      exploration_fraction=0.3)),
}

def episodes(env_id, algo):
    cls, kwargs = ALGOS[algo]
    env = Monitor(gymnasium.make(env_id))
    model = cls("MlpPolicy", env, seed=3, device="cpu", policy_kwargs=dict(net_arch=[32, 32]), **kwargs)
    model.learn(total_timesteps=STEPS)
    return {"lengths": env.get_episode_lengths(), "returns": env.get_episode_rewards()}

out = {algo: {env_id: episodes(env_id, algo) for env_id in ("gymlab/CartPole-v0", "CartPole-v0")} for algo in ALGOS}
out["jax"] = "jax" in sys.modules
print(json.dumps(out))
"""


@pytest.mark.slow
def test_stable_baselines3_sees_exactly_gymnasiums_episodes():
    pytest.importorskip("stable_baselines3")
    got = fresh("STEPS = 2000\n" + SB3, timeout=300)
    assert got.pop("jax") is False
    for algo, sides in got.items():
        ours, theirs = sides["gymlab/CartPole-v0"], sides["CartPole-v0"]
        assert len(ours["lengths"]) >= 15, (algo, ours)  # enough episodes for a difference to show
        assert ours == theirs, algo
        assert len(set(ours["lengths"])) > 1, algo
