"""The human decision test's statistics (hwround.replay.agreement), against hand-computed values: a constant policy
cannot score above chance, the bootstrap resamples vehicles, the critical gap's likelihood fit finds a known gap."""

import math

import numpy as np
import pytest

from hwround.replay.agreement import (
    Confusion,
    accepted_and_rejected,
    bootstrap_interval,
    fit_critical_gap,
    go_time_error,
    median_wait,
    normal_cdf,
    premature_rate,
)


def test_confusion_scores_hand_values():
    c = Confusion.of([1, 1, 1, 0, 0, 1, 0, 0, 0, 0], [1, 1, 1, 1, 1, 0, 0, 0, 0, 0])
    assert (c.tp, c.tn, c.fp, c.fn) == (3, 4, 1, 2)
    assert c.accuracy == pytest.approx(0.7)
    assert c.balanced_accuracy == pytest.approx((3 / 5 + 4 / 5) / 2)
    # p_o = 0.7; p_e = (4 * 5 + 6 * 5) / 100 = 0.5
    assert c.kappa == pytest.approx((0.7 - 0.5) / 0.5)
    assert c.mcc == pytest.approx((3 * 4 - 1 * 2) / math.sqrt(4 * 5 * 5 * 6))


@pytest.mark.parametrize("constant", [True, False])
def test_a_constant_scores_chance_whatever_the_base_rate(constant):
    reference = [True] * 90 + [False] * 10  # a constant 'enter' matches 90 % of the frames
    c = Confusion.of([constant] * 100, reference)
    assert c.accuracy == pytest.approx(0.9 if constant else 0.1)
    assert (c.balanced_accuracy, c.kappa, c.mcc) == (0.5, 0.0, 0.0)


def test_mismatched_lengths_are_refused():
    with pytest.raises(ValueError, match="3 decisions against 2 reference frames"):
        Confusion.of([True, False, True], [True, False])


def test_the_bootstrap_resamples_whole_vehicles():
    perfect = Confusion(5, 5, 0, 0)
    assert bootstrap_interval([perfect] * 7, lambda c: c.balanced_accuracy) == (1.0, 1.0)
    clusters = [Confusion(5, 5, 0, 0), Confusion(0, 0, 5, 5), Confusion(4, 4, 1, 1)]
    low, high = bootstrap_interval(clusters, lambda c: c.balanced_accuracy, seed=3)
    point = sum(clusters, Confusion(0, 0, 0, 0)).balanced_accuracy
    assert 0.0 <= low < point < high <= 1.0
    assert bootstrap_interval(clusters, lambda c: c.balanced_accuracy, seed=3) == (low, high)  # seeded


def test_go_time_error_hand_values():
    times = [0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4]
    human = [False, False, True, True, True, True, True, True]  # goes at 0.4
    pairs = [
        (times, [False] * 7 + [True], human),  # goes at 1.4: 1.0 s late, within 1 s
        (times, [True] * 8, human),  # goes at 0.0: 0.4 s early
        (times, [False] * 8, human),  # never
        (times, [True] * 8, [False] * 8),  # the reference never goes: not counted
    ]
    err = go_time_error(pairs)
    assert err.sequences == 3 and err.never == 1
    assert err.median_abs == pytest.approx(0.7) and err.within == pytest.approx(2 / 3)


def test_premature_rate_counts_only_frames_with_a_close_vehicle():
    decided = [True, True, False, True, False]
    lags = [0.0, 2.9, 1.0, 3.0, math.inf]
    assert premature_rate(decided, lags) == pytest.approx(2 / 3)  # 0.0, 2.9, 1.0 are under 3 s
    assert math.isnan(premature_rate([True], [math.inf]))


def test_median_wait_and_the_accepted_and_rejected_lags():
    times = [0.0, 0.2, 0.4, 0.6]
    assert median_wait([(times, [False, True, True, True]), (times, [False, False, False, True])]) == pytest.approx(0.4)
    with pytest.raises(ValueError, match="no sequence has an enter frame"):
        median_wait([(times, [False] * 4)])
    assert accepted_and_rejected([1.0, 2.5, 2.0, 6.0], [False, False, False, True]) == (6.0, 2.5)
    # While a circulating vehicle blocks the zone, waiting rejects nothing: 2.5 s was offered behind it.
    blocked = [False, True, False, False]
    assert accepted_and_rejected([1.0, 2.5, 2.0, 6.0], [False, False, False, True], blocked) == (6.0, 2.0)
    assert accepted_and_rejected([4.0, 1.0], [True, True]) == (4.0, -math.inf)
    assert accepted_and_rejected([4.0, 1.0], [False, False]) is None


def test_normal_cdf_matches_erf():
    x = np.linspace(-6, 6, 241)
    exact = np.array([0.5 * (1 + math.erf(v / math.sqrt(2))) for v in x])
    assert np.abs(normal_cdf(x) - exact).max() < 2e-7


def test_the_likelihood_fit_finds_a_known_critical_gap():
    """Drivers with critical gaps drawn from N(4 s, 1 s) reject every lag below theirs and take the first above."""
    rng = np.random.default_rng(0)
    drivers = []
    for _ in range(400):
        critical, lags = rng.normal(4.0, 1.0), rng.exponential(4.0, size=40)
        accepted = np.flatnonzero(lags > critical)
        if len(accepted):
            k = accepted[0]
            drivers.append((float(lags[k]), float(lags[:k].max()) if k else -math.inf))
    fit = fit_critical_gap(drivers + [(1.0, 2.0)])  # one driver took less than they had refused: no interval
    assert abs(fit.mean - 4.0) < 0.25 and abs(fit.sigma - 1.0) < 0.3
    assert fit.drivers == len(drivers) and fit.left_out == 1
    with pytest.raises(ValueError, match="cannot be fitted"):
        fit_critical_gap([(1.0, 2.0)])


def test_gap_and_clearance_are_fitted_to_the_rule_that_tells_the_frames_apart():
    from hwround.replay.agreement import fit_gap_and_clearance

    # Drivers enter when the next car is >= 4 s away and the one inside leaves within 1.5 s.
    frames = [(a, c, a >= 4.0 and c <= 1.5) for a in (1.0, 3.0, 4.0, 6.0, np.inf) for c in (0.0, 1.0, 1.5, 3.0)]
    fit = fit_gap_and_clearance(frames)
    assert (fit.gap, fit.clearance, fit.balanced_accuracy, fit.frames) == (3.25, 1.5, 1.0, 20)
    with pytest.raises(ValueError, match="one decision only"):
        fit_gap_and_clearance([(1.0, 0.0, True), (2.0, 0.0, True)])
    with pytest.raises(ValueError, match="no frames"):
        fit_gap_and_clearance([])
