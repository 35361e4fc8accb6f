"""Helpers shared by the experiments tests (on sys.path through conftest.py)."""

from __future__ import annotations

import pandas as pd

from gymlab.experiments import results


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
