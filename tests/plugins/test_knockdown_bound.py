"""The worst-case peak (Lemma 3 / Eq. 17, corrected): Mobius closed form against the plain recursion."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sensorsched_knockdown.accel.table import PeakTable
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


# --- the tabulated peaks and the closed form --------------------------------------------------------------

def _reference_cycle_matrix(W, V, dwell, step, after):
    """The original scalar-tuple implementation of cycle_matrix (repeated squaring, rescaled), kept as the
    reference the stacked and tabulated versions must reproduce bit for bit."""
    def mul(x, y):
        a1, b1, c1, d1 = x
        a2, b2, c2, d2 = y
        return (a1 * a2 + b1 * c2, a1 * b2 + b1 * d2, c1 * a2 + d1 * c2, c1 * b2 + d1 * d2)

    def rescale(x):
        s = np.maximum(np.maximum(np.abs(x[0]), np.abs(x[1])), np.maximum(np.abs(x[2]), np.abs(x[3])))
        s = np.where(s > 0, s, 1.0)
        return tuple(v / s for v in x)

    W, V, d, step, after = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (W, V, dwell, step, after)))
    iv, sw = 1.0 / V, step * W
    one, zero = np.ones(W.shape), np.zeros(W.shape)
    power, result = rescale((1.0 + sw * iv, sw, iv, one)), (one, zero, zero, one)
    e = np.rint(d).astype(np.int64) - 1
    while np.any(e > 0):
        odd = (e & 1).astype(bool)
        if odd.any():
            result = tuple(np.where(odd, p, r) for p, r in zip(rescale(mul(result, power)), result, strict=True))
        e = e >> 1
        if np.any(e > 0):
            power = rescale(mul(power, power))
    r11, r12, r21, r22 = result
    x = (r11, r12, r11 * iv + r21, r12 * iv + r22)
    aw = after * W
    m11, m12, m21, m22 = rescale((x[0] + aw * x[2], x[1] + aw * x[3], x[2], x[3]))
    # the positive root of m21 x^2 + (m22 - m11) x - m12 = 0, as sensorsched.mobius.fixed_point takes it; the
    # original clamped m11 - m22 at 0, which is the same where m11 >= m22 (after >= step: every real
    # schedule) and the wrong root elsewhere
    a = m11 - m22
    root = np.sqrt(a * a + 4.0 * m12 * m21)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(a >= 0, (a + root) / (2.0 * m21), 2.0 * m12 / (root - a))


def _reference_peak(W, V, d, c, rate, gap="corrected", clamp=False):
    if clamp and gap == "corrected":
        d = np.minimum(d, c)
    elif clamp and gap == "published-2020":
        d = np.minimum(d, np.floor(np.asarray(c) / rate))
    step, after = gap_times(c, d, rate, gap)
    return _reference_cycle_matrix(W, V, d, step, after)


def _random_points(rng, n, zero=True):
    W = 10.0 ** rng.uniform(-5, 5, n)
    if zero:
        W[: max(1, n // 10)] = 0.0
    return W, 10.0 ** rng.uniform(-3, 3, n)


@pytest.mark.parametrize("gap", ["corrected", "published-2019", "published-2020"])
@pytest.mark.parametrize("rate", [0.5, 1.0, 2.0])
def test_table_and_peak_from_samples_equal_the_reference_bit_for_bit(gap, rate):
    rng = np.random.default_rng(17)
    n = 200
    W, V = _random_points(rng, n)
    cap = rng.integers(1, 700, n)
    table = PeakTable(W, V, rate, gap, cap)
    for clamp in (False, True):
        d = np.minimum(rng.integers(1, 700, (4, n)), cap)
        c = rng.integers(4, 1500, (4, 1))
        with np.errstate(invalid="ignore"):
            ref = _reference_peak(W[None], V[None], d, c, rate, gap, clamp)
            assert np.array_equal(peak_from_samples(W[None], V[None], d, c, rate, gap, clamp=clamp), ref,
                                  equal_nan=True)
            assert np.array_equal(table(d, c, clamp=clamp), ref, equal_nan=True)
            idx = rng.integers(0, n, 300)
            dd, cc = np.minimum(rng.integers(1, 700, 300), cap[idx]), rng.integers(4, 1500, 300)
            assert np.array_equal(table(dd, cc, idx, clamp=clamp),
                                  _reference_peak(W[idx], V[idx], dd, cc, rate, gap, clamp), equal_nan=True)


@pytest.mark.parametrize("gap", ["corrected", "published-2019", "published-2020"])
def test_one_entry_in_python_floats_is_the_table_bit_for_bit(gap):
    """PeakTable.peak (the greedy's path for few points) against the reference, also on a table that was
    never filled (its entries built one by one by the table's recursion) and after it was filled."""
    rng = np.random.default_rng(23)
    n = 40
    W, V = _random_points(rng, n, zero=True)
    cap = rng.integers(1, 900, n)
    for rate in (0.5, 1.0, 2.0):
        fresh, filled = PeakTable(W, V, rate, gap, cap), PeakTable(W, V, rate, gap, cap)
        filled(cap, 2 * int(cap.max()))  # every entry of the table
        idx = rng.integers(0, n, 400)
        d = np.minimum(np.floor(10 ** rng.uniform(0, 3, 400)).astype(np.int64), cap[idx])
        c = d + rng.integers(0 if gap != "published-2020" else 1, 300, 400)
        if gap == "published-2020":
            c = np.maximum(c, np.ceil((d + 1) * rate).astype(np.int64))  # a gap that is not negative
        ref = _reference_peak(W[idx], V[idx], d, c, rate, gap, False)
        for table in (fresh, filled):
            got = np.array([table.peak(int(i), int(k), int(m)) for i, k, m in zip(idx, d, c, strict=True)])
            assert np.array_equal(got, ref)


def test_table_refuses_dwell_outside_its_capacity():
    table = PeakTable(np.array([0.5, 0.5]), np.array([10.0, 10.0]), 1.0, "corrected", np.array([3, 5]))
    table(np.array([3, 5]), 10)
    with pytest.raises(ValueError, match="capacities"):
        table(np.array([4, 5]), 10)
    with pytest.raises(ValueError, match="capacities"):
        table(np.array([0, 1]), 10)


def test_closed_form_is_exact_to_a_few_ulps():
    mp = pytest.importorskip("mpmath")
    mp.mp.dps = 60
    rng = np.random.default_rng(5)

    def exact(W, V, d, c, rate):
        W, V, s, a = mp.mpf(W), mp.mpf(V), 1 / mp.mpf(rate), (c + 1 - d) / mp.mpf(rate)
        M = (mp.matrix([[1, a * W], [0, 1]]) * mp.matrix([[1, 0], [1 / V, 1]])
             * mp.matrix([[1 + s * W / V, s * W], [1 / V, 1]]) ** (d - 1))
        diff = M[0, 0] - M[1, 1]
        return (diff + mp.sqrt(diff ** 2 + 4 * M[0, 1] * M[1, 0])) / (2 * M[1, 0])

    worst = 0.0
    for _ in range(150):
        r, V = 10.0 ** rng.uniform(-14, 16), 10.0 ** rng.uniform(-6, 4)
        d = int(10 ** rng.uniform(0, 3.3))
        c = d + int(10 ** rng.uniform(0, 3.3)) - 1
        rate = float(rng.choice([0.5, 1.0, 2.0]))
        lam = PeakTable(np.array([r * V]), np.array([V]), rate, "corrected", np.array([d])).closed(
            np.array([d]), np.array([c]), np.array([0]))[0]
        x = exact(r * V, V, d, c, rate)
        worst = max(worst, float(abs(lam - x) / x))
    assert worst < 2e-15


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), gap=st.sampled_from(["corrected", "published-2019"]),
       rate=st.sampled_from([0.25, 0.5, 1.0, 2.0, 10.0]))
def test_matrix_product_is_within_its_stated_error_of_the_closed_form(seed, gap, rate):
    """PeakTable.tol is 100 times this bound; the end condition's shortcuts rely on it."""
    rng = np.random.default_rng(seed)
    n = 4000
    W, V = 10.0 ** rng.uniform(-8, 8, n), 10.0 ** rng.uniform(-8, 6, n)
    d = np.floor(10 ** rng.uniform(0, 3.7, n)).astype(np.int64)
    c = d + np.floor(10 ** rng.uniform(0, 4, n)).astype(np.int64) - 1
    if gap == "published-2019":
        c = np.maximum(c, int(np.ceil(rate)))  # a gap after the series of at least one step
    table = PeakTable(W, V, rate, gap, np.ones(n, dtype=np.int64))  # the closed form needs no table
    ref, cf = peak_from_samples(W, V, d, c, rate, gap), table.closed(d, c)
    step = 1.0 / rate if gap == "corrected" else 1.0
    bound = 1e-14 * (1.0 + 1.0 / np.sqrt(step * W / V))
    assert np.all(np.abs(ref - cf) <= bound * cf)
    assert np.allclose(table.tol, 100 * bound, rtol=1e-12)


def test_closed_form_special_cases():
    table = PeakTable(np.array([0.0, 0.5, 1e8]), np.array([10.0, 10.0, 1e-8]), 1.0, "corrected",
                      np.array([5, 5, 5000]))
    assert table.closed(np.array([1, 1, 1]), np.array([10, 10, 6000]))[0] == 0.0
    c = np.array([30, 30, 30])
    assert np.all(table.closed(np.array([31, 31, 31]), c, clamp=True)
                  == table.closed(np.array([30, 30, 30]), c))
    assert np.isnan(table.closed(np.array([1, 6, 1]), np.array([10, 5, 10]))[1])  # after < step


@pytest.mark.parametrize("gap", ["corrected", "published-2019"])
def test_thresholds_and_comparisons(gap):
    rng = np.random.default_rng(8)
    n = 60
    W, V = _random_points(rng, n)
    cap = rng.integers(1, 300, n)
    table = PeakTable(W, V, 1.0, gap, cap)
    idx = rng.integers(0, n, 3000)
    d = np.minimum(rng.integers(1, 300, 3000), cap[idx])
    c = d + rng.integers(0, 400, 3000)
    lam = table(d, c, idx, clamp=True)
    for level in (float(np.median(lam[lam > 0])), float(lam[7]), float(lam[11])):  # two levels are ties
        exact = lam < level
        assert np.array_equal(table.below(d, c, idx, level), exact)
        yes, no = table.clear(d, c, idx, level)
        assert not np.any(yes & no) and np.all(exact[yes]) and not np.any(exact[no])
        assert not yes[lam == level].any() and not no[lam == level].any()  # a tie is never "clear"
        gamma = table.thresholds(level)[table.off[idx] + d - 1]
        sure = yes | no
        assert np.array_equal((c < gamma)[sure], exact[sure])
        # first_below: least d with c < gamma(d)
        fb = table.first_below(idx, c, level)
        for k in range(0, 3000, 97):
            g = table.thresholds(level)[table.off[idx[k]]:table.off[idx[k]] + cap[idx[k]]]
            hit = np.flatnonzero(c[k] < g)
            assert fb[k] == (hit[0] + 1 if hit.size else cap[idx[k]] + 1)
