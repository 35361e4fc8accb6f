"""Workflows that combine experiments with figures and reports, and the Python API (`api`): above
`experiments`, `plots` and `report`, below `cli/`.

`reproduce` runs the study's plan and writes its figures and report. `gymlab.train`, `gymlab.load`,
`gymlab.reproduce` and `gymlab.Results` are `gymlab.workflows.api`'s.
"""
