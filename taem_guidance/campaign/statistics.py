"""The statistics a campaign's claims rest on: exact binomial bounds, paired tests, bootstrap intervals.

* ``clopper_pearson``: the exact two-sided interval of a success rate;
* ``lower_bound``: the exact one-sided lower confidence bound, the form of a certification claim
  ("success probability >= 99.73 % with 90 % confidence" holds when the 90 % lower bound is at
  least 0.9973);
* ``flights_needed``: how many flights such a claim needs with a given number of failures (with
  none, N >= ln(1 - confidence) / ln(p): 852 flights for 99.73 % at 90 %);
* ``mcnemar_exact``: McNemar's exact test of two classifiers of the same flights (the flights that
  joined and left a box), two-sided, on the discordant pairs alone;
* ``bootstrap_interval``: a percentile bootstrap interval of a statistic of paired differences,
  from a seeded generator so that it reruns to the digit.
"""

import math
from collections.abc import Callable

import numpy as np
from scipy.stats import beta, binomtest

CONFIDENCE = 0.95
# 3 sigma of a normal distribution, one-sided: the success probability of a "3-sigma" claim.
THREE_SIGMA_RATE = 0.9973
CLAIM_CONFIDENCE = 0.90
BOOTSTRAP_RESAMPLES = 2000
BOOTSTRAP_SEED = 2027


def clopper_pearson(successes: int, trials: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Exact (Clopper-Pearson) two-sided interval of a binomial proportion; (0, 1) without trials."""
    if trials == 0:
        return (0.0, 1.0)
    tail = (1.0 - confidence) / 2.0
    low = 0.0 if successes == 0 else float(beta.ppf(tail, successes, trials - successes + 1))
    high = 1.0 if successes == trials else float(beta.ppf(1.0 - tail, successes + 1, trials - successes))
    return (low, high)


def lower_bound(successes: int, trials: int, confidence: float) -> float:
    """Exact (Clopper-Pearson) one-sided lower confidence bound of a binomial proportion; 0 without trials.

    The true rate is at least this with probability ``confidence``: beta.ppf(1 - confidence, s, n - s + 1).
    """
    if trials == 0 or successes == 0:
        return 0.0
    return float(beta.ppf(1.0 - confidence, successes, trials - successes + 1))


def flights_needed(rate: float, confidence: float, failures: int = 0) -> int:
    """The fewest flights with ``failures`` failures whose ``confidence`` lower bound reaches ``rate``."""
    if not (0.0 < rate < 1.0 and 0.0 < confidence < 1.0 and failures >= 0):
        raise ValueError(f"need 0 < rate < 1, 0 < confidence < 1 and failures >= 0, got {rate}, {confidence}, "
                         f"{failures}")
    trials = max(failures + 1, math.ceil(math.log(1.0 - confidence) / math.log(rate)))
    while lower_bound(trials - failures, trials, confidence) < rate:
        trials += 1
    return trials


def mcnemar_exact(joined: int, left: int) -> float:
    """Two-sided exact McNemar p-value of ``joined`` flights that only the second classifier counts
    and ``left`` that only the first does (a binomial test of the discordant pairs at 1/2); 1 with none."""
    discordant = joined + left
    if discordant == 0:
        return 1.0
    return float(binomtest(joined, discordant, 0.5).pvalue)


def bootstrap_interval(values: np.ndarray, statistic: Callable[..., np.ndarray] = np.median,
                       confidence: float = CONFIDENCE, resamples: int = BOOTSTRAP_RESAMPLES,
                       seed: int = BOOTSTRAP_SEED) -> tuple[float, float] | None:
    """Percentile bootstrap interval of ``statistic`` (a numpy reduction taking ``axis``) over the
    finite ``values``; None without any."""
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    if values.size == 0:
        return None
    rng = np.random.default_rng(seed)
    # In blocks of resamples, so that 10,000 flights x 2,000 resamples stay small in memory.
    block = max(1, 2_000_000 // values.size)
    estimates = np.concatenate([statistic(values[rng.integers(0, values.size, size=(min(block, resamples - start),
                                                                                   values.size))], axis=1)
                                for start in range(0, resamples, block)])
    tail = 100.0 * (1.0 - confidence) / 2.0
    return float(np.percentile(estimates, tail)), float(np.percentile(estimates, 100.0 - tail))
