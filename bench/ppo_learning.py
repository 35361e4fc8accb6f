"""PPO's learning targets with its rl-baselines3-zoo presets, as a user runs them.

    python bench/ppo_learning.py [--runs 10] [--seed 2027] [--envs CartPole-v1 Acrobot-v1] [--episodes N]

Trains `gymlab.train("ppo", ENV, preset="zoo", runs=R, seed=S)` and counts the runs that reach the goal
within the zoo's n_timesteps, in training episodes (actions sampled, as the zoo trains): a window of
100 consecutive episodes whose mean length is >= 475 (CartPole-v1) or <= 100 (Acrobot-v1) and whose last
episode ended within the step budget (the records' cum_steps: all 8 or 16 envs of the run). Target:
>= 9 of 10 runs on each env. Also prints the last-100-episode mean at the budget and the steps to solve.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

GOALS = {"CartPole-v1": (475.0, "max", 100_000), "Acrobot-v1": (100.0, "min", 1_000_000)}  # zoo n_timesteps
WINDOW = 100


def first_solved(lengths: np.ndarray, steps: np.ndarray, goal: float, direction: str, budget: int) -> int | None:
    """cum_steps at the end of the first 100-episode window meeting the goal within `budget`, else None."""
    means = np.convolve(lengths, np.ones(WINDOW) / WINDOW, "valid")
    ok = (means >= goal) if direction == "max" else (means <= goal)
    ok &= steps[WINDOW - 1:] <= budget
    return int(steps[WINDOW - 1:][ok][0]) if ok.any() else None


def main() -> None:
    import gymlab

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10)
    parser.add_argument("--seed", type=int, default=2027)
    parser.add_argument("--envs", nargs="+", default=list(GOALS))
    parser.add_argument("--episodes", type=int, default=None, help="episodes per run (default: the preset's)")
    args = parser.parse_args()
    for env in args.envs:
        goal, direction, budget = GOALS[env]
        start = time.perf_counter()
        res = gymlab.train("ppo", env, preset="zoo", runs=args.runs, seed=args.seed, episodes=args.episodes,
                           quiet=True)
        wall = time.perf_counter() - start
        solved, at_budget = [], []
        for _, run in res.records.groupby("run"):
            lengths, steps = run["length"].to_numpy(float), run["cum_steps"].to_numpy()
            solved.append(first_solved(lengths, steps, goal, direction, budget))
            within = lengths[steps <= budget]
            at_budget.append(within[-WINDOW:].mean())
        n = sum(s is not None for s in solved)
        sign = ">=" if direction == "max" else "<="
        print(f"{env}: {n}/{args.runs} runs reach a 100-episode mean {sign} {goal:g} within {budget} steps "
              f"(target >= {int(np.ceil(0.9 * args.runs))}); steps to solve: "
              f"{[s for s in solved]}; last-100 mean at the budget per run: {np.round(at_budget, 1).tolist()}; "
              f"{res.records['episode'].nunique()} episodes, {wall:.0f} s; folder {res.path}")


if __name__ == "__main__":
    main()
