"""gymlab's envs against Gymnasium's over whole free-running episodes.

The Gymnasium classes must give exactly Gymnasium's observations, rewards and flags. The JAX envs must
match one step at a time from Gymnasium's states (float32 tolerance) and whole episodes in JAX's
float64 mode, run closed-loop by the same policy from Gymnasium's initial state.

XLA contracts a*b + c into fused multiply-adds and divides by constants as multiplications, so JAX's
float64 steps differ from numpy's in the last bit; CartPole's unstable dynamics grow that to 1e-6 after
about 300 steps (e^(4.4/s * 6 s)). Whole float64 episodes are therefore compared closely over their
first FLOAT64_CLOSE_STEPS steps and exactly in their length, rewards and end.
"""

import dataclasses
import math
import warnings

import gymnasium
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gymlab import envs
from gymlab.envs import acrobot, cartpole

THETA_LIMIT = 12 * 2 * math.pi / 360


@dataclasses.dataclass(frozen=True)
class Policy:
    """hi if w·obs + b > 0 else lo; or, with `random`, a seeded uniform action sequence."""

    name: str
    w: tuple = (0.0,)
    b: float = 0.0
    hi: int = 1
    lo: int = 0
    random: bool = False

    def sequence(self, seed, num_actions, length):
        return np.random.default_rng(seed).integers(num_actions, size=length)

    def numpy(self, obs, t, seq):
        if self.random:
            return int(seq[t])
        return self.hi if float(np.dot(self.w, obs.astype(np.float64))) + self.b > 0 else self.lo

    def jax(self, obs, t, seq):
        if self.random:
            return seq[t]
        value = jnp.dot(jnp.asarray(self.w), obs.astype(jnp.float64)) + self.b
        return jnp.where(value > 0, self.hi, self.lo)


CARTPOLE_POLICIES = [
    Policy("random", random=True),  # pole angle / cart position
    Policy("push_right", w=(0, 0, 0, 0), b=1.0),  # pole angle
    Policy("balance", w=(0.5, 1.0, 10.0, 2.0)),  # time limit
    Policy("drift", w=(0.5, 1.0, 10.0, 2.0), b=-2.0),  # cart position
]
ACROBOT_POLICIES = [
    Policy("random", random=True),  # time limit
    Policy("pump", w=(0, 0, 0, 0, -1.0, 0), hi=2),  # the goal
]
CASES = [
    ("CartPole-v0", CARTPOLE_POLICIES),
    ("CartPole-v1", CARTPOLE_POLICIES),
    ("Acrobot-v1", ACROBOT_POLICIES),
]
SEEDS = range(6)
FLOAT64_CLOSE_STEPS = 250


def make(env_id, **kwargs):
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", ".*is out of date", DeprecationWarning)
        return gymnasium.make(env_id, **kwargs)


def run_episode(env, policy, seed):
    """One whole episode: initial state and per-step (state, action, obs, reward, terminated, truncated)."""
    obs, _ = env.reset(seed=seed)
    seq = policy.sequence(seed, env.action_space.n, 1000)
    steps = {k: [] for k in ("state", "action", "obs", "reward", "terminated", "truncated")}
    first = (obs, env.unwrapped.state.astype(np.float64))
    for t in range(1000):
        steps["state"].append(env.unwrapped.state.astype(np.float64))
        action = policy.numpy(obs, t, seq)
        obs, reward, terminated, truncated, _ = env.step(action)
        for key, value in zip(steps, (None, action, obs, reward, terminated, truncated)):
            if value is not None:
                steps[key].append(value)
        if terminated or truncated:
            break
    return first, {k: np.array(v) for k, v in steps.items()}


def end_kind(env_id, episode):
    """How the episode ended: "x", "theta", "goal" or "time"."""
    if episode["truncated"][-1] and not episode["terminated"][-1]:
        return "time"
    if env_id == "Acrobot-v1":
        return "goal"
    x, theta = episode["obs"][-1][[0, 2]]
    return "x" if abs(x) > 2.4 else "theta"


@pytest.fixture(scope="module")
def episodes():
    """Gymnasium's own episodes for every (env, policy, seed), collected once."""
    out = {}
    for env_id, policies in CASES:
        env = make(env_id)
        for policy in policies:
            for seed in SEEDS:
                out[env_id, policy, seed] = run_episode(env, policy, seed)
    return out


@pytest.mark.parametrize("env_id, policies", CASES, ids=[c[0] for c in CASES])
def test_gymnasium_class_gives_gymnasiums_episodes_exactly(env_id, policies, episodes):
    ours = make(f"gymlab/{env_id}")
    kinds = set()
    for policy in policies:
        for seed in SEEDS:
            (obs0, _), theirs = episodes[env_id, policy, seed]
            (our_obs0, _), mine = run_episode(ours, policy, seed)
            np.testing.assert_array_equal(our_obs0, obs0)
            assert mine["obs"].dtype == np.float32
            for key in theirs:
                np.testing.assert_array_equal(mine[key], theirs[key], err_msg=f"{policy.name} {seed} {key}")
            kinds.add(end_kind(env_id, theirs))
    expected = {"goal", "time"} if env_id == "Acrobot-v1" else {"x", "theta", "time"}
    assert kinds == expected
    if env_id == "CartPole-v0":
        lengths = [len(episodes[env_id, CARTPOLE_POLICIES[2], s][1]["obs"]) for s in SEEDS]
        assert lengths == [200] * len(SEEDS)


@pytest.mark.parametrize(
    "env_id, ours_kwargs, set_theirs",
    [
        ("CartPole-v1", {"kinematics_integrator": "semi-implicit"}, ("kinematics_integrator", "semi-implicit")),
        ("Acrobot-v1", {"torque_noise_max": 0.3}, ("torque_noise_max", 0.3)),
    ],
)
def test_options_match_gymnasiums(env_id, ours_kwargs, set_theirs):
    theirs = make(env_id)
    setattr(theirs.unwrapped, *set_theirs)
    ours = make(f"gymlab/{env_id}", **ours_kwargs)
    policy = Policy("random", random=True)
    for seed in range(3):
        expected, got = run_episode(theirs, policy, seed)[1], run_episode(ours, policy, seed)[1]
        for key in expected:
            np.testing.assert_array_equal(got[key], expected[key])
    plain = run_episode(make(f"gymlab/{env_id}"), policy, 0)[1]
    assert not np.array_equal(plain["obs"][:20], run_episode(ours, policy, 0)[1]["obs"][:20])


def jax_state(env_id, components, dtype):
    """A JAX EnvState (time 0) holding Gymnasium's state components."""
    cls = acrobot.EnvState if env_id == "Acrobot-v1" else cartpole.EnvState
    comps = jnp.asarray(np.asarray(components), dtype)
    return cls(*jnp.moveaxis(comps, -1, 0), jnp.zeros(comps.shape[:-1], jnp.int32))


@pytest.mark.parametrize("env_id, policies", CASES, ids=[c[0] for c in CASES])
def test_jax_env_matches_one_step_from_synced_states(env_id, policies, episodes):
    env, params = envs.make(env_id)
    batch = [episodes[env_id, p, s][1] for p in policies for s in SEEDS]
    states = np.concatenate([e["state"] for e in batch])
    actions = np.concatenate([e["action"] for e in batch])
    obs = np.concatenate([e["obs"] for e in batch])
    terminated = np.concatenate([e["terminated"] for e in batch])
    step = jax.jit(jax.vmap(lambda s, a: env.step_env(jax.random.key(0), s, a, params)))
    got_obs, _, reward, got_term, _, _ = step(jax_state(env_id, states, jnp.float32), jnp.asarray(actions))
    assert got_obs.dtype == jnp.float32
    np.testing.assert_allclose(np.asarray(got_obs), obs, rtol=2e-5, atol=2e-5)
    # Flags agree except where float32 rounding can decide a threshold.
    if env_id == "Acrobot-v1":
        height = -obs[:, 0] - (obs[:, 0] * obs[:, 2] - obs[:, 1] * obs[:, 3])
        clear = np.abs(height - 1.0) > 1e-4
    else:
        clear = (np.abs(np.abs(obs[:, 0]) - 2.4) > 1e-4) & (np.abs(np.abs(obs[:, 2]) - THETA_LIMIT) > 1e-4)
    np.testing.assert_array_equal(np.asarray(got_term)[clear], terminated[clear])
    expected_reward = np.where(terminated, 0.0, -1.0) if env_id == "Acrobot-v1" else np.ones(len(obs))
    np.testing.assert_array_equal(np.asarray(reward)[clear], expected_reward[clear])


@pytest.mark.slow
@pytest.mark.parametrize("env_id, policies", CASES, ids=[c[0] for c in CASES])
def test_jax_env_matches_whole_episodes_in_float64(env_id, policies, episodes):
    env, params = envs.make(env_id)
    with jax.enable_x64(True):
        for policy in policies:

            @jax.jit
            def run(state, seq):
                def body(carry, t):
                    obs, state = carry
                    action = policy.jax(obs, t, seq)
                    out = env.step_env(jax.random.key(0), state, action, params)
                    obs, state, reward, term, trunc, _ = out
                    return (obs, state), (obs, reward, term, trunc)

                obs = (acrobot if env_id == "Acrobot-v1" else cartpole).observation(state)
                return jax.lax.scan(body, (obs, state), jnp.arange(params.max_steps_in_episode))[1]

            for seed in SEEDS:
                (_, start), theirs = episodes[env_id, policy, seed]
                seq = jnp.asarray(policy.sequence(seed, env.num_actions, 1000))
                state = jax_state(env_id, start, jnp.float64)
                assert jax.tree.leaves(state)[0].dtype == jnp.float64
                obs, reward, term, trunc = (np.asarray(a)[: len(theirs["obs"])] for a in run(state, seq))
                close = slice(0, FLOAT64_CLOSE_STEPS)
                np.testing.assert_allclose(obs[close], theirs["obs"][close], rtol=1e-6, atol=1e-6)
                np.testing.assert_array_equal(reward, theirs["reward"])
                np.testing.assert_array_equal(term, theirs["terminated"])
                # gymlab keeps truncated apart: never True together with terminated.
                np.testing.assert_array_equal(trunc, theirs["truncated"] & ~theirs["terminated"])
