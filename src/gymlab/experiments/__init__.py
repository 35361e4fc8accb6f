"""Experiments: presets, the chunked resumable runner, results folders on disk, evaluation, statistics.

    from gymlab.experiments.config import resolve_config
    from gymlab.experiments.runner import run_experiment
    from gymlab.experiments import results

    cfg = resolve_config("dqn", "CartPole-v0", preset=None, overrides=[("runs", "4")])
    folder = run_experiment(cfg, "results/dqn", progress=True, quiet=False)   # resumes if interrupted
    res = results.load(folder)                    # Results(config, metadata, records: DataFrame, ...)
    params = results.load_params(folder, run=0)   # nested dict of numpy arrays

The folder layout is in docs/architecture.md ("experiments: a results folder"). Bad input and damaged
folders raise `errors.ExperimentError` (a `gymlab.errors.GymlabError`) with a one-line message.
"""
