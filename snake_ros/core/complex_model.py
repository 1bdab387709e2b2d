"""
The complex model (4) of a planar N-link snake robot, in plain numpy.

State ``x`` (flat, size 2N + 4): ``(theta, p, thetadot, pdot)`` with theta the
absolute link angles [rad] (link 1 the tail, link N the head), p = (p_x, p_y)
the CM of the robot [m] and their time derivatives. Input ``u`` (size N - 1):
joint torques [N m]; u_i acts +u_i on link i+1 and -u_i on link i, so a
positive u_i drives the joint angle phi_i = theta_{i+1} - theta_i up.

This module is the readable reference implementation. The compiled kernels in
:mod:`snake_ros.core.kernels` compute the same quantities and are tested
against it.
"""

from collections import namedtuple
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike

from .matrices import matrices
from .params import SnakeParams

ComplexState = namedtuple('ComplexState', 'theta p thetadot pdot')
ComplexState.__doc__ = """
Named views (no copies) into a complex-model state vector (4), from :func:`state_views`.

Attributes
----------
theta : numpy.ndarray, shape (..., N)
    Link angles theta_i to the global x axis [rad], counter-clockwise positive, link 1
    the tail.
p : numpy.ndarray, shape (..., 2)
    The robot's CM (p_x, p_y) [m].
thetadot : numpy.ndarray, shape (..., N)
    Link angular velocities [rad/s].
pdot : numpy.ndarray, shape (..., 2)
    CM velocity [m/s], global frame.
"""


def state_views(x: np.ndarray, n_links: int) -> ComplexState:
    """
    Return named views ``(theta, p, thetadot, pdot)`` into a flat state.

    Parameters
    ----------
    x : ndarray, shape (..., 2N + 4)
        Complex-model state (theta [rad], p [m], thetadot [rad/s], pdot [m/s]).
    n_links : int
        Number of links N.

    Returns
    -------
    ComplexState
        Views of shapes (..., N), (..., 2), (..., N), (..., 2); no copies.

    Raises
    ------
    ValueError
        If the last axis of ``x`` is not 2N + 4 long.

    """
    n = n_links
    if x.shape[-1] != 2 * n + 4:
        raise ValueError(f'state must have {2 * n + 4} entries for N = {n}, got {x.shape[-1]}')
    return ComplexState(x[..., :n], x[..., n:n + 2], x[..., n + 2:2 * n + 2], x[..., 2 * n + 2:])


def pack_state(theta: ArrayLike, p: ArrayLike, thetadot: ArrayLike,
               pdot: ArrayLike) -> np.ndarray:
    """
    Concatenate the parts into a flat complex-model state.

    Parameters
    ----------
    theta, thetadot : array_like, shape (N,)
        Link angles [rad] and rates [rad/s].
    p, pdot : array_like, shape (2,)
        CM position [m] and velocity [m/s].

    Returns
    -------
    ndarray, shape (2N + 4,)

    """
    return np.concatenate([np.asarray(theta, float), np.asarray(p, float),
                           np.asarray(thetadot, float), np.asarray(pdot, float)])


def straight_state(params: SnakeParams, heading: float = 0.0,
                   position: ArrayLike = (0.0, 0.0)) -> np.ndarray:
    """
    Return the state at rest, straight along ``heading``, CM at ``position``.

    Parameters
    ----------
    params : SnakeParams
        The robot (N).
    heading : float
        Angle of every link [rad].
    position : array_like, shape (2,)
        CM position [m].

    Returns
    -------
    ndarray, shape (2N + 4,)

    """
    n = params.n_links
    return pack_state(np.full(n, float(heading)), position, np.zeros(n), np.zeros(2))


def joint_angles(theta: ArrayLike) -> np.ndarray:
    """
    Return the joint angles phi = -D theta, phi_i = theta_{i+1} - theta_i.

    Parameters
    ----------
    theta : array_like, shape (..., N)
        Link angles [rad] (or their rates: the map is linear).

    Returns
    -------
    ndarray, shape (..., N-1)
        [rad] (or [rad/s]).

    """
    theta = np.asarray(theta)
    return theta[..., 1:] - theta[..., :-1]


@lru_cache(maxsize=64)
def scaled_kt(n_links: int, half_length: float) -> np.ndarray:
    """
    Return -l K^T, computed once per robot (the simulator needs it often).

    Parameters
    ----------
    n_links : int
        Number of links N.
    half_length : float
        Half link length l [m].

    Returns
    -------
    ndarray, shape (N, N)
        [m], read-only: X = (-l K^T) cos(theta) + e p_x.

    """
    a = -half_length * matrices(n_links).K.T
    a.flags.writeable = False
    return a


def link_positions(theta: ArrayLike, p: ArrayLike,
                   params: SnakeParams) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the link CM positions of the kinematics of (4): X = -l K^T cos(theta) + e p_x.

    Parameters
    ----------
    theta : array_like, shape (N,)
        Link angles [rad].
    p : array_like, shape (2,)
        CM of the robot [m].
    params : SnakeParams
        The robot.

    Returns
    -------
    X, Y : ndarray, shape (N,)
        [m]; Y = -l K^T sin(theta) + e p_y.

    """
    a = scaled_kt(params.n_links, params.half_length)
    return a @ np.cos(theta) + p[0], a @ np.sin(theta) + p[1]


def link_velocities(theta: ArrayLike, thetadot: ArrayLike, pdot: ArrayLike,
                    params: SnakeParams) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the link CM velocities: Xdot = l K^T (sin(theta) thetadot) + e pdot_x.

    Parameters
    ----------
    theta : array_like, shape (N,)
        Link angles [rad].
    thetadot : array_like, shape (N,)
        Link angular rates [rad/s].
    pdot : array_like, shape (2,)
        CM velocity [m/s].
    params : SnakeParams
        The robot.

    Returns
    -------
    Xdot, Ydot : ndarray, shape (N,)
        [m/s]; Ydot = -l K^T (cos(theta) thetadot) + e pdot_y.

    """
    mats = matrices(params.n_links)
    lh = params.half_length
    return (lh * mats.K.T @ (np.sin(theta) * thetadot) + pdot[0],
            -lh * mats.K.T @ (np.cos(theta) * thetadot) + pdot[1])


def head_position(theta: ArrayLike, p: ArrayLike, params: SnakeParams) -> np.ndarray:
    """
    Return the position of the head tip (front end of link N).

    Parameters
    ----------
    theta : array_like, shape (N,)
        Link angles [rad].
    p : array_like, shape (2,)
        CM of the robot [m].
    params : SnakeParams
        The robot.

    Returns
    -------
    ndarray, shape (2,)
        [m].

    """
    X, Y = link_positions(theta, p, params)
    lh = params.half_length
    return np.array([X[-1] + lh * np.cos(theta[-1]), Y[-1] + lh * np.sin(theta[-1])])


def link_endpoints(theta: ArrayLike, p: ArrayLike, params: SnakeParams) -> np.ndarray:
    """
    Return the N + 1 joint and end points of the chain, tail tip first.

    Parameters
    ----------
    theta : array_like, shape (N,)
        Link angles [rad].
    p : array_like, shape (2,)
        CM of the robot [m].
    params : SnakeParams
        The robot.

    Returns
    -------
    ndarray, shape (N+1, 2)
        [m].

    """
    X, Y = link_positions(theta, p, params)
    lh = params.half_length
    c, s = np.cos(theta), np.sin(theta)
    pts = np.empty((params.n_links + 1, 2))
    pts[:-1, 0] = X - lh * c
    pts[:-1, 1] = Y - lh * s
    pts[-1] = X[-1] + lh * c[-1], Y[-1] + lh * s[-1]
    return pts


def heading(theta: ArrayLike) -> float | np.ndarray:
    """
    Return the mean link angle theta_bar = (1/N) sum theta_i, the robot's heading.

    Parameters
    ----------
    theta : array_like, shape (..., N)
        Link angles [rad].

    Returns
    -------
    float or ndarray, shape (...)
        [rad].

    """
    return np.mean(theta, axis=-1)


def friction_link_frame(v_t: np.ndarray, v_n: np.ndarray,
                        params: SnakeParams) -> tuple[np.ndarray, np.ndarray]:
    """
    Ground friction in the link frames, (2) viscous or (3) Coulomb.

    Parameters
    ----------
    v_t, v_n : ndarray, shape (N,)
        Tangential and normal link CM velocities [m/s].
    params : SnakeParams
        The robot (friction law and coefficients, link mass, gravity).

    Returns
    -------
    f_t, f_n : ndarray, shape (N,)
        Friction forces [N]. Coulomb uses ``sgn`` exactly when
        ``params.coulomb_eps == 0`` (sgn(0) = 0) and ``tanh(v / eps)`` otherwise.

    """
    if params.friction == 'viscous':
        return -params.c_t * v_t, -params.c_n * v_n
    mg = params.mass * params.gravity
    if params.coulomb_eps > 0.0:
        eps = params.coulomb_eps
        return (-mg * params.mu_t * np.tanh(v_t / eps), -mg * params.mu_n * np.tanh(v_n / eps))
    return -mg * params.mu_t * np.sign(v_t), -mg * params.mu_n * np.sign(v_n)


def friction_forces(theta: ArrayLike, thetadot: ArrayLike, pdot: ArrayLike,
                    params: SnakeParams) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the global-frame ground friction forces (f_x, f_y) on the link CMs, (2) or (3).

    Parameters
    ----------
    theta : array_like, shape (N,)
        Link angles [rad].
    thetadot : array_like, shape (N,)
        Link angular rates [rad/s].
    pdot : array_like, shape (2,)
        CM velocity [m/s].
    params : SnakeParams
        The robot (friction law and coefficients).

    Returns
    -------
    f_x, f_y : ndarray, shape (N,)
        [N]: f_x = cos(theta) f_t - sin(theta) f_n, f_y = sin(theta) f_t + cos(theta) f_n.

    """
    Xd, Yd = link_velocities(theta, thetadot, pdot, params)
    c, s = np.cos(theta), np.sin(theta)
    v_t = c * Xd + s * Yd
    v_n = -s * Xd + c * Yd
    f_t, f_n = friction_link_frame(v_t, v_n, params)
    return c * f_t - s * f_n, s * f_t + c * f_n


def mass_matrix(theta: np.ndarray, params: SnakeParams) -> np.ndarray:
    """
    Return the mass matrix of (4): M(theta) = J I + m l^2 (S V S + C V C).

    Parameters
    ----------
    theta : ndarray, shape (N,)
        Link angles [rad].
    params : SnakeParams
        The robot.

    Returns
    -------
    ndarray, shape (N, N)
        [kg m^2], symmetric positive definite.

    """
    mats = matrices(params.n_links)
    ml2 = params.mass * params.half_length ** 2
    return (params.inertia * np.eye(params.n_links)
            + ml2 * mats.V * np.cos(theta[:, None] - theta[None, :]))


def coriolis_matrix(theta: np.ndarray, params: SnakeParams) -> np.ndarray:
    """
    Return W(theta) = m l^2 (S V C - C V S) of (4), which enters as W thetadot^2.

    Parameters
    ----------
    theta : ndarray, shape (N,)
        Link angles [rad].
    params : SnakeParams
        The robot.

    Returns
    -------
    ndarray, shape (N, N)
        [kg m^2].

    """
    mats = matrices(params.n_links)
    ml2 = params.mass * params.half_length ** 2
    return ml2 * mats.V * np.sin(theta[:, None] - theta[None, :])


def _bias(theta, thetadot, fx, fy, params):
    """Return r = -W thetadot^2 + l S K f_x - l C K f_y, so that M thetaddot = r - D^T u."""
    mats = matrices(params.n_links)
    lh = params.half_length
    return (-coriolis_matrix(theta, params) @ thetadot ** 2
            + lh * np.sin(theta) * (mats.K @ fx) - lh * np.cos(theta) * (mats.K @ fy))


def accelerations(x: ArrayLike, u: ArrayLike,
                  params: SnakeParams) -> tuple[np.ndarray, np.ndarray]:
    """
    Accelerations (thetaddot, pddot) of the complex model (4).

    Parameters
    ----------
    x : ndarray, shape (2N + 4,)
        Complex-model state (theta [rad], p [m], thetadot [rad/s], pdot [m/s]).
    u : ndarray, shape (N - 1,)
        Joint torques [N m].
    params : SnakeParams
        The robot.

    Returns
    -------
    thetaddot : ndarray, shape (N,) [rad/s^2]
    pddot : ndarray, shape (2,) [m/s^2]

    """
    n = params.n_links
    theta, _, thetadot, pdot = state_views(np.asarray(x, float), n)
    fx, fy = friction_forces(theta, thetadot, pdot, params)
    mats = matrices(n)
    rhs = _bias(theta, thetadot, fx, fy, params) - mats.D.T @ np.asarray(u, float)
    thetaddot = np.linalg.solve(mass_matrix(theta, params), rhs)
    pddot = np.array([fx.sum(), fy.sum()]) / (n * params.mass)
    return thetaddot, pddot


def rhs(t: float, x: np.ndarray, u: ArrayLike, params: SnakeParams) -> np.ndarray:
    """
    Time derivative of the complex-model state (4): f(t, x, u, params).

    Parameters
    ----------
    t : float
        Time [s] (the model is time invariant; kept for the f(t, x, u) form).
    x : ndarray, shape (2N + 4,)
        Complex-model state (theta [rad], p [m], thetadot [rad/s], pdot [m/s]).
    u : ndarray, shape (N - 1,)
        Joint torques [N m], held constant by the caller; u_i acts +u_i on link i + 1
        and -u_i on link i (generalised force -D^T u).
    params : SnakeParams
        The robot.

    Returns
    -------
    ndarray, shape (2N + 4,)
        dx/dt = (thetadot, pdot, thetaddot [rad/s^2], pddot [m/s^2]).

    """
    n = params.n_links
    thetaddot, pddot = accelerations(x, u, params)
    out = np.empty(2 * n + 4)
    out[:n + 2] = x[n + 2:]
    out[n + 2:2 * n + 2] = thetaddot
    out[2 * n + 2:] = pddot
    return out


def linearizing_torques(x: ArrayLike, ubar: ArrayLike, params: SnakeParams) -> np.ndarray:
    """
    Partial feedback linearisation of the complex model.

    u = (D M^-1 D^T)^-1 (ubar + D M^-1 r) gives phiddot = -D thetaddot = ubar.

    Parameters
    ----------
    x : ndarray, shape (2N + 4,)
        Complex-model state (theta [rad], p [m], thetadot [rad/s], pdot [m/s]).
    ubar : ndarray, shape (N - 1,)
        Desired joint accelerations [rad/s^2], for example from (12).
    params : SnakeParams
        The model the law uses (may differ from the plant's).

    Returns
    -------
    ndarray, shape (N - 1,)
        Joint torques [N m].

    """
    n = params.n_links
    theta, _, thetadot, pdot = state_views(np.asarray(x, float), n)
    fx, fy = friction_forces(theta, thetadot, pdot, params)
    r = _bias(theta, thetadot, fx, fy, params)
    D = matrices(n).D
    M = mass_matrix(theta, params)
    Minv_Dt = np.linalg.solve(M, D.T)
    Minv_r = np.linalg.solve(M, r)
    return np.linalg.solve(D @ Minv_Dt, np.asarray(ubar, float) + D @ Minv_r)


def kinetic_energy(x: ArrayLike, params: SnakeParams) -> float:
    """
    Return the kinetic energy: the links' translational and rotational energy.

    Parameters
    ----------
    x : ndarray, shape (2N + 4,)
        Complex-model state (theta [rad], p [m], thetadot [rad/s], pdot [m/s]).
    params : SnakeParams
        The robot.

    Returns
    -------
    float
        [J].

    """
    n = params.n_links
    theta, _, thetadot, pdot = state_views(np.asarray(x, float), n)
    Xd, Yd = link_velocities(theta, thetadot, pdot, params)
    return 0.5 * params.mass * np.sum(Xd ** 2 + Yd ** 2) + 0.5 * params.inertia * np.sum(
        thetadot ** 2)


def friction_power(x: ArrayLike, params: SnakeParams) -> float:
    """
    Return the power of the ground friction forces (2) or (3), f . Xdot.

    Parameters
    ----------
    x : ndarray, shape (2N + 4,)
        Complex-model state (theta [rad], p [m], thetadot [rad/s], pdot [m/s]).
    params : SnakeParams
        The robot.

    Returns
    -------
    float
        [W], <= 0.

    """
    n = params.n_links
    theta, _, thetadot, pdot = state_views(np.asarray(x, float), n)
    Xd, Yd = link_velocities(theta, thetadot, pdot, params)
    fx, fy = friction_forces(theta, thetadot, pdot, params)
    return float(fx @ Xd + fy @ Yd)


def joint_power(x: ArrayLike, u: ArrayLike, params: SnakeParams) -> float:
    """
    Return the power of the joint torques, u . phidot.

    Parameters
    ----------
    x : ndarray, shape (2N + 4,)
        Complex-model state (theta [rad], p [m], thetadot [rad/s], pdot [m/s]).
    u : array_like, shape (N-1,)
        Joint torques [N m].
    params : SnakeParams
        The robot.

    Returns
    -------
    float
        [W].

    """
    n = params.n_links
    thetadot = state_views(np.asarray(x, float), n).thetadot
    return float(np.asarray(u, float) @ joint_angles(thetadot))


def angular_momentum(x: ArrayLike, params: SnakeParams) -> float:
    """
    Return the angular momentum about the robot's CM.

    Parameters
    ----------
    x : ndarray, shape (2N + 4,)
        Complex-model state (theta [rad], p [m], thetadot [rad/s], pdot [m/s]).
    params : SnakeParams
        The robot.

    Returns
    -------
    float
        [kg m^2/s]; > 0 counter-clockwise.

    """
    n = params.n_links
    theta, p, thetadot, pdot = state_views(np.asarray(x, float), n)
    X, Y = link_positions(theta, p, params)
    Xd, Yd = link_velocities(theta, thetadot, pdot, params)
    rx, ry = X - p[0], Y - p[1]
    vx, vy = Xd - pdot[0], Yd - pdot[1]
    return float(params.mass * np.sum(rx * vy - ry * vx) + params.inertia * np.sum(thetadot))
