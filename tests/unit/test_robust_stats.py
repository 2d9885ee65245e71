"""Statistics of sweeps and studies against published values."""

from __future__ import annotations

import numpy as np
import pytest

from graspdebris.errors import GraspDebrisError
from graspdebris.robust.stats import (
    factor_table,
    format_factor_table,
    point_biserial,
    roc_auc,
    roc_curve,
    spearman,
    wilson_interval,
)


@pytest.mark.parametrize(
    "k, n, lo, hi",
    [
        # Newcombe (1998), Statistics in Medicine 17:857-872, Table I, method 3 (Wilson score)
        (81, 263, 0.2553, 0.3662),
        (15, 148, 0.0624, 0.1605),
        (0, 20, 0.0, 0.1611),
        (1, 29, 0.0061, 0.1718),
    ],
)
def test_wilson_matches_newcombe_table(k, n, lo, hi):
    a, b = wilson_interval(k, n, 0.95)
    assert a == pytest.approx(lo, abs=5e-5)
    assert b == pytest.approx(hi, abs=5e-5)


def test_wilson_edges_and_symmetry():
    assert wilson_interval(0, 0) == (0.0, 1.0)
    lo, hi = wilson_interval(20, 20)
    assert hi == 1.0 and lo == pytest.approx(1 - 0.1611, abs=5e-5)
    a = wilson_interval(7, 30)
    b = wilson_interval(23, 30)
    assert a[0] == pytest.approx(1 - b[1]) and a[1] == pytest.approx(1 - b[0])
    # wider at higher confidence
    assert wilson_interval(7, 30, 0.99)[0] < a[0]
    with pytest.raises(GraspDebrisError):
        wilson_interval(5, 3)


def test_roc_auc_known_values():
    # scikit-learn's roc_auc_score documentation example: 0.75
    assert roc_auc([0, 0, 1, 1], [0.1, 0.4, 0.35, 0.8]) == pytest.approx(0.75)
    assert roc_auc([0, 0, 1, 1], [1, 2, 3, 4]) == 1.0
    assert roc_auc([1, 1, 0, 0], [1, 2, 3, 4]) == 0.0
    assert roc_auc([0, 1, 0, 1], [1, 1, 1, 1]) == 0.5  # ties count 1/2
    assert roc_auc([1, 1, 1], [1, 2, 3]) is None
    fpr, tpr = roc_curve([0, 0, 1, 1], [0.1, 0.4, 0.35, 0.8])
    assert np.trapezoid(tpr, fpr) == pytest.approx(0.75)


def test_spearman_wikipedia_example():
    # Wikipedia "Spearman's rank correlation coefficient", IQ vs hours of TV: rho = -29/165
    iq = [106, 100, 86, 101, 99, 103, 97, 113, 112, 110]
    tv = [7, 27, 2, 50, 28, 29, 20, 12, 6, 17]
    rho, p = spearman(iq, tv)
    assert rho == pytest.approx(-29 / 165, abs=1e-12)
    assert 0.5 < p < 0.7
    assert spearman([1, 2, 3, 4], [1, 4, 9, 16])[0] == pytest.approx(1.0)
    assert spearman([1, 2], [2, 1]) == (None, None)
    assert spearman([1, 1, 1], [1, 2, 3]) == (None, None)


def test_factor_table_finds_the_driving_error():
    rng = np.random.default_rng(3)
    n = 400
    friction = 1 + 0.2 * rng.standard_normal(n)
    noise = rng.standard_normal(n)
    failed = friction < 0.9  # only low friction fails
    rows = factor_table({"noise": noise, "friction": friction}, failed, {"friction": "x"}, nbins=4)
    assert rows[0].name == "friction"
    assert rows[0].auc < 0.02  # lower friction -> failure: AUC near 0
    assert rows[0].p_value < 1e-10
    assert abs(rows[1].auc - 0.5) < 0.1
    b = rows[0].bins
    assert sum(x["runs"] for x in b) == n
    assert b[0]["rate"] > 0.9 and b[-1]["rate"] == 0.0
    assert point_biserial(failed, friction) < -0.5
    text = format_factor_table(rows)
    assert "friction (x)" in text.splitlines()[1]


def test_factor_table_constant_factor():
    rows = factor_table({"c": np.ones(5)}, np.array([1, 0, 1, 0, 0], bool))
    assert rows[0].auc is None and rows[0].strength == 0.0
    assert rows[0].bins[0]["runs"] == 5
