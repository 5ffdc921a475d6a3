"""The one table of random streams: every generator of an experiment comes from here.

A run has one integer ``seed``. Each concern draws from its own
``np.random.Generator``, so that adding a draw to one concern never shifts
another, and every result depends on the seed and its own indices alone
(not on the number of workers, chunks or robots moved in lock step).

Spawned streams: :func:`stream` ``(seed, *key)`` is ``SeedSequence(seed)``
with ``spawn_key = key``, i.e. ``SeedSequence(seed).spawn(key[0] + 1)[key[0]]``
and so on down.

=================================  =============================================
key                                concern
=================================  =============================================
``(WALKS, w, STARTS)``             random walk ``w`` of the graph's data: its starts
``(WALKS, w, DECISIONS)``          ... its actions
``(TD_TRAINING, STARTS)``          TD training: its episodes' starts
``(TD_TRAINING, DECISIONS)``       ... its exploration
``(TEST, i, STARTS)``              test episode ``i``: its start
``(TEST, i, DECISIONS)``           ... its decisions (ties, random actions)
``(PROTOCOL, p, STARTS, i)``       protocol ``p`` (0 reversal, 1 probe, 2 dmp): episode ``i``'s start
``(PROTOCOL, p, DECISIONS, k, i)``  ... navigator ``k``'s decisions in episode ``i``
``(PROTOCOL, p, PLACES)``          ... the dmp platform places
``(RL, a)``                        deep-RL agent ``a`` (0 ppo, 1 dqn, 2 ppo-node): the
                                   integer seed given to Stable-Baselines3 (its
                                   network, exploration and robot ``i``'s starts,
                                   seeded ``seed + i``)
=================================  =============================================

Tagged streams: ``SeedSequence([seed, TAG])``, for the concerns that were
seeded this way before the table existed (kept so that committed results
reproduce bit for bit):

==========================  ==================================================
tag                         concern
==========================  ==================================================
``POSES`` (0x5A4D)          random poses of a perception dataset (the SOFM's 10,000)
``SUBSET`` (0x7AB1E1)       Table I: the training subset of the maps
``FIGURE`` (0xF16)          Figs. 4 and 7: which poses are drawn
==========================  ==================================================

Table I draws its own poses as dataset seed ``seed + TABLE1_OFFSET``.
Seeded by the integer itself (``np.random.default_rng(seed)``): a SOFM's
initialisation (``SOFM(seed=seed)``), TD's initial weights
(``TDNavigator(seed=seed)``) and the starts of ``WaterMaze(seed=seed)``.
"""

from __future__ import annotations

import numpy as np

WALKS, TD_TRAINING, TEST, PROTOCOL, RL = 0, 1, 2, 3, 4
"""First keys of the spawned streams."""
STARTS, DECISIONS, PLACES = 0, 1, 2
"""Inner keys: starts, then actions / exploration / decisions, then platform places."""

POSES, SUBSET, FIGURE = 0x5A4D, 0x7AB1E1, 0xF16
"""Tags of the tagged streams."""
TABLE1_OFFSET = 10_000
"""Table I's own poses are the dataset of seed ``seed + TABLE1_OFFSET``."""


def stream(seed: int, *key: int) -> np.random.SeedSequence:
    """The SeedSequence of ``seed`` with ``spawn_key = key`` (the table above)."""
    return np.random.SeedSequence(int(seed), spawn_key=tuple(int(k) for k in key))


def generator(seed: int, *key: int) -> np.random.Generator:
    """``np.random.default_rng(stream(seed, *key))``: one generator per concern."""
    return np.random.default_rng(stream(seed, *key))


def tagged(seed: int, tag: int) -> np.random.Generator:
    """The generator of a tagged concern: ``default_rng(SeedSequence([seed, tag]))``."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(tag)]))
