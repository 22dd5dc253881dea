"""The cubic smoothing spline of the track (docs/method.md §4.3), in time and memory linear
in its points: Reinsch's banded form.

``make_smoothing_spline`` (scipy) minimises the same ``sum (y_i - f(x_i))^2 + lam int f''^2``
and gives the same curve to about 1e-10 relative (its own rounding), but builds its system
with a Python loop per point: 36 s of a 960 000-edge capture's 37 s, twice per track. Here
the second derivatives at the knots solve one symmetric positive definite pentadiagonal
system (``scipy.linalg.solveh_banded``), 0.3 % of that time (docs/method.md §4.3).
"""

from __future__ import annotations

import numpy as np


def smoothing_slopes(x: np.ndarray, y: np.ndarray, lam: float) -> np.ndarray:
    """The derivative, at every knot, of the natural cubic smoothing spline of ``(x, y)``.

    Parameters
    ----------
    x : numpy.ndarray of float64
        Knots, strictly increasing (at least 3), s.
    y : numpy.ndarray of float64
        Values at the knots (the track: angle, rev).
    lam : float
        Weight of the roughness penalty ``int f''^2``, s^3 (the track's ``rho h^4``: an
        edge rate rho per s and a bandwidth h, s).

    Returns
    -------
    numpy.ndarray
        ``f'(x_i)`` (rev/s for the track).

    Notes
    -----
    With ``h_i = x_{i+1} - x_i``, ``Q`` the n x (n - 2) second-difference matrix (column j:
    ``1/h_{j-1}``, ``-1/h_{j-1} - 1/h_j``, ``1/h_j``) and ``R`` the tridiagonal
    ``(h_{j-1} + h_j)/3``, ``h_j/6``, the second derivatives at the interior knots solve
    ``(R + lam Q'Q) gamma = Q'y``, the fitted values are ``g = y - lam Q gamma`` (Green and
    Silverman, Nonparametric Regression and Generalized Linear Models, 1994, §2.3), and the
    slopes follow from each knot's interval.
    """
    n = x.size
    h = np.diff(x)
    a, c = 1.0 / h[:-1], 1.0 / h[1:]
    b = -(a + c)  # column m of Q (knot m + 1): rows m, m + 1, m + 2
    band = np.zeros((3, n - 2))  # upper form: band[2] the diagonal, band[1, 1:] the first
    band[2] = (h[:-1] + h[1:]) / 3.0 + lam * (a * a + b * b + c * c)
    band[1, 1:] = h[1:-1] / 6.0 + lam * (b[:-1] * a[1:] + c[:-1] * b[1:])
    band[0, 2:] = lam * (c[:-2] * a[2:])
    from scipy.linalg import solveh_banded

    gamma = solveh_banded(band, a * y[:-2] + b * y[1:-1] + c * y[2:])
    q_gamma = np.zeros(n)
    q_gamma[:-2] += a * gamma
    q_gamma[1:-1] += b * gamma
    q_gamma[2:] += c * gamma
    g = y - lam * q_gamma
    second = np.concatenate([[0.0], gamma, [0.0]])  # a natural spline's ends
    slopes = np.empty(n)
    slopes[:-1] = (g[1:] - g[:-1]) / h - h * (2 * second[:-1] + second[1:]) / 6.0
    slopes[-1] = (g[-1] - g[-2]) / h[-1] + h[-1] * (second[-2] + 2 * second[-1]) / 6.0
    return slopes
