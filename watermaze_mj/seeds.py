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

Many streams at once: :func:`generators` gives ``[generator(seed, *key_i)]`` for keys that differ in
one element (the test episodes' starts, say), their states hashed together as numpy's ``SeedSequence``
hashes them one by one (1.2 against 19 us a generator: a test task makes 2000).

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


# numpy's SeedSequence (numpy/random/bit_generator.pyx): its pool of 4 words and the hash constants
_POOL, _MASK = 4, 0xFFFFFFFF
_INIT_A, _MULT_A, _INIT_B, _MULT_B = 0x43B0D7E5, 0x931E8875, 0x8B51F9DD, 0x58F38DED
_MIX_L, _MIX_R, _XSHIFT = np.uint32(0xCA01F9DD), np.uint32(0x4973F715), np.uint32(16)


def _words(n: int) -> list[int]:
    """An integer's 32-bit words, least significant first (numpy's ``_int_to_uint32_array``)."""
    if n < 0:
        raise ValueError(f"seeds and keys must be >= 0, got {n}")
    out = [] if n else [0]
    while n:
        out.append(n & _MASK)
        n >>= 32
    return out


class _State(np.random.bit_generator.ISeedSequence):
    """A seed sequence whose one state is already hashed: what ``PCG64`` asks of it (4 uint64 words)."""

    __slots__ = ("_state",)

    def __init__(self, state: np.ndarray) -> None:
        self._state = state

    def generate_state(self, n_words, dtype=np.uint32):
        if n_words != 4 or np.dtype(dtype) != np.uint64:
            raise ValueError("only PCG64's state (4 uint64 words) is held here")
        return self._state.copy()


def generators(seed: int, *key) -> list[np.random.Generator]:
    """``[generator(seed, *k) for k in keys]`` where one element of ``key`` is a sequence of indices
    (each key takes one of its values in turn), bit for bit: the states are SeedSequence's hashes of
    the same words, computed for all keys at once (``tests/test_sampling.py`` compares them)."""
    at = [i for i, k in enumerate(key) if not isinstance(k, (int, np.integer))]
    if len(at) != 1:
        raise ValueError("exactly one element of key must be a sequence of indices")
    values = np.asarray(key[at[0]], np.int64).ravel()
    if values.size == 0:
        return []
    if values.min() < 0 or values.max() > _MASK:
        return [generator(seed, *key[:at[0]], int(v), *key[at[0] + 1:]) for v in values.tolist()]
    run = _words(int(seed))
    run += [0] * max(0, _POOL - len(run))  # a spawned sequence pads its entropy to the pool
    columns = [np.full(values.size, w, np.uint32) for w in run]
    for i, k in enumerate(key):
        columns += [values.astype(np.uint32)] if i == at[0] else [np.full(values.size, w, np.uint32) for w in _words(int(k))]
    hc = _INIT_A

    def hashmix(value: np.ndarray) -> np.ndarray:
        nonlocal hc
        value = value ^ np.uint32(hc)
        hc = (hc * _MULT_A) & _MASK
        value = value * np.uint32(hc)
        return value ^ (value >> _XSHIFT)

    def mix(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        r = _MIX_L * x - _MIX_R * y
        return r ^ (r >> _XSHIFT)

    pool = [hashmix(columns[i]) for i in range(_POOL)]
    for src in range(_POOL):
        for dst in range(_POOL):
            if src != dst:
                pool[dst] = mix(pool[dst], hashmix(pool[src]))
    for src in range(_POOL, len(columns)):
        for dst in range(_POOL):
            pool[dst] = mix(pool[dst], hashmix(columns[src]))
    hb, words = _INIT_B, np.empty((values.size, 8), np.uint32)
    for i in range(8):  # generate_state(4, uint64): 8 words from the pool in turn, then pairs as uint64
        v = pool[i % _POOL] ^ np.uint32(hb)
        hb = (hb * _MULT_B) & _MASK
        v = v * np.uint32(hb)
        words[:, i] = v ^ (v >> _XSHIFT)
    states = words.astype("<u4").view("<u8")
    return [np.random.Generator(np.random.PCG64(_State(row))) for row in states]

