"""The worst-case peak (Lemma 3 / Eq. 17, corrected): Mobius closed form against the plain recursion."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sensorsched_knockdown.bound import gap_times, iterate_peak, peak_from_samples, worst_case_peak


def _closed(W, V, d, c, rate=1.0, gap="corrected"):
    return float(peak_from_samples(np.array([W]), np.array([V]), np.array([d]), np.array([c]), rate, gap)[0])


@pytest.mark.parametrize("W, V, d, c, rate", [
    (0.5, 10.0, 1, 40, 1.0),
    (0.5, 10.0, 3, 40, 1.0),
    (0.9, 10.0, 7, 23, 2.0),
    (0.9, 10.0, 150, 400, 1.0),      # the [[V, 0], [1, V]] form overflows around here
    (0.9, 10.0, 300, 400, 1.0),
    (0.7, 5.0, 480, 600, 0.5),
    (1e6, 1e-3, 300, 500, 1.0),      # W / V = 1e9
    (3.0, 0.01, 150, 200, 1.0),
    (1e-3, 100.0, 20, 60, 1.0),
])
def test_closed_form_matches_iteration(W, V, d, c, rate):
    ref = iterate_peak(W, V, d, c, rate)
    assert _closed(W, V, d, c, rate) == pytest.approx(ref, rel=1e-11)


@pytest.mark.parametrize("gap", ["corrected", "published-2019", "published-2020"])
def test_every_gap_convention_matches_its_iteration(gap):
    for W, V, d, c, rate in [(0.5, 10.0, 4, 30, 1.0), (0.8, 3.0, 9, 50, 2.0), (0.2, 20.0, 120, 300, 1.0),
                             (0.3, 10.0, 3, 20, 0.5)]:
        assert _closed(W, V, d, c, rate, gap) == pytest.approx(iterate_peak(W, V, d, c, rate, gap), rel=1e-11)


@settings(max_examples=60, deadline=None)
@given(W=st.floats(1e-2, 1e3), V=st.floats(1e-2, 1e3), d=st.integers(1, 400), extra=st.integers(0, 300),
       rate=st.sampled_from([0.5, 1.0, 2.0, 5.0]))
def test_closed_form_is_the_fixed_point_of_the_cycle_map(W, V, d, extra, rate):
    c = d + extra
    lam = _closed(W, V, d, c, rate)
    assert np.isfinite(lam) and lam > 0
    # one cycle of the scalar recursion maps lambda to itself
    step, after = (float(x) for x in gap_times(np.array(c), np.array(d), rate))
    p = lam
    for k in range(d):
        p = p * V / (p + V) + (step if k < d - 1 else after) * W
    assert p == pytest.approx(lam, rel=1e-10)


def test_one_observation_is_the_quadratic_root():
    W, V, c = 0.37, 10.0, 41
    T = float(c)  # T_wc = (c + 1 - 1) / rate
    expect = (T * W + np.sqrt((T * W) ** 2 + 4 * T * W * V)) / 2
    assert _closed(W, V, 1, c) == pytest.approx(expect, rel=1e-14)


def test_zero_process_noise_gives_zero_and_no_nan():
    lam = peak_from_samples(np.zeros(4), np.full(4, 10.0), np.array([1, 5, 150, 900]), np.full(4, 1000), 1.0)
    assert np.array_equal(lam, np.zeros(4))


def test_huge_dwell_and_ratio_stay_finite():
    d = np.array([1, 10, 100, 500, 1000, 5000])
    lam = peak_from_samples(np.full(6, 1e8), np.full(6, 1e-8), d, np.full(6, 6000), 1.0)
    assert np.all(np.isfinite(lam)) and np.all(lam > 0)
    # with W / V this large one observation resets the variance to ~V, so lambda ~ T_wc W
    assert lam == pytest.approx((6000 + 1 - d) * 1e8, rel=1e-9)


def test_vectorised_over_points_and_batches():
    rng = np.random.default_rng(3)
    W, V = rng.uniform(0, 1, 5), rng.uniform(1, 20, 5)
    d = rng.integers(1, 30, size=(4, 5))
    c = np.array([40, 55, 70, 90])[:, None]
    lam = peak_from_samples(W[None], V[None], d, c, 1.0)
    assert lam.shape == (4, 5)
    for b in range(4):
        for i in range(5):
            assert lam[b, i] == pytest.approx(_closed(W[i], V[i], d[b, i], c[b, 0]), rel=1e-13)


def test_monotone_in_dwell_and_samples():
    W, V = np.full(60, 0.6), np.full(60, 10.0)
    d = np.arange(1, 61)
    for gap in ("corrected", "published-2019"):
        lam = peak_from_samples(W, V, d, np.full(60, 60), 1.0, gap)
        assert np.all(np.diff(lam) <= 1e-12 * lam[1:]), gap  # more observations: lower peak
        lam_c = peak_from_samples(W[:20], V[:20], np.full(20, 5), np.arange(60, 80), 1.0, gap)
        assert np.all(np.diff(lam_c) > 0), gap  # longer cycle: higher peak


def test_clamp_extends_by_the_continuous_sampling_value():
    W, V = np.full(3, 0.6), np.full(3, 10.0)
    clamped = peak_from_samples(W, V, np.array([30, 31, 90]), np.full(3, 30), 1.0, clamp=True)
    assert np.allclose(clamped, clamped[0], rtol=1e-13)
    # at d = c every gap is one sampling period: the fixed point of p -> u(p) + W / rate
    mu = clamped[0]
    assert mu * 10 / (mu + 10) + 0.6 == pytest.approx(mu, rel=1e-12)


def test_published_2019_is_looser_and_2020_tighter_than_corrected():
    W, V, d, c = np.full(3, 0.8), np.full(3, 10.0), np.array([1, 3, 8]), np.full(3, 25)
    corr = peak_from_samples(W, V, d, c, 2.0)
    old = peak_from_samples(W, V, d, c, 2.0, "published-2019")
    new = peak_from_samples(W, V, d, c, 1.0, "published-2020")
    assert np.all(old >= corr) and np.all(new < peak_from_samples(W, V, d, c, 1.0))
    # at 1 Hz with one observation, 2019 equals corrected: ceil(T f) / f = (ceil(T f) + 1 - 1) / f
    assert peak_from_samples(W, V, np.ones(3), c, 1.0, "published-2019") == pytest.approx(
        peak_from_samples(W, V, np.ones(3), c, 1.0))


def test_worst_case_peak_uses_ceil_with_tolerance():
    W, V, d = np.array([0.5]), np.array([10.0]), np.array([2])
    whole = worst_case_peak(W, V, d, 30.0 * (1 + 1e-13), 1.0)
    assert whole == pytest.approx(peak_from_samples(W, V, d, np.array([30]), 1.0))
    later = peak_from_samples(W, V, d, np.array([31]), 1.0)
    assert worst_case_peak(W, V, d, 30.001, 1.0) == pytest.approx(later)
