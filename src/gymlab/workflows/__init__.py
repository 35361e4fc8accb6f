"""Workflows that combine experiments with figures and reports: above `plots/` and `report/`, below `cli/`.

`reproduce` runs the study's plan and writes its figures and report.
"""
