"""The validation experiment (the `gymlab validate` command is in cli/validate.py): one preset trained on gymlab's compiled env and on the real Gymnasium env.

    gymlab validate reinforce --env Acrobot-v1 --runs 8 --episodes 500

trains `ALGO` with the same resolved config (preset, runs, episodes, seed, chunks) on gymlab's compiled
`ENV` and, through the host loop, on `gymnasium:ENV`, into OUT/compiled and OUT/gymnasium (ordinary
results folders: resume, figures and reports work on them), and writes OUT/validation.json: per side the
converged length (mean, sd, bootstrap CI) and episodes to solve; between them two-sided Mann-Whitney
tests on both, a bootstrap CI of the difference of converged means, a verdict, and the speed ratio.
"Agree" means no difference is detected at the 5 % level; with few runs that is weak evidence.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from gymlab.envs.specs import GYMNASIUM_PREFIX

ALPHA = 0.05


def validate(
    algo: str = "reinforce", env_id: str = "Acrobot-v1", preset: str = "study", runs: int = 8,
    episodes: int = 500, seed: int = 0, chunk_episodes: int = 50, out: str | Path | None = None,
    quiet: bool = True,
) -> dict[str, Any]:
    """Train both sides (or resume / reuse complete folders) and compare them; the validation.json dict."""
    from gymlab.experiments import _io, runner
    from gymlab.experiments.config import resolve_config

    out = Path(out) if out is not None else Path("results") / f"validate-{algo}-{env_id}-{preset}"
    overrides = [("runs", runs), ("episodes", episodes), ("seed", seed), ("chunk_episodes", chunk_episodes)]
    compiled = resolve_config(algo, env_id, preset=preset, overrides=[(k, str(v)) for k, v in overrides])
    host = dict(compiled, env=GYMNASIUM_PREFIX + env_id)  # the same agent values, field for field
    for cfg, name in ((compiled, "compiled"), (host, "gymnasium")):
        runner.run_experiment(cfg, out / name, progress=not quiet, quiet=quiet)
    report = compare_folders(out / "compiled", out / "gymnasium")
    report["command"] = (f"gymlab validate {algo} --env {env_id} --preset {preset} --runs {runs} "
                         f"--episodes {episodes} --seed {seed} --out {out}")
    _io.write_json(out / "validation.json", report)
    return report


def compare_folders(compiled_dir: Path, host_dir: Path) -> dict[str, Any]:
    """Learning outcomes and speed of two complete results folders of the same experiment."""
    from gymlab.experiments import results, stats

    sides = {"compiled": results.load(compiled_dir), "gymnasium": results.load(host_dir)}
    summaries = {k: stats.summarize(r) for k, r in sides.items()}
    conv = {k: np.asarray(s["per_run"]["converged_length"], float) for k, s in summaries.items()}
    ets = {k: np.array([math.nan if v is None else v for v in s["per_run"]["episodes_to_solve"]], float)
           for k, s in summaries.items()}
    p_conv = _mann_whitney(conv["compiled"], conv["gymnasium"])
    solve = stats.compare_episodes_to_solve(ets["compiled"], ets["gymnasium"])
    diff_ci = _diff_ci(conv["compiled"], conv["gymnasium"])
    agree = p_conv >= ALPHA and solve["p_two_sided"] >= ALPHA and diff_ci[0] <= 0.0 <= diff_ci[1]
    n = min(len(v) for v in conv.values())
    speed = {k: _speed(r) for k, r in sides.items()}
    ratio = speed["gymnasium"]["train_s"] / speed["compiled"]["train_s"] if speed["compiled"]["train_s"] else None
    verdict = (f"{'agree' if agree else 'differ'}: converged length p = {p_conv:.3g}, episodes to solve "
               f"p = {solve['p_two_sided']:.3g} (two-sided Mann-Whitney, {n} runs a side), difference of "
               f"converged means {np.mean(conv['compiled']) - np.mean(conv['gymnasium']):.1f} "
               f"[{diff_ci[0]:.1f}, {diff_ci[1]:.1f}]; the host loop took {ratio:.1f}x the compiled training time")
    return stats._jsonable({
        "algo": sides["compiled"].config["algo"], "env": sides["compiled"].config["env"],
        "preset": sides["compiled"].config["preset"], "runs": n,
        "episodes": summaries["compiled"]["episodes"],
        "sides": {k: {"folder": str(d), "converged": s["converged"], "solve": s["solve"],
                      "runs_nonfinite": s["runs_nonfinite"], "speed": speed[k]}
                  for (k, s), d in zip(summaries.items(), (compiled_dir, host_dir))},
        "tests": {"converged_p_two_sided": p_conv, "converged_diff_mean_ci": list(diff_ci),
                  "episodes_to_solve": solve, "alpha": ALPHA},
        "agree": agree, "speed_ratio_host_over_compiled": ratio, "verdict": verdict,
    })


def _mann_whitney(a: np.ndarray, b: np.ndarray) -> float:
    """Two-sided Mann-Whitney p of a vs b (1 when all values are tied, NaN when a side is empty)."""
    import scipy.stats

    if a.size == 0 or b.size == 0:
        return math.nan
    if np.all(np.concatenate([a, b]) == a[0]):
        return 1.0
    return float(scipy.stats.mannwhitneyu(a, b, alternative="two-sided").pvalue)


def _diff_ci(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """95 % percentile-bootstrap CI of mean(a) - mean(b), fixed seed."""
    import scipy.stats

    if a.size < 2 or b.size < 2:
        return math.nan, math.nan
    res = scipy.stats.bootstrap((a, b), lambda x, y, axis=-1: x.mean(axis) - y.mean(axis), n_resamples=9999,
                                method="percentile", rng=np.random.default_rng(0))
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def _speed(res: Any) -> dict[str, float]:
    """Wall, compile and training seconds of a folder, and its environment steps per training second."""
    wall, compile_s = float(res.metadata["wall_time_s"]), float(res.metadata.get("compile_time_s", 0.0))
    train = max(wall - compile_s, 1e-9)
    steps = float(res.records["length"].sum())
    return {"wall_s": wall, "compile_s": compile_s, "train_s": train, "env_steps": steps,
            "steps_per_s": steps / train}
