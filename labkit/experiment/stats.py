"""Statistics of a pick experiment: success rates with honest intervals."""

from __future__ import annotations

import math

__all__ = ["wilson_interval", "Z_95"]

#: The 97.5 % quantile of the standard normal: a two-sided 95 % interval.
Z_95 = 1.959963984540054


def wilson_interval(k: int, n: int, z: float = Z_95) -> tuple[float, float]:
    r"""Wilson score interval for a success probability from ``k`` successes in ``n`` trials.

    .. math::

        \frac{\hat p + \frac{z^2}{2n} \pm z \sqrt{\frac{\hat p (1 - \hat p)}{n} + \frac{z^2}{4n^2}}}{1 + \frac{z^2}{n}},
        \qquad \hat p = k / n

    Unlike the normal ("Wald") interval it stays inside [0, 1] and does not collapse to a point
    at 0 or n successes, which is where a good robot lives.

    References
    ----------
    E. B. Wilson, "Probable inference, the law of succession, and statistical inference",
    J. Am. Stat. Assoc. 22 (1927) 209-212.

    Examples
    --------
    The paper's Table 2, 189 of 200:

    >>> lo, hi = wilson_interval(189, 200)
    >>> round(lo, 4), round(hi, 4)
    (0.9042, 0.969)
    >>> wilson_interval(0, 10)[0], round(wilson_interval(10, 10)[0], 4)
    (0.0, 0.7225)
    """
    from labkit.errors import ConfigurationError

    if n <= 0 or not 0 <= k <= n:
        raise ConfigurationError(f"need 0 <= k <= n and n > 0, got k={k}, n={n}")
    p = k / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    lo = 0.0 if k == 0 else max(0.0, centre - half)
    hi = 1.0 if k == n else min(1.0, centre + half)
    return lo, hi
