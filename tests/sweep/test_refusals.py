"""Bad sweep input is refused before anything runs: one `error:` line, exit status 2, no folder made."""

from __future__ import annotations

import pytest
from sweep_helpers import assert_refused, run_cli

BASE = ["sweep", "dqn", "CartPole-v0", "--runs", "2", "--episodes", "2", "--quiet"]


@pytest.mark.parametrize("args, says", [
    (["--grid", "lrr=1e-3,1e-4"], "did you mean 'lr'"),
    (["--grid", "lr=-1e-3,1e-4"], "lr must be > 0"),
    (["--grid", "lr=abc"], "lr expects a number"),
    (["--grid", "hidden=64x64,abc"], "hidden expects a whole number"),
    (["--grid", "gamma=0.9,1.5"], "gamma must be in [0, 1]"),
    (["--grid", "lr="], "lists no values"),
    (["--grid", "lr=1e-3,1e-3"], "lists a value twice"),
    ([], "nothing to sweep"),
    (["--random", "3", "--space", "hidden=log:16:128"], "hidden is structural"),
    (["--random", "3", "--space", "batch_size=uniform:16:128"], "batch_size is structural"),
    (["--random", "3", "--space", "lr=log:0:1"], "LO > 0"),
    (["--random", "3", "--space", "lr=normal:0:1"], "unknown distribution"),
    (["--random", "3"], "needs --random N"),
    (["--grid", "lr=1e-3", "--random", "2", "--space", "gamma=uniform:0.9:1"], "either --grid or --random"),
    (["--grid", "runs=2,3"], "cannot be swept"),
    (["--grid", "lr=1e-3,2e-3", "--set", "lr=1e-4"], "both set and swept"),
    (["--grid", "lr=1,2,3,4,5,6,7,8,9", "--grid", "gamma=0.1,0.2,0.3,0.4,0.5,0.6,0.7,0.8"], "pass --yes"),
    (["--grid", "lr=1e-3,2e-3", "--confirm", "3"], "--confirm must be between"),
    (["--grid", "lr=1e-3", "--preset", "nope"], "no preset 'nope'"),
])
def test_bad_input_is_one_line_and_exit_2(args, says, capsys, tmp_path):
    assert_refused([*BASE, *args], says, capsys, tmp_path / "sweep")


def test_spec_file_problems_are_refused(capsys, tmp_path):
    spec = tmp_path / "s.yaml"
    spec.write_text("grid: {lr: [1e-3]}\nalgo: reinforce\n")
    code, err = run_cli([*BASE, "--spec", str(spec), "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and "is for algo 'reinforce'" in err
    spec.write_text("grid: {lr: [1e-3]}\ngrdi: 1\n")
    code, err = run_cli([*BASE, "--spec", str(spec), "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and "unknown key 'grdi'" in err


def test_spec_file_and_options_resolve_alike():
    from gymlab.sweeps import spec as sweep_spec

    req = sweep_spec.SweepRequest("dqn", "CartPole-v0", grid={"lr": ["1e-3", "2e-3"]}, overrides=[("runs", "3")])
    by_options = sweep_spec.resolve_spec(req)
    assert [c["name"] for c in by_options["cells"]] == ["lr=0.001", "lr=0.002"] and by_options["runs"] == 3
    random = sweep_spec.resolve_spec(sweep_spec.SweepRequest("dqn", "CartPole-v0", random=5,
                                                             space={"lr": "log:1e-4:1e-2",
                                                                    "double_q": "choice:true,false"}))
    again = sweep_spec.resolve_spec(sweep_spec.SweepRequest("dqn", "CartPole-v0", random=5,
                                                            space={"lr": "log:1e-4:1e-2",
                                                                   "double_q": "choice:true,false"}))
    assert random == again and random["mode"] == "random"  # seeded
    assert all(1e-4 <= c["values"]["lr"] <= 1e-2 for c in random["cells"])


def test_structural_grid_makes_compile_groups():
    from gymlab.sweeps import spec as sweep_spec

    spec = sweep_spec.resolve_spec(sweep_spec.SweepRequest(
        "dqn", "CartPole-v0", grid={"hidden": ["16x16", "32"], "lr": ["1e-3", "2e-3"]}))
    configs = [sweep_spec.cell_config(sweep_spec.spec_base(spec), c["values"]) for c in spec["cells"]]
    assert spec["cells"][0]["name"] == "hidden=16x16,lr=0.001"
    assert sweep_spec.group_cells(configs) == [[0, 1], [2, 3]]
