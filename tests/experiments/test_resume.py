"""Resume after the training process is killed (SIGKILL, Ctrl-C, death in the middle of a save):
the resumed folder equals an uninterrupted run's, bit for bit. Real REINFORCE, real CLI, subprocesses."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from exp_helpers import assert_same_results

pytestmark = pytest.mark.slow  # a module-wide fixture trains for many seconds

HERE = Path(__file__).parent

ARGS = ["train", "reinforce", "CartPole-v0", "--runs", "2", "--episodes", "12", "--set", "chunk_episodes=2", "--quiet"]


def gymlab(args, mode="", gate=None, **popen):
    """Start `gymlab args` (through interrupted_cli.py with GYMLAB_TEST_MODE=mode) in a subprocess."""
    env = {**os.environ, "GYMLAB_TEST_MODE": mode, "GYMLAB_TEST_GATE": str(gate)}
    cmd = [sys.executable, str(HERE / "interrupted_cli.py"), *map(str, args)]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **popen)


def finish(proc, timeout=240):
    out, err = proc.communicate(timeout=timeout)
    return proc.returncode, out, err


def episodes_saved(out: Path) -> int:
    """Episodes in the checkpoint (0 when there is none yet)."""
    from safetensors import safe_open

    path = out / "checkpoint" / "state.safetensors"
    try:
        with safe_open(str(path), framework="numpy") as f:
            return int(f.metadata()["episodes_done"])
    except Exception:  # not written yet
        return 0


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("resume") / "uninterrupted"
    code, _, err = finish(gymlab([*ARGS, "--out", out]))
    assert code == 0, err
    return out


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGINT], ids=["SIGKILL", "SIGINT"])
def test_killed_mid_run_then_resumed_equals_uninterrupted(reference, tmp_path, sig):
    out = tmp_path / "killed"
    # Gated: after two chunks the process waits for a file that never appears, so the signal lands
    # mid-run however slow or loaded the machine is.
    proc = gymlab([*ARGS, "--out", out], mode="gated", gate=tmp_path / "never-opened")
    deadline = time.monotonic() + 240
    while episodes_saved(out) < 4:
        assert proc.poll() is None, proc.communicate()[1]
        assert time.monotonic() < deadline, "no checkpoint written"
        time.sleep(0.05)
    proc.send_signal(sig)
    code, _, err = finish(proc)
    meta = json.loads((out / "metadata.json").read_text())
    assert meta["status"] != "complete" and 4 <= episodes_saved(out) < 12
    if sig == signal.SIGINT:
        assert code == 130 and meta["status"] == "interrupted"
        assert err.strip().startswith("error: interrupted after") and "--out" in err and "Traceback" not in err
    else:
        assert code == -signal.SIGKILL
    code, _, err = finish(gymlab([*ARGS, "--out", out]))
    assert code == 0, err
    assert_same_results(reference, out)
    assert json.loads((out / "metadata.json").read_text())["sessions"] == 2


def test_killed_while_saving_a_checkpoint_then_resumed(reference, tmp_path):
    out = tmp_path / "died"
    code, _, _ = finish(gymlab([*ARGS, "--out", out], mode="die-in-save"))
    assert code == -signal.SIGKILL
    assert episodes_saved(out) == 2  # the first checkpoint, intact; the second never replaced it
    assert list(out.rglob(".*.tmp"))  # the half-done save's temporary file was left behind
    code, _, err = finish(gymlab([*ARGS, "--out", out]))
    assert code == 0, err
    assert not list(out.rglob(".*.tmp"))
    assert_same_results(reference, out)



def test_uneven_runs_over_devices_resume_bit_identical(tmp_path, monkeypatch):
    """3 runs on 2 host devices (BatchedTrainer pads): a resumed run still equals an uninterrupted one."""
    from gymlab.configs import algorithms
    from gymlab.configs.experiment import resolve_config
    from gymlab.errors import TrainingInterrupted
    from gymlab.experiments.runner import run_experiment

    config = resolve_config("reinforce", "CartPole-v0",
                            overrides=[("runs", "3"), ("episodes", "6"), ("chunk_episodes", "2")])
    run_experiment(config, tmp_path / "reference", progress=False, quiet=True)
    real_batched, calls = algorithms.batched, []

    def interrupting(trainer):
        batch = real_batched(trainer)
        run = batch.run_episodes

        def run_or_stop(carries, n):
            calls.append(n)
            if len(calls) == 2:
                raise KeyboardInterrupt
            return run(carries, n)

        batch.run_episodes = run_or_stop
        return batch

    monkeypatch.setattr(algorithms, "batched", interrupting)
    with pytest.raises(TrainingInterrupted):
        run_experiment(config, tmp_path / "resumed", progress=False, quiet=True)
    run_experiment(config, tmp_path / "resumed", progress=False, quiet=True)
    assert len(calls) == 4  # 1 chunk, the interrupted one, then the last 2
    assert_same_results(tmp_path / "reference", tmp_path / "resumed")
