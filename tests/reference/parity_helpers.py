"""The parity helpers, now in gymlab.experiments.parity (the faithfulness record measures the same
cases); kept under this name for tests that import them from here."""

from gymlab.experiments.parity import max_abs_diff, torch_net_like  # noqa: F401
