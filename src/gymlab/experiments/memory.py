"""How much memory an experiment needs, estimated before it runs, and the refusal of what cannot fit.

Per run: the network parameters with their target copy, gradients and optimizer state; DQN's replay
memory; REINFORCE's episode buffers; the activations of one update; twice over, since a chunk's input
and output carries are alive together. Then x runs, plus the records of every episode (device, host
and the final DataFrame) and a fixed allowance for Python, JAX and XLA. All float32, as trained.
"""

from __future__ import annotations

import os

from gymlab.configs.experiment import ExperimentConfig
from gymlab.errors import ExperimentError

RUNTIME_BYTES = 256 * 2**20  # Python, JAX and XLA themselves
RECORD_BYTES = 3 * 9 * 8  # one episode's row: 9 columns, at most 8 bytes each, in ~3 copies
_OPTIMIZER_COPIES = {"sgd": 0, "adam": 2, "adamw": 2}  # + 1 with amsgrad


def estimate(exp_config: ExperimentConfig, obs_dim: int, num_actions: int, max_steps: int) -> dict[str, int]:
    """Bytes by part ("replay memory", "parameters and optimizer state", "records", ...) and "total"."""
    agent, runs, dqn = exp_config.agent, exp_config.runs, exp_config.algo == "dqn"
    hidden = tuple(getattr(agent, "hidden", ()))
    net = _mlp_floats((obs_dim, *hidden, num_actions))
    opt = _OPTIMIZER_COPIES.get(getattr(agent, "optimizer", "adam"), 2) + bool(getattr(agent, "amsgrad", False))
    if dqn:  # online and target nets, one optimizer, sampled mini-batches
        params = net * (2 + 1 + opt)
        replay = agent.memory_size * (2 * obs_dim * 4 + 4 + 4 + 2)
        activations = agent.batch_size * sum(hidden) * 4 * 4
    else:  # REINFORCE (and any episodic algorithm): policy and value nets, one episode at a time
        params = (net + _mlp_floats((obs_dim, *hidden, 1))) * (1 + 1 + opt)
        replay = max_steps * (obs_dim * 4 + 12)
        activations = max_steps * sum(hidden) * 4 * 2 * 2
    per_run = 2 * (params * 4 + replay + activations)
    parts = {
        "replay memory" if dqn else "episode buffers": 2 * replay * runs,
        "parameters and optimizer state": 2 * params * 4 * runs,
        "activations": 2 * activations * runs,
        "records": exp_config.episodes * runs * RECORD_BYTES,
        "runtime": RUNTIME_BYTES,
    }
    parts["total"] = per_run * runs + parts["records"] + RUNTIME_BYTES
    return parts


def available_bytes() -> int | None:
    """Memory the machine can give now (MemAvailable of /proc/meminfo, else free pages); None if unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, OSError, ValueError):
        return None


def check_fits(exp_config: ExperimentConfig) -> None:
    """ExperimentError naming the estimate and what is available when `exp_config` cannot fit in memory."""
    obs_dim, num_actions, max_steps = _env_sizes(exp_config.env)
    parts = estimate(exp_config, obs_dim, num_actions, max_steps)
    have = available_bytes()
    if have is None or parts["total"] <= have:
        return
    shares = sorted((k for k in parts if k not in ("total", "runtime") and parts[k] >= parts["total"] / 20),
                    key=parts.get, reverse=True)
    detail = ", ".join(f"{k} {_gb(parts[k])}" for k in shares)
    raise ExperimentError(
        f"this experiment needs about {_gb(parts['total'])} of memory ({detail}; {exp_config.runs} runs) but "
        f"{_gb(have)} is available; lower memory_size, hidden, batch_size, runs or episodes")


def _mlp_floats(sizes: tuple[int, ...]) -> int:
    """Weights and biases of an MLP with layer widths `sizes`."""
    return sum((a + 1) * b for a, b in zip(sizes[:-1], sizes[1:]))


def _env_sizes(env_id: str) -> tuple[int, int, int]:
    """(observation size, number of actions, time limit) of `env_id`, from its Gymnasium class (no JAX)."""
    import importlib
    import warnings

    from gymlab.envs.registry import GYMNASIUM_ENTRY_POINTS
    from gymlab.envs.specs import GYMNASIUM_PREFIX, get_spec

    spec = get_spec(env_id)
    if env_id in GYMNASIUM_ENTRY_POINTS:
        module, cls = GYMNASIUM_ENTRY_POINTS[env_id].split(":")
        env = getattr(importlib.import_module(module), cls)()
    else:
        import gymnasium

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            env = gymnasium.make(env_id.removeprefix(GYMNASIUM_PREFIX))
    try:
        obs_dim = int(env.observation_space.shape[0]) if env.observation_space.shape else 1
        num_actions = int(getattr(env.action_space, "n", 1))
    finally:
        env.close()
    return obs_dim, num_actions, spec.max_episode_steps


def _gb(n: int) -> str:
    return f"{n / 1e9:.1f} GB" if n >= 1e8 else f"{n / 1e6:.1f} MB"
