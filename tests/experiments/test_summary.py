"""The runner's numpy-only summary.json equals the pandas/scipy statistics it replaced on the train path,
and `gymlab train` imports neither pandas nor scipy. Every number is bit for bit scipy's and pandas'
except the bootstrap CI's two bounds: the standard library's normal quantile differs from scipy's ndtri
in the last bit, which moves a bound by a few ulps (measured: <= 1.2e-15 relative, half of them exact).
With scipy's normal (`normal="scipy"`) the one bootstrap is scipy.stats.bootstrap's BCa bit for bit."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import scipy.stats

from gymlab.stats import bootstrap, summary
from gymlab.stats import core as stats
from gymlab.store import records as records_mod
from gymlab.store import results

sys.path.insert(0, str(Path(__file__).parents[1] / "report"))
from conftest import synthetic_records  # noqa: E402  (tests/report's learning curves)


def scipy_bca(values: np.ndarray, confidence: float = stats.CONFIDENCE, seed: int = stats.BOOTSTRAP_SEED,
              statistic=np.mean) -> tuple[float, float]:
    """scipy.stats.bootstrap's BCa CI (the percentile one where BCa is not finite), as gymlab 0.2.1 called it."""
    values = np.asarray(values, dtype=float)
    if values.size < 2:
        return math.nan, math.nan
    if np.ptp(values) == 0:
        return float(values[0]), float(values[0])
    for method in ("BCa", "percentile"):
        res = scipy.stats.bootstrap((values,), statistic, confidence_level=confidence, n_resamples=9999,
                                    method=method, rng=np.random.default_rng(seed))
        low, high = res.confidence_interval
        if np.isfinite(low) and np.isfinite(high):
            break
    return float(low), float(high)


def scipy_reference(config: dict, frame: pd.DataFrame) -> dict:
    """summarize as it was before summary.py: pandas run table, scipy's BCa bootstrap."""
    spec = stats.get_spec(config["env"])
    finite, excluded = stats.split_finite(frame)
    table = stats.run_table(finite, spec)
    conv = table["converged_length"].to_numpy()
    low, high = scipy_bca(conv)
    converged = {"n": conv.size, "mean": conv.mean() if conv.size else math.nan,
                 "std": conv.std(ddof=1) if conv.size > 1 else math.nan, "ci_low": low, "ci_high": high,
                 "confidence": stats.CONFIDENCE}
    return stats.assemble(config, spec, stats.WINDOW, runs=frame["run"].nunique(), excluded=excluded,
                          episodes=frame["episode"].nunique(), run_ids=table.index.to_numpy(), converged=converged,
                          converged_lengths=conv, ets=table["episodes_to_solve"].to_numpy())


CI_REL = 1e-14  # the bounds' tolerance (see the module docstring); everything else must be equal


def same_summary(got: dict, want: dict) -> None:
    """`got` == `want`, the converged CI bounds to CI_REL."""
    for key in ("ci_low", "ci_high"):
        a, b = got["converged"].pop(key), want["converged"].pop(key)
        assert (a is None and b is None) or math.isclose(a, b, rel_tol=CI_REL, abs_tol=0), (key, a, b)
    assert got == want


def as_arrays(frame: pd.DataFrame) -> dict[str, np.ndarray]:
    """The runner's [runs, episodes] arrays of a long records frame."""
    runs = frame["run"].nunique()
    return {k: frame[k].to_numpy().reshape(runs, -1) for k in frame.columns if k not in ("run", "episode")}


@pytest.mark.parametrize("env,kwargs", [
    ("CartPole-v0", {}), ("CartPole-v0", {"speed": 0.2, "runs": 7}), ("Acrobot-v1", {"runs": 5}),
    ("Acrobot-v1", {"nonfinite": (1, 3), "runs": 6}), ("CartPole-v0", {"episodes": 60}),
    ("gymnasium:CartPole-v1", {"runs": 3}), ("CartPole-v0", {"nonfinite": (0,), "runs": 1}),
])
def test_numpy_summary_equals_the_pandas_scipy_one(env, kwargs):
    frame = synthetic_records(env, seed=len(kwargs), **kwargs)
    config = {"algo": "dqn", "env": env}
    same_summary(summary.summarize_records(config, as_arrays(frame)), scipy_reference(config, frame))


def test_the_bootstrap_equals_scipys_bca_on_many_samples():
    rng = np.random.default_rng(5)
    samples = ([rng.normal(100, 30, n) for n in (2, 3, 5, 20, 37)]
               + [rng.integers(0, 4, n).astype(float) for n in (4, 20)])
    samples += [np.r_[np.full(19, 200.0), 150.0], np.r_[np.full(10, 9.0), np.full(10, 10.0)], np.array([1.0, 1.0])]
    samples += [np.round(rng.gamma(2, 40, 20), 2) for _ in range(20)]
    exact = 0
    for i, values in enumerate(samples):
        for seed, conf in ((0, 0.95), (3, 0.9)):
            want = scipy_bca(values, conf, seed=seed)
            got = bootstrap.bootstrap_ci(values, conf, seed=seed, normal="stdlib")
            assert np.allclose(got, want, rtol=CI_REL, atol=0, equal_nan=True), (i, got, want)
            exact += np.array_equal(got, want, equal_nan=True)
            assert np.array_equal(bootstrap.bootstrap_ci(values, conf, seed=seed, normal="scipy"), want, equal_nan=True)
            want_iqm = scipy_bca(values, conf, seed=seed, statistic=stats.iqm)  # ranking.json's IQM CIs
            assert np.array_equal(stats.bootstrap_ci(values, conf, seed=seed, statistic=stats.iqm), want_iqm,
                                  equal_nan=True), (i, want_iqm)
    assert exact >= len(samples)  # at least half of the 2 x len(samples) intervals are bit for bit scipy's


def test_parquet_written_with_pyarrow_reads_back_as_the_pandas_frame(tmp_path):
    arrays = as_arrays(synthetic_records("CartPole-v0", runs=3, episodes=7, nonfinite=(1,)))
    arrays["epsilon"] = np.linspace(1, 0, 21, dtype=np.float32).reshape(3, 7)
    records_mod.write_parquet(tmp_path / "records.parquet", arrays)
    old = pd.DataFrame(records_mod.columns(arrays))  # the frame the runner wrote with pandas before
    old.to_parquet(tmp_path / "old.parquet", index=False)
    new = results.load_records(tmp_path)
    pd.testing.assert_frame_equal(new, old, check_dtype=True)
    pd.testing.assert_frame_equal(new, pd.read_parquet(tmp_path / "old.parquet"), check_dtype=True)
    assert list(new["finite"]) == list(arrays["finite"].reshape(-1)) and not new["finite"].all()


def test_a_real_train_writes_the_summary_of_its_records(trained_dir):
    res = results.load(trained_dir)
    on_disk = json.loads((trained_dir / "summary.json").read_text())
    on_disk.pop("wall_time_s")
    same_summary(on_disk, json.loads(json.dumps(scipy_reference(res.config, res.records))))


@pytest.mark.slow
def test_train_imports_neither_pandas_nor_scipy(tmp_path):
    code = (
        "import sys, json\n"
        "from gymlab.cli import main\n"
        f"try:\n    main(['train', 'reinforce', 'CartPole-v0', '--set', 'runs=2', '--set', 'episodes=3', "
        f"'--set', 'chunk_episodes=3', '-q', '--out', {str(tmp_path / 'out')!r}])\n"
        "except SystemExit as e:\n    assert e.code in (0, None), e.code\n"
        "print(json.dumps(sorted({m.split('.')[0] for m in sys.modules} & {'pandas', 'scipy', 'matplotlib', "
        "'torch', 'ray', 'tensorboard'})))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    assert json.loads(out.stdout.strip().splitlines()[-1]) == []
    assert results.load(tmp_path / "out").summary["runs"] == 2
