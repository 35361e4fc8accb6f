"""Workflows: what combines experiments with figures and reports, and the Python API (`api`).

Above `experiments`, `plots` and `report`, below the CLI. `gymlab.train`, `gymlab.load`,
`gymlab.reproduce` and `gymlab.Results` are `gymlab.workflows.api`'s.
"""
