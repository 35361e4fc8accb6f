"""Experiments: the chunked, resumable runner (checkpoints, resume, continuation), the memory estimate,
progress bars and TensorBoard.

    from gymlab.configs.experiment import resolve_config
    from gymlab.experiments.runner import run_experiment
    from gymlab.store import results

    cfg = resolve_config("dqn", "CartPole-v0", preset=None, overrides=[("runs", "4")])
    folder = run_experiment(cfg, "results/dqn", progress=True, quiet=False)   # resumes if interrupted
    res = results.load(folder)                    # Results(config, metadata, records: DataFrame, ...)
    params = results.load_params(folder, run=0)   # nested dict of numpy arrays

Sweeps (every cell of a grid or random search x every run, one compiled program per structure) are
`gymlab.sweeps`, whose cells this runner trains::

    from gymlab.sweeps.run import run_sweep
    made = run_sweep("dqn", "CartPole-v0", "sweeps/lr", grid={"lr": [1e-4, 5e-4, 1e-3]},
                     overrides=[("runs", "20"), ("episodes", "500")], confirm=2)
    made["ranking"], made["rows"]                 # ranking.json, sweep.parquet (a DataFrame)

The folder layouts are in docs/architecture.md ("store: a results folder"). Bad input and damaged
folders raise `errors.ExperimentError` (a `gymlab.errors.GymlabError`) with a one-line message.
"""
