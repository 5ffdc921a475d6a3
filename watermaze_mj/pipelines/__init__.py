"""Pipelines: whole runs that compute with ``experiments/`` and then hand the results to ``reports/``
(the reproduction, the protocols, trial videos)."""
