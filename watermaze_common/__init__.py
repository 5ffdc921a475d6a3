"""The leaf every layer stands on: the one artifact format and the one choice check.

- :mod:`watermaze_common.artifacts`: atomic file writes, and the npz + JSON header
  artifact (navigators, SOFMs, samples, transitions, policies) with its one writer
  and one reader;
- :mod:`watermaze_common.checks`: :func:`~watermaze_common.checks.check_choice`, the
  one-line ``unknown X 'v'; choose from 'a', 'b'`` error, and
  :func:`~watermaze_common.checks.shown`, how every error quotes a value (80 characters);
- :mod:`watermaze_common.limits`: the bounds on TOML and JSON header input (size, nesting).

It imports only the standard library and numpy: ``perception/`` and ``navigation/``
may import it, which they may not do with ``watermaze_mj`` (importing that runs its
``__init__``, which imports mujoco; docs/ARCHITECTURE.md). ``watermaze_mj/io.py``
re-exports the artifact functions with the application's error classes.
"""
