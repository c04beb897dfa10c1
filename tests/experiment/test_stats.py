"""Wilson intervals against values computed independently."""

import pytest

from labkit.errors import ConfigurationError
from labkit.experiment.stats import wilson_interval


@pytest.mark.parametrize(
    "k, n, lo, hi",
    [
        # computed separately from the closed form; 0/10 and 10/10 are the textbook values
        # (Newcombe, Stat. Med. 17 (1998) 857, Table II: 0.0000-0.2775 and 0.7225-1.0000)
        (189, 200, 0.904213, 0.969015),
        (196, 200, 0.949713, 0.992196),
        (5, 10, 0.236593, 0.763407),
        (0, 10, 0.0, 0.277533),
        (10, 10, 0.722467, 1.0),
        (1, 1, 0.206549, 1.0),
    ],
)
def test_wilson_known_values(k, n, lo, hi):
    got = wilson_interval(k, n)
    assert got == pytest.approx((lo, hi), abs=2e-6)


def test_wilson_contains_the_rate_and_narrows_with_n():
    for n in (10, 100, 1000):
        lo, hi = wilson_interval(n // 2, n)
        assert lo < 0.5 < hi
    assert (
        wilson_interval(500, 1000)[1] - wilson_interval(500, 1000)[0]
        < wilson_interval(5, 10)[1] - wilson_interval(5, 10)[0]
    )


@pytest.mark.parametrize("k, n", [(-1, 10), (11, 10), (0, 0)])
def test_wilson_bad_input(k, n):
    with pytest.raises(ConfigurationError):
        wilson_interval(k, n)
