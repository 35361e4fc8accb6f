"""gymlab on a real local Ray (in a loopback-only network namespace): the same bits as the local backend,
resume across backends, Ctrl-C on the driver, an unreachable cluster (workers killed mid-unit:
test_ray_kills.py)."""

from __future__ import annotations

import subprocess
import sys

import pytest
from exp_helpers import assert_same_results
from ray_helpers import (
    CLI,
    SMALL_DQN,
    env,
    episodes_saved,
    interrupted_on_ray,
    killed_locally,
    netns_command,
    read_json,
    require_netns,
    scenario,
    shared_report,
)

pytestmark = pytest.mark.slow  # a module-wide fixture trains for many seconds

TRAIN_RF = ["train", "reinforce", "CartPole-v0", "--runs", "20", "--episodes", "6", "--set", "chunk_episodes=2",
            "--quiet"]
# 3 chunks: the interrupted run is held after two (GYMLAB_TEST_MODE=gated)
TRAIN_DQN = ["train", "dqn", "CartPole-v0", "--runs", "4", "--episodes", "9",
             *[a for s in [*SMALL_DQN, "chunk_episodes=3"] for a in ("--set", s)], "--quiet"]


@pytest.fixture(scope="module")
def same_root(tmp_path_factory):
    """Local references, Ray runs of the same experiments, and a local run killed then finished on Ray."""

    def make(root):
        partial = root / "partial-reinforce"
        held = killed_locally([*TRAIN_RF, "--out", partial], partial, 2, GYMLAB_TEST_MODE="gated",
                              GYMLAB_TEST_GATE=str(root / "never-opened"))
        assert 2 <= held < 6, "the local run was not killed part-way"
        return scenario("same", root)

    return shared_report(tmp_path_factory, "ray-same", make)


@pytest.mark.parametrize("algo", ["reinforce", "dqn"])
def test_runs_trained_on_ray_equal_the_local_backend_bit_for_bit(same_root, algo):
    root, report = same_root
    assert [w["devices"] for w in report["workers"]] == [2, 2]  # the local backend's layout
    assert len(report["units"][algo]) == 2  # split over both workers
    assert_same_results(root / f"local-{algo}", root / f"ray-{algo}")
    assert read_json(root / f"ray-{algo}" / "metadata.json")["status"] == "complete"


def test_workers_of_one_cpu_give_the_bits_of_the_local_two_device_layout(same_root):
    root, report = same_root
    assert [w["devices"] for w in report["workers_1"]] == [1, 1]
    assert_same_results(root / "local-reinforce", root / "ray1-reinforce")


def test_a_run_started_locally_and_killed_finishes_on_ray_bit_identical(same_root):
    root, report = same_root
    assert 2 <= report["resumed_from"] < 6
    assert not (root / "partial-reinforce" / "checkpoint").exists()
    assert_same_results(root / "local-reinforce", root / "partial-reinforce")


def test_ctrl_c_on_the_driver_saves_the_finished_chunks_and_leaves_no_ray_process(same_root):
    """Then the folder is finished on the local backend: the same bits as the uninterrupted local run."""
    root, _ = same_root
    out = root / "interrupted-dqn"
    interrupted_on_ray([*TRAIN_DQN, "--out", out], out, 3, out.parent / "never-opened")
    assert read_json(out / "metadata.json")["status"] == "interrupted" and 3 <= episodes_saved(out) < 9
    done = subprocess.run([*CLI, *TRAIN_DQN, "--out", out], env=env(), capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert_same_results(root / "local-dqn", out)


@pytest.mark.parametrize("how", ["--address", "RAY_ADDRESS"])
def test_an_unreachable_cluster_gives_one_line_and_exit_2(tmp_path, how):
    require_netns()
    args = [*TRAIN_RF, "--backend", "ray", "--out", tmp_path / "never"]
    extra = {"RAY_ADDRESS": "127.0.0.1:9"} if how == "RAY_ADDRESS" else {}
    args += ["--address", "127.0.0.1:9"] if how == "--address" else []
    proc = subprocess.run(netns_command([*CLI, *args]), env=env(**extra), capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: cannot reach the Ray cluster at 127.0.0.1:9")
    assert not (tmp_path / "never").exists()


def test_without_the_ray_extra_the_backend_names_it(tmp_path):
    require_netns()  # nothing here may start Ray outside the namespace, even by mistake
    code = "import sys; sys.modules['ray'] = None; from gymlab.cli import main; main(sys.argv[1:])"
    proc = subprocess.run(netns_command([sys.executable, "-c", code, *TRAIN_RF, "--backend", "ray", "--out",
                                         tmp_path / "never"]), env=env(), capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "error: --backend ray needs Ray, which is the ray extra: pip install 'gymlab[ray]'"]
