"""The numerics level: chosen before JAX starts, written to metadata.json, kept by a resume, and
`gymlab fingerprint` (this machine's digits against the published ones)."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from gymlab import _jax_setup
from gymlab.errors import GymlabError
from gymlab.faithfulness import fingerprint

CLI = "import sys; from gymlab.cli import main; sys.argv = ['gymlab'] + sys.argv[1:]; main()"


def gymlab(*args: str, timeout: int = 600) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
    return subprocess.run([sys.executable, "-c", CLI, *args], capture_output=True, text=True, env=env,
                          timeout=timeout)


def test_the_level_in_effect_is_read_off_the_flags_when_gymlab_did_not_start_jax(monkeypatch):
    monkeypatch.setattr(_jax_setup, "_numerics", None)
    portable = " ".join(_jax_setup.NUMERICS_FLAGS["portable"])
    monkeypatch.setenv("XLA_FLAGS", f"--xla_force_host_platform_device_count=2 {portable}")
    assert _jax_setup.numerics() == "portable"
    monkeypatch.setenv("XLA_FLAGS", f"{portable} --xla_cpu_max_isa=AVX2")  # the last occurrence wins
    assert _jax_setup.numerics() == "fast"
    monkeypatch.delenv("XLA_FLAGS")
    assert _jax_setup.numerics() == "fast"


def test_another_level_than_the_one_jax_runs_with_is_refused_in_one_line():
    assert _jax_setup.numerics() == "portable"  # tests/conftest.py starts JAX as the CLI does
    assert _jax_setup.set_numerics() == "portable"
    with pytest.raises(GymlabError, match="runs with portable numerics, not fast"):
        _jax_setup.set_numerics("fast")
    with pytest.raises(GymlabError, match="unknown numerics 'exact'"):
        _jax_setup.set_numerics("exact")


def _tree_hash(folder: Path) -> str:
    """Every file's name and bytes but the lock's (each process that opens the folder writes its pid there)."""
    h = hashlib.sha256()
    for f in sorted(folder.rglob("*")):
        if f.is_file() and f.name != ".gymlab.lock":
            h.update(f.relative_to(folder).as_posix().encode() + f.read_bytes())
    return h.hexdigest()


@pytest.mark.slow
def test_metadata_records_the_level_and_a_resume_under_another_is_refused(tmp_path):
    out = tmp_path / "rf"
    base = ["train", "reinforce", "CartPole-v0", "--runs", "1", "--out", str(out), "-q"]
    done = gymlab(*base, "--episodes", "2", "--numerics", "fast")
    assert done.returncode == 0, done.stderr
    assert json.loads((out / "metadata.json").read_text())["numerics"] == "fast"
    before = _tree_hash(out)
    refused = gymlab(*base, "--episodes", "3")  # portable by default: continuing would mix two levels
    assert refused.returncode == 2
    assert refused.stderr.strip().splitlines() == [
        f"error: {out} was trained with fast numerics and this process runs portable: a run's bits depend on "
        "them, so go on with --numerics fast"]
    assert _tree_hash(out) == before
    bad = gymlab(*base, "--episodes", "3", "--numerics", "exact")
    assert bad.returncode == 2 and bad.stderr.strip().splitlines()[-1].startswith("error: unknown numerics 'exact'")
    assert _tree_hash(out) == before
    resumed = gymlab(*base, "--episodes", "3", "--numerics", "fast")
    assert resumed.returncode == 0, resumed.stderr
    assert json.loads((out / "metadata.json").read_text())["episodes_done"] == 3


@pytest.mark.slow
def test_fingerprint_reproduces_the_published_digits_and_names_a_mismatch(tmp_path):
    """One run of `gymlab fingerprint` (its 7 experiments train for a minute) against another machine's
    file that differs in one experiment: this machine's column is the published digits, the differing
    experiment is named, exit 1. What `--json` prints for the published file (`compare` of the same
    digests) is checked without training again."""
    published = fingerprint.published()
    other = dict(published, digests=dict(published["digests"], **{"dqn-Acrobot-v1": "0" * 16}))
    (tmp_path / "other.json").write_text(json.dumps(other))
    differs = gymlab("fingerprint", "--against", str(tmp_path / "other.json"))
    assert differs.returncode == 1, differs.stderr
    lines = differs.stdout.strip().splitlines()
    rows = [line.split() for line in lines[1:-1]]  # experiment, this machine, the file's, match
    assert len(rows) == len(fingerprint.EXPERIMENTS)
    mine = {name: digest for name, digest, _, _ in rows}
    assert mine == published["digests"]  # a fresh CLI process, portable numerics by default
    assert [r[-1] for r in rows] == ["yes"] * 3 + ["NO"] + ["yes"] * 3
    assert lines[-1].startswith("this machine does NOT reproduce the published digits")
    assert lines[-1].endswith("for: dqn-Acrobot-v1")
    result = json.loads(json.dumps(fingerprint.compare(mine, published)))
    assert result["reproduces"] is True and result["numerics"] == "portable"
    assert {r["name"]: r["digest"] for r in result["experiments"]} == published["digests"]
    assert fingerprint.summary_lines(result)[-1].startswith("this machine reproduces the published digits")


def test_the_fingerprint_digest_sees_one_changed_parameter(tmp_path):
    """folder_digest can fail: one flipped bit of one parameter of one run changes it."""
    import numpy as np
    import pyarrow as pa
    import pyarrow.parquet as pq
    from safetensors.numpy import save_file

    (tmp_path / "params").mkdir()
    pq.write_table(pa.table({"length": np.arange(4, dtype=np.int32)}), tmp_path / "records.parquet")
    w = np.linspace(-1, 1, 6, dtype=np.float32)
    save_file({"policy/w": w}, tmp_path / "params" / "run_000.safetensors")
    before = fingerprint.folder_digest(tmp_path)
    w.view(np.int32)[3] ^= 1
    save_file({"policy/w": w}, tmp_path / "params" / "run_000.safetensors")
    assert fingerprint.folder_digest(tmp_path) != before
