"""The statistics every report uses: the 95 % t-interval across seeds, the paired tests the claims are
judged by (a two-sided t-test of a difference, two one-sided t-tests of equivalence within a margin),
Holm's correction over a claim's comparisons, and the seeds a comparison would need for 80 % power.

All of them work on per-seed paired differences ``d`` (method a minus method b, the same seed's map,
data and test starts for both): ``n`` seeds, mean ``m``, standard deviation ``s`` (ddof 1), standard
error ``s / sqrt(n)``, ``n - 1`` degrees of freedom.
"""

from __future__ import annotations

import math

import numpy as np

ALPHA = 0.05
"""The level of every test and interval (95 %)."""
POWER = 0.8
"""The power :func:`seeds_for_power` asks for."""
MOST_SEEDS = 10_000
""":func:`seeds_for_power` gives up above this many seeds (None: out of reach at the effect observed)."""


def _stats():
    from scipy import stats  # scipy.stats takes 0.7 s to import: only reports that need it pay for it

    return stats


def t_quantile(df: int, level: float = 1 - ALPHA / 2) -> float:
    """Student's t quantile with ``df`` degrees of freedom (default 0.975: a two-sided 95 % interval)."""
    return float(_stats().t.ppf(level, df))


def t_half_width(values: np.ndarray, axis: int = 0) -> np.ndarray | float:
    """Half the width of the 95 % t-interval of the mean of ``values`` along ``axis`` (n >= 2)."""
    n = values.shape[axis]
    return t_quantile(n - 1) * values.std(axis=axis, ddof=1) / math.sqrt(n)


def interval(values, low: float = -math.inf, high: float = math.inf) -> tuple[float, float, float, int]:
    """Mean and 95 % t-interval across seeds, clipped to [low, high] (what is possible); n. The
    bounds are NaN (absent) with fewer than two values."""
    v = np.asarray([x for x in values if x is not None and not (isinstance(x, float) and math.isnan(x))], float)
    if len(v) == 0:
        return float("nan"), float("nan"), float("nan"), 0
    m = float(v.mean())
    if len(v) < 2:
        return m, float("nan"), float("nan"), 1
    half = float(t_half_width(v))
    return m, max(m - half, low), min(m + half, high), len(v)


def _moments(d) -> tuple[int, float, float]:
    d = np.asarray(d, np.float64)
    if d.ndim != 1 or len(d) < 2:
        raise ValueError(f"a paired test needs the differences of 2 or more seeds, got shape {d.shape}")
    return len(d), float(d.mean()), float(d.std(ddof=1))


def paired_count_p(a, b) -> float | None:
    """Two-sided p of McNemar's exact test: per seed, whether method a (``a``) and method b (``b``) each
    reached a criterion, the same seeds for both; the binomial test of the discordant seeds (a's alone
    against b's alone) at one half. None where no seed is discordant (nothing to test)."""
    a, b = np.asarray(a, bool), np.asarray(b, bool)
    only_a, only_b = int((a & ~b).sum()), int((b & ~a).sum())
    if only_a + only_b == 0:
        return None
    return float(_stats().binomtest(only_a, only_a + only_b, 0.5).pvalue)


def difference_p(d) -> float:
    """Two-sided p-value of the paired t-test of mean 0 (no difference). Differences that do not vary:
    0 when their mean is not 0, else 1."""
    n, m, s = _moments(d)
    if s == 0:
        return 0.0 if m != 0 else 1.0
    return float(2 * _stats().t.sf(abs(m) / (s / math.sqrt(n)), n - 1))


def equivalence_p(d, margin: float) -> float:
    """p-value of two one-sided t-tests (TOST) that the mean lies within ``(-margin, +margin)``: the
    larger of the p-values of H0 ``mean <= -margin`` and H0 ``mean >= +margin``; below ``ALPHA`` the two
    are shown equivalent within the margin. Differences that do not vary: 0 inside the margin, else 1."""
    n, m, s = _moments(d)
    if not margin > 0:
        raise ValueError(f"the equivalence margin must be > 0, got {margin!r}")
    if s == 0:
        return 0.0 if abs(m) < margin else 1.0
    se, t = s / math.sqrt(n), _stats().t
    return float(max(t.sf((m + margin) / se, n - 1), t.cdf((m - margin) / se, n - 1)))


def holm(pvalues) -> list[float]:
    """Holm's step-down adjusted p-values, in the order given: the k-th smallest of m times (m - k + 1),
    never below the one before, at most 1. A hypothesis is rejected at ``ALPHA`` when its adjusted
    p-value is below it (the family-wise error rate of the comparisons stays at ``ALPHA``)."""
    p = [float(v) for v in pvalues]
    order = sorted(range(len(p)), key=lambda i: p[i])
    out, running = [0.0] * len(p), 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (len(p) - rank) * p[i]))
        out[i] = running
    return out


def difference_power(n: int, effect: float, sd: float, alpha: float = ALPHA) -> float:
    """Power of the two-sided paired t-test with ``n`` seeds when the true mean difference is ``effect``
    and the per-seed standard deviation ``sd`` (the noncentral t)."""
    if n < 2:
        return 0.0
    if sd == 0:
        return 1.0 if effect != 0 else alpha
    stats, df = _stats(), n - 1
    tc, nc = stats.t.ppf(1 - alpha / 2, df), effect * math.sqrt(n) / sd
    return float(stats.nct.sf(tc, df, nc) + stats.nct.cdf(-tc, df, nc))


def equivalence_power(n: int, effect: float, sd: float, margin: float, alpha: float = ALPHA) -> float:
    """Power of the TOST with ``n`` seeds at a true mean ``effect`` (per-seed standard deviation ``sd``):
    the usual approximation P(lower test rejects) + P(upper test rejects) - 1, from the noncentral t,
    at least 0."""
    if n < 2:
        return 0.0
    if sd == 0:
        return 1.0 if abs(effect) < margin else 0.0
    stats, df = _stats(), n - 1
    tc, se = stats.t.ppf(1 - alpha, df), sd / math.sqrt(n)
    lower = stats.nct.sf(tc, df, (effect + margin) / se)
    upper = stats.nct.cdf(-tc, df, (effect - margin) / se)
    return float(max(0.0, lower + upper - 1.0))


def seeds_for_power(kind: str, effect: float, sd: float, margin: float | None = None,
                    power: float = POWER) -> int | None:
    """The fewest seeds (2 or more) with which a comparison reaches ``power`` if the effect and the
    per-seed spread are what was observed: ``kind`` "difference" (the paired t-test) or "equivalence"
    (the TOST within ``margin``). None when it needs more than :data:`MOST_SEEDS` (an effect of 0 for a
    difference, an effect at or beyond the margin for an equivalence)."""
    if kind not in ("difference", "equivalence"):
        raise ValueError(f"kind must be 'difference' or 'equivalence', got {kind!r}")
    if kind == "equivalence" and (margin is None or abs(effect) >= margin):
        return None
    if kind == "difference" and effect == 0:
        return None
    reach = ((lambda n: difference_power(n, effect, sd)) if kind == "difference" else
             (lambda n: equivalence_power(n, effect, sd, margin)))
    if reach(MOST_SEEDS) < power:
        return None
    lo, hi = 2, MOST_SEEDS  # power grows with n: the least n that reaches it, by bisection
    if reach(lo) >= power:
        return lo
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (lo, mid) if reach(mid) >= power else (mid, hi)
    return hi


def format_p(p: float) -> str:
    """A p-value as the reports write it: three decimals, "< 0.001" below that."""
    return "< 0.001" if p < 0.001 else f"{p:.3f}"
