"""Statistics of saved results: the summary of an experiment, bootstrap CIs, IQM, comparisons, the
tests of the study's claims and the one scorer of a sweep."""
