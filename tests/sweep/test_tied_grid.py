"""A tied grid (`--grid lr_policy,lr_value=...`): the tied keys take one value per cell; bad ties are refused."""

from __future__ import annotations

import pytest
from sweep_helpers import assert_refused

from gymlab.sweeps import spec as sweep_spec

BASE = ["sweep", "reinforce", "CartPole-v0", "--runs", "2", "--episodes", "2", "--quiet"]


def resolve(grid, **kw):
    return sweep_spec.resolve_spec(sweep_spec.SweepRequest("reinforce", "CartPole-v0", grid=grid, **kw))


def test_tied_keys_are_equal_in_every_cell_and_named_once():
    spec = resolve(sweep_spec.parse_grid(["lr_policy,lr_value=5e-4,8e-4,1e-3", "gamma=0.99,1"]))
    assert spec["keys"] == ["lr_policy", "lr_value", "gamma"] and spec["ties"] == [["lr_policy", "lr_value"]]
    assert len(spec["cells"]) == 6  # 3 tied values x 2 gammas, not 3 x 3 x 2
    for cell in spec["cells"]:
        assert cell["values"]["lr_policy"] == cell["values"]["lr_value"]
    assert [c["values"]["lr_policy"] for c in spec["cells"][::2]] == [5e-4, 8e-4, 1e-3]
    assert spec["cells"][0]["name"] == "lr_policy=lr_value=0.0005,gamma=0.99"
    assert all("/" not in c["name"] and " " not in c["name"] for c in spec["cells"])


def test_a_plain_grid_has_no_ties_entry():
    spec = resolve({"lr_policy": ["1e-3", "2e-3"]})
    assert "ties" not in spec and spec["cells"][0]["name"] == "lr_policy=0.001"


def test_the_spec_file_and_the_python_api_take_a_tie(tmp_path):
    file = tmp_path / "s.yaml"
    file.write_text('grid: {"lr_policy, lr_value": [1e-3, 2e-3]}\n')
    req = sweep_spec.load_spec_file(file, sweep_spec.SweepRequest("reinforce", "CartPole-v0"))
    spec = sweep_spec.resolve_spec(req)
    assert spec["ties"] == [["lr_policy", "lr_value"]]
    assert [c["values"]["lr_value"] for c in spec["cells"]] == [1e-3, 2e-3]


@pytest.mark.parametrize("args, says", [
    (["--grid", "lr_policy,lr_valeu=1e-3,2e-3"], "did you mean 'lr_value'"),
    (["--grid", "lr_policy,lr_policy=1e-3"], "names 'lr_policy' twice"),
    (["--grid", "lr_policy,lr_value=1e-3", "--grid", "lr_value=2e-3"], "names 'lr_value' twice"),
    (["--grid", "lr_policy,=1e-3"], "keys joined by single commas"),
    (["--grid", "lr_policy,hidden=1e-3"], "tied keys must have one type"),
    (["--grid", "lr_policy,lr_value=1e-3,-1"], "must be > 0"),
    (["--grid", "lr_policy,episodes=1e-3"], "cannot be swept"),
    (["--grid", "lr_policy,lr_value=1e-3", "--set", "lr_value=1e-4"], "both set and swept"),
])
def test_bad_ties_are_one_line_and_exit_2(args, says, capsys, tmp_path):
    assert_refused([*BASE, *args], says, capsys, tmp_path / "sweep")
