"""The 95 % t-interval across seeds, the one formula every report uses."""

from __future__ import annotations

import math

import numpy as np


def t_quantile(df: int) -> float:
    """Student's t 0.975 quantile with ``df`` degrees of freedom (a two-sided 95 % interval)."""
    from scipy import stats  # scipy.stats takes 0.7 s to import: only reports that need it pay for it

    return float(stats.t.ppf(0.975, df))


def t_half_width(values: np.ndarray, axis: int = 0) -> np.ndarray | float:
    """Half the width of the 95 % t-interval of the mean of ``values`` along ``axis`` (n >= 2)."""
    n = values.shape[axis]
    return t_quantile(n - 1) * values.std(axis=axis, ddof=1) / math.sqrt(n)
