"""
Right-hand sides of the complex model (4), its closed loop, and the simplified model (7).

* :func:`full_rhs`: the complex model (4) in the state (theta, p, thetadot,
  pdot), 2N + 4 entries, with joint torques ``u`` held constant.
* :func:`reduced_rhs`: the complex model closed by the partial feedback
  linearisation and (12). Then phiddot = ubar exactly, so the joint error obeys
  (13) and phi(t) is known in closed form (:func:`gait.closed_loop_joints`);
  the remaining unactuated coordinates are y = (theta_bar, p_x, p_y,
  theta_bar', p_x', p_y') with theta = theta_bar e - Dbar phi. Contracting the
  rotational equations with e^T removes the torques (e^T D^T = 0):

      (e^T M e) theta_bar'' = e^T r + e^T M Dbar phi'',   N m p'' = (e^T f_x, e^T f_y),

  r = -W thetadot^2 + l S K f_x - l C K f_y. No linear solve is needed.
* :func:`simplified_rhs`: the simplified model (7) with held joint forces.

:func:`rhs` dispatches on ``kind`` (``KIND_*``) for the integrators.
"""

import math

import numba as nb
import numpy as np

from .linalg import cholesky, cholesky_solve, solve_or_nan
from .packing import (MODEL_VISCOUS, P_ALPHA, P_C1, P_C2, P_C3, P_C4, P_CN, P_CT, P_EPS, P_J,
                      P_KD, P_KP, P_L, P_M, P_MODEL, P_OMEGA, P_PHI0, P_WN, P_WT)


@nb.njit(cache=True, inline='always')
def _friction(vt, vn, par):
    if par[P_MODEL] == MODEL_VISCOUS:
        return -par[P_CT] * vt, -par[P_CN] * vn
    eps = par[P_EPS]
    if eps > 0.0:
        return -par[P_WT] * math.tanh(vt / eps), -par[P_WN] * math.tanh(vn / eps)
    st = 0.0 if vt == 0.0 else (1.0 if vt > 0.0 else -1.0)
    sn = 0.0 if vn == 0.0 else (1.0 if vn > 0.0 else -1.0)
    return -par[P_WT] * st, -par[P_WN] * sn


@nb.njit(cache=True)
def friction_global(theta: np.ndarray, thetadot: np.ndarray, pxd: float, pyd: float,
                    par: np.ndarray, K: np.ndarray, s: np.ndarray, c: np.ndarray,
                    fx: np.ndarray, fy: np.ndarray) -> None:
    """
    Fill s, c (sin, cos of theta) and the global friction forces fx, fy, (2) or (3).

    Parameters
    ----------
    theta, thetadot : ndarray, shape (N,)
        Link angles [rad] and rates [rad/s].
    pxd, pyd : float
        CM velocity [m/s].
    par : ndarray, shape (PAR_SIZE,)
        :func:`~.packing.pack_par` (friction law and coefficients, l).
    K : ndarray, shape (N, N)
        The matrix K of the kinematics.
    s, c, fx, fy : ndarray, shape (N,)
        Outputs: sin(theta), cos(theta) and the friction forces [N] on the link
        CMs, global frame.

    """
    n = theta.shape[0]
    lh = par[P_L]
    for i in range(n):
        s[i] = math.sin(theta[i])
        c[i] = math.cos(theta[i])
    for i in range(n):
        ax = 0.0
        ay = 0.0
        for k in range(n):
            ax += K[k, i] * s[k] * thetadot[k]
            ay += K[k, i] * c[k] * thetadot[k]
        xd = lh * ax + pxd
        yd = -lh * ay + pyd
        vt = c[i] * xd + s[i] * yd
        vn = -s[i] * xd + c[i] * yd
        ft, fn = _friction(vt, vn, par)
        fx[i] = c[i] * ft - s[i] * fn
        fy[i] = s[i] * ft + c[i] * fn


@nb.njit(cache=True)
def _mass_and_bias(x, data, M, r):
    """
    Fill M(theta) and r = -W thetadot^2 + l S K f_x - l C K f_y of the complex model.

    So that M thetaddot = r - D^T u. Also leaves the friction forces f_x, f_y
    in ``data``'s work rows 2 and 3.
    """
    par, K, V, Dbar, vec, work = data
    n = K.shape[0]
    lh = par[P_L]
    ml2 = par[P_M] * lh * lh
    theta = x[:n]
    thetadot = x[n + 2:2 * n + 2]
    s = work[0]
    c = work[1]
    fx = work[2]
    fy = work[3]
    friction_global(theta, thetadot, x[2 * n + 2], x[2 * n + 3], par, K, s, c, fx, fy)
    for i in range(n):
        kfx = 0.0
        kfy = 0.0
        wsum = 0.0
        for j in range(n):
            kfx += K[i, j] * fx[j]
            kfy += K[i, j] * fy[j]
            wsum += V[i, j] * (s[i] * c[j] - c[i] * s[j]) * thetadot[j] * thetadot[j]
            M[i, j] = ml2 * V[i, j] * (c[i] * c[j] + s[i] * s[j])
        M[i, i] += par[P_J]
        r[i] = -ml2 * wsum + lh * s[i] * kfx - lh * c[i] * kfy


@nb.njit(cache=True)
def mass_matrix_factor(x: np.ndarray, data: tuple, M: np.ndarray, r: np.ndarray) -> bool:
    """
    Fill r (:func:`_mass_and_bias`) and the Cholesky factor of M(theta) of (4) into ``M``.

    M(theta) is symmetric positive definite for J > 0 (its kinetic energy has
    J thetadot^T thetadot in it).

    Parameters
    ----------
    x : ndarray, shape (2N + 4,)
        Complex-model state (4): theta [rad], p [m], thetadot [rad/s], pdot [m/s].
    data : tuple
        ``(par, K, V, Dbar, vec, work)`` of :func:`~.packing.full_data`.
    M : ndarray, shape (N, N)
        Output: the lower Cholesky factor of M(theta) [kg m^2], or M(theta).
    r : ndarray, shape (N,)
        Output: r = -W thetadot^2 + l S K f_x - l C K f_y [N m].

    Returns
    -------
    bool
        False when the factorisation fails (a non-finite state); ``M`` then
        holds M(theta) itself, unfactored.

    """
    _mass_and_bias(x, data, M, r)
    if cholesky(M):
        return True
    _mass_and_bias(x, data, M, r)
    return False


@nb.njit(cache=True)
def full_rhs(t: float, x: np.ndarray, data: tuple, out: np.ndarray) -> None:
    """
    Evaluate the complex model (4) with held torques into ``out``.

    Parameters
    ----------
    t : float
        Time [s] (unused: time invariant).
    x : ndarray, shape (2N + 4,)
        Complex-model state (theta [rad], p [m], thetadot [rad/s], pdot [m/s]).
    data : tuple
        ``(par, K, V, Dbar, vec, work)`` of :func:`~.packing.full_data`; the
        torques u [N m] are ``vec[0]``.
    out : ndarray, shape (2N + 4,)
        Output: dx/dt (NaN where the state is not finite).

    """
    par, K, V, Dbar, vec, work = data
    u = vec[0]
    n = K.shape[0]
    M = np.empty((n, n))
    r = work[4]
    factored = mass_matrix_factor(x, data, M, r)
    for i in range(n):
        # M thetaddot = r - D^T u, (D^T u)_i = u_i - u_{i-1}
        if i < n - 1:
            r[i] -= u[i]
        if i > 0:
            r[i] += u[i - 1]
    if factored:
        cholesky_solve(M, r)
        acc = r
    else:
        acc = solve_or_nan(M, r)
    for i in range(n + 2):
        out[i] = x[n + 2 + i]
    for i in range(n):
        out[n + 2 + i] = acc[i]
    fx = work[2]
    fy = work[3]
    sx = 0.0
    sy = 0.0
    for i in range(n):
        sx += fx[i]
        sy += fy[i]
    nm = n * par[P_M]
    out[2 * n + 2] = sx / nm
    out[2 * n + 3] = sy / nm


@nb.njit(cache=True, inline='always')
def _propagator(t, kp, kd):
    m = -0.5 * kd
    d2 = 0.25 * kd * kd - kp
    if d2 > 0.0:
        d = math.sqrt(d2)
        C = math.cosh(d * t)
        S = math.sinh(d * t) / d
    elif d2 < 0.0:
        w = math.sqrt(-d2)
        C = math.cos(w * t)
        S = math.sin(w * t) / w
    else:
        C = 1.0
        S = t
    g = math.exp(m * t)
    return g * (C - m * S), g * S, -kp * g * S, g * (C + m * S)


@nb.njit(cache=True)
def closed_loop_joint_state(t: float, par: np.ndarray, off: np.ndarray, e0: np.ndarray,
                            ed0: np.ndarray, phi: np.ndarray, phid: np.ndarray,
                            phidd: np.ndarray) -> None:
    """
    Fill the joint angles, rates and accelerations at t under (12) and the linearisation.

    The error e = phi_ref - phi obeys (13) from (e(0), e'(0)); phi_ref is (9)-(11).

    Parameters
    ----------
    t : float
        Time [s].
    par : ndarray, shape (PAR_SIZE,)
        :func:`~.packing.pack_par` (alpha, omega, phi0, kp, kd).
    off : ndarray, shape (N-1,)
        Joint phase offsets (i - 1) delta [rad].
    e0, ed0 : ndarray, shape (N-1,)
        e(0) [rad] and e'(0) [rad/s].
    phi, phid, phidd : ndarray, shape (N-1,)
        Outputs [rad], [rad/s], [rad/s^2].

    """
    p00, p01, p10, p11 = _propagator(t, par[P_KP], par[P_KD])
    a = par[P_ALPHA]
    w = par[P_OMEGA]
    kp = par[P_KP]
    kd = par[P_KD]
    for j in range(off.shape[0]):
        arg = w * t + off[j]
        sj = math.sin(arg)
        cj = math.cos(arg)
        e = p00 * e0[j] + p01 * ed0[j]
        ed = p10 * e0[j] + p11 * ed0[j]
        edd = -kp * e - kd * ed
        phi[j] = a * sj + par[P_PHI0] - e
        phid[j] = a * w * cj - ed
        phidd[j] = -a * w * w * sj - edd


@nb.njit(cache=True)
def body_shape(t: float, theta_bar: float,
               data: tuple) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Return the link angles from the closed-loop joints: theta = theta_bar e - Dbar phi(t).

    Parameters
    ----------
    t : float
        Time [s].
    theta_bar : float
        Mean link angle [rad].
    data : tuple
        ``(par, K, V, Dbar, vec, work)`` of :func:`~.packing.reduced_data`.

    Returns
    -------
    theta, dphid, dphidd : ndarray, shape (N,)
        Views into ``data``'s work rows: theta [rad], Dbar phi'(t) [rad/s] and
        Dbar phi''(t) [rad/s^2], so that thetadot = theta_bar' e - Dbar phi' and
        thetaddot = theta_bar'' e - Dbar phi''.

    """
    par, K, V, Dbar, vec, work = data
    n = K.shape[0]
    nj = n - 1
    phi = work[0, :nj]
    phid = work[1, :nj]
    phidd = work[2, :nj]
    closed_loop_joint_state(t, par, vec[0], vec[1], vec[2], phi, phid, phidd)
    theta = work[3]
    dphid = work[4]
    dphidd = work[5]
    for i in range(n):
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
        for j in range(nj):
            a0 += Dbar[i, j] * phi[j]
            a1 += Dbar[i, j] * phid[j]
            a2 += Dbar[i, j] * phidd[j]
        theta[i] = theta_bar - a0
        dphid[i] = a1
        dphidd[i] = a2
    return theta, dphid, dphidd


@nb.njit(cache=True)
def rotational_terms(s: np.ndarray, c: np.ndarray, thetadot: np.ndarray,
                     dphidd: np.ndarray, V: np.ndarray, par: np.ndarray) -> tuple[float, float]:
    """
    Return e^T M e and e^T M Dbar phi'' - e^T W thetadot^2 (the frictionless part) of (4).

    With (e^T M)_j = J + m l^2 (c_j (V c)_j + s_j (V s)_j) and
    e^T W thetadot^2 = m l^2 sum_j thetadot_j^2 (c_j (V s)_j - s_j (V c)_j).

    Parameters
    ----------
    s, c : ndarray, shape (N,)
        sin(theta), cos(theta).
    thetadot : ndarray, shape (N,)
        Link rates [rad/s].
    dphidd : ndarray, shape (N,)
        Dbar phi'' [rad/s^2].
    V : ndarray, shape (N, N)
        The matrix V.
    par : ndarray, shape (PAR_SIZE,)
        :func:`~.packing.pack_par` (m, J, l).

    Returns
    -------
    etMe : float
        e^T M e [kg m^2].
    smooth : float
        [N m].

    """
    n = s.shape[0]
    lh = par[P_L]
    ml2 = par[P_M] * lh * lh
    etMe = 0.0
    smooth = 0.0
    for j in range(n):
        vs = 0.0
        vc = 0.0
        for i in range(n):
            vs += V[i, j] * s[i]
            vc += V[i, j] * c[i]
        row = par[P_J] + ml2 * (c[j] * vc + s[j] * vs)
        etMe += row
        w2 = thetadot[j] * thetadot[j]
        smooth += row * dphidd[j] - ml2 * w2 * (c[j] * vs - s[j] * vc)
    return etMe, smooth


@nb.njit(cache=True)
def reduced_rhs(t: float, y: np.ndarray, data: tuple, out: np.ndarray) -> None:
    """
    Evaluate the closed-loop complex model in (theta_bar, p) into ``out``.

    The complex model (4) under (9)-(12) and the partial feedback linearisation,
    contracted with e^T (see :mod:`snake_ros.core.kernels`).

    Parameters
    ----------
    t : float
        Time [s] (gait phase omega t).
    y : ndarray, shape (6,)
        (theta_bar [rad], p_x, p_y [m], theta_bar' [rad/s], p_x', p_y' [m/s]).
    data : tuple
        ``(par, K, V, Dbar, vec, work)`` of :func:`~.packing.reduced_data`, vec
        rows (offsets, e(0), e'(0)).
    out : ndarray, shape (6,)
        Output: dy/dt.

    """
    par, K, V, Dbar, vec, work = data
    n = K.shape[0]
    lh = par[P_L]
    theta, dphid, dphidd = body_shape(t, y[0], data)
    thetadot = work[10]
    for i in range(n):
        thetadot[i] = y[3] - dphid[i]
    s = work[6]
    c = work[7]
    fx = work[8]
    fy = work[9]
    friction_global(theta, thetadot, y[4], y[5], par, K, s, c, fx, fy)
    etMe, smooth = rotational_terms(s, c, thetadot, dphidd, V, par)
    friction = 0.0  # l e^T (S K f_x - C K f_y)
    for j in range(n):
        kfx = 0.0
        kfy = 0.0
        for i in range(n):
            kfx += K[j, i] * fx[i]
            kfy += K[j, i] * fy[i]
        friction += lh * (s[j] * kfx - c[j] * kfy)
    sx = 0.0
    sy = 0.0
    for i in range(n):
        sx += fx[i]
        sy += fy[i]
    nm = n * par[P_M]
    out[0] = y[3]
    out[1] = y[4]
    out[2] = y[5]
    out[3] = (smooth + friction) / etMe
    out[4] = sx / nm
    out[5] = sy / nm


@nb.njit(cache=True)
def simplified_rhs(t: float, x: np.ndarray, data: tuple, out: np.ndarray) -> None:
    """
    Evaluate the simplified model (7a)-(7h) with held joint forces into ``out``.

    Parameters
    ----------
    t : float
        Time [s] (unused: time invariant).
    x : ndarray, shape (2N + 4,)
        Simplified-model state (phi [m], theta [rad], p [m], v_phi [m/s],
        v_theta [rad/s], v_t, v_n [m/s]).
    data : tuple
        ``(par, ADbar, DDt, unused, vec, work)`` of
        :func:`~.packing.simplified_data`; the forces u [N] are ``vec[0]``.
    out : ndarray, shape (2N + 4,)
        Output: dx/dt.

    """
    par, ADbar, DDt, _, vec, work = data
    u = vec[0]
    n1 = ADbar.shape[0]
    n = n1 + 1
    m = par[P_M]
    c1 = par[P_C1]
    c2 = par[P_C2]
    c3 = par[P_C3]
    c4 = par[P_C4]
    th = x[n1]
    vth = x[2 * n1 + 3]
    vt = x[2 * n1 + 4]
    vn = x[2 * n1 + 5]
    sum_phi = 0.0
    quad = 0.0
    for i in range(n1):
        sum_phi += x[i]
    for i in range(n1):
        ad_phi = 0.0
        ad_vphi = 0.0
        ddu = 0.0
        for j in range(n1):
            ad_phi += ADbar[i, j] * x[j]
            ad_vphi += ADbar[i, j] * x[n1 + 3 + j]
            ddu += DDt[i, j] * u[j]
        quad += x[i] * ad_vphi
        out[i] = x[n1 + 3 + i]
        out[n1 + 3 + i] = -(c1 / m) * x[n1 + 3 + i] + (c2 / m) * vt * ad_phi + ddu / m
    ct = math.cos(th)
    st = math.sin(th)
    out[n1] = vth
    out[n1 + 1] = vt * ct - vn * st
    out[n1 + 2] = vt * st + vn * ct
    out[2 * n1 + 3] = -c3 * vth + (c4 / n1) * vt * sum_phi
    out[2 * n1 + 4] = -(c1 / m) * vt + (2.0 * c2 / (n * m)) * vn * sum_phi - (
        c2 / (n * m)) * quad
    out[2 * n1 + 5] = -(c1 / m) * vn + (2.0 * c2 / (n * m)) * vt * sum_phi


KIND_REDUCED = 0
KIND_FULL = 1
KIND_SIMPLIFIED = 2


@nb.njit(cache=True)
def rhs(kind: int, t: float, y: np.ndarray, data: tuple, out: np.ndarray) -> None:
    """
    Evaluate :func:`reduced_rhs` (``KIND_REDUCED``), :func:`full_rhs` or :func:`simplified_rhs`.

    Parameters
    ----------
    kind : int
        ``KIND_REDUCED``, ``KIND_FULL`` or ``KIND_SIMPLIFIED``.
    t, y, data, out
        As for that right-hand side.

    """
    if kind == KIND_REDUCED:
        reduced_rhs(t, y, data, out)
    elif kind == KIND_FULL:
        full_rhs(t, y, data, out)
    else:
        simplified_rhs(t, y, data, out)
