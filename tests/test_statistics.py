"""The tests the claims are judged by (watermaze_mj/reports/intervals.py), on cases computed by hand: with
2 degrees of freedom Student's t has a closed form, sf(t) = 1/2 - t / (2 sqrt(2 + t^2))."""

import math

import numpy as np
import pytest

from watermaze_mj.reports import intervals as st


def sf2(t: float) -> float:
    """Student's t survival function, 2 degrees of freedom."""
    return 0.5 - t / (2 * math.sqrt(2 + t * t))


def test_the_paired_difference_test_on_three_seeds():
    d = [1.0, 2.0, 3.0]  # mean 2, sd 1, se 1 / sqrt 3
    assert st.difference_p(d) == pytest.approx(2 * sf2(2 * math.sqrt(3)), rel=1e-9)  # 0.0742: not below 0.05
    assert st.difference_p([-v for v in d]) == pytest.approx(st.difference_p(d), rel=1e-12)
    assert st.difference_p([2.0, 2.0, 2.0]) == 0.0 and st.difference_p([0.0, 0.0]) == 1.0
    with pytest.raises(ValueError, match="2 or more seeds"):
        st.difference_p([1.0])


def test_two_one_sided_tests_show_equivalence_within_the_margin():
    d = [0.1, 0.3, 0.5]  # mean 0.3, sd 0.2, se 0.2 / sqrt 3: the upper test decides
    se = 0.2 / math.sqrt(3)
    want = max(sf2((0.3 + 1.0) / se), sf2((1.0 - 0.3) / se))
    assert want == pytest.approx(0.01308, abs=1e-5)
    assert st.equivalence_p(d, 1.0) == pytest.approx(want, rel=1e-9)  # below 0.05: like random within +-1
    assert st.equivalence_p(d, 0.4) > 0.05  # a margin inside the spread: not shown
    wide = [-3.0, 0.0, 3.0]  # mean 0 but sd 3: the mean is near 0 and still not shown within +-1
    assert st.equivalence_p(wide, 1.0) == pytest.approx(sf2(1.0 / (3.0 / math.sqrt(3))), rel=1e-9)
    assert st.equivalence_p(wide, 1.0) > 0.05 and st.difference_p(wide) == 1.0  # neither like nor unlike
    assert st.equivalence_p([0.5, 0.5], 1.0) == 0.0 and st.equivalence_p([1.5, 1.5], 1.0) == 1.0


def test_holm_adjusts_in_step_down_order_and_keeps_the_given_order():
    assert st.holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])  # 3 x 0.01, 2 x 0.03, max(1 x 0.04, 0.06)
    assert st.holm([0.04, 0.001]) == pytest.approx([0.04, 0.002])
    assert st.holm([0.6, 0.5]) == [1.0, 1.0] and st.holm([0.02]) == [0.02] and st.holm([]) == []


def test_the_seeds_for_80_percent_power():
    # the paired t-test at half a standard deviation: 34 pairs (as G*Power gives; the normal
    # approximation ((1.96 + 0.84) / 0.5)^2 = 31.4 is a little low)
    assert st.seeds_for_power("difference", -2.0, 4.0) == 34
    assert st.difference_power(34, 2.0, 4.0) >= 0.8 > st.difference_power(33, 2.0, 4.0)
    assert st.difference_power(20, 0.0, 4.0) == pytest.approx(0.05, abs=1e-9)  # no effect: the test's size
    assert st.seeds_for_power("difference", 0.0, 4.0) is None
    n = st.seeds_for_power("equivalence", 0.2, 1.5, margin=1.0)
    assert st.equivalence_power(n, 0.2, 1.5, 1.0) >= 0.8 > st.equivalence_power(n - 1, 0.2, 1.5, 1.0)
    assert st.seeds_for_power("equivalence", 1.2, 1.5, margin=1.0) is None  # beyond the margin: never
    rng = np.random.default_rng(0)  # the TOST's power by simulation, at the n it gives
    sims = rng.normal(0.2, 1.5, (4000, n))
    shown = np.mean([st.equivalence_p(row, 1.0) < 0.05 for row in sims])
    assert shown == pytest.approx(0.8, abs=0.04)


def test_p_values_are_written_to_three_decimals_and_small_ones_as_a_bound():
    from watermaze_mj.reports.intervals import format_p

    assert [format_p(p) for p in (0.9871, 0.05, 0.0012, 0.00099, 0.0)] == ["0.987", "0.050", "0.001", "< 0.001",
                                                                          "< 0.001"]


def test_mcnemars_exact_test_counts_only_the_seeds_where_the_two_differ():
    from watermaze_mj.reports.intervals import paired_count_p

    # 8 seeds reached by a alone, 1 by b alone, 1 by both: binomial(8 of 9, 1/2), two-sided = 2 * 10/512
    a = [True] * 9 + [False]
    b = [False] * 8 + [True, True]
    assert paired_count_p(a, b) == pytest.approx(2 * (1 + 9) / 2 ** 9)
    assert paired_count_p([True, False], [True, False]) is None  # no seed where they differ
    assert paired_count_p([True], [False]) == pytest.approx(1.0)  # one discordant seed tells nothing
