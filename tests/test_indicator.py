import numpy as np
import pytest

from sb3_gaits.rewards import expected_indicator, expected_indicator_grid, lifted_vonmises_cdf

PHI = np.linspace(0.0, 1.0, 501)
# (start, end): an ordinary phase, one starting at 0, one ending at 1, and phases wrapping past 1
# written both ways.
PHASES = [(0.2, 0.6), (0.0, 0.4), (0.6, 1.0), (0.8, 1.3), (0.7, 0.1), (0.0, 1.0)]


@pytest.mark.parametrize("start,end", PHASES)
@pytest.mark.parametrize("kappa", [4.0, 25.0, 100.0])
def test_bounded_and_periodic(start, end, kappa):
    value = expected_indicator(PHI, start, end, kappa)
    assert np.all(value >= -1e-12) and np.all(value <= 1 + 1e-12)
    for shift in (1.0, -1.0, 3.0):
        np.testing.assert_allclose(
            expected_indicator(PHI + shift, start, end, kappa), value, atol=1e-12
        )


@pytest.mark.parametrize("split", [0.0, 0.3, 0.75, 0.95])
@pytest.mark.parametrize("ratio", [0.2, 0.5, 0.8])
def test_complementary_phases_sum_to_one(split, ratio):
    first = expected_indicator(PHI, split, split + ratio, 25.0)
    second = expected_indicator(PHI, split + ratio, split + 1.0, 25.0)
    np.testing.assert_allclose(first + second, 1.0, atol=1e-12)


@pytest.mark.parametrize("start,end", PHASES)
@pytest.mark.parametrize("kappa", [4.0, 25.0, 100.0])
def test_integral_is_phase_length(start, end, kappa):
    phi = (np.arange(20000) + 0.5) / 20000
    length = (end - start) % 1.0 or 1.0
    assert expected_indicator(phi, start, end, kappa).mean() == pytest.approx(length, abs=1e-6)


@pytest.mark.parametrize("start,end", PHASES)
def test_converges_to_hard_indicator(start, end):
    length = (end - start) % 1.0 or 1.0
    local = np.mod(PHI - start, 1.0)
    hard = (local < length).astype(float)
    # Away from the boundaries (more than 0.02 of a cycle) the error must shrink with kappa.
    far = np.minimum(np.abs(local), np.abs(local - length)) > 0.02
    far &= np.minimum(np.abs(local - 1.0), 1.0) > 0.02
    errors = [
        np.abs(expected_indicator(PHI, start, end, k) - hard)[far].max() for k in (25.0, 400.0, 1e4)
    ]
    assert errors[0] > errors[1] > errors[2] or errors[0] < 1e-9
    assert errors[2] < 1e-9


def _monte_carlo(phi, start, end, kappa, n, rng):
    a = rng.vonmises(2 * np.pi * start, kappa, size=(n, 1))
    b = rng.vonmises(2 * np.pi * end, kappa, size=(n, 1))
    x = 2 * np.pi * phi[None, :]
    # phi is inside the counter-clockwise arc from A to B.
    inside = np.mod(x - a, 2 * np.pi) < np.mod(b - a, 2 * np.pi)
    return inside.mean(axis=0)


@pytest.mark.parametrize(
    "start,end", [(0.2, 0.6), (0.0, 0.4), (0.8, 1.3), (0.7, 0.1), (0.35, 0.55)]
)
@pytest.mark.parametrize("kappa", [25.0, 100.0])
def test_agrees_with_monte_carlo(start, end, kappa):
    rng = np.random.default_rng(0)
    phi = np.linspace(0.0, 1.0, 41)
    estimate = _monte_carlo(phi, start, end, kappa, 200_000, rng)
    # Binomial standard error is at most 0.0011 here; the lifted form and the circular
    # indicator differ by ~1e-3 at most for these phase lengths.
    np.testing.assert_allclose(expected_indicator(phi, start, end, kappa), estimate, atol=6e-3)


def test_paper_product_form_breaks_at_the_wrap_but_ours_does_not():
    # Stance [0.6, 1.2): at phi = 0.1 the foot is mid-stance.
    from scipy.stats import vonmises

    def cut_at_zero_cdf(phi, mean):  # P(X < phi) on a circle cut at 0
        return vonmises.cdf(2 * np.pi * phi, 25.0, loc=2 * np.pi * mean) - vonmises.cdf(
            0.0, 25.0, loc=2 * np.pi * mean
        )

    product = cut_at_zero_cdf(0.1, 0.6) * (1 - cut_at_zero_cdf(0.1, 0.2))
    assert product < 0.01
    assert expected_indicator(0.1, 0.6, 1.2, 25.0) > 0.99


def test_lifted_cdf_adds_one_per_turn():
    x = np.linspace(-7, 7, 57)
    np.testing.assert_allclose(
        lifted_vonmises_cdf(x + 2 * np.pi, 10.0), lifted_vonmises_cdf(x, 10.0) + 1.0, atol=1e-12
    )
    assert np.all(np.diff(lifted_vonmises_cdf(x, 10.0)) > 0)


@pytest.mark.parametrize("kappa", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_kappa(kappa):
    with pytest.raises(ValueError, match="kappa"):
        expected_indicator(0.5, 0.0, 0.5, kappa)


def test_bad_phase_boundaries():
    with pytest.raises(ValueError, match="length"):
        expected_indicator(0.5, 0.0, 1.5, 25.0)
    with pytest.raises(ValueError, match="finite"):
        expected_indicator(0.5, float("nan"), 0.5, 25.0)


def lifted_cdf_by_quadrature(x: float, kappa: float) -> float:
    """The lifted Von Mises CDF from its density, for checks beyond scipy's CDF (which
    switches to a normal approximation from kappa = 50 on, about 1e-6 off)."""
    from scipy.integrate import quad
    from scipy.special import i0e

    turns = np.floor((x + np.pi) / (2 * np.pi))
    wrapped = x - 2 * np.pi * turns
    density = lambda t: np.exp(kappa * (np.cos(t) - 1.0)) / (2 * np.pi * i0e(kappa))  # noqa: E731
    # The density peaks sharply at 0 for a large kappa: split the integral there.
    if wrapped <= 0.0:
        return turns + quad(density, -np.pi, wrapped, epsabs=1e-15, limit=200)[0]
    below = quad(density, -np.pi, 0.0, epsabs=1e-15, limit=200)[0]
    return turns + below + quad(density, 0.0, wrapped, epsabs=1e-15, limit=200)[0]


@pytest.mark.parametrize("kappa", [0.5, 4.0, 25.0, 49.0, 1e6])
def test_the_grid_is_the_weighted_sum_of_indicators(kappa):
    starts, ends = zip(*PHASES, strict=True)
    weights = np.random.default_rng(3).normal(size=(len(PHASES), 3))
    grid = expected_indicator_grid(starts, ends, weights, kappa, 1024)
    phi = np.arange(1025) / 1024
    summed = np.stack([expected_indicator(phi, a, b, kappa) for a, b in PHASES], -1) @ weights
    assert grid.shape == (1025, 3)
    # 1e6 needs more sine terms than the grid holds: it falls back to the CDF itself.
    np.testing.assert_allclose(grid, summed, rtol=0, atol=1e-11)


@pytest.mark.parametrize("kappa", [25.0, 100.0, 400.0])
def test_the_grid_is_exact_where_scipy_approximates(kappa):
    start, end = 0.8, 1.3
    grid = expected_indicator_grid([start], [end], [[1.0]], kappa, 4096)[:, 0]
    # Inside the phase, on both of its edges and outside it.
    for k in (0, 48, 1024, 1232, 3200, 3264, 4080):
        phi = k / 4096
        exact = lifted_cdf_by_quadrature(2 * np.pi * (phi - start), kappa)
        exact -= lifted_cdf_by_quadrature(2 * np.pi * (phi - end), kappa)
        assert grid[k] == pytest.approx(exact, abs=1e-11)


def test_the_grid_checks_its_phases_and_kappa():
    with pytest.raises(ValueError, match="length"):
        expected_indicator_grid([0.0], [1.5], [[1.0]], 25.0, 64)
    with pytest.raises(ValueError, match="kappa"):
        expected_indicator_grid([0.0], [0.5], [[1.0]], 0.0, 64)
