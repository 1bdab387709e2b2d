"""
Offline closed-loop runs of the simplified model (7) under the gait (9)-(11).

:func:`run_simplified` starts the simplified model from rest (phi = 0, heading
0, CM at the origin), drives the joint references (9)-(11) through the joint
law (12) and the linearising law (8), and integrates with
``scipy.integrate.solve_ivp`` (DOP853). In the simplified model the joints are
prismatic, so the gait amplitude ``alpha`` and offset ``phi0`` are lateral
displacements in metres; omega [rad/s] and delta [rad] are as usual.

Besides the state, the integrator carries the running integrals of v_t, v_n
and v_theta, so averages over whole gait periods (the quantities the averaging
analysis (23)-(28) predicts) are exact to the solver tolerance and need no
quadrature of samples.
"""

import math
import time
from typing import TYPE_CHECKING

import numpy as np
from scipy.integrate import solve_ivp

from . import simplified_model as sm
from .gait import law12, references
from .matrices import matrices
from .params import ControllerGains, GaitParams, SimplifiedCoeffs
from .simulate import check_run_args

if TYPE_CHECKING:  # for the annotation only (solve_ivp's result is an OptimizeResult)
    from scipy.optimize import OptimizeResult

__all__ = ['run_simplified', 'SimplifiedRun', 'transient_time']


def transient_time(gains: ControllerGains, coeffs: SimplifiedCoeffs, mass: float = 1.0,
                   factor: float = 10.0) -> float:
    """
    Estimate a time after which the start-up transient has died out [s].

    ``factor`` times the slowest time constant of the loop: the joint error
    (13) decays as exp(-kd t / 2) at best, the averaged velocities (23) as
    exp(-c1 t / m) and exp(-c3 t).

    Parameters
    ----------
    gains : ControllerGains
        kp, kd of (12).
    coeffs : SimplifiedCoeffs
        Friction coefficients c1..c4 of (7).
    mass : float
        Link mass m [kg].
    factor : float
        Number of time constants.

    Returns
    -------
    float
        [s].

    """
    kp, kd = gains.kp, gains.kd
    d2 = 0.25 * kd * kd - kp
    joint_rate = 0.5 * kd - (math.sqrt(d2) if d2 > 0.0 else 0.0)
    taus = [1.0 / joint_rate, mass / coeffs.c1, 1.0 / coeffs.c3]
    return factor * max(taus)


class SimplifiedRun:
    """
    Trajectory and summary of one simplified-model run.

    Attributes
    ----------
    n_links : int
        Number of links N.
    gait : GaitParams
        alpha, phi0 [m]; omega [rad/s]; delta [rad].
    gains : ControllerGains
        kp, kd of (12).
    coeffs : SimplifiedCoeffs
        c1..c4 of (7).
    mass : float
        Link mass m [kg].
    t : ndarray, shape (k,)
        Sample times [s].
    x : ndarray, shape (k, 2N + 4)
        Simplified-model states (phi, theta, p_x, p_y, v_phi, v_theta, v_t, v_n).
    phi_ref : ndarray, shape (k, N-1)
        Joint references (9) at ``t`` [m].
    nfev : int
        Right-hand-side evaluations.
    n_steps : int
        Accepted solver steps.
    wall_time : float
        Wall time of the integration [s].
    status : int
        solve_ivp's status (0: success).
    transient : float
        Default start [s] of the cycle averages in :meth:`summary`.

    Parameters
    ----------
    n_links, gait, gains, coeffs, mass, t, x, phi_ref, wall_time, transient
        The attributes above.
    sol : scipy.integrate OdeResult
        ``solve_ivp``'s result (dense output), for ``nfev``, ``n_steps`` and
        ``status``.
    meta : dict, optional
        How the run was made, for the records.

    """

    model = 'simplified'

    def __init__(self, n_links: int, gait: GaitParams, gains: ControllerGains,
                 coeffs: SimplifiedCoeffs, mass: float, t: np.ndarray, x: np.ndarray,
                 phi_ref: np.ndarray, sol: 'OptimizeResult', wall_time: float, transient: float,
                 meta: dict | None = None) -> None:
        self.n_links = int(n_links)
        self.gait = gait
        self.gains = gains
        self.coeffs = coeffs
        self.mass = float(mass)
        self.t = t
        self.x = x
        self.phi_ref = phi_ref
        self._sol = sol
        self.nfev = int(sol.nfev)
        self.n_steps = int(len(sol.sol.ts) - 1)
        self.wall_time = float(wall_time)
        self.status = int(sol.status)
        self.transient = float(transient)
        self.meta = dict(meta or {})

    @property
    def n(self) -> int:
        """Number of links N."""
        return self.n_links

    def _views(self):
        return sm.state_views(self.x, self.n_links)

    @property
    def phi(self) -> np.ndarray:
        """Joint displacements, shape (k, N-1) [m]."""
        return self._views().phi

    @property
    def theta(self) -> np.ndarray:
        """Heading theta, shape (k,) [rad]."""
        return self._views().theta

    @property
    def heading(self) -> np.ndarray:
        """Heading theta, shape (k,) [rad] (the same as :attr:`theta`)."""
        return self.theta

    @property
    def p(self) -> np.ndarray:
        """CM positions, shape (k, 2) [m]."""
        return self._views().p

    @property
    def v_t(self) -> np.ndarray:
        """Forward velocity in the robot frame, shape (k,) [m/s]."""
        return self._views().v_t

    @property
    def v_n(self) -> np.ndarray:
        """Normal velocity in the robot frame, shape (k,) [m/s]."""
        return self._views().v_n

    @property
    def v_theta(self) -> np.ndarray:
        """Turning rate, shape (k,) [rad/s]."""
        return self._views().v_theta

    @property
    def duration(self) -> float:
        """Simulated time T [s]."""
        return float(self.t[-1] - self.t[0])

    @property
    def period(self) -> float:
        """Gait period 2 pi / omega [s]."""
        return 2.0 * math.pi / self.gait.omega

    def average_velocity(self) -> float:
        """
        Return the average velocity (30) of the run.

        Returns
        -------
        float
            vbar = |p(T) - p(0)| / T [m/s], T the simulated time.

        """
        return float(np.linalg.norm(self.p[-1] - self.p[0]) / self.duration)

    def tracking_error_max(self, after: float = 0.0) -> float:
        """
        Return max_i,t |phi_ref - phi| over the samples t >= ``after``.

        Parameters
        ----------
        after : float
            Start of the window [s].

        Returns
        -------
        float
            [m] (prismatic joints).

        """
        sel = self.t >= after
        return float(np.max(np.abs(self.phi_ref[sel] - self.phi[sel])))

    def _integrals(self, times):
        """Return the running integrals of (v_t, v_n, v_theta) at ``times``, shape (k, 3)."""
        y = self._sol.sol(np.asarray(times, float))
        return y[-3:].T

    def period_averages(self, after: float = 0.0) -> np.ndarray:
        """
        Averages of v_t, v_n, v_theta over each whole gait period after ``after``.

        Periods start at t = k 2 pi / omega (the phase of the gait (9)) and
        only those lying entirely in [``after``, T] are used.

        Parameters
        ----------
        after : float
            Start of the averaging window [s].

        Returns
        -------
        t_start : ndarray, shape (K,)
            Start of each period [s].
        averages : ndarray, shape (K, 3)
            Mean (v_t [m/s], v_n [m/s], v_theta [rad/s]) over each period.

        """
        k0, k1 = self._period_range(after)
        bounds = np.arange(k0, k1 + 1) * self.period
        if k1 <= k0:
            return bounds[:0], np.empty((0, 3))
        ints = self._integrals(bounds)
        return bounds[:-1], np.diff(ints, axis=0) / self.period

    def _period_range(self, after):
        tol = 1e-9 * self.period
        k0 = int(math.ceil((max(float(after), 0.0) - tol) / self.period))
        k1 = int(math.floor((self.duration + tol) / self.period))
        return k0, k1

    def cycle_average(self, after: float | None = None) -> tuple[float, float, float]:
        """
        Average (v_t, v_n, v_theta) over all whole gait periods after ``after``.

        This is what (28) predicts once the transient has died out.

        Parameters
        ----------
        after : float, optional
            Start of the averaging window [s]; default :attr:`transient`.

        Returns
        -------
        tuple of float
            (v_t [m/s], v_n [m/s], v_theta [rad/s]).

        Raises
        ------
        ValueError
            If no whole gait period lies after ``after``.

        """
        after = self.transient if after is None else float(after)
        k0, k1 = self._period_range(after)
        if k1 <= k0:
            raise ValueError(f'no whole gait period ({self.period:.4g} s) between '
                             f't = {after:.4g} s and T = {self.duration:.4g} s')
        ints = self._integrals([k0 * self.period, k1 * self.period])
        avg = (ints[1] - ints[0]) / ((k1 - k0) * self.period)
        return float(avg[0]), float(avg[1]), float(avg[2])

    def averaging_window(self) -> tuple[float, int]:
        """
        Return the start [s] and number of periods of :meth:`summary`'s cycle averages.

        The default transient, or the second half of the run if the run is too
        short for that; ``(after, 0)`` if not even one period fits.

        Returns
        -------
        after : float
            [s].
        periods : int
            Whole gait periods in the window.

        """
        after = self.transient
        k0, k1 = self._period_range(after)
        if k1 - k0 < 1:
            after = 0.5 * self.duration
            k0, k1 = self._period_range(after)
        return after, max(k1 - k0, 0)

    def body_points(self, k: int, link_length: float = 0.14) -> np.ndarray:
        """
        Return the link CM positions of sample ``k`` for drawing.

        The simplified model has no link geometry: the links are drawn parallel
        to the heading, ``link_length`` apart along it, with lateral offsets y
        from phi = -D y (the complex model's sign convention) and zero mean.
        Illustrative only.

        Parameters
        ----------
        k : int
            Sample index.
        link_length : float
            Spacing of the drawn links [m].

        Returns
        -------
        ndarray, shape (N, 2)
            [m].

        """
        n = self.n_links
        theta = float(self.theta[k])
        y = -matrices(n).Dbar @ self.phi[k]
        s = (np.arange(n) - 0.5 * (n - 1)) * float(link_length)
        c, si = math.cos(theta), math.sin(theta)
        px, py = self.p[k]
        return np.column_stack([px + c * s - si * y, py + si * s + c * y])

    def summary(self) -> dict:
        """
        Return the JSON-friendly summary: RunResult's keys plus cycle averages.

        Returns
        -------
        dict
            average_velocity (30) [m/s], final_cm [m], final_heading [rad],
            tracking_error_max [m], rhs_evaluations, steps, rejected_steps,
            wall_time_s, status, and ``cycle_average`` (v_t, v_n [m/s],
            v_theta [rad/s], after_s, periods) with ``period_averages``
            (t_start [s] and per-period v_t, v_n, v_theta).

        """
        out = dict(
            average_velocity=self.average_velocity(),
            final_cm=[float(v) for v in self.p[-1]],
            final_heading=float(self.theta[-1]),
            tracking_error_max=self.tracking_error_max(),
            rhs_evaluations=int(self.nfev),
            steps=int(self.n_steps),
            rejected_steps=None,
            wall_time_s=float(self.wall_time),
            status=int(self.status),
        )
        after, periods = self.averaging_window()
        if periods > 0:
            v_t, v_n, v_theta = self.cycle_average(after)
            t_start, per = self.period_averages(after)
        else:
            v_t = v_n = v_theta = None
            t_start, per = np.empty(0), np.empty((0, 3))
        out['cycle_average'] = dict(v_t=v_t, v_n=v_n, v_theta=v_theta, after_s=float(after),
                                    periods=int(periods), period_s=float(self.period))
        out['period_averages'] = dict(t_start=[float(v) for v in t_start],
                                      v_t=[float(v) for v in per[:, 0]],
                                      v_n=[float(v) for v in per[:, 1]],
                                      v_theta=[float(v) for v in per[:, 2]])
        return out


def closed_loop_rhs(t: float, y: np.ndarray, n_links: int, gait: GaitParams,
                    gains: ControllerGains, coeffs: SimplifiedCoeffs, mass: float) -> np.ndarray:
    """
    Simplified model (7) under (9)-(12) and law (8), with the velocity integrals.

    Parameters
    ----------
    t : float
        Time [s]; the gait phase is omega t.
    y : ndarray, shape (2N + 7,)
        Simplified-model state followed by the integrals of v_t, v_n, v_theta.
    n_links : int
        Number of links N.
    gait : GaitParams
        alpha, phi0 [m]; omega [rad/s]; delta [rad].
    gains : ControllerGains
        kp, kd of (12).
    coeffs : SimplifiedCoeffs
        Friction coefficients c1..c4 of (7).
    mass : float
        Link mass m [kg].

    Returns
    -------
    ndarray, shape (2N + 7,)

    """
    ns = 2 * n_links + 4
    x = y[:ns]
    s = sm.state_views(x, n_links)
    refs = references(gait.omega * t, n_links, gait)
    ubar = law12(s.phi, s.v_phi, refs, gains)
    u = sm.linearizing_forces(x, ubar, n_links, coeffs, mass)
    out = np.empty(ns + 3)
    out[:ns] = sm.rhs(t, x, u, n_links, coeffs, mass)
    out[ns] = s.v_t
    out[ns + 1] = s.v_n
    out[ns + 2] = s.v_theta
    return out


def run_simplified(n_links: int = 10, gait: GaitParams | None = None,
                   gains: ControllerGains | None = None, coeffs: SimplifiedCoeffs | None = None,
                   mass: float = 1.0, duration: float = 10.0, rtol: float = 1e-3,
                   atol: float = 1e-3, n_samples: int = 1001,
                   max_step: float = np.inf) -> SimplifiedRun:
    """
    Run the gait (9)-(11) with laws (12) and (8) on the simplified model (7), from rest.

    Parameters
    ----------
    n_links : int
        Number of links N >= 2.
    gait : GaitParams
        alpha and phi0 in metres (prismatic joints), omega [rad/s], delta [rad].
        Default: alpha = 0.05 m, omega = 70 deg/s, delta = 24.1 deg, phi0 = 0.
    gains : ControllerGains
        kp, kd of (12).
    coeffs : SimplifiedCoeffs
        c1..c4 of (7).
    mass : float
        Link mass m [kg].
    duration : float
        T [s].
    rtol, atol : float
        Tolerances of DOP853.
    n_samples : int
        Number of evenly spaced output samples, including t = 0 and t = T.
    max_step : float
        Largest solver step [s].

    Returns
    -------
    SimplifiedRun

    """
    n = int(n_links)
    if n < 2:
        raise ValueError(f'n_links must be >= 2, got {n_links!r}')
    gait = gait or GaitParams(alpha=0.05)
    gains = gains or ControllerGains()
    coeffs = coeffs or SimplifiedCoeffs()
    if not (np.isfinite(mass) and mass > 0):
        raise ValueError(f'mass must be a finite number > 0, got {mass!r}')
    check_run_args(duration, rtol, atol, n_samples)
    t_eval = np.linspace(0.0, float(duration), int(n_samples))
    y0 = np.zeros(2 * n + 7)
    t0 = time.perf_counter()
    sol = solve_ivp(closed_loop_rhs, (0.0, float(duration)), y0, method='DOP853',
                    t_eval=t_eval, dense_output=True, rtol=float(rtol), atol=float(atol),
                    max_step=float(max_step), args=(n, gait, gains, coeffs, float(mass)))
    wall = time.perf_counter() - t0
    if sol.status < 0:
        raise RuntimeError(f'simplified-model integration failed: {sol.message}')
    x = sol.y[:2 * n + 4].T
    phi_ref = references(gait.omega * t_eval, n, gait)[0]
    return SimplifiedRun(n, gait, gains, coeffs, mass, t_eval, x, phi_ref, sol, wall,
                         transient_time(gains, coeffs, mass),
                         meta=dict(method='solve_ivp-DOP853', rtol=float(rtol),
                                   atol=float(atol)))
