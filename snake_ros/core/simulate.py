"""
Offline closed-loop runs: the paper's Section VI experiment and its variants.

:func:`run_complex` starts from rest and straight along +x (all theta = 0, CM
at the origin), drives the gait (9)-(11) through law (12) and the complex
model's partial feedback linearisation, and integrates for ``duration`` with
an adaptive Dormand-Prince 5(4) method (scipy's RK45, compiled) at the given
tolerances. The result carries the trajectory and the average velocity (30).

:func:`run_plain` is the same experiment written the obvious way (full
2N + 4 state, numpy right-hand side, ``scipy.integrate.solve_ivp``): the
baseline for the benchmarks and an independent check in the tests.

:func:`run_held` integrates the complex model with torques from a control law
sampled every ``dt`` and held in between (zero-order hold), as the ROS node
set does.
"""

from dataclasses import dataclass, field
import time

import numpy as np
from scipy.integrate import solve_ivp

from . import complex_model as cm
from . import kernels
from .control import Law, PDGains
from .gait import closed_loop_joints, law12, references
from .matrices import matrices
from .params import ControllerGains, GaitParams, SimplifiedCoeffs, SnakeParams
from .plant import Plant


@dataclass
class RunResult:
    """
    Trajectory and summary of one run.

    Attributes
    ----------
    snake : SnakeParams
        The robot.
    gait : GaitParams
        The gait (9): alpha, phi0 [rad], omega [rad/s], delta [rad].
    gains : ControllerGains
        k_p, k_d of (12).
    t : ndarray, shape (k,)
        Sample times [s].
    x : ndarray, shape (k, 2N + 4)
        Complex-model states (4) at ``t``: theta [rad], p [m], thetadot [rad/s],
        pdot [m/s].
    phi_ref : ndarray, shape (k, N-1)
        Joint references (9) at ``t`` [rad].
    nfev : int
        Right-hand-side evaluations.
    n_steps, n_rejected : int
        Accepted and rejected solver steps.
    wall_time : float
        Wall time of the integration [s].
    status : int
        0 on success; negative when the integration stopped early.
    meta : dict
        How the run was made (method, tolerances, ...), for the records.

    """

    snake: SnakeParams
    gait: GaitParams
    gains: ControllerGains
    t: np.ndarray
    x: np.ndarray
    phi_ref: np.ndarray
    nfev: int
    n_steps: int
    n_rejected: int
    wall_time: float
    status: int = 0
    meta: dict = field(default_factory=dict)

    @property
    def n(self) -> int:
        """Number of links N."""
        return self.snake.n_links

    @property
    def p(self) -> np.ndarray:
        """CM positions, shape (k, 2) [m]."""
        return self.x[:, self.n:self.n + 2]

    @property
    def theta(self) -> np.ndarray:
        """Link angles, shape (k, N) [rad]."""
        return self.x[:, :self.n]

    @property
    def phi(self) -> np.ndarray:
        """Joint angles, shape (k, N-1) [rad]."""
        return cm.joint_angles(self.theta)

    @property
    def heading(self) -> np.ndarray:
        """Mean link angle, shape (k,) [rad]."""
        return cm.heading(self.theta)

    @property
    def duration(self) -> float:
        """Simulated time T [s]."""
        return float(self.t[-1] - self.t[0])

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
        Return max_i,t |phi_ref - phi| over t >= ``after``.

        Parameters
        ----------
        after : float
            Start of the window [s].

        Returns
        -------
        float
            [rad] ([m] for the simplified model's prismatic joints).

        """
        sel = self.t >= after
        return float(np.max(np.abs(self.phi_ref[sel] - self.phi[sel])))

    def summary(self) -> dict:
        """
        Return the JSON-friendly summary the CLI prints.

        Returns
        -------
        dict
            ``average_velocity`` (30) [m/s], ``final_cm`` [m], ``final_heading``
            (the mean link angle) [rad], ``tracking_error_max`` [rad], the solver's
            ``rhs_evaluations``, ``steps``, ``rejected_steps``, ``wall_time_s`` [s]
            and ``status``.

        """
        return dict(
            average_velocity=self.average_velocity(),
            final_cm=[float(v) for v in self.p[-1]],
            final_heading=float(self.heading[-1]),
            tracking_error_max=self.tracking_error_max(),
            rhs_evaluations=int(self.nfev),
            steps=int(self.n_steps),
            rejected_steps=int(self.n_rejected),
            wall_time_s=float(self.wall_time),
            status=int(self.status),
        )


def _sample_times(duration, n_samples):
    return np.linspace(0.0, float(duration), int(n_samples))


def reduced_to_full(t: np.ndarray, y: np.ndarray, snake: SnakeParams, gait: GaitParams,
                    gains: ControllerGains) -> np.ndarray:
    """
    Rebuild full states (theta, p, thetadot, pdot) from reduced ones.

    Parameters
    ----------
    t : ndarray, shape (k,)
        Times [s] of the samples (gait phase omega t).
    y : ndarray, shape (k, 6)
        (theta_bar, p_x, p_y, theta_bar', p_x', p_y').
    snake : SnakeParams
        The robot.
    gait : GaitParams
        The gait (9)-(11) of the run.
    gains : ControllerGains
        kp, kd of (12).

    Returns
    -------
    ndarray, shape (k, 2N + 4)
        Complex-model states (theta [rad], p [m], thetadot [rad/s], pdot [m/s]),
        theta = theta_bar e - Dbar phi with phi from the closed loop of (12).

    """
    n = snake.n_links
    phi, phid, _ = closed_loop_joints(t, n, gait, gains)
    Dbar = matrices(n).Dbar
    x = np.empty((len(t), 2 * n + 4))
    x[:, :n] = y[:, 0:1] - phi @ Dbar.T
    x[:, n:n + 2] = y[:, 1:3]
    x[:, n + 2:2 * n + 2] = y[:, 3:4] - phid @ Dbar.T
    x[:, 2 * n + 2:] = y[:, 4:6]
    return x


METHODS = ('auto', 'adaptive', 'stick-slip')


def resolve_method(snake: SnakeParams, method: str = 'auto') -> str:
    """
    Return the integration method to use, resolving ``'auto'``.

    Exact-sign Coulomb friction (3) (``coulomb_eps == 0``) gets the stick-slip
    time-stepping, which handles sticking exactly; everything else gets the
    adaptive Dormand-Prince 5(4) method.

    Parameters
    ----------
    snake : SnakeParams
        The robot (its friction law).
    method : str
        One of :data:`METHODS`.

    Returns
    -------
    str
        ``'adaptive'`` or ``'stick-slip'``.

    Raises
    ------
    ValueError
        For an unknown ``method``.

    """
    if method not in METHODS:
        raise ValueError(f'method must be one of {METHODS}, got {method!r}')
    if method != 'auto':
        return method
    if snake.friction == 'coulomb' and snake.coulomb_eps == 0.0:
        return 'stick-slip'
    return 'adaptive'


def run_complex(snake: SnakeParams | None = None, gait: GaitParams | None = None,
                gains: ControllerGains | None = None, duration: float = 10.0,
                rtol: float = 1e-3, atol: float = 1e-3, n_samples: int = 1001,
                max_step: float = np.inf, method: str = 'auto', step: float = 2e-3) -> RunResult:
    """
    Run the paper's Section VI case on the complex model (fast path).

    The closed loop (gait (9)-(11), law (12), partial feedback linearisation)
    is integrated in the reduced coordinates of :func:`kernels.reduced_rhs`
    (exact, since the joint motion then has a closed form).

    Parameters
    ----------
    snake : SnakeParams
        The robot; default :class:`SnakeParams` (the paper's).
    gait : GaitParams
        The gait (9)-(11); default :class:`GaitParams`.
    gains : ControllerGains
        kp, kd of (12); default :class:`ControllerGains`.
    duration : float
        T [s] (the paper: 10 s).
    rtol, atol : float
        Tolerances of the adaptive solver (the paper: 1e-3 with ode45).
    n_samples : int
        Number of evenly spaced output samples, including t = 0 and t = T.
    max_step : float
        Largest adaptive step [s].
    method : str
        ``'adaptive'`` (Dormand-Prince 5(4), scipy's RK45 compiled; with
        exact-sign Coulomb friction its answer depends on the tolerance),
        ``'stick-slip'`` (Coulomb only: time-stepping with the set-valued law
        implicit in velocity, first order in ``step``, no chattering) or
        ``'auto'`` (:func:`resolve_method`).
    step : float
        Time step h [s] of the stick-slip method.

    Returns
    -------
    RunResult

    """
    snake = snake or SnakeParams()
    gait = gait or GaitParams()
    gains = gains or ControllerGains()
    check_run_args(duration, rtol, atol, n_samples)
    method = resolve_method(snake, method)
    if method == 'stick-slip' and snake.friction != 'coulomb':
        raise ValueError('the stick-slip method is for Coulomb friction only')
    if method == 'stick-slip' and not (np.isfinite(step) and 0 < step <= duration):
        raise ValueError(f'step must be in (0, duration], got {step!r}')
    data = kernels.reduced_data(snake, gait, gains)
    t_eval = _sample_times(duration, n_samples)
    y0 = np.zeros(6)
    t0 = time.perf_counter()
    if method == 'adaptive':
        _, ys, stats = kernels.dopri5(kernels.KIND_REDUCED, 0.0, y0, float(duration),
                                      float(rtol), float(atol), float(max_step), t_eval, data)
        meta = dict(method='adaptive', rtol=float(rtol), atol=float(atol))
    else:
        _, ys, stats = kernels.stick_slip_integrate(0.0, y0, float(duration), float(step),
                                                    t_eval, data, 1e-10)
        meta = dict(method='stick-slip', step=float(duration) / int(stats[1]),
                    newton_iterations=int(stats[2]))
        stats[2] = 0
    wall = time.perf_counter() - t0
    x = reduced_to_full(t_eval, ys, snake, gait, gains)
    phi_ref = references(gait.omega * t_eval, snake.n_links, gait)[0]
    return RunResult(snake, gait, gains, t_eval, x, phi_ref, int(stats[0]), int(stats[1]),
                     int(stats[2]), wall, int(stats[3]), meta=meta)


def convergence_study(snake: SnakeParams | None = None, gait: GaitParams | None = None,
                      gains: ControllerGains | None = None, duration: float = 10.0,
                      method: str = 'auto', target: float = 1e-3, rtol: float = 1e-3,
                      step: float = 2e-3, max_levels: int = 6) -> dict:
    """
    Refine the solver until the average velocity (30) settles.

    The adaptive method divides rtol = atol by 10 per level, the stick-slip
    method halves the step; the study stops when two successive levels agree
    to ``target`` (relative). For the first-order stick-slip method the
    Richardson extrapolate 2 v(h/2) - v(h) is reported as the estimate of the
    converged value.

    Parameters
    ----------
    snake, gait, gains, duration
        As for :func:`run_complex`.
    method : str
        ``'adaptive'``, ``'stick-slip'`` or ``'auto'`` (:func:`resolve_method`).
    target : float
        Relative change of (30) between levels that counts as converged.
    rtol : float
        Tolerance of the first adaptive level (rtol = atol).
    step : float
        Step [s] of the first stick-slip level.
    max_levels : int
        Most levels run.

    Returns
    -------
    dict
        ``levels`` (list of dicts: rtol or step, average_velocity, wall_time_s,
        rhs_evaluations), ``converged`` (bool), ``estimate`` (m/s) and
        ``relative_change`` of the last level.

    """
    snake = snake or SnakeParams()
    method = resolve_method(snake, method)
    levels = []
    prev = None
    converged = False
    estimate = None
    change = None
    for k in range(max_levels):
        if method == 'adaptive':
            tol = rtol * 10.0 ** -k
            r = run_complex(snake, gait, gains, duration, rtol=tol, atol=tol, n_samples=2,
                            method='adaptive')
            level = dict(rtol=tol, atol=tol)
        else:
            h = step * 0.5 ** k
            r = run_complex(snake, gait, gains, duration, n_samples=2, method='stick-slip',
                            step=h)
            level = dict(step=h)
        v = r.average_velocity()
        level.update(average_velocity=v, wall_time_s=r.wall_time, rhs_evaluations=r.nfev)
        levels.append(level)
        if prev is not None:
            change = abs(v - prev) / max(abs(v), 1e-300)
            estimate = 2.0 * v - prev if method == 'stick-slip' else v
            if change < target:
                converged = True
                break
        prev = v
    return dict(method=method, levels=levels, converged=converged,
                estimate=estimate if estimate is not None else prev,
                relative_change=change)


def check_run_args(duration: float, rtol: float, atol: float, n_samples: int) -> None:
    """
    Raise ValueError unless duration, rtol, atol > 0 (finite) and n_samples >= 2.

    Parameters
    ----------
    duration : float
        Simulated time [s].
    rtol, atol : float
        Solver tolerances.
    n_samples : int
        Number of output samples.

    Raises
    ------
    ValueError
        Naming the first bad argument.

    """
    if not (np.isfinite(duration) and duration > 0):
        raise ValueError(f'duration must be a finite number > 0, got {duration!r}')
    for name, v in (('rtol', rtol), ('atol', atol)):
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f'{name} must be a finite number > 0, got {v!r}')
    if int(n_samples) < 2:
        raise ValueError(f'n_samples must be >= 2, got {n_samples!r}')


def plain_closed_loop_rhs(t: float, x: np.ndarray, snake: SnakeParams, gait: GaitParams,
                          gains: ControllerGains) -> np.ndarray:
    """
    Return the full-state closed loop: gait (9)-(11), (12), linearising law, model (4) (numpy).

    Parameters
    ----------
    t : float
        Time [s] (gait phase omega t).
    x : ndarray, shape (2N + 4,)
        Complex-model state (4): theta [rad], p [m], thetadot [rad/s], pdot [m/s].
    snake : SnakeParams
        The robot (plant and controller model).
    gait : GaitParams
        The gait.
    gains : ControllerGains
        kp, kd of (12).

    Returns
    -------
    ndarray, shape (2N + 4,)
        dx/dt.

    """
    n = snake.n_links
    theta, _, thetadot, _ = cm.state_views(x, n)
    refs = references(gait.omega * t, n, gait)
    ubar = law12(cm.joint_angles(theta), cm.joint_angles(thetadot), refs, gains)
    u = cm.linearizing_torques(x, ubar, snake)
    return cm.rhs(t, x, u, snake)


def run_plain(snake: SnakeParams | None = None, gait: GaitParams | None = None,
              gains: ControllerGains | None = None, duration: float = 10.0, rtol: float = 1e-3,
              atol: float = 1e-3, n_samples: int = 1001, method: str = 'RK45') -> RunResult:
    """
    Run the Section VI case written plainly: numpy model + ``solve_ivp`` (baseline).

    Parameters
    ----------
    snake, gait, gains, duration, rtol, atol, n_samples
        As for :func:`run_complex`.
    method : str
        ``scipy.integrate.solve_ivp``'s method.

    Returns
    -------
    RunResult
        With the full 2N + 4 state integrated.

    """
    snake = snake or SnakeParams()
    gait = gait or GaitParams()
    gains = gains or ControllerGains()
    check_run_args(duration, rtol, atol, n_samples)
    t_eval = _sample_times(duration, n_samples)
    x0 = cm.straight_state(snake)
    t0 = time.perf_counter()
    sol = solve_ivp(plain_closed_loop_rhs, (0.0, float(duration)), x0, method=method,
                    t_eval=t_eval, rtol=rtol, atol=atol, args=(snake, gait, gains))
    wall = time.perf_counter() - t0
    phi_ref = references(gait.omega * t_eval, snake.n_links, gait)[0]
    n_steps = len(sol.t)
    return RunResult(snake, gait, gains, sol.t, sol.y.T, phi_ref, int(sol.nfev), n_steps, 0,
                     wall, int(sol.status), meta=dict(method=f'plain-{method}'))


def run_held(snake: SnakeParams | None = None, gait: GaitParams | None = None,
             gains: ControllerGains | None = None, duration: float = 2.0, dt: float = 0.01,
             law: str = 'linearizing', model: str = 'complex',
             coeffs: SimplifiedCoeffs | None = None,
             controller_params: SnakeParams | None = None, pd_gains: PDGains | None = None,
             limit: float = np.inf, rtol: float = 1e-8, atol: float = 1e-10) -> RunResult:
    """
    Run the sampled closed loop with a zero-order hold, as the ROS node set runs it.

    At t_k = k dt the references (9)-(11) at phase omega t_k and the state
    x(t_k) give the input by ``law`` (see :class:`snake_ros.core.control.Law`),
    held over [t_k, t_k+1) while the plant is integrated accurately.

    Parameters
    ----------
    snake : SnakeParams
        The plant's robot; default :class:`SnakeParams`.
    gait : GaitParams
        The gait (9)-(11); default :class:`GaitParams`.
    gains : ControllerGains
        kp, kd of (12); default :class:`ControllerGains`.
    duration : float
        Simulated time [s]; ``round(duration / dt)`` periods are run.
    dt : float
        Control period [s].
    law, model : str
        Control law and plant model.
    coeffs : SimplifiedCoeffs
        c1..c4 of the simplified plant (7) and of law (8); default
        :class:`SimplifiedCoeffs`.
    controller_params : SnakeParams, optional
        The controller's model of the robot (default: the plant's).
    pd_gains : PDGains, optional
        Gains of the 'pd' law.
    limit : float
        Input saturation [N m] or [N]; inf disables it.
    rtol, atol : float
        Tolerances of the plant integrator within one period.

    Returns
    -------
    RunResult
        Samples at every t_k (``x`` holds the plant's own state layout),
        ``meta['u']`` the inputs, shape (K, N-1).

    """
    snake = snake or SnakeParams()
    gait = gait or GaitParams()
    gains = gains or ControllerGains()
    coeffs = coeffs or SimplifiedCoeffs()
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f'dt must be a finite number > 0, got {dt!r}')
    plant = Plant(snake, model=model, coeffs=coeffs, rtol=rtol, atol=atol)
    ctrl = controller_params or snake
    steps = int(round(float(duration) / float(dt)))
    n = snake.n_links
    x = plant.initial_state()
    xs = np.empty((steps + 1, x.size))
    us = np.empty((steps, n - 1))
    ts = np.arange(steps + 1) * float(dt)
    xs[0] = x
    evaluate = Law(law, ctrl, gains=gains, pd_gains=pd_gains, coeffs=coeffs, limit=limit,
                   model=model)
    t0 = time.perf_counter()
    for k in range(steps):
        u = evaluate(x, references(gait.omega * ts[k], n, gait))
        x = plant.step(x, u, dt, t=ts[k])
        xs[k + 1] = x
        us[k] = u
    wall = time.perf_counter() - t0
    phi_ref = references(gait.omega * ts, n, gait)[0]
    result = RunResult(snake, gait, gains, ts, xs, phi_ref, plant.nfev, steps, 0, wall,
                       meta=dict(method=f'held-{model}-{law}', u=us, dt=float(dt)))
    return result
