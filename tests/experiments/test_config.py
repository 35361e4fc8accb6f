"""Config resolution: precedence, coercion to the Config field types, and one-line errors."""

from __future__ import annotations

import pytest

from gymlab.configs.experiment import ExperimentConfig, compile_group, config_differences, parse_set, resolve_config
from gymlab.errors import GymlabError


def test_defaults_and_the_resolved_shape(fake):
    typed = resolve_config("fake", "CartPole-v0")
    assert isinstance(typed, ExperimentConfig) and typed.agent.hidden == (4,) and typed.runs == 20
    cfg = typed.to_dict()
    assert list(cfg) == ["algo", "env", "preset", "runs", "episodes", "seed", "chunk_episodes", "agent"]
    assert cfg["agent"] == {"lr": 0.1, "epsilon": 0.5, "hidden": [4], "mode": "a", "greedy": True}
    assert cfg["preset"] == "default"
    assert ExperimentConfig.from_dict(cfg) == typed


def test_precedence_preset_then_file_then_set(fake, tmp_path):
    file = tmp_path / "c.yaml"
    file.write_text("preset: fast\nepisodes: 20\nagent:\n  lr: 0.25\n  epsilon: 0.1\n")
    cfg = resolve_config("fake", "CartPole-v0", config_file=file, overrides=[("epsilon", "0.9")]).to_dict()
    assert cfg["preset"] == "fast"
    assert cfg["episodes"] == 20  # file over preset
    assert cfg["agent"]["lr"] == 0.25  # file over preset
    assert cfg["agent"]["epsilon"] == 0.9  # --set over file
    cfg = resolve_config("fake", "CartPole-v0", preset="fast")
    assert (cfg.episodes, cfg.agent.lr) == (8, 0.5)


def test_a_saved_config_file_resolves_to_itself(fake, tmp_path):
    from gymlab.store.files import write_yaml

    cfg = resolve_config("fake", "CartPole-v0", overrides=[("hidden", "8,8"), ("runs", "3")])
    write_yaml(tmp_path / "config.yaml", cfg.to_dict())
    assert resolve_config("fake", "CartPole-v0", config_file=tmp_path / "config.yaml") == cfg


@pytest.mark.parametrize(("key", "value", "expected"), [
    ("lr", "1e-3", 0.001), ("agent.lr", "2", 2.0), ("hidden", "8, 16", [8, 16]), ("greedy", "false", False),
    ("hidden", 16, [16]), ("mode", "b", "b"), ("runs", "1e1", 10), ("seed", "7", 7),
])
def test_values_are_coerced_to_the_field_types(fake, key, value, expected):
    cfg = resolve_config("fake", "CartPole-v0", overrides=[(key, value)]).to_dict()
    name = key.removeprefix("agent.")
    assert (cfg["agent"].get(name) if name in cfg["agent"] else cfg[name]) == expected


@pytest.mark.parametrize(("overrides", "message"), [
    ([("episode", "3")], "did you mean 'episodes'"),
    ([("zzz", "3")], "known keys: runs"),
    ([("epsilonn", "1")], "did you mean 'epsilon'"),
    ([("lr", "abc")], "expects a number, got 'abc'"),
    ([("runs", "2.5")], "whole number"),
    ([("greedy", "maybe")], "true or false"),
    ([("lr", "-1")], "lr must be > 0"),
    ([("epsilon", "1.5")], "epsilon must be in [0, 1]"),
    ([("runs", "0")], "runs must be >= 1"),
    ([("episodes", "-3")], "episodes must be >= 1"),
    ([("mode", "c")], "mode must be one of"),
])
def test_bad_values_raise_one_line_errors(fake, overrides, message):
    with pytest.raises((GymlabError, ValueError)) as info:
        resolve_config("fake", "CartPole-v0", overrides=overrides)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_unknown_algorithm_environment_and_preset(fake):
    with pytest.raises(ValueError, match="unknown algorithm"):
        resolve_config("sac", "CartPole-v0")
    with pytest.raises(ValueError, match="unknown environment"):
        resolve_config("fake", "MountainCar-v0")
    with pytest.raises(ValueError, match="unknown preset"):
        resolve_config("fake", "CartPole-v0", preset="nope")


def test_config_file_problems(fake, tmp_path):
    with pytest.raises(GymlabError, match="config file not found"):
        resolve_config("fake", "CartPole-v0", config_file=tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("agent: [1,\n  lr: 2\n")
    with pytest.raises(GymlabError, match=r"malformed YAML in .*bad.yaml at line"):
        resolve_config("fake", "CartPole-v0", config_file=bad)
    bad.write_text("- 1\n- 2\n")
    with pytest.raises(GymlabError, match="must hold a mapping"):
        resolve_config("fake", "CartPole-v0", config_file=bad)
    bad.write_text("algo: dqn\n")
    with pytest.raises(GymlabError, match="is for algo 'dqn', not 'fake'"):
        resolve_config("fake", "CartPole-v0", config_file=bad)


def test_parse_set_and_differences():
    assert parse_set(["lr=1e-3", " runs = 4 "]) == [("lr", "1e-3"), ("runs", "4")]
    with pytest.raises(ValueError, match="key=value"):
        parse_set(["lr"])
    a = {"runs": 2, "agent": {"lr": 0.1, "hidden": [4]}}
    assert config_differences(a, {"runs": 2, "agent": {"lr": 0.1, "hidden": (4,)}}) == []
    assert config_differences(a, {"runs": 3, "agent": {"lr": 0.2, "hidden": [4]}}) == ["agent.lr", "runs"]


@pytest.mark.parametrize(("algo", "env", "key", "value"), [
    ("reinforce", "Acrobot-v1", "lr_policy", "1e300"), ("dqn", "CartPole-v0", "grad_clip_max", "-1e39"),
    ("dqn", "CartPole-v0", "memory_size", "3000000000"), ("reinforce", "CartPole-v0", "hidden", "[4, 5000000000]"),
])
def test_values_the_compiled_program_cannot_hold_are_refused(algo, env, key, value):
    """The check is on the value the program sees: 1e300 is a finite Python float but inf in float32."""
    with pytest.raises(ValueError) as info:
        resolve_config(algo, env, overrides=[(key, value)])
    assert key in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize("algo", ["dqn", "reinforce"])
def test_traced_fields_are_exactly_the_float_fields(algo):
    """Which fields are data is marked on each field; 0.2.1 traced every float field (same bits)."""
    import dataclasses
    import typing

    from gymlab import agents

    config_cls = agents.get(algo).Config
    hints = typing.get_type_hints(config_cls)
    floats = {f.name for f in dataclasses.fields(config_cls) if hints[f.name] is float}
    assert set(resolve_config(algo, "CartPole-v0").traced_fields) == floats and floats


def test_the_compile_group_is_the_static_part_only():
    a = resolve_config("dqn", "CartPole-v0", overrides=[("runs", "3"), ("seed", "1")])
    b = resolve_config("dqn", "CartPole-v0", overrides=[("runs", "5"), ("lr", "0.123"), ("gamma", "0.9")])
    c = resolve_config("dqn", "CartPole-v0", overrides=[("hidden", "[32]")])
    assert compile_group(a) == compile_group(b) != compile_group(c)
    assert compile_group(a) != compile_group(a.replace(env="Acrobot-v1"))
