"""A sweep's inputs resolved before anything trains: successive halving picks a chunk that divides its
rung budgets when none is given (a given one that does not is refused), and the Python API refuses a
grid or space that is not a mapping in one line."""

from __future__ import annotations

import pytest
from sweep_helpers import assert_refused

import gymlab
from gymlab.sweeps import spec as sweep_spec

GRID = ["--grid", "lr_policy=1e-3,2e-3,3e-3", "--runs", "2", "--episodes", "100", "--halving", "3", "--quiet"]


def resolved(*sets: tuple[str, str]):
    return sweep_spec.resolve_spec(sweep_spec.SweepRequest(
        algo="reinforce", env="CartPole-v0", grid={"lr_policy": ["1e-3", "2e-3", "3e-3"]},
        overrides=[("runs", "2"), ("episodes", "100"), *sets], halving=3))


def test_halving_without_a_chunk_trains_in_chunks_that_divide_its_rungs():
    spec = resolved()  # rungs of 100 // 9 = 11 and 33 episodes: the default chunk of 50 divides neither
    assert spec["chunk_episodes"] == 11 and spec["halving"]["episodes"] == [11, 33, 100]
    base = sweep_spec.spec_base(spec)
    assert base.chunk_episodes == 11 and all(n % base.chunk_episodes == 0 for n in spec["halving"]["episodes"][:-1])
    assert sweep_spec.halving_chunk(3, 4, 1000, 50) == 37  # 1000 // 27; rungs 37, 111, 333 then 1000
    assert resolved(("episodes", "1000"))["chunk_episodes"] == 50  # rung 1 of 111 episodes: the default stays


def test_halving_with_a_chunk_that_does_not_divide_rung_one_is_refused(capsys, tmp_path):
    assert_refused(["sweep", "reinforce", "CartPole-v0", *GRID, "--set", "chunk_episodes=50"],
                   "rung 1's 11 episodes are not a multiple of chunk_episodes 50", capsys, tmp_path / "out")
    assert resolved(("chunk_episodes", "11"))["chunk_episodes"] == 11


@pytest.mark.parametrize("kwargs", [{"grid": [("lr", [1e-3])]}, {"space": [("lr", "log:1e-4:1e-2")], "random": 2}])
def test_the_api_refuses_a_grid_or_space_that_is_not_a_mapping(kwargs, tmp_path):
    with pytest.raises(gymlab.GymlabError, match=r"expects a mapping of keys to values") as info:
        gymlab.sweep("dqn", "CartPole-v0", out=tmp_path / "out", **kwargs)
    assert "\n" not in str(info.value) and not (tmp_path / "out").exists()
