"""gymlab's optimizers (agents/core/torch_optim.py) against torch.optim's own trajectories, recorded with torch
in experiments/data/torch_optim.npz by tests/fixtures/make_torch_optim_fixtures.py (so this needs no
torch): every option is fed the fixture's gradient sequence (5 steps of scale 3, 200 of 0.3, 200 of 1)
from the same initial parameters, and its parameters after every step are compared with torch's.

Used by tests/agents/test_torch_optim.py and by the reproduction's faithfulness record
(faithfulness.record). The npz holds arrays and one JSON string only: loaded without pickle.
"""

from __future__ import annotations

import functools
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

FIXTURE = Path(__file__).with_name("data") / "torch_optim.npz"
BOUND = 1e-6  # largest absolute parameter error allowed at any step (issue 9)


@functools.cache
def fixture() -> dict[str, Any]:
    """{"arrays": {name: array}, "options": {name: spec}, "torch": version, "leaves": sorted leaf names}."""
    with np.load(FIXTURE, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(str(arrays.pop("options")))
    leaves = sorted(k.split("/")[1] for k in arrays if k.startswith("init/"))
    return {"arrays": arrays, "options": meta["options"], "torch": meta["torch"], "leaves": leaves}


def leaf_arrays(prefix: str) -> dict[str, np.ndarray]:
    """{leaf: array} of one fixture group: "init", "grads" or an option's name (its trajectory)."""
    data = fixture()
    return {k: data["arrays"][f"{prefix}/{k}"] for k in data["leaves"]}


def build(spec: dict, **numbers):
    """The torch_optim optimizer of a fixture spec; `numbers` override its values (may be traced)."""
    import optax

    from gymlab.agents.core import torch_optim

    s = spec | numbers
    steps = []
    if s["clip"] == "value":
        steps.append(torch_optim.clip_grad_value(s["clip_max"]))
    elif s["clip"] == "norm":
        steps.append(torch_optim.clip_grad_norm(s["clip_max"]))
    lr = torch_optim.linear_lr(s["lr"], s["lr_end"], s["lr_decay_updates"])
    if s["optimizer"] == "sgd":
        steps.append(torch_optim.sgd(lr, s["momentum"], s["dampening"], s["weight_decay"], s["nesterov"]))
    else:
        steps.append(torch_optim.adam(lr, weight_decay=s["weight_decay"], amsgrad=s["amsgrad"],
                                      decoupled=s["optimizer"] == "adamw"))
    return optax.chain(*steps)


def run(opt, params: dict | None = None, grads: dict | None = None) -> dict:
    """The parameters after each step of `opt` fed `grads` (default: the fixture's): {leaf: [T, *shape]}."""
    import jax.numpy as jnp
    import optax
    from jax import lax

    params = {k: jnp.asarray(v) for k, v in leaf_arrays("init").items()} if params is None else params
    grads = {k: jnp.asarray(v) for k, v in leaf_arrays("grads").items()} if grads is None else grads

    def step(carry, g):
        p, state = carry
        updates, state = opt.update(g, state, p)
        p = optax.apply_updates(p, updates)
        return (p, state), p

    return lax.scan(step, (params, opt.init(params)), grads)[1]


def max_error(got: dict, want: dict) -> float:
    """Largest |got - want| over every leaf and step."""
    return max(float(np.max(np.abs(np.asarray(got[k]) - want[k]))) for k in want)


def describe(spec: dict) -> str:
    """"adamw lr=0.001 wd=0.01 amsgrad, clip value 1": what a fixture option sets."""
    parts = [spec["optimizer"], f"lr={spec['lr']:g}"]
    if spec["lr_decay_updates"]:
        parts.append(f"-> {spec['lr_end']:g} over {spec['lr_decay_updates']:g} updates")
    if spec["weight_decay"]:
        parts.append(f"wd={spec['weight_decay']:g}")
    parts += [k for k in ("amsgrad", "nesterov") if spec.get(k)]
    parts += [f"{k}={spec[k]:g}" for k in ("momentum", "dampening") if spec.get(k)]
    if spec["clip"] != "none":
        parts.append(f"clip {spec['clip']} {spec['clip_max']:g}")
    return " ".join(parts)


def check_optimizers(build: Callable[[dict], Any] = build, bound: float = BOUND) -> dict[str, Any]:
    """Every fixture option through `build` (default: gymlab's torch_optim): per option its largest
    absolute error over all steps against torch's trajectory and whether it is within `bound`."""
    import jax

    data = fixture()
    rows = []
    for name, spec in sorted(data["options"].items()):
        err = max_error(jax.jit(lambda: run(build(spec)))(), leaf_arrays(name))
        rows.append({"option": name, "setting": describe(spec), "max_abs_error": err, "passed": err <= bound})
    steps = len(next(iter(leaf_arrays("grads").values())))
    return {"bound": bound, "steps": steps, "torch": data["torch"], "fixture": FIXTURE.name, "options": rows,
            "passed": all(r["passed"] for r in rows)}
