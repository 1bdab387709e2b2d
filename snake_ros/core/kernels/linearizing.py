"""The partial feedback linearisation of the complex model and law (12), compiled."""

import numba as nb
import numpy as np

from .dynamics import mass_matrix_factor
from .linalg import cholesky, cholesky_solve, solve_or_nan


@nb.njit(cache=True)
def linearizing_torques(x: np.ndarray, ubar: np.ndarray, data: tuple, out: np.ndarray) -> None:
    """
    Partial feedback linearisation of the complex model (4), compiled.

    u = (D M^-1 D^T)^-1 (ubar + D M^-1 r), r = -W thetadot^2 + l S K f_x - l C K f_y,
    gives phiddot = ubar.

    Parameters
    ----------
    x : ndarray, shape (2N + 4,)
        Complex-model state (4): theta [rad], p [m], thetadot [rad/s], pdot [m/s].
    ubar : ndarray, shape (N - 1,)
        Desired joint accelerations [rad/s^2].
    data : tuple
        :func:`~.packing.full_data` of the controller's model.
    out : ndarray, shape (N - 1,)
        Output: the torques [N m] (NaN for a non-finite state).

    """
    par, K, V, Dbar, vec, work = data
    n = K.shape[0]
    nj = n - 1
    M = np.empty((n, n))
    r = work[4]
    if not mass_matrix_factor(x, data, M, r):
        _linearizing_torques_lu(M, r, ubar, out)
        return
    # X = M^-1 D^T column by column ((D^T)_{i,k} = 1 if i == k, -1 if i == k + 1),
    # then A = D M^-1 D^T (symmetric positive definite) and b = ubar + D M^-1 r
    X = np.zeros((n, n))
    for k in range(nj):
        X[k, k] = 1.0
        X[k + 1, k] = -1.0
        cholesky_solve(M, X[:, k])
    col = work[5]
    for i in range(n):
        col[i] = r[i]
    cholesky_solve(M, col)
    A = np.empty((nj, nj))
    b = work[6, :nj]
    for i in range(nj):
        for k in range(nj):
            A[i, k] = X[i, k] - X[i + 1, k]
        b[i] = ubar[i] + col[i] - col[i + 1]
    if cholesky(A):
        cholesky_solve(A, b)
        for i in range(nj):
            out[i] = b[i]
    else:
        u = solve_or_nan(A, b)
        for i in range(nj):
            out[i] = u[i]


@nb.njit(cache=True)
def _linearizing_torques_lu(M, r, ubar, out):
    """Do :func:`linearizing_torques` by LU (``M`` not factored); NaN if not finite."""
    n = M.shape[0]
    nj = n - 1
    rhs = np.zeros((n, n))  # columns: D^T (N-1 of them), then r
    for i in range(n):
        rhs[i, nj] = r[i]
        if i < nj:
            rhs[i, i] = 1.0
        if i > 0:
            rhs[i, i - 1] = -1.0
    X = solve_or_nan(M, rhs)
    A = np.empty((nj, nj))
    b = np.empty(nj)
    for i in range(nj):
        for k in range(nj):
            A[i, k] = X[i, k] - X[i + 1, k]
        b[i] = ubar[i] + X[i, nj] - X[i + 1, nj]
    u = solve_or_nan(A, b)
    for i in range(nj):
        out[i] = u[i]


@nb.njit(cache=True)
def linearizing_law12(x: np.ndarray, phi_ref: np.ndarray, phid_ref: np.ndarray,
                      phidd_ref: np.ndarray, kp: float, kd: float, data: tuple,
                      out: np.ndarray) -> None:
    """
    Law (12) and the partial feedback linearisation in one call; torques into ``out``.

    phi = -D theta and phidot = -D thetadot from the complex-model state ``x``,
    ubar = phiddot_ref + kd (phidot_ref - phidot) + kp (phi_ref - phi), then
    :func:`linearizing_torques` of ubar.

    Parameters
    ----------
    x : ndarray, shape (2N + 4,)
        Complex-model state (4): theta [rad], p [m], thetadot [rad/s], pdot [m/s].
    phi_ref, phid_ref, phidd_ref : ndarray, shape (N - 1,)
        References (9)-(11) [rad], [rad/s], [rad/s^2].
    kp, kd : float
        Gains of (12) [1/s^2], [1/s].
    data : tuple
        :func:`~.packing.full_data` of the controller's model.
    out : ndarray, shape (N - 1,)
        Output: the torques [N m].

    """
    n = data[1].shape[0]
    nj = n - 1
    td = n + 2
    ubar = data[5][7, :nj]
    for i in range(nj):
        phi = x[i + 1] - x[i]
        phid = x[td + i + 1] - x[td + i]
        ubar[i] = phidd_ref[i] + kd * (phid_ref[i] - phid) + kp * (phi_ref[i] - phi)
    linearizing_torques(x, ubar, data, out)
