"""
Figures of merit of a gait: steady speed, power, cost of transport, peak torque.

Definitions (issue 18):

* the **gait period** is P = 2 pi / omega and **the last k periods** of a record that
  ends at t_end are the window [t_end - k P, t_end]: :func:`gait_period` and
  :func:`last_periods` of :mod:`snake_ros.core.periods`, the definitions the demo, the
  monitor and ``snake-ros analyze`` use (re-exported here);
* a **run** starts at rest and straight, as in Section VI (all theta = 0, CM at the
  origin, the gait (9)-(11) from t = 0 without a ramp, law (12) with the linearising
  law), and lasts 10 s plus two whole gait periods (:func:`run_duration`); the
  **steady window** is its last two periods, [10 s, 10 s + 2 P]
  (:func:`steady_window`);
* the **steady speed** is the CM chord over those last two periods divided by their
  duration, |p(10 + 2P) - p(10)| / (2P) [m/s];
* the **power** is the mean over the same periods of sum_i max(u_i phidot_i, 0), the
  positive joint work per second [W] (a joint that is driven backwards does not give
  energy back);
* the **cost of transport** is power / (N m g speed) [-];
* the **peak torque** is max_i max_t |u_i| over the same periods [N m].

u are the joint torques of the linearising law, u = (D M^-1 D^T)^-1 (ubar + D M^-1 r)
with ubar from (12) (:func:`snake_ros.core.kernels.linearizing_torques`), and phidot
the joint rates, both from the simulation of :func:`snake_ros.core.simulate.run_complex`
(same kernels, same tolerances):

* adaptive method (viscous friction, or smoothed Coulomb friction): the solver's dense
  output at ``samples_per_period`` evenly spaced times per period; the torques from
  the state at each sample; the mean by the trapezoidal rule over the window, the peak
  as the largest sample;
* stick-slip method (exact-sign Coulomb friction): the window is integrated with a
  step that divides it evenly and the torques are those of each step: the friction
  forces the step applied (slipping contacts -mu m g sgn(v), sticking ones the
  multiplier that holds them, recovered from the step's velocity change) put into the
  equations of motion, u = Dbar^T (r - M thetaddot) with thetaddot the step's
  acceleration (the same u as the linearising law's when the friction is known); the
  mean is over the steps.

Accuracy (the paper's N = 10 robot, checked against rtol 1e-10 and 256 or more samples
per period): at rtol = atol = 1e-3 the solver's error dominates, 0.3 % for three gaits
up to 200 deg/s but 2.9 % in the speed at 37 deg, 300 deg/s; at 1e-4 with 48 samples per
period speed, power and peak torque are within 0.06 %, 0.04 % and 0.16 % for nine gaits
(with 32 samples the sampled peak torque is up to 0.7 % low). The stick-slip torques
close the work-energy balance (joint work = kinetic energy change + friction
dissipation) to 1e-3 at a 5 ms step and
2e-4 at 1.25 ms; at 5 ms the speed is within 0.02 %, the power within 0.3 % and the
peak torque within 1.5 % of a 0.5 ms step. A state-based law would be far off there:
in about every step two or three contacts stick, and their force is the multiplier,
not sgn(0) = 0.
"""

from dataclasses import dataclass, field
import math
import time

import numba as nb
import numpy as np

from . import kernels
from .gait import closed_loop_joints
from .matrices import matrices
from .params import ControllerGains, GaitParams, SnakeParams
from .periods import gait_period, last_periods  # noqa: F401 - re-exported
from .simulate import resolve_method

SETTLE_TIME = 10.0
"""Time from the start to the steady window [s]: the paper's T of Section VI."""

STEADY_PERIODS = 2
"""Whole gait periods in the steady window."""

SAMPLES_PER_PERIOD = 48
"""Default samples per gait period of the adaptive method's torques and rates."""

STICK_SLIP_STEP = 5e-3
"""Default largest step [s] of the stick-slip method (``snake-ros reproduce``'s)."""


def run_duration(omega: float, settle: float = SETTLE_TIME,
                 periods: int = STEADY_PERIODS) -> float:
    """
    Return the length of a run [s]: ``settle`` plus ``periods`` whole gait periods.

    Parameters
    ----------
    omega : float
        Gait frequency omega of (9) [rad/s], > 0.
    settle : float
        Time from the start to the steady window [s] (default 10 s, Section VI's T).
    periods : int
        Whole gait periods in the steady window.

    Returns
    -------
    float
        settle + periods 2 pi / omega [s].

    """
    return float(settle) + int(periods) * gait_period(omega)


def steady_window(omega: float, settle: float = SETTLE_TIME,
                  periods: int = STEADY_PERIODS) -> tuple[float, float]:
    """
    Return the steady window (start, end) [s]: the last ``periods`` periods of a run.

    That is :func:`last_periods` of :func:`run_duration`, written (settle, settle +
    periods P) so that its start is ``settle`` exactly.

    Parameters
    ----------
    omega : float
        Gait frequency omega of (9) [rad/s], > 0.
    settle : float
        Start of the window [s] (default 10 s, Section VI's T).
    periods : int
        Whole gait periods P = 2 pi / omega in the window.

    Returns
    -------
    tuple of float
        (settle, settle + periods P) [s].

    """
    return float(settle), run_duration(omega, settle, periods)


@dataclass
class GaitMetrics:
    """
    Steady speed, power, cost of transport and peak torque of one run.

    Attributes
    ----------
    steady_speed : float
        CM chord over the steady window / its duration [m/s].
    power : float
        Mean of sum_i max(u_i phidot_i, 0) over the window [W].
    cost_of_transport : float
        power / (N m g steady_speed) [-]; inf when the robot does not move.
    peak_torque : float
        max_i max_t |u_i| over the window [N m].
    mean_joint_power : float
        Mean of sum_i u_i phidot_i over the window (signed: < 0 when the joints take
        more energy back than they give) [W].
    window : tuple of float
        (start, end) of the steady window [s].
    period : float
        Gait period 2 pi / omega [s].
    method : str
        ``'adaptive'`` or ``'stick-slip'``.
    nfev : int
        Right-hand-side (adaptive) or geometry (stick-slip) evaluations.
    status : int
        0 on success; negative when the integration failed (the figures are NaN).
    wall_time : float
        Wall time of the evaluation [s].
    samples : dict
        With ``keep_samples``: ``t`` (k,), ``theta`` (k, N), ``p`` (k, 2), ``u``
        (k, N - 1), ``phidot`` (k, N - 1) over the window (stick-slip: ``t`` are the
        step ends, ``theta`` and ``p`` the states there).

    """

    steady_speed: float
    power: float
    cost_of_transport: float
    peak_torque: float
    mean_joint_power: float
    window: tuple[float, float]
    period: float
    method: str
    nfev: int
    status: int
    wall_time: float
    samples: dict = field(default_factory=dict, repr=False)

    @property
    def ok(self) -> bool:
        """Whether the run succeeded and every figure is finite (cost of transport aside)."""
        return self.status == 0 and all(math.isfinite(v) for v in (
            self.steady_speed, self.power, self.peak_torque))

    def to_dict(self) -> dict:
        """
        Return the figures as a JSON-friendly dict (inf and NaN as None).

        Returns
        -------
        dict
            ``steady_speed`` [m/s], ``power`` [W], ``cost_of_transport`` [-],
            ``peak_torque`` [N m], ``mean_joint_power`` [W], ``window`` ([start, end]
            [s]), ``period`` [s], ``method``, ``nfev``, ``status`` and ``wall_time_s``
            [s]; the samples are left out.

        """
        def num(v):
            return float(v) if math.isfinite(v) else None
        return dict(steady_speed=num(self.steady_speed), power=num(self.power),
                    cost_of_transport=num(self.cost_of_transport),
                    peak_torque=num(self.peak_torque),
                    mean_joint_power=num(self.mean_joint_power),
                    window=[float(self.window[0]), float(self.window[1])],
                    period=float(self.period), method=self.method, nfev=int(self.nfev),
                    status=int(self.status), wall_time_s=float(self.wall_time))


P_L, P_M, P_J, P_WT, P_WN = kernels.P_L, kernels.P_M, kernels.P_J, kernels.P_WT, kernels.P_WN


@nb.njit(cache=True)
def _law_torques(xs, ubars, data, out):
    """Write the linearising law's torques at each state ``xs[k]`` for ``ubars[k]`` to ``out``."""
    for k in range(xs.shape[0]):
        kernels.linearizing_torques(xs[k], ubars[k], data, out[k])


@nb.njit(cache=True)
def _least_squares(A, g):
    """Solve min |A f - g| (A: 3 x k): normal equations for k <= 3, else lstsq (min norm)."""
    k = A.shape[1]
    if k <= 3:
        N = A.T @ A
        det = np.linalg.det(N)
        scale = 1.0
        for p in range(k):
            scale *= N[p, p]
        if abs(det) > 1e-12 * scale:
            return np.linalg.solve(N, A.T @ g)
    return np.linalg.lstsq(A, g)[0]


@nb.njit(cache=True)
def _stick_slip_torques(ts, ys, data, stick_tol, u_out, phid_out):
    """
    Torques of each stick-slip step from its friction forces; rates at its end.

    Step k runs from ts[k] to ts[k + 1] with the states ys[k] -> ys[k + 1] (q, v) of
    :func:`kernels.stick_slip_integrate`. Its geometry is evaluated as the integrator
    did, at (ts[k + 1], q_k, v_k); a contact j whose velocity G_j v_k+1 + beta_j is
    within ``stick_tol`` of 0 sticks, the others slip with f_j = -w_j sgn. The
    sticking forces are the least-squares solution of sum_stick G_j f_j = M_r (v_k+1 -
    v*) / h - sum_slip G_j f_j, clipped to [-w_j, w_j]. Then with the link forces,
    thetaddot = theta_bar'' e - Dbar phi'' (theta_bar'' the step's) and
    u = Dbar^T (r - M thetaddot).
    """
    par, K, V, Dbar, vec, work = data
    n = K.shape[0]
    nj = n - 1
    m = 2 * n
    lh = par[P_L]
    ml2 = par[P_M] * lh * lh
    G = np.empty((m, 3))
    beta = np.empty(m)
    F = np.empty(3)
    Mr = np.empty(3)
    w = np.empty(m)
    for i in range(n):
        w[2 * i] = par[P_WT]
        w[2 * i + 1] = par[P_WN]
    f = np.empty(m)
    stick = np.empty(m, dtype=np.int64)
    g = np.empty(3)
    fx = np.empty(n)
    fy = np.empty(n)
    thdd = np.empty(n)
    b = np.empty(n)
    for k in range(ts.shape[0] - 1):
        h = ts[k + 1] - ts[k]
        q = ys[k, :3]
        v = ys[k, 3:]
        vn = ys[k + 1, 3:]
        kernels.contact_geometry(ts[k + 1], q, v, data, G, beta, F, Mr)
        dphidd = work[5]
        s = work[6]
        c = work[7]
        thetadot = work[10]
        for a in range(3):
            g[a] = Mr[a] * (vn[a] - (v[a] + h * F[a] / Mr[a])) / h
        ns = 0
        for j in range(m):
            r = G[j, 0] * vn[0] + G[j, 1] * vn[1] + G[j, 2] * vn[2] + beta[j]
            if abs(r) <= stick_tol:
                stick[ns] = j
                ns += 1
                f[j] = 0.0
            else:
                f[j] = -w[j] if r > 0.0 else w[j]
                for a in range(3):
                    g[a] -= G[j, a] * f[j]
        if ns > 0:
            A = np.empty((3, ns))
            for p in range(ns):
                for a in range(3):
                    A[a, p] = G[stick[p], a]
            sol = _least_squares(A, g)
            for p in range(ns):
                j = stick[p]
                f[j] = min(max(sol[p], -w[j]), w[j])
        for i in range(n):
            ft = f[2 * i]
            fn = f[2 * i + 1]
            fx[i] = c[i] * ft - s[i] * fn
            fy[i] = s[i] * ft + c[i] * fn
        thbar_dd = (vn[0] - v[0]) / h
        for i in range(n):
            thdd[i] = thbar_dd - dphidd[i]
        for i in range(n):
            kfx = 0.0
            kfy = 0.0
            acc = 0.0
            wsum = 0.0
            for j in range(n):
                kfx += K[i, j] * fx[j]
                kfy += K[i, j] * fy[j]
                acc += ml2 * V[i, j] * (c[i] * c[j] + s[i] * s[j]) * thdd[j]
                wsum += V[i, j] * (s[i] * c[j] - c[i] * s[j]) * thetadot[j] * thetadot[j]
            acc += par[P_J] * thdd[i]
            b[i] = -ml2 * wsum + lh * s[i] * kfx - lh * c[i] * kfy - acc
        for a in range(nj):
            acc = 0.0
            for i in range(n):
                acc += Dbar[i, a] * b[i]
            u_out[k, a] = acc
            phid_out[k, a] = work[1, a]


def _full_states(t, y, snake, gait, gains):
    """Full states (theta, p, thetadot, pdot) and (phidot, phiddot) at times ``t``."""
    n = snake.n_links
    phi, phid, phidd = closed_loop_joints(t, n, gait, gains)
    Dbar = matrices(n).Dbar
    x = np.empty((len(t), 2 * n + 4))
    x[:, :n] = y[:, 0:1] - phi @ Dbar.T
    x[:, n:n + 2] = y[:, 1:3]
    x[:, n + 2:2 * n + 2] = y[:, 3:4] - phid @ Dbar.T
    x[:, 2 * n + 2:] = y[:, 4:6]
    return x, phid, phidd


def _figures(snake, chord, duration, positive, signed, peak):
    speed = chord / duration
    weight = snake.n_links * snake.mass * snake.gravity
    cot = positive / (weight * speed) if speed > 0.0 else math.inf
    return speed, positive, cot, peak, signed


def evaluate_gait(snake: SnakeParams | None = None, gait: GaitParams | None = None,
                  gains: ControllerGains | None = None, settle: float = SETTLE_TIME,
                  periods: int = STEADY_PERIODS, method: str = 'auto', rtol: float = 1e-3,
                  atol: float = 1e-3, step: float = STICK_SLIP_STEP,
                  samples_per_period: int = SAMPLES_PER_PERIOD,
                  keep_samples: bool = False) -> GaitMetrics:
    """
    Run a gait from rest and straight and measure it over its last whole periods.

    The complex model (4) under the gait (9)-(11), law (12) and the linearising law,
    from all theta = 0 and the CM at rest at the origin (Section VI); the figures are
    those of the module docstring over :func:`steady_window`.

    Parameters
    ----------
    snake : SnakeParams
        The robot; default :class:`SnakeParams` (the paper's).
    gait : GaitParams
        The gait (9)-(11); default :class:`GaitParams`.
    gains : ControllerGains
        k_p, k_d of (12); default :class:`ControllerGains`.
    settle : float
        Time before the steady window [s] (default 10 s, Section VI's T).
    periods : int
        Whole gait periods in the steady window (default 2).
    method : str
        ``'auto'``, ``'adaptive'`` or ``'stick-slip'`` as in
        :func:`snake_ros.core.simulate.run_complex`.
    rtol, atol : float
        Relative and absolute tolerances of the adaptive method (> 0).
    step : float
        Largest step [s] of the stick-slip method; the settling time and the window are
        each divided into equal steps no longer than it.
    samples_per_period : int
        Samples per gait period of the adaptive method's torques and rates (>= 8).
    keep_samples : bool
        Keep the window's samples in :attr:`GaitMetrics.samples`.

    Returns
    -------
    GaitMetrics
        The figures; ``status`` < 0 and NaN figures when the integration failed.

    Raises
    ------
    ValueError
        If ``method`` is unknown, or is ``'stick-slip'`` with viscous friction, or
        ``settle``, ``periods``, ``samples_per_period``, ``rtol``, ``atol`` or ``step`` is
        out of range.

    """
    snake = snake or SnakeParams()
    gait = gait or GaitParams()
    gains = gains or ControllerGains()
    method = resolve_method(snake, method)
    if method == 'stick-slip' and snake.friction != 'coulomb':
        raise ValueError('the stick-slip method is for Coulomb friction only')
    if not (math.isfinite(settle) and settle >= 0.0):
        raise ValueError(f'settle must be a finite number >= 0, got {settle!r}')
    if int(periods) < 1:
        raise ValueError(f'periods must be >= 1, got {periods!r}')
    if int(samples_per_period) < 8:
        raise ValueError(f'samples_per_period must be >= 8, got {samples_per_period!r}')
    for name, v in (('rtol', rtol), ('atol', atol), ('step', step)):
        if not (math.isfinite(v) and v > 0.0):
            raise ValueError(f'{name} must be a finite number > 0, got {v!r}')
    period = gait_period(gait.omega)
    t0, t1 = steady_window(gait.omega, settle, periods)
    n = snake.n_links
    data = kernels.reduced_data(snake, gait, gains)
    start = time.perf_counter()
    if method == 'adaptive':
        t = np.linspace(t0, t1, int(samples_per_period) * int(periods) + 1)
        _, ys, stats = kernels.dopri5(kernels.KIND_REDUCED, 0.0, np.zeros(6), t1, float(rtol),
                                      float(atol), math.inf, t, data)
        status, nfev = int(stats[3]), int(stats[0])
        x, phid, ubar = _full_states(t, ys, snake, gait, gains)
        u = np.empty((len(t), n - 1))
        if status == 0:
            _law_torques(x, ubar, kernels.full_data(snake), u)
        power = np.sum(u * phid, axis=1)
        positive = np.trapezoid(np.maximum(u * phid, 0.0).sum(axis=1), t) / (t1 - t0)
        signed = np.trapezoid(power, t) / (t1 - t0)
        theta, p = x[:, :n], x[:, n:n + 2]
    else:
        k0 = max(1, math.ceil(t0 / step - 1e-9)) if t0 > 0.0 else 0
        y0 = np.zeros(6)
        nfev = 0
        status = 0
        if k0:
            y0, _, stats = kernels.stick_slip_integrate(0.0, y0, t0, t0 / k0, np.empty(0),
                                                        data, 1e-10)
            nfev, status = int(stats[0]), int(stats[3])
        k1 = max(1, math.ceil((t1 - t0) / step - 1e-9))
        t = t0 + (t1 - t0) * np.arange(k1 + 1) / k1
        _, ys, stats = kernels.stick_slip_integrate(t0, y0, t1, (t1 - t0) / k1, t, data,
                                                    1e-10)
        nfev += int(stats[0])
        status = status or int(stats[3])
        u = np.full((k1, n - 1), np.nan)
        phid = np.full((k1, n - 1), np.nan)
        if status == 0:
            _stick_slip_torques(t, ys, data, 1e-12, u, phid)
        positive = float(np.maximum(u * phid, 0.0).sum(axis=1).mean())
        signed = float((u * phid).sum(axis=1).mean())
        x, _, _ = _full_states(t, ys, snake, gait, gains)
        theta, p = x[:, :n], x[:, n:n + 2]
        t = t[1:]
        theta, p = theta[1:], p[1:]
        chord_p = (x[0, n:n + 2], x[-1, n:n + 2])
    wall = time.perf_counter() - start
    if method == 'adaptive':
        chord_p = (p[0], p[-1])
    chord = float(np.hypot(*(chord_p[1] - chord_p[0])))
    peak = float(np.max(np.abs(u))) if u.size else 0.0
    if status != 0 or not np.all(np.isfinite(u)):
        status = status or -2
        speed = power_v = cot = peak = signed = math.nan
    else:
        speed, power_v, cot, peak, signed = _figures(snake, chord, t1 - t0, float(positive),
                                                     float(signed), peak)
    samples = dict(t=t, theta=theta, p=p, u=u, phidot=phid) if keep_samples else {}
    return GaitMetrics(steady_speed=speed, power=power_v, cost_of_transport=cot,
                       peak_torque=peak, mean_joint_power=signed, window=(t0, t1),
                       period=period, method=method, nfev=nfev, status=status,
                       wall_time=wall, samples=samples)
