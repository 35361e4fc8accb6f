"""Configs: frozen, every field documented, one-line validation errors naming the field; agents.get."""

import dataclasses
import re
from pathlib import Path

import pytest
import yaml

from gymlab import agents
from gymlab.configs import presets

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("name", agents.ALGORITHMS)
def test_every_field_has_help_and_config_is_frozen(name):
    cfg = agents.get(name).Config()
    for f in dataclasses.fields(cfg):
        assert f.metadata.get("help"), f.name
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.gamma = 0.5


@pytest.mark.parametrize(
    "name, field, value, message",
    [
        ("dqn", "lr", -0.001, "lr must be > 0, got -0.001"),
        ("dqn", "eps_start", 1.5, "eps_start must be in [0, 1], got 1.5"),
        ("dqn", "eps_end", -0.1, "eps_end must be in [0, 1]"),
        ("dqn", "batch_size", 20_000, "batch_size must be <= memory_size (10000), got 20000"),
        ("dqn", "tau", 0.0, "tau must be in (0, 1], got 0.0"),
        ("dqn", "tau", 1.5, "tau must be in (0, 1]"),
        ("dqn", "gamma", 1.01, "gamma must be in [0, 1]"),
        ("dqn", "loss", "l1", "loss must be one of huber, mse"),
        ("dqn", "hidden", (64, 0), "hidden must be a non-empty tuple of positive ints"),
        ("reinforce", "lr_policy", 0.0, "lr_policy must be > 0"),
        ("reinforce", "lr_value", -1e-3, "lr_value must be > 0"),
        ("reinforce", "optimizer", "rmsprop", "optimizer must be one of adam, sgd"),
    ],
)
def test_validation_names_the_field(name, field, value, message):
    with pytest.raises(ValueError) as err:
        agents.get(name).Config(**{field: value})
    assert message in str(err.value)
    assert "\n" not in str(err.value)


def test_get_unknown_algorithm_lists_known():
    with pytest.raises(ValueError, match="unknown algorithm 'foo'; known: dqn, reinforce"):
        agents.get("foo")


def test_run_key_is_raw_and_depends_on_seed_and_index_only():
    k = agents.run_key(3, 7)
    assert k.dtype == "uint32" and k.shape == (2,)
    assert (agents.run_key(3, 7) == k).all()
    assert not (agents.run_key(3, 8) == k).all() and not (agents.run_key(4, 7) == k).all()


def test_study_presets_are_the_studys_values():
    r_cp = presets.get_preset("reinforce", "CartPole-v0")
    assert (r_cp.gamma, r_cp.lr_policy, r_cp.lr_value) == (1.0, 1e-3, 1e-3)
    r_ac = presets.get_preset("reinforce", "Acrobot-v1", "study")
    assert (r_ac.lr_policy, r_ac.lr_value) == (8e-4, 8e-4)
    for env_id, hidden in (("CartPole-v0", (64, 64)), ("Acrobot-v1", (128, 128))):
        d = presets.get_preset("dqn", env_id, "study")
        assert (d.gamma, d.lr, d.batch_size, d.tau, d.memory_size, d.hidden) == (1.0, 1e-4, 128, 0.005, 10_000, hidden)
        assert (d.eps_start, d.eps_decay, d.eps_end, d.eps_schedule) == (0.9, 0.999, 0.05, "exponential")
        assert (d.optimizer, d.amsgrad, d.loss, d.grad_clip, d.grad_clip_max) == (
            "adamw", True, "huber", "value", 100.0
        )


def test_preset_listing_has_a_source_for_every_value():
    rows = presets.list_presets()
    assert {(r["algo"], r["env"], r["preset"]) for r in rows} >= {
        ("reinforce", "CartPole-v0", "study"), ("dqn", "CartPole-v0", "tuned"), ("dqn", "Acrobot-v1", "study")
    }
    for row in rows:
        assert set(row["values"]) == set(row["sources"])
        assert all(row["sources"].values())
        if row["preset"] == "tuned":
            assert any("gymlab train" in s and "--preset tuned --runs 20" in s for s in row["sources"].values())
    with pytest.raises(ValueError, match="no preset 'best' for dqn on CartPole-v0; known:"):
        presets.get_preset("dqn", "CartPole-v0", "best")


@pytest.mark.parametrize("algo", ["reinforce", "dqn"])
def test_an_env_without_presets_trains_with_the_config_defaults_unless_one_is_named(algo):
    from gymlab.configs.experiment import resolve_config

    cfg = resolve_config(algo, "CartPole-v1")  # compiled, but the study has no CartPole-v1
    assert cfg.preset == "default" and cfg.agent == agents.get(algo).Config()
    assert resolve_config(algo, "CartPole-v0").preset == "study"
    with pytest.raises(ValueError, match=f"no presets for {algo} on CartPole-v1"):
        resolve_config(algo, "CartPole-v1", preset="study")


@pytest.mark.parametrize("algo, env", [("dqn", "CartPole-v1"), ("ppo", "CartPole-v1"), ("ppo", "Acrobot-v1")])
def test_the_default_name_resolves_again_as_config_yaml_and_sweep_cells_pass_it(algo, env):
    from gymlab.configs.experiment import resolve_config

    cfg = resolve_config(algo, env, overrides=[("gamma", "0.9")])
    again = resolve_config(algo, env, preset=cfg.preset, overrides=[("gamma", "0.9")])
    assert cfg.preset == again.preset == "default" and again.agent == cfg.agent


def test_ppo_has_no_study_preset_trains_with_cleanrls_defaults_and_names_its_own():
    from gymlab.configs.experiment import resolve_config

    assert resolve_config("ppo", "CartPole-v0").agent == agents.get("ppo").Config()  # CleanRL's Args
    assert presets.get_preset("ppo", "CartPole-v0", "cleanrl") == agents.get("ppo").Config()
    zoo = resolve_config("ppo", "CartPole-v1", preset="zoo")
    assert (zoo.agent.num_envs, zoo.agent.num_steps, zoo.agent.update_epochs, zoo.episodes) == (8, 32, 20, 600)
    with pytest.raises(ValueError, match="no preset 'study' for ppo on CartPole-v1; known:"):
        resolve_config("ppo", "CartPole-v1", preset="study")
    rows = {(r["env"], r["preset"]): r for r in presets.list_presets() if r["algo"] == "ppo"}
    assert set(rows) == {("CartPole-v0", "cleanrl"), ("CartPole-v1", "cleanrl"), ("Acrobot-v1", "cleanrl"),
                         ("CartPole-v1", "zoo"), ("Acrobot-v1", "zoo")}
    assert "rl-baselines3-zoo" in rows["CartPole-v1", "zoo"]["sources"]["gae_lambda"]


def test_tuned_presets_carry_their_episode_budget_and_name_their_search():
    from gymlab.configs.experiment import resolve_config

    rows = [r for r in presets.list_presets() if r["preset"] == "tuned"]
    assert {(r["algo"], r["env"]) for r in rows} == {(a, e) for a in ("reinforce", "dqn")
                                                    for e in ("CartPole-v0", "Acrobot-v1")}
    for row in rows:
        budget = row["experiment"]["episodes"]
        assert "docs/tuning.md" in row["experiment_sources"]["episodes"]
        assert resolve_config(row["algo"], row["env"], preset="tuned").episodes == budget
        assert resolve_config(row["algo"], row["env"], preset="tuned", overrides=[("episodes", "7")]).episodes == 7
        study = presets.get_preset(row["algo"], row["env"], "study")
        changed = [k for k, v in row["values"].items() if getattr(study, k) != v]
        assert changed and all("docs/tuning.md" in row["sources"][k] for k in changed)
        for source in row["sources"].values():  # every search named is a spec file that loads
            for name in re.findall(r"docs/tuning/[\w.-]+\.yaml", source):
                assert yaml.safe_load((ROOT / name).read_text())["runs"] > 0, name
    assert presets.get_preset("reinforce", "Acrobot-v1", "tuned").entropy_coef > 0
    acrobot = next(r for r in rows if (r["algo"], r["env"]) == ("reinforce", "Acrobot-v1"))
    assert "reinforce-Acrobot-v1-entropy.yaml" in acrobot["sources"]["entropy_coef"]
    assert "reinforce-Acrobot-v1.yaml" in acrobot["sources"]["lr_policy"]
    assert resolve_config("dqn", "CartPole-v0").episodes == 1000  # the study preset keeps the defaults


def test_the_loss_follow_up_cells_are_the_tuned_dqn_preset_and_its_huber_variant():
    """docs/tuning.md ran the cells of docs/tuning/dqn-CartPole-v0-loss.yaml as `gymlab train dqn CartPole-v0
    --preset tuned --runs 20 --seed 9090 [--set loss=huber]`: the same configs, so the same bits."""
    from gymlab.configs.experiment import resolve_config
    from gymlab.sweeps import spec as sweep_spec

    request = sweep_spec.SweepRequest("dqn", "CartPole-v0")
    spec = sweep_spec.resolve_spec(sweep_spec.load_spec_file(ROOT / "docs/tuning/dqn-CartPole-v0-loss.yaml", request))
    base = sweep_spec.spec_base(spec)
    assert sorted(c["values"]["loss"] for c in spec["cells"]) == ["huber", "mse"]
    for cell in spec["cells"]:
        cfg = sweep_spec.cell_config(base, cell["values"])
        tuned = resolve_config("dqn", "CartPole-v0", preset="tuned",
                               overrides=[("runs", 20), ("seed", 9090), ("loss", cell["values"]["loss"])])
        assert cfg.agent == tuned.agent
        assert (cfg.runs, cfg.episodes, cfg.seed, cfg.chunk_episodes) == (
            tuned.runs, tuned.episodes, tuned.seed, tuned.chunk_episodes)
    assert presets.get_preset("dqn", "CartPole-v0", "tuned").loss == "mse"
