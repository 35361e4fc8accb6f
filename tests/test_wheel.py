"""`python -m build` makes an sdist and a wheel, and the wheel alone gives a working `gymlab`.

The wheel is built from the sdist (so both are checked) without build isolation (no network: the test
venv's setuptools builds it) and installed with `--no-deps` into a fresh venv outside the repository
whose only other packages are the test venv's site-packages, added as a plain path (.pth line), which
does not load the editable install of this checkout. `gymlab` must then come from the wheel.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def run(argv, cwd, **kw):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    out = subprocess.run([str(a) for a in argv], cwd=cwd, capture_output=True, text=True, env=env, timeout=600, **kw)
    assert out.returncode == 0, (argv, out.stdout[-2000:], out.stderr[-3000:])
    return out.stdout


@pytest.mark.slow
def test_the_wheel_installs_and_runs_outside_the_repository(tmp_path):
    pytest.importorskip("build")
    dist = tmp_path / "dist"
    run([sys.executable, "-m", "build", "--no-isolation", "--skip-dependency-check", "--outdir", dist, ROOT],
        cwd=tmp_path)
    wheel, = dist.glob("gymlab-*.whl")
    assert list(dist.glob("gymlab-*.tar.gz"))
    names = zipfile.ZipFile(wheel).namelist()
    assert "gymlab/cli/__init__.py" in names and "gymlab/workflows/reproduce.py" in names
    assert any(n.endswith("entry_points.txt") for n in names)
    assert "gymlab/faithfulness/data/torch_optim.npz" in names  # package data: the faithfulness record reads it

    venv = tmp_path / "venv"
    run([sys.executable, "-m", "venv", "--without-pip", venv], cwd=tmp_path)
    py = venv / "bin" / "python"
    site = run([py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], cwd=tmp_path).strip()
    (Path(site) / "test_venv.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    run([sys.executable, "-m", "pip", "--python", py, "install", "--no-deps", "--no-index", "-q", wheel], cwd=tmp_path)

    where = run([py, "-c", "import sys, gymlab; print(gymlab.__file__); print('jax' in sys.modules)"], cwd=tmp_path)
    assert where.splitlines() == [str(Path(site) / "gymlab" / "__init__.py"), "False"]
    gymlab = venv / "bin" / "gymlab"
    assert "train" in run([gymlab, "--help"], cwd=tmp_path)
    run([gymlab, "train", "reinforce", "CartPole-v0", "--runs", "1", "--episodes", "2", "--out", "out", "--quiet"],
        cwd=tmp_path)
    assert ((tmp_path / "out" / "summary.json").is_file()
            and (tmp_path / "out" / "params" / "run_000.safetensors").is_file())
    run([gymlab, "faithfulness", "--out", "faith", "--no-parity"], cwd=tmp_path)  # finds its fixture installed
    assert json.loads((tmp_path / "faith" / "faithfulness.json").read_text())["optimizers"]["passed"] is True
