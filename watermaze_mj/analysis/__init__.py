"""Analysis that never imports the maze: metrics, the Pathfinder rule set, diagnostics, track export,
episode records and Table I's node coverage (tests/test_layering.py)."""
