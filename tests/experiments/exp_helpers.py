"""Helpers shared by the experiments tests (on sys.path through conftest.py)."""

from __future__ import annotations

import pandas as pd

from gymlab.store import results


def snapshot(folder):
    """Every file's bytes under `folder`, by relative path."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def assert_same_results(a, b):
    """Records and params bit for bit equal."""
    ra, rb = results.load(a).records, results.load(b).records
    pd.testing.assert_frame_equal(ra, rb, check_exact=True)
    for run_id in range(results.load(a).config["runs"]):
        pa, pb = results.load_params_flat(a, run_id), results.load_params_flat(b, run_id)
        assert pa.keys() == pb.keys()
        for k in pa:
            assert pa[k].dtype == pb[k].dtype and pa[k].tobytes() == pb[k].tobytes()


def assert_events_match_records(tb_root, records):
    """TensorBoard's own reader finds exactly the records' values at episode and cum_steps steps."""
    import numpy as np
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    from gymlab.experiments.tensorboard import METRICS, run_dir

    metrics = [m for m in METRICS if m in records.columns]
    assert sorted(p.name for p in tb_root.glob("run_*")) == [f"run_{r:03d}" for r in sorted(records["run"].unique())]
    for run_id, frame in records.groupby("run"):
        acc = EventAccumulator(str(run_dir(tb_root, run_id)), size_guidance={"scalars": 0})
        acc.Reload()
        axes = {"episode": "episode", "env_steps": "cum_steps"}
        assert sorted(acc.Tags()["scalars"]) == sorted(f"{a}/{m}" for a in axes for m in metrics)
        for axis, step_column in axes.items():
            for m in metrics:
                events = acc.Scalars(f"{axis}/{m}")
                assert [e.step for e in events] == frame[step_column].astype(int).tolist(), (run_id, axis, m)
                got = np.array([e.value for e in events], dtype=np.float32)
                np.testing.assert_array_equal(got, frame[m].to_numpy(np.float32), strict=True)
