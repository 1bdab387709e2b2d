"""
The simplified model (7) and its linearising law (8), in plain numpy.

The revolute joints become prismatic: phi_i is the lateral (normal-direction)
distance between links i and i+1 [m]. State (flat, 2N + 4 entries)::

    (phi[N-1], theta, p_x, p_y, v_phi[N-1], v_theta, v_t, v_n)

with theta the heading [rad], p the CM in the global frame [m], v_t and v_n the
CM velocity in the robot frame [m/s]. Input u (N-1): joint forces [N].
"""

from collections import namedtuple

import numpy as np
from numpy.typing import ArrayLike

from .matrices import matrices
from .params import SimplifiedCoeffs

SimplifiedState = namedtuple('SimplifiedState', 'phi theta p v_phi v_theta v_t v_n')
SimplifiedState.__doc__ = """
Named views (no copies) into a simplified-model state vector (7), from :func:`state_views`.

Attributes
----------
phi : numpy.ndarray, shape (..., N - 1)
    Joint coordinates: the lateral displacements between neighbouring links [m].
theta : numpy.ndarray, shape (...)
    Heading [rad], counter-clockwise from the global x axis.
p : numpy.ndarray, shape (..., 2)
    CM (p_x, p_y) [m], global frame.
v_phi : numpy.ndarray, shape (..., N - 1)
    Joint velocities [m/s].
v_theta : numpy.ndarray, shape (...)
    Turn rate [rad/s], counter-clockwise positive.
v_t, v_n : numpy.ndarray, shape (...)
    CM velocity in the robot frame, tangential (forward) and normal [m/s].
"""


def state_views(x: np.ndarray, n_links: int) -> SimplifiedState:
    """
    Return named views into a flat simplified-model state.

    Parameters
    ----------
    x : ndarray, shape (..., 2N + 4)
        Simplified-model state (phi [m], theta [rad], p [m], v_phi [m/s],
        v_theta [rad/s], v_t [m/s], v_n [m/s]).
    n_links : int
        Number of links N.

    Returns
    -------
    SimplifiedState
        Views, no copies.

    Raises
    ------
    ValueError
        If the last axis of ``x`` is not 2N + 4 long.

    """
    n1 = n_links - 1
    if x.shape[-1] != 2 * n_links + 4:
        raise ValueError(f'state must have {2 * n_links + 4} entries for N = {n_links}, '
                         f'got {x.shape[-1]}')
    return SimplifiedState(x[..., :n1], x[..., n1], x[..., n1 + 1:n1 + 3],
                           x[..., n1 + 3:2 * n1 + 3], x[..., 2 * n1 + 3], x[..., 2 * n1 + 4],
                           x[..., 2 * n1 + 5])


def rest_state(n_links: int) -> np.ndarray:
    """
    Return the state straight (phi = 0), heading 0, CM at the origin, at rest.

    Parameters
    ----------
    n_links : int
        Number of links N.

    Returns
    -------
    ndarray, shape (2N + 4,)

    """
    return np.zeros(2 * n_links + 4)


def rhs(t: float, x: np.ndarray, u: ArrayLike, n_links: int, coeffs: SimplifiedCoeffs,
        mass: float = 1.0) -> np.ndarray:
    """
    Return the right-hand side of (7a)-(7h).

    Parameters
    ----------
    t : float
        Time [s] (unused; the model is time invariant).
    x : ndarray, shape (2N + 4,)
        Simplified-model state (phi, theta, p_x, p_y, v_phi, v_theta, v_t, v_n).
    u : ndarray, shape (N - 1,)
        Joint forces [N].
    n_links : int
        Number of links N.
    coeffs : SimplifiedCoeffs
        Friction coefficients c1..c4 of (7).
    mass : float
        Link mass m [kg].

    Returns
    -------
    ndarray, shape (2N + 4,)
        The time derivative of ``x``.

    """
    mats = matrices(n_links)
    n, m = n_links, mass
    c1, c2, c3, c4 = coeffs.c1, coeffs.c2, coeffs.c3, coeffs.c4
    s = state_views(np.asarray(x, float), n)
    ad_phi = mats.ADbar @ s.phi
    sum_phi = np.sum(s.phi)
    out = np.empty(2 * n + 4)
    n1 = n - 1
    ct, st = np.cos(s.theta), np.sin(s.theta)
    out[:n1] = s.v_phi                                                       # (7a)
    out[n1] = s.v_theta                                                      # (7b)
    out[n1 + 1] = s.v_t * ct - s.v_n * st                                    # (7c)
    out[n1 + 2] = s.v_t * st + s.v_n * ct                                    # (7d)
    out[n1 + 3:2 * n1 + 3] = (-(c1 / m) * s.v_phi + (c2 / m) * s.v_t * ad_phi
                              + (1.0 / m) * (mats.D @ mats.D.T) @ np.asarray(u, float))  # (7e)
    out[2 * n1 + 3] = -c3 * s.v_theta + (c4 / n1) * s.v_t * sum_phi          # (7f)
    out[2 * n1 + 4] = (-(c1 / m) * s.v_t + (2 * c2 / (n * m)) * s.v_n * sum_phi
                       - (c2 / (n * m)) * s.phi @ (mats.ADbar @ s.v_phi))    # (7g)
    out[2 * n1 + 5] = -(c1 / m) * s.v_n + (2 * c2 / (n * m)) * s.v_t * sum_phi  # (7h)
    return out


def linearizing_forces(x: ArrayLike, ubar: ArrayLike, n_links: int,
                       coeffs: SimplifiedCoeffs, mass: float = 1.0) -> np.ndarray:
    """
    Law (8): u = m (D D^T)^-1 (ubar + (c1/m) v_phi - (c2/m) v_t A Dbar phi).

    Gives v_phidot = ubar in (7e).

    Parameters
    ----------
    x : array_like, shape (2N + 4,)
        Simplified-model state (7): phi [m], theta [rad], p [m], v_phi [m/s],
        v_theta [rad/s], v_t, v_n [m/s].
    ubar : array_like, shape (N - 1,)
        Desired joint accelerations [m/s^2], for example from (12).
    n_links : int
        Number of links N.
    coeffs : SimplifiedCoeffs
        c1..c4 of the model the law uses.
    mass : float
        Link mass m [kg].

    Returns
    -------
    ndarray, shape (N - 1,)
        Joint forces [N].

    """
    mats = matrices(n_links)
    s = state_views(np.asarray(x, float), n_links)
    m = mass
    return m * mats.DDt_inv @ (np.asarray(ubar, float) + (coeffs.c1 / m) * s.v_phi
                               - (coeffs.c2 / m) * s.v_t * (mats.ADbar @ s.phi))
