"""The tests of the study's stated reasons (stats.claims), on hand-computed cases."""

import math

import numpy as np
import pandas as pd
import pytest

from gymlab.envs.specs import get_spec
from gymlab.stats import claims


def _records(lengths, finite=None):
    rows = []
    for run, ls in enumerate(lengths):
        for ep, length in enumerate(ls):
            ok = True if finite is None else finite[run][ep]
            rows.append({"run": run, "episode": ep, "length": length, "finite": ok})
    return pd.DataFrame(rows)


def test_run_measures_by_hand():
    rec = _records([[10, 200, 200], [10, 20, 30], [200, 200, 200]],
                   finite=[[1, 1, 1], [1, 1, 1], [1, 0, 1]])
    m = claims.run_measures(rec, get_spec("CartPole-v0"), window=2)
    assert m["unstable"].tolist() == [False, True, True]  # run 1 never solves, run 2 went non-finite
    assert m["fluctuation"].tolist() == [0.0, 5.0, 0.0]  # std of the last 2 lengths
    assert m["mean_all"].tolist() == pytest.approx([410 / 3, 20.0, 200.0])
    assert m["episodes_to_solve"].tolist() == [3.0, math.inf, 2.0]


def test_the_one_sided_tests_by_hand():
    # U of x = 6 of 6 pairs; exact one-sided p = 1 / C(5, 2)
    assert claims.worse_mwu([3, 4, 5], [1, 2]) == {"u": 6.0, "p": pytest.approx(0.1), "effect": 1.0}
    # [[2 unstable, 1 not], [0, 3]]: P(X >= 2) = C(2,2) C(4,1) / C(6,3) = 0.2
    f = claims.worse_fraction([True, True, False], [False, False, False])
    assert f == {"frac": pytest.approx(2 / 3), "frac_ref": 0.0, "p": pytest.approx(0.2), "effect": pytest.approx(2 / 3)}
    assert claims.worse_mwu([7, 7], [7, 7])["p"] == 1.0


def _measures(**cols):
    return pd.DataFrame(cols)


def test_a_claim_is_supported_only_with_evidence():
    n = 8  # scipy's exact distribution up to 8 per side
    slow = _measures(mean_all=np.arange(n) + 0.0, episodes_to_solve=np.full(n, math.inf))
    fast = _measures(mean_all=np.arange(n) + 100.0, episodes_to_solve=np.arange(n) + 200.0)
    # CartPole: a lower mean over all episodes is slower; every slow run is below every fast run
    res = claims.check_claim("slow", slow, fast, higher_is_better=True)
    assert res["tests"]["mean_all"]["p"] == pytest.approx(1 / math.comb(2 * n, n))
    assert res["tests"]["mean_all"]["effect"] == 1.0 and res["verdict"] == "supported"
    # the same numbers on Acrobot (shorter is better): the "slow" cell is the faster one
    assert claims.check_claim("slow", slow, fast, higher_is_better=False)["tests"]["mean_all"]["p"] > 0.5
    calm = _measures(unstable=[False] * 4, fluctuation=[1.0, 2.0, 3.0, 4.0])
    wild = _measures(unstable=[True, False, False, False], fluctuation=[2.5, 1.5, 3.5, 0.5])
    res = claims.check_claim("unstable", wild, calm, higher_is_better=True)
    assert res["tests"]["unstable"]["effect"] == pytest.approx(0.25)
    assert res["tests"]["unstable"]["p"] == pytest.approx(35 / 70)  # C(1,1) C(7,3) / C(8,4)
    assert res["tests"]["fluctuation"]["effect"] == pytest.approx(6 / 16)  # pairs where wild swings more
    assert res["verdict"] == "not supported"
    with pytest.raises(ValueError, match="unknown claim kind"):
        claims.check_claim("noisy", wild, calm, True)
