"""Infrastructure below the maze: the worker pool, resumable task graphs, a run folder's settings.
Nothing here imports the simulator (tests/test_layering.py)."""
