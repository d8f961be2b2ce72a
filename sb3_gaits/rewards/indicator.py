"""The expected phase indicator E[I(phi)] of the paper's Eq. (1).

A phase runs from a random start A to a random end B on the gait cycle, both Von Mises
distributed around the nominal boundaries. The reward uses the expectation of the indicator
"phi lies inside the phase", which is a smooth, periodic bump that tends to the hard 0/1
indicator of [start, end) as the concentration kappa grows.

Which formula, and why not the paper's product form
---------------------------------------------------
The paper writes P(A < phi < B) = P(A < phi) * (1 - P(B < phi)). On a circle "A < phi" has no
meaning without choosing where the circle is cut, and with the cut at 0 the product is wrong
for any phase that starts at 0 or wraps past 1 (a stance phase [0.6, 1.2) would come out as
zero on [0, 0.2)). We use the *lifted difference form* instead:

    E[I(phi)] = F(2*pi*(phi - a)) - F(2*pi*(phi - b)),    a < b <= a + 1,

where F is the Von Mises CDF (mean 0, concentration kappa) continued to the whole real line by
F(x + 2*pi) = F(x) + 1. It is the exact expectation of sum_k 1[A' < phi + k < B'] for lifted
boundaries A' = a + noise, B' = b + noise (noise in (-1/2, 1/2] of a cycle), which equals the
circular indicator except on the negligible event that the noise reverses or doubles the
phase. Consequences that the tests check: it is periodic in phi with period 1, it lies in
[0, 1] for a, b drawn with a shared kappa, complementary phases sum to exactly 1, its integral
over one cycle is exactly the phase length b - a, and it tends to 1[a <= phi < b] as kappa grows.

Two ways to compute it
----------------------
:func:`expected_indicator` evaluates F with scipy at any phi (scipy's CDF is a series below
kappa = 50 and a normal approximation from there on, about 1e-6 off).
:func:`expected_indicator_grid` samples a weighted sum of phases on a grid of one cycle, the
lookup table the gaits interpolate each step, from F's sine series (Fourier coefficients
I_n(kappa) / I_0(kappa)) with one inverse FFT: exact to rounding at every kappa it takes, and
about 25 times faster for a gait's table (BENCHMARKS.md), which counts where an env draws a
new gait several times an episode.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import ive
from scipy.stats import vonmises

TWO_PI = 2.0 * np.pi

#: Fourier terms of the Von Mises CDF below this size are dropped (rounding is 1e-16 anyway).
_NEGLIGIBLE_TERM = 1e-18


def check_kappa(kappa: float) -> float:
    """Return ``kappa`` as a float; ``ValueError`` unless it is a positive finite number."""
    kappa = float(kappa)
    if not np.isfinite(kappa) or kappa <= 0.0:
        raise ValueError(f"kappa must be a positive finite number, got {kappa!r}")
    return kappa


def lifted_vonmises_cdf(x: ArrayLike, kappa: float) -> NDArray[np.float64]:
    """Von Mises CDF (mean 0) continued to the real line so that F(x + 2*pi) = F(x) + 1.

    :param x: angles in radians, any real value.
    :param kappa: concentration, > 0.
    """
    x = np.asarray(x, dtype=np.float64)
    turns = np.floor((x + np.pi) / TWO_PI)
    wrapped = x - TWO_PI * turns  # in [-pi, pi), where scipy's CDF runs from 0 to 1
    return turns + vonmises.cdf(wrapped, check_kappa(kappa))


def expected_indicator(
    phi: ArrayLike, start: float, end: float, kappa: float
) -> NDArray[np.float64]:
    """E[I(phi)] = P(A < phi < B) for one phase with Von Mises boundaries (paper Eq. 1).

    Uses the lifted difference form described in the module docstring, which is right on the
    circle, including phases that start at 0 or wrap past 1.

    :param phi: cycle time(s) in cycle units; any real value, the result has period 1.
    :param start: nominal phase start, in cycle units.
    :param end: nominal phase end, in cycle units. An ``end <= start`` wraps past 1 (it is
        read as ``end + 1``); the phase length ``end - start`` must end up in (0, 1].
    :param kappa: Von Mises concentration shared by start and end (kappa = 1 / std**2, std in
        radians of the 2*pi cycle).
    :return: array of the shape of ``phi`` with values in [0, 1].
    """
    start, end = lift_phase(start, end)
    phi = np.asarray(phi, dtype=np.float64)
    return lifted_vonmises_cdf(TWO_PI * (phi - start), kappa) - lifted_vonmises_cdf(
        TWO_PI * (phi - end), kappa
    )


def lift_phase(start: float, end: float) -> tuple[float, float]:
    """Return (start, end) with ``start < end <= start + 1``, reading ``end <= start`` as a wrap.

    :raises ValueError: if the boundaries are not finite or the phase length is not in (0, 1].
    """
    start, end = float(start), float(end)
    if not (np.isfinite(start) and np.isfinite(end)):
        raise ValueError(f"phase boundaries must be finite, got start={start}, end={end}")
    if end <= start:
        end += 1.0
    length = end - start
    if not 0.0 < length <= 1.0 + 1e-12:
        raise ValueError(
            f"phase [{start}, {end}) has length {length}; a phase covers a fraction in (0, 1] "
            "of the cycle"
        )
    return start, end


@lru_cache(maxsize=32)
def _cdf_series(kappa: float, max_terms: int) -> NDArray[np.float64] | None:
    """(1 / pi) * (I_n(kappa) / I_0(kappa)) / n for n = 1, 2, ...: the sine coefficients of the
    Von Mises CDF, F(x) = (x + pi) / (2 pi) + sum_n c_n sin(n x), up to the last term that is
    not negligible; None if more than ``max_terms`` are not."""
    n = np.arange(1, max_terms + 1)
    coefficients = ive(n, kappa) / ive(0, kappa) / (np.pi * n)  # ive: no overflow at any kappa
    kept = np.flatnonzero(coefficients > _NEGLIGIBLE_TERM)
    if len(kept) and kept[-1] == max_terms - 1:
        return None
    return coefficients[: kept[-1] + 1 if len(kept) else 0]


def expected_indicator_grid(
    starts: ArrayLike, ends: ArrayLike, weights: ArrayLike, kappa: float, size: int
) -> NDArray[np.float64]:
    """sum_p weights[p] * E[I_p(k / size)] for k = 0, ..., size: a weighted sum of phases'
    expected indicators (:func:`expected_indicator`) on a grid of one cycle, shape
    (size + 1, m) for ``weights`` of shape (n_phases, m).

    The same numbers as summing :func:`expected_indicator` (to rounding), and faster: with
    F's sine series, E[I(phi)] = (b - a) + sum_n c_n (sin 2 pi n (phi - a) - sin 2 pi n
    (phi - b)), so the whole grid is one inverse FFT of the phases' summed coefficients (the
    series is cut where its terms drop below 1e-18; a kappa too large for ``size / 2`` terms
    falls back to the CDF itself). A multi-gait env builds a grid for every gait it draws,
    several times an episode.

    :param starts: nominal phase starts, cycle units (any real; an end <= start wraps).
    :param ends: nominal phase ends, cycle units.
    :param weights: (n_phases, m) weight of each phase in each of the m sums.
    :param kappa: Von Mises concentration shared by every boundary.
    :param size: grid intervals per cycle (the last point repeats the first).
    """
    kappa = check_kappa(kappa)
    lifted = np.array([lift_phase(a, b) for a, b in zip(starts, ends, strict=True)]).reshape(-1, 2)
    weights = np.asarray(weights, dtype=np.float64).reshape(len(lifted), -1)
    series = _cdf_series(kappa, size // 2)
    if series is None:
        phi = np.arange(size + 1) / size
        indicators = [expected_indicator(phi, a, b, kappa) for a, b in lifted]
        return np.stack(indicators, axis=-1) @ weights
    n = np.arange(1, len(series) + 1)
    # sin(2 pi n (phi - a)) = Im(exp(2 pi i n phi) exp(-2 pi i n a)): per sum and term n, the
    # phases' weighted exp(-2 pi i n a) - exp(-2 pi i n b), then one inverse FFT over phi.
    boundaries = np.exp(-2j * np.pi * np.outer(lifted[:, 0], n)) - np.exp(
        -2j * np.pi * np.outer(lifted[:, 1], n)
    )
    spectrum = np.zeros((size, weights.shape[1]), dtype=np.complex128)
    spectrum[1 : len(n) + 1] = (boundaries * series).T @ weights
    periodic = np.fft.ifft(spectrum, axis=0).imag * size
    lengths = (lifted[:, 1] - lifted[:, 0]) @ weights
    grid = np.empty((size + 1, weights.shape[1]))
    grid[:size] = lengths + periodic
    grid[size] = grid[0]
    return grid
