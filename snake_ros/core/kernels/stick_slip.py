"""
Stick-slip time-stepping of the reduced closed loop with exact set-valued Coulomb friction (3).

:func:`stick_slip_integrate` is a Moreau-type scheme: each step minimises the
implicit friction objective (:func:`_friction_step`), so that sticking is exact.
"""

import math

import numba as nb
import numpy as np

from .dynamics import body_shape, rotational_terms
from .packing import P_L, P_M, P_WN, P_WT


@nb.njit(cache=True)
def contact_geometry(t: float, q: np.ndarray, v: np.ndarray, data: tuple, G: np.ndarray,
                     beta: np.ndarray, F: np.ndarray, Mr: np.ndarray) -> None:
    """
    Friction contacts and smooth forces of the reduced closed loop at (t, q).

    Contact 2i is link i's tangential velocity and 2i + 1 its normal one (the
    v_t,i and v_n,i of (2)-(3)): v_j = G_j . (theta_bar', p_x', p_y') + beta_j. The
    generalised friction force is sum_j G_j f_j.

    Parameters
    ----------
    t : float
        Time [s]: the joints follow their closed-loop solution phi(t) of (13).
    q : numpy.ndarray, shape (3,)
        The unactuated coordinates (theta_bar [rad], p_x [m], p_y [m]).
    v : numpy.ndarray, shape (3,)
        Their rates (theta_bar' [rad/s], p_x', p_y' [m/s]), for the Coriolis terms.
    data : tuple
        ``(par, K, V, Dbar, vec, work)`` of :func:`~.packing.reduced_data`.
    G : numpy.ndarray, shape (2N, 3)
        Receives the contact Jacobians G_j ([m/rad] in column 0, 1 in the others).
    beta : numpy.ndarray, shape (2N,)
        Receives the contact velocities of the joints' motion beta_j [m/s].
    F : numpy.ndarray, shape (3,)
        Receives the generalised forces without friction [N m, N, N] (joint motion
        prescribed).
    Mr : numpy.ndarray, shape (3,)
        Receives the diagonal reduced mass (e^T M e [kg m^2], N m [kg], N m [kg]).

    """
    par, K, V, Dbar, vec, work = data
    n = K.shape[0]
    lh = par[P_L]
    theta, dphid, dphidd = body_shape(t, q[0], data)
    s = work[6]
    c = work[7]
    for i in range(n):
        s[i] = math.sin(theta[i])
        c[i] = math.cos(theta[i])
    thetadot = work[10]
    for i in range(n):
        thetadot[i] = v[0] - dphid[i]
    etMe, etr = rotational_terms(s, c, thetadot, dphidd, V, par)
    for i in range(n):
        a = 0.0
        b = 0.0
        xo = 0.0
        yo = 0.0
        for k in range(n):
            a += K[k, i] * s[k]
            b -= K[k, i] * c[k]
            xo -= K[k, i] * s[k] * dphid[k]
            yo += K[k, i] * c[k] * dphid[k]
        a *= lh
        b *= lh
        xo *= lh
        yo *= lh
        G[2 * i, 0] = c[i] * a + s[i] * b
        G[2 * i, 1] = c[i]
        G[2 * i, 2] = s[i]
        beta[2 * i] = c[i] * xo + s[i] * yo
        G[2 * i + 1, 0] = -s[i] * a + c[i] * b
        G[2 * i + 1, 1] = -s[i]
        G[2 * i + 1, 2] = c[i]
        beta[2 * i + 1] = -s[i] * xo + c[i] * yo
    F[0] = etr
    F[1] = 0.0
    F[2] = 0.0
    Mr[0] = etMe
    Mr[1] = n * par[P_M]
    Mr[2] = n * par[P_M]


@nb.njit(cache=True)
def _solve3(H, g, out):
    """Solve the symmetric positive definite 3 x 3 system H out = g (Cholesky)."""
    l00 = math.sqrt(H[0, 0])
    l10 = H[1, 0] / l00
    l20 = H[2, 0] / l00
    l11 = math.sqrt(max(H[1, 1] - l10 * l10, 1e-300))
    l21 = (H[2, 1] - l20 * l10) / l11
    l22 = math.sqrt(max(H[2, 2] - l20 * l20 - l21 * l21, 1e-300))
    y0 = g[0] / l00
    y1 = (g[1] - l10 * y0) / l11
    y2 = (g[2] - l20 * y0 - l21 * y1) / l22
    out[2] = y2 / l22
    out[1] = (y1 - l21 * out[2]) / l11
    out[0] = (y0 - l10 * out[1] - l20 * out[2]) / l00


@nb.njit(cache=True)
def _newton_smoothed(vstar, v, Mr, G, beta, w, h, eps, max_iter):
    """
    Newton's method with backtracking on the smoothed step objective at ``eps``.

    Objective 1/2 |v - v*|_M^2 + h sum_j w_j sqrt(r_j^2 + eps^2), r_j = G_j v + beta_j.
    Updates ``v`` in place and returns the number of iterations.
    """
    m = G.shape[0]
    H = np.empty((3, 3))
    g = np.empty(3)
    dv = np.empty(3)
    vt = np.empty(3)
    it = 0
    for it in range(1, max_iter + 1):
        for a in range(3):
            g[a] = Mr[a] * (v[a] - vstar[a])
            for b in range(3):
                H[a, b] = 0.0
            H[a, a] = Mr[a]
        for j in range(m):
            r = G[j, 0] * v[0] + G[j, 1] * v[1] + G[j, 2] * v[2] + beta[j]
            q = math.sqrt(r * r + eps * eps)
            gj = h * w[j] * r / q
            hj = h * w[j] * eps * eps / (q * q * q)
            for a in range(3):
                g[a] += gj * G[j, a]
                for b in range(3):
                    H[a, b] += hj * G[j, a] * G[j, b]
        _solve3(H, g, dv)
        dec = g[0] * dv[0] + g[1] * dv[1] + g[2] * dv[2]
        if dec < 1e-28 * (1.0 + Mr[0] + Mr[1]):
            break
        f0 = 0.0
        for a in range(3):
            f0 += 0.5 * Mr[a] * (v[a] - vstar[a]) ** 2
        for j in range(m):
            r = G[j, 0] * v[0] + G[j, 1] * v[1] + G[j, 2] * v[2] + beta[j]
            f0 += h * w[j] * math.sqrt(r * r + eps * eps)
        step = 1.0
        for _ls in range(40):
            for a in range(3):
                vt[a] = v[a] - step * dv[a]
            f1 = 0.0
            for a in range(3):
                f1 += 0.5 * Mr[a] * (vt[a] - vstar[a]) ** 2
            for j in range(m):
                r = G[j, 0] * vt[0] + G[j, 1] * vt[1] + G[j, 2] * vt[2] + beta[j]
                f1 += h * w[j] * math.sqrt(r * r + eps * eps)
            if f1 <= f0 - 0.25 * step * dec:
                break
            step *= 0.5
        for a in range(3):
            v[a] = vt[a]
        if step * math.sqrt(dv[0] ** 2 + dv[1] ** 2 + dv[2] ** 2) < 1e-15:
            break
    return it


@nb.njit(cache=True)
def _solve_active(vstar, v, Mr, G, beta, w, h, sgn):
    """
    Exact step minimiser for a given stick/slip pattern, if it is consistent.

    ``sgn[j]`` is 0 for a sticking contact (r_j = 0 with multiplier mu_j) and
    +-1 for a slipping one. Solves the KKT system
    M (v - v*) + h sum_slip w_j s_j G_j + sum_stick mu_j G_j = 0, G_stick v = -beta,
    and accepts it only if every |mu_j| <= h w_j and every slipping contact
    keeps its sign. Writes ``v`` and returns True when accepted.
    """
    m = G.shape[0]
    stick = np.empty(3, dtype=np.int64)
    k = 0
    for j in range(m):
        if sgn[j] == 0.0:
            if k == 3:
                return False
            stick[k] = j
            k += 1
    v0 = np.empty(3)
    for a in range(3):
        acc = 0.0
        for j in range(m):
            acc += h * w[j] * sgn[j] * G[j, a]
        v0[a] = vstar[a] - acc / Mr[a]
    vn = v0.copy()
    if k > 0:
        A = np.empty((k, k))
        rhs = np.empty(k)
        scale = 1.0
        for p in range(k):
            jp = stick[p]
            for q in range(k):
                jq = stick[q]
                acc = 0.0
                for a in range(3):
                    acc += G[jp, a] * G[jq, a] / Mr[a]
                A[p, q] = acc
            rhs[p] = G[jp, 0] * v0[0] + G[jp, 1] * v0[1] + G[jp, 2] * v0[2] + beta[jp]
            scale *= A[p, p]
        # refuse (nearly) dependent sticking contacts
        if k == 1:
            det = A[0, 0]
        elif k == 2:
            det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
        else:
            det = (A[0, 0] * (A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1])
                   - A[0, 1] * (A[1, 0] * A[2, 2] - A[1, 2] * A[2, 0])
                   + A[0, 2] * (A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0]))
        if not abs(det) > 1e-10 * scale:
            return False
        mu = np.linalg.solve(A, rhs)
        for p in range(k):
            if abs(mu[p]) > h * w[stick[p]] * (1.0 + 1e-9):
                return False
        for a in range(3):
            acc = 0.0
            for p in range(k):
                acc += mu[p] * G[stick[p], a]
            vn[a] = v0[a] - acc / Mr[a]
    for j in range(m):
        if sgn[j] != 0.0:
            r = G[j, 0] * vn[0] + G[j, 1] * vn[1] + G[j, 2] * vn[2] + beta[j]
            if r * sgn[j] < 0.0:
                return False
    for a in range(3):
        v[a] = vn[a]
    return True


@nb.njit(cache=True)
def _pattern(v, G, beta, eps, sgn):
    """Stick/slip pattern of a smoothed solution: |r_j| < 10 eps sticks (sgn 0)."""
    for j in range(G.shape[0]):
        r = G[j, 0] * v[0] + G[j, 1] * v[1] + G[j, 2] * v[2] + beta[j]
        if abs(r) < 10.0 * eps:
            sgn[j] = 0.0
        else:
            sgn[j] = 1.0 if r > 0.0 else -1.0


@nb.njit(cache=True)
def _friction_step(vstar, v, Mr, G, beta, w, h, eps_min, sgn):
    """
    Implicit Coulomb step: argmin_v 1/2 |v - v*|_M^2 + h sum_j w_j |G_j v + beta_j|.

    The minimiser is the velocity after one step of the set-valued law
    f_j in -w_j Sgn(v_j) taken implicitly (sticking is exact). First the
    previous step's stick/slip pattern ``sgn`` is tried (:func:`_solve_active`);
    if it no longer fits, Newton's method on the pseudo-Huber smoothing
    sqrt(r^2 + eps^2) at eps = 1e-4 m/s finds the new pattern, which is then
    solved exactly; failing that, eps is driven down to ``eps_min`` by factors
    of 1e-3. ``v`` holds the initial guess and receives the solution; ``sgn``
    receives the pattern. Returns the number of Newton iterations.
    """
    vtry = v.copy()
    if _solve_active(vstar, vtry, Mr, G, beta, w, h, sgn):
        for a in range(3):
            v[a] = vtry[a]
        return 0
    eps = 1e-4
    iters = _newton_smoothed(vstar, v, Mr, G, beta, w, h, eps, 30)
    while True:
        _pattern(v, G, beta, eps, sgn)
        if _solve_active(vstar, v, Mr, G, beta, w, h, sgn):
            return iters
        if eps <= eps_min:
            _pattern(v, G, beta, eps, sgn)
            return iters
        eps = max(eps * 1e-3, eps_min)
        iters += _newton_smoothed(vstar, v, Mr, G, beta, w, h, eps, 30)


@nb.njit(cache=True)
def stick_slip_integrate(t0: float, y0: np.ndarray, t_end: float, h_max: float,
                         t_eval: np.ndarray, data: tuple,
                         eps_min: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Time-step the reduced closed loop with exact set-valued Coulomb friction (3).

    Moreau-type scheme on the unactuated coordinates q = (theta_bar, p_x, p_y):
    geometry at (t_k+1, q_k), smooth forces explicit, friction implicit in
    the new velocity (:func:`_friction_step`), q_k+1 = q_k + h v_k+1. First
    order in h, free of chattering: a sticking contact has zero velocity.

    Parameters
    ----------
    t0, t_end : float
        Start and end time [s].
    y0 : ndarray, shape (6,)
        (theta_bar [rad], p_x, p_y [m], theta_bar' [rad/s], p_x', p_y' [m/s]).
    h_max : float
        Largest step [s]; the steps are equal, ceil((t_end - t0) / h_max) of them.
    t_eval : ndarray, shape (k,)
        Sorted output times [s].
    data : tuple
        :func:`~.packing.reduced_data`.
    eps_min : float
        Smallest smoothing velocity [m/s] of the pattern search.

    Returns
    -------
    y_end, ys, stats
        As :func:`~.dopri5.dopri5` (``ys`` linearly interpolated between steps;
        ``stats`` = [steps, steps, Newton iterations, status]).

    """
    par, K, V, Dbar, vec, work = data
    n = K.shape[0]
    m = 2 * n
    nsteps = max(1, int(math.ceil((t_end - t0) / h_max - 1e-9)))
    h = (t_end - t0) / nsteps
    G = np.empty((m, 3))
    beta = np.empty(m)
    w = np.empty(m)
    for i in range(n):
        w[2 * i] = par[P_WT]
        w[2 * i + 1] = par[P_WN]
    F = np.empty(3)
    Mr = np.empty(3)
    vstar = np.empty(3)
    sgn = np.zeros(m)
    sgn[0] = 2.0  # no pattern yet: the first step searches
    q = y0[:3].copy()
    v = y0[3:].copy()
    y = np.empty(6)
    ys = np.full((t_eval.shape[0], 6), np.nan)
    stats = np.zeros(4, dtype=np.int64)
    ie = 0
    while ie < t_eval.shape[0] and t_eval[ie] <= t0:
        if t_eval[ie] == t0:
            ys[ie, :3] = q
            ys[ie, 3:] = v
        ie += 1
    newton = 0
    t = t0
    for k in range(nsteps):
        t1 = t0 + (k + 1) * h
        contact_geometry(t1, q, v, data, G, beta, F, Mr)
        for a in range(3):
            vstar[a] = v[a] + h * F[a] / Mr[a]
        qold0 = q[0]
        qold1 = q[1]
        qold2 = q[2]
        vold0 = v[0]
        vold1 = v[1]
        vold2 = v[2]
        newton += _friction_step(vstar, v, Mr, G, beta, w, h, eps_min, sgn)
        for a in range(3):
            q[a] += h * v[a]
        if not (math.isfinite(q[0]) and math.isfinite(v[0])):
            stats[3] = -2
            break
        while ie < t_eval.shape[0] and t_eval[ie] <= t1 + 1e-12 * h:
            x = (t_eval[ie] - t) / h
            ys[ie, 0] = qold0 + x * (q[0] - qold0)
            ys[ie, 1] = qold1 + x * (q[1] - qold1)
            ys[ie, 2] = qold2 + x * (q[2] - qold2)
            ys[ie, 3] = vold0 + x * (v[0] - vold0)
            ys[ie, 4] = vold1 + x * (v[1] - vold1)
            ys[ie, 5] = vold2 + x * (v[2] - vold2)
            ie += 1
        t = t1
    y[:3] = q
    y[3:] = v
    stats[0] = nsteps
    stats[1] = nsteps
    stats[2] = newton
    return y, ys, stats
