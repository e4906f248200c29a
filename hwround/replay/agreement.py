"""How well a policy's entry decisions agree with recorded drivers', by statistics a constant policy cannot win.

Most frames of a wait are of one kind, so the share of matching frames rewards a constant: always *enter* matches
every enter frame. Here the decisions are scored as a classifier of the reference's *enter* (positive) against
*stay* (negative), from the full confusion over all frames:

* balanced accuracy ``(TPR + TNR) / 2``: 0.5 for every constant and for guessing at any rate;
* Cohen's kappa ``(p_o - p_e) / (1 - p_e)``, the agreement beyond what the two base rates give by chance (0 for a
  constant);
* Matthews' correlation ``(TP TN - FP FN) / sqrt((TP + FP)(TP + FN)(TN + FP)(TN + FN))`` (0 for a constant);
* intervals by the bootstrap over *vehicles* (a wait's frames are far from independent: its sequences are
  resampled whole, :func:`bootstrap_interval`);
* the **go time** (the first frame a decider says enter) against the reference's: the median absolute error and
  the share within ``GO_TOLERANCE``; a policy that never says enter in a sequence misses it;
* the **premature enter rate**: of the frames at which a circulating vehicle reaches the entry's merge point within
  ``PREMATURE_LAG`` seconds (or is inside its conflict zone), the share at which the decider says enter.

And two fits the replay's baselines use, each from recordings other than those it is scored on:

* :func:`median_wait`: the clock-only policy's wait (seconds from the stop to the go instant);
* :func:`fit_critical_gap`: the critical gap by maximum likelihood (Troutbeck's estimator, as the HCM's): each
  driver's critical gap is drawn from N(mu, sigma); a driver who rejected a largest gap ``r`` and accepted ``a``
  has a critical gap between them, with probability ``Phi((a - mu) / sigma) - Phi((r - mu) / sigma)``. The gap
  offered at a frame is the time until the next circulating vehicle not yet in the conflict zone reaches the
  merge point (drivers go as the one passing clears: the gap they take is the one behind it).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

#: A go time this close to the reference's (s) counts as right.
GO_TOLERANCE = 1.0
#: A circulating vehicle this close to the merge point (s) makes an enter premature.
PREMATURE_LAG = 3.0
#: Bootstrap resamples, and the interval's coverage.
BOOTSTRAP_SAMPLES = 1000
CONFIDENCE = 0.95
#: The grid the critical gap's likelihood is maximised over: mean and standard deviation (s).
GAP_MEANS = np.arange(0.2, 12.0 + 1e-9, 0.05)
GAP_SIGMAS = np.arange(0.1, 4.0 + 1e-9, 0.05)


@dataclass(frozen=True)
class Confusion:
    """Frame counts of a decider (enter = positive) against a reference."""

    tp: int  # both enter
    tn: int  # both stay
    fp: int  # the decider enters, the reference stays
    fn: int  # the decider stays, the reference enters

    @classmethod
    def of(cls, decided: Sequence[bool], reference: Sequence[bool]) -> Confusion:
        d, r = np.asarray(decided, dtype=bool), np.asarray(reference, dtype=bool)
        if d.shape != r.shape:
            raise ValueError(f"{len(d)} decisions against {len(r)} reference frames; they must pair up")
        return cls(int((d & r).sum()), int((~d & ~r).sum()), int((d & ~r).sum()), int((~d & r).sum()))

    def __add__(self, other: Confusion) -> Confusion:
        return Confusion(self.tp + other.tp, self.tn + other.tn, self.fp + other.fp, self.fn + other.fn)

    @property
    def frames(self) -> int:
        return self.tp + self.tn + self.fp + self.fn

    @property
    def accuracy(self) -> float:
        return (self.tp + self.tn) / self.frames if self.frames else math.nan

    @property
    def balanced_accuracy(self) -> float:
        """(TPR + TNR) / 2; nan when the reference has frames of one kind only."""
        if not (self.tp + self.fn and self.tn + self.fp):
            return math.nan
        return (self.tp / (self.tp + self.fn) + self.tn / (self.tn + self.fp)) / 2

    @property
    def kappa(self) -> float:
        """Cohen's kappa: (p_o - p_e) / (1 - p_e), p_e from the two enter rates."""
        n = self.frames
        if not n:
            return math.nan
        p_o = (self.tp + self.tn) / n
        p_e = ((self.tp + self.fp) * (self.tp + self.fn) + (self.tn + self.fn) * (self.tn + self.fp)) / n**2
        return (p_o - p_e) / (1 - p_e) if p_e < 1 else math.nan

    @property
    def mcc(self) -> float:
        """Matthews' correlation; 0 when a margin is empty (a constant decider)."""
        denominator = (self.tp + self.fp) * (self.tp + self.fn) * (self.tn + self.fp) * (self.tn + self.fn)
        if not self.frames:
            return math.nan
        return (self.tp * self.tn - self.fp * self.fn) / math.sqrt(denominator) if denominator else 0.0


def bootstrap_interval(
    clusters: Sequence[Confusion],
    statistic: Callable[[Confusion], float],
    samples: int = BOOTSTRAP_SAMPLES,
    confidence: float = CONFIDENCE,
    seed: int = 0,
) -> tuple[float, float]:
    """The percentile interval of ``statistic`` over resamples of whole clusters (one per vehicle's wait)."""
    if not clusters:
        return math.nan, math.nan
    counts = np.array([[c.tp, c.tn, c.fp, c.fn] for c in clusters])
    rng = np.random.default_rng(seed)
    picks = rng.integers(len(clusters), size=(samples, len(clusters)))
    totals = counts[picks].sum(axis=1)  # (samples, 4)
    values = np.array([statistic(Confusion(*map(int, row))) for row in totals])
    values = values[np.isfinite(values)]
    if not len(values):
        return math.nan, math.nan
    tail = (1 - confidence) / 2 * 100
    low, high = np.percentile(values, [tail, 100 - tail])
    return float(low), float(high)


def go_time(times: Sequence[float], enters: Sequence[bool]) -> float | None:
    """The time of the first enter frame (None: it never enters)."""
    return next((float(t) for t, e in zip(times, enters) if e), None)


@dataclass(frozen=True)
class GoTimeError:
    """The decider's go times against the reference's over the sequences in which the reference goes."""

    median_abs: float  # seconds, over the sequences in which both go
    within: float  # share of those sequences with both going within the tolerance of each other
    never: int  # sequences in which the decider never says enter (and the reference does)
    sequences: int


def go_time_error(
    pairs: Sequence[tuple[Sequence[float], Sequence[bool], Sequence[bool]]], tolerance: float = GO_TOLERANCE
) -> GoTimeError:
    """``pairs``: (times, decided, reference) per sequence. A sequence the decider never enters counts against
    ``within`` and is left out of the median."""
    errors, never, n = [], 0, 0
    for times, decided, reference in pairs:
        ref = go_time(times, reference)
        if ref is None:
            continue
        n += 1
        mine = go_time(times, decided)
        if mine is None:
            never += 1
        else:
            errors.append(abs(mine - ref))
    errors_ = np.array(errors)
    median = float(np.median(errors_)) if len(errors_) else math.nan
    within = float((errors_ <= tolerance + 1e-9).sum() / n) if n else math.nan
    return GoTimeError(median, within, never, n)


def premature_rate(decided: Sequence[bool], lags: Sequence[float], threshold: float = PREMATURE_LAG) -> float:
    """Of the frames whose lag (s; 0 while a circulating vehicle is inside the zone) is under ``threshold``,
    the share the decider enters at (nan: no such frame)."""
    d, lag = np.asarray(decided, dtype=bool), np.asarray(lags, dtype=float)
    close = lag < threshold
    return float(d[close].mean()) if close.any() else math.nan


def median_wait(waits: Sequence[tuple[Sequence[float], Sequence[bool]]]) -> float:
    """The median over sequences of the seconds from the first frame (the stop) to the first enter frame."""
    values = [go - times[0] for times, enters in waits if (go := go_time(times, enters)) is not None]
    if not values:
        raise ValueError("no sequence has an enter frame: a wait cannot be fitted")
    return float(np.median(values))


def accepted_and_rejected(
    gaps: Sequence[float], enters: Sequence[bool], blocked: Sequence[bool] | None = None
) -> tuple[float, float] | None:
    """A driver's accepted gap (the gap offered at their first enter frame) and largest rejected gap (the largest
    offered over their stay frames, leaving out those at which a circulating vehicle blocks the zone: waiting for
    it to pass rejects nothing; -inf with none); None when they never enter."""
    first = next((k for k, e in enumerate(enters) if e), None)
    if first is None:
        return None
    free = [not b for b in blocked] if blocked is not None else [True] * len(gaps)
    rejected = max((float(x) for x, f in zip(gaps[:first], free[:first]) if f), default=-math.inf)
    return float(gaps[first]), rejected


#: Abramowitz & Stegun 7.1.26: erf(x) = 1 - (a1 t + ... + a5 t^5) exp(-x^2), t = 1 / (1 + p x), |error| < 1.5e-7.
_ERF_P = 0.3275911
_ERF_A = (0.254829592, -0.284496736, 1.421413741, -1.453152027, 1.061405429)


def normal_cdf(x: np.ndarray) -> np.ndarray:
    """The standard normal's CDF, Phi(x) = (1 + erf(x / sqrt 2)) / 2, vectorised (A&S 7.1.26, error < 1e-7)."""
    z = np.abs(np.asarray(x, dtype=float)) / math.sqrt(2.0)
    t = 1.0 / (1.0 + _ERF_P * z)
    poly = t * (_ERF_A[0] + t * (_ERF_A[1] + t * (_ERF_A[2] + t * (_ERF_A[3] + t * _ERF_A[4]))))
    erf = 1.0 - poly * np.exp(-z * z)
    return 0.5 * (1.0 + np.sign(x) * erf)


@dataclass(frozen=True)
class GapFit:
    """The critical gap's distribution fitted to drivers' accepted and rejected lags."""

    mean: float  # seconds
    sigma: float  # seconds
    drivers: int  # drivers used
    left_out: int  # drivers whose accepted lag is not above their largest rejected one (no interval to fit)


def fit_critical_gap(
    drivers: Sequence[tuple[float, float]], means: np.ndarray = GAP_MEANS, sigmas: np.ndarray = GAP_SIGMAS
) -> GapFit:
    """The maximum-likelihood (mean, sigma) over the grid ``means`` x ``sigmas`` (see the module's docstring);
    ``drivers`` holds (accepted, largest rejected) lags. Lags beyond the grid's largest mean + 5 sigma are
    clipped there (an empty ring's infinite lag says only 'larger than any critical gap')."""
    usable = [(a, r) for a, r in drivers if a > r]
    if not usable:
        raise ValueError("no driver accepted a lag larger than they rejected: a critical gap cannot be fitted")
    cap = float(means.max() + 5 * sigmas.max())
    a = np.clip([u[0] for u in usable], -cap, cap)
    r = np.clip([u[1] for u in usable], -cap, cap)
    mu, sigma = means[:, None, None], sigmas[None, :, None]
    p = normal_cdf((a - mu) / sigma) - normal_cdf((r - mu) / sigma)
    loglik = np.log(np.maximum(p, 1e-300)).sum(axis=2)
    i, j = np.unravel_index(int(np.argmax(loglik)), loglik.shape)
    return GapFit(float(means[i]), float(sigmas[j]), len(usable), len(drivers) - len(usable))


#: The grids :func:`fit_gap_and_clearance` searches (seconds).
CLEARANCE_GAPS = np.round(np.arange(0.0, 10.01, 0.25), 2)
CLEARANCES = np.round(np.arange(0.0, 6.01, 0.25), 2)


@dataclass(frozen=True)
class ClearanceFit:
    """The two thresholds of gap acceptance with clearance, fitted to drivers' frames."""

    gap: float  # seconds the next crossing vehicle needs at least to reach the zone
    clearance: float  # seconds within which those inside must have left it
    balanced_accuracy: float  # on the frames it was fitted on
    frames: int


def fit_gap_and_clearance(
    frames: Sequence[tuple[float, float, bool]], gaps: np.ndarray = CLEARANCE_GAPS, clearances: np.ndarray = CLEARANCES
) -> ClearanceFit:
    """The (gap, clearance) of the grid whose rule "enter iff arrival >= gap and clearing <= clearance" has the
    highest balanced accuracy on ``frames`` (arrival, clearing, the driver entered) — the measure the test
    scores, so a rule that enters at every frame scores 0.5, not the base rate. Ties go to the smallest gap,
    then the smallest clearance (the most cautious of the equally good).

    :raises ValueError: no frames, or frames of one class only (nothing to tell apart).
    """
    if not frames:
        raise ValueError("no frames to fit gap acceptance with clearance on")
    arrival = np.array([f[0] for f in frames], dtype=float)
    clearing = np.array([f[1] for f in frames], dtype=float)
    enter = np.array([bool(f[2]) for f in frames])
    if enter.all() or not enter.any():
        raise ValueError("the frames hold one decision only: gap acceptance with clearance cannot be fitted")
    go = (arrival[None, None, :] >= gaps[:, None, None]) & (clearing[None, None, :] <= clearances[None, :, None])
    tpr = (go & enter).sum(axis=2) / enter.sum()
    tnr = (~go & ~enter).sum(axis=2) / (~enter).sum()
    score = 0.5 * (tpr + tnr)
    i, j = np.unravel_index(int(np.argmax(score)), score.shape)
    return ClearanceFit(float(gaps[i]), float(clearances[j]), float(score[i, j]), len(frames))
