"""The same digits on every machine: every compiled algorithm-env pair and the Gymnasium host loop give
the same records and parameters under 1 host device (every experiment) and 3 (one env per algorithm) as
under the 2 the release's digits were made with (src/gymlab/faithfulness/data/fingerprints.json).

Each layout trains `gymlab fingerprint`'s tiny experiments in a child process of its own, with its own
device count (`--xla_force_host_platform_device_count`, which otherwise follows the cores). The CPU's
instruction set is not varied: portable numerics cap XLA at SSE4.2, after any cap in XLA_FLAGS (the last
occurrence wins), so a cap set here would change nothing (docs/explanation/determinism.md).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from gymlab.faithfulness import fingerprint

pytestmark = pytest.mark.slow

CHILD = """
import json, sys
from gymlab import _jax_setup
_jax_setup.configure(numerics=sys.argv[1])
from gymlab.faithfulness import fingerprint
names = sys.argv[2].split(",")
print(json.dumps(fingerprint.digests(names=names)))
"""


def digests_under(numerics: str, devices: int, names: list[str]) -> dict[str, str]:
    env = {**os.environ, "XLA_FLAGS": f"--xla_force_host_platform_device_count={devices}"}
    done = subprocess.run([sys.executable, "-c", CHILD, numerics, ",".join(names)], env=env, capture_output=True,
                          text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


ALL = [e[0] for e in fingerprint.EXPERIMENTS]


# 1 device, the compile without SPMD partitioning: every experiment; 3 devices, partitioned as the published
# 2 are but otherwise: one env per algorithm (the env does not change how a program is partitioned)
LAYOUTS = [(1, ALL), (3, ["reinforce-CartPole-v0", "dqn-CartPole-v0", "ppo-CartPole-v1"])]


@pytest.mark.parametrize(("devices", "names"), LAYOUTS, ids=[str(d) for d, _ in LAYOUTS])
def test_portable_numerics_give_the_published_digits_under_any_device_count(devices, names):
    published = fingerprint.published()
    assert published["numerics"] == "portable"
    assert digests_under("portable", devices, names) == {k: published["digests"][k] for k in names}


def test_fast_numerics_do_not_depend_on_the_device_count():
    """Fast numerics follow the CPU, not the core count: a device alone compiles like one of several (the
    pairs that once differed: REINFORCE's and PPO's vmapped updates; DQN's runs, one after another, never did)."""
    names = ["reinforce-CartPole-v0", "ppo-CartPole-v1"]
    one, two = (digests_under("fast", n, names) for n in (1, 2))
    assert one == two
    assert one != {k: v for k, v in fingerprint.published()["digests"].items() if k in names}, (
        "fast and portable gave the same digits: the portable flags changed nothing")
