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
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.stats import vonmises

TWO_PI = 2.0 * np.pi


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
