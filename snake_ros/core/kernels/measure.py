"""What the sensors report of a complex-model state, in one compiled pass."""

import math

import numba as nb
import numpy as np

from .linalg import all_finite


@nb.njit(cache=True)
def complex_speeds(x: np.ndarray, n: int) -> tuple[bool, float, float]:
    """
    Return (finite, joint rate, CM speed) of a complex-model state.

    Parameters
    ----------
    x : ndarray, shape (2N + 4,)
        Complex-model state (4): theta [rad], p [m], thetadot [rad/s], pdot [m/s].
    n : int
        Number of links N.

    Returns
    -------
    finite : bool
        Every entry of ``x`` is finite.
    rate : float
        max |phidot_i| = max |thetadot_i+1 - thetadot_i| [rad/s].
    speed : float
        |pdot| [m/s].

    """
    finite = all_finite(x)
    rate = 0.0
    for i in range(n - 1):
        r = abs(x[n + 2 + i + 1] - x[n + 2 + i])
        if r > rate or r != r:
            rate = r
    return finite, rate, math.hypot(x[2 * n + 2], x[2 * n + 3])


@nb.njit(cache=True)
def mean_heading(x: np.ndarray, n: int) -> float:
    """
    Return the mean link angle of a complex-model state: the heading of :func:`measure_complex`.

    :func:`measure_complex` calls it, so the simulator's cm_pose-only path and a full
    measurement agree to the last bit.

    Parameters
    ----------
    x : ndarray, shape (2N + 4,)
        Complex-model state (4): theta [rad], p [m], thetadot [rad/s], pdot [m/s].
    n : int
        Number of links N.

    Returns
    -------
    float
        [rad].

    """
    heading = 0.0
    for i in range(n):
        heading += x[i]
    return heading / n


@nb.njit(cache=True)
def measure_complex(x: np.ndarray, n: int, scaled_kt: np.ndarray, out: np.ndarray) -> None:
    """
    Fill ``out`` with what the sensors report for a complex-model state ``x``.

    Layout: phi (N - 1) = theta_{i+1} - theta_i, phidot (N - 1), theta (N),
    link CM x (N), link CM y (N) [m], heading = mean(theta) [rad], turn rate =
    mean(thetadot) [rad/s], CM p (2) [m], CM velocity pdot (2) [m/s].

    Parameters
    ----------
    x : ndarray, shape (2N + 4,)
        Complex-model state (4): theta [rad], p [m], thetadot [rad/s], pdot [m/s].
    n : int
        Number of links N.
    scaled_kt : ndarray, shape (N, N)
        -l K^T, so that X = -l K^T cos(theta) + p_x (as
        :func:`complex_model.link_positions`).
    out : ndarray, shape (5N + 4,)
        Output.

    """
    nj = n - 1
    td = n + 2
    turn = 0.0
    for i in range(n):
        turn += x[td + i]
        out[2 * nj + i] = x[i]
    for i in range(nj):
        out[i] = x[i + 1] - x[i]
        out[nj + i] = x[td + i + 1] - x[td + i]
    bx = 2 * nj + n
    by = bx + n
    c = np.empty(n)
    s = np.empty(n)
    for k in range(n):
        c[k] = math.cos(x[k])
        s[k] = math.sin(x[k])
    for i in range(n):
        ax = 0.0
        ay = 0.0
        for k in range(n):
            ax += scaled_kt[i, k] * c[k]
            ay += scaled_kt[i, k] * s[k]
        out[bx + i] = ax + x[n]
        out[by + i] = ay + x[n + 1]
    out[by + n] = mean_heading(x, n)
    out[by + n + 1] = turn / n
    for i in range(2):
        out[by + n + 2 + i] = x[n + i]
        out[by + n + 4 + i] = x[2 * n + 2 + i]
