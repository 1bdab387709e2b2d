"""
The guided closed loop offline: LOS guidance, heading control, gait, controller, plant.

:func:`run_guided` is the sampled loop the guided node set runs in lockstep
(guidance_node, gait_node, controller_node, sim_node), offline: at each control tick
the LOS guidance of :mod:`snake_ros.core.guidance` gives theta_ref from the CM, the
heading controller (:func:`~snake_ros.core.guidance.heading_offset`) gives the gait's
offset phi0 of (9), and the joint law (12) drives the complex model (4) over the
period. SI units and radians (REP 103).
"""

from dataclasses import dataclass, field
import math
import time
from typing import Optional, TYPE_CHECKING

import numpy as np

from .guidance import GuidanceParams, heading_offset, LOSGuidance, Path
from .params import ControllerGains, GaitParams, SnakeParams

if TYPE_CHECKING:  # the annotation only: importing control loads numba
    from .control import PDGains


@dataclass
class GuidedRun:
    """
    A guided closed-loop run: trajectory, the guidance's outputs per tick, summary.

    Attributes
    ----------
    snake : SnakeParams
        The robot.
    path : Path
        The path followed.
    params : GuidanceParams
        Look-ahead distance and acceptance radius.
    t : ndarray, shape (K+1,)
        Tick times t_k = k dt [s].
    x : ndarray, shape (K+1, 2N + 4)
        Plant states at t_k.
    cross_track_error, heading_ref, phi0 : ndarray, shape (K+1,)
        e [m], theta_ref [rad] and the commanded phi0 [rad] at each tick (the
        last tick's as if one more period followed).
    segment : ndarray of int, shape (K+1,)
        Active segment at each tick.
    done : ndarray of bool, shape (K+1,)
        The path's end reached at or before each tick.
    wall_time : float
        Wall time of the loop [s].
    meta : dict
        How it was run: method, dt [s], k_theta, max_offset [rad], the gait, and
        the law and tolerances (or the stick-slip step [s]).

    """

    snake: object
    path: Path
    params: GuidanceParams
    t: np.ndarray
    x: np.ndarray
    cross_track_error: np.ndarray
    heading_ref: np.ndarray
    phi0: np.ndarray
    segment: np.ndarray
    done: np.ndarray
    wall_time: float
    meta: dict = field(default_factory=dict)

    @property
    def p(self) -> np.ndarray:
        """CM positions, shape (K+1, 2) [m]."""
        n = self.snake.n_links
        return self.x[:, n:n + 2]


GUIDED_METHODS = ('auto', 'held', 'stick-slip')


def resolve_guided_method(snake: SnakeParams, method: str = 'auto') -> str:
    """
    Return the plant method of :func:`run_guided`: 'auto' is stick-slip for exact Coulomb.

    Parameters
    ----------
    snake : SnakeParams
        The robot (its friction model and ``coulomb_eps``).
    method : {'auto', 'held', 'stick-slip'}
        The method asked for.

    Returns
    -------
    str
        ``'held'`` or ``'stick-slip'``.

    Raises
    ------
    ValueError
        For an unknown ``method``.

    """
    if method not in GUIDED_METHODS:
        raise ValueError(f'method must be one of {GUIDED_METHODS}, got {method!r}')
    if method != 'auto':
        return method
    if snake.friction == 'coulomb' and snake.coulomb_eps == 0.0:
        return 'stick-slip'
    return 'held'


def run_guided(path: Path, snake: Optional[SnakeParams] = None,
               gait: Optional[GaitParams] = None, gains: Optional[ControllerGains] = None,
               params: Optional[GuidanceParams] = None, k_theta: float = 0.5,
               max_offset: float = math.radians(30.0), duration: float = 60.0,
               dt: float = 0.01, law: str = 'linearizing', rtol: float = 1e-8,
               atol: float = 1e-10, pd_gains: Optional['PDGains'] = None, method: str = 'held',
               step: float = 2e-3) -> GuidedRun:
    """
    Run the guided closed loop offline, sampled as the node set runs it in lockstep.

    At each t_k = k dt: the LOS guidance of the CM p(t_k) gives theta_ref, the
    heading controller (:func:`heading_offset`) of theta_ref and the mean link
    angle theta_bar(t_k) gives phi0, the gait (9)-(11) at phase omega t_k with
    that phi0 gives the references of [t_k, t_k+1).

    Parameters
    ----------
    path : Path
        The path, in the frame of the CM (the robot starts at rest at the
        origin, straight along +x).
    snake, gait, gains : SnakeParams, GaitParams, ControllerGains, optional
        Defaults: the paper's robot and gait; the gait's phi0 is replaced by the
        heading controller's.
    params : GuidanceParams, optional
        Look-ahead distance and acceptance radius.
    k_theta, max_offset : float
        The heading controller's gain [rad/rad] and bound [rad] (the gait node's
        ``k_theta`` and ``max_offset``; the defaults are ``config/snake_ros.yaml``'s).
    duration, dt : float
        Simulated time [s] (``round(duration / dt)`` periods) and control period [s].
    law : str
        Joint control law of the 'held' method (:class:`snake_ros.core.control.Law`).
    rtol, atol : float
        Tolerances of the 'held' plant integrator within one period (sim_node's defaults).
    pd_gains : PDGains, optional
        Gains of the 'pd' law.
    method : str
        ``'held'``: ``law``'s input at t_k held over the period while the
        complex model is integrated, exactly as sim_node and controller_node
        run in lockstep (:func:`snake_ros.core.simulate.run_held`); ``'stick-slip'``
        (Coulomb friction): law (12) with the partial feedback linearisation in
        continuous time, the joints in closed form over each period, the
        unactuated coordinates by stick-slip time-stepping with exact sticking
        at ``step`` (as ``run_complex(method='stick-slip')``, restarted at every
        t_k with the new phi0); ``'auto'``: :func:`resolve_guided_method`.
    step : float
        Time step h [s] of the stick-slip method (rounded down to dt / an integer).

    Returns
    -------
    GuidedRun

    Raises
    ------
    ValueError
        For a ``dt``, ``duration`` or ``step`` that is not finite and positive, or
        the stick-slip method without Coulomb friction.
    FloatingPointError
        If a stick-slip period fails.

    """
    from . import kernels

    snake = snake or SnakeParams()
    gait = gait or GaitParams()
    gains = gains or ControllerGains()
    params = params or GuidanceParams()
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f'dt must be a finite number > 0, got {dt!r}')
    if not (math.isfinite(duration) and duration > 0):
        raise ValueError(f'duration must be a finite number > 0, got {duration!r}')
    method = resolve_guided_method(snake, method)
    if method == 'stick-slip' and snake.friction != 'coulomb':
        raise ValueError('the stick-slip method is for Coulomb friction only')
    if method == 'stick-slip' and not (math.isfinite(step) and 0 < step <= dt):
        raise ValueError(f'step must be in (0, dt], got {step!r}')
    guidance = LOSGuidance(path, params)
    steps = int(round(float(duration) / float(dt)))
    n = snake.n_links
    ts = np.arange(steps + 1) * float(dt)
    xs = np.empty((steps + 1, 2 * n + 4))
    out = np.empty((steps + 1, 3))
    segments = np.empty(steps + 1, dtype=int)
    done = np.empty(steps + 1, dtype=bool)
    if method == 'held':
        advance = _held_stepper(snake, gait, gains, law, rtol, atol, pd_gains, dt, xs[0])
    else:
        advance = _stick_slip_stepper(snake, gait, gains, dt, step, xs[0])
    t0 = time.perf_counter()
    for k in range(steps + 1):
        x = xs[k]
        g = guidance.update((x[n], x[n + 1]))
        phi0 = heading_offset(g.heading_ref, kernels.mean_heading(x, n), k_theta, max_offset)
        out[k] = g.cross_track_error, g.heading_ref, phi0
        segments[k] = g.segment
        done[k] = g.done
        if k < steps:
            xs[k + 1] = advance(k, ts[k], x, phi0)
    wall = time.perf_counter() - t0
    meta = dict(method=method, dt=float(dt), k_theta=float(k_theta), max_offset=float(max_offset),
                gait=gait.to_dict())
    if method == 'held':
        meta.update(law=law, rtol=float(rtol), atol=float(atol))
    else:
        meta.update(law='linearizing, continuous', step=float(dt) / math.ceil(dt / step - 1e-9))
    return GuidedRun(snake, path, params, ts, xs, out[:, 0].copy(), out[:, 1].copy(),
                     out[:, 2].copy(), segments, done, wall, meta=meta)


def _held_stepper(snake, gait, gains, law, rtol, atol, pd_gains, dt, x0):
    """Prepare the 'held' method (x0 := initial state); return advance(k, t, x, phi0)."""
    from .control import Law
    from .gait import references
    from .plant import Plant

    plant = Plant(snake, rtol=rtol, atol=atol)
    evaluate = Law(law, snake, gains=gains, pd_gains=pd_gains)
    x0[:] = plant.initial_state()
    n = snake.n_links

    def advance(k, t, x, phi0):
        u = evaluate(x, references(gait.omega * t, n, gait.replace(phi0=phi0)))
        return plant.step(x, u, dt, t=t)
    return advance


def _stick_slip_stepper(snake, gait, gains, dt, step, x0):
    """Prepare the 'stick-slip' method (:func:`run_guided`); return advance(k, t, x, phi0)."""
    from . import kernels
    from .gait import joint_offsets
    from .matrices import matrices

    n = snake.n_links
    data = kernels.reduced_data(snake, gait, gains)
    par, vec = data[0], data[4]
    off = joint_offsets(n, gait.delta)
    dbar = matrices(n).Dbar
    joints = np.zeros((3, n - 1))  # phi, phi', phi'' at t_k (at rest, straight)
    y = np.zeros(6)               # theta_bar, p_x, p_y and their rates
    no_samples = np.empty(0)
    x0[:] = 0.0

    def advance(k, t, x, phi0):
        phi, phid, phidd = joints
        par[kernels.P_PHI0] = phi0
        vec[0] = gait.omega * t + off  # the gait's phase at t_k: tau = 0 of this period
        vec[1] = gait.alpha * np.sin(vec[0]) + phi0 - phi   # e(t_k) = phi_ref - phi
        vec[2] = gait.alpha * gait.omega * np.cos(vec[0]) - phid
        y[:], _, stats = kernels.stick_slip_integrate(0.0, y, float(dt), float(step),
                                                      no_samples, data, 1e-10)
        if stats[3] != 0 or not np.all(np.isfinite(y)):
            raise FloatingPointError(f'stick-slip step failed at t = {t:.6g} s')
        kernels.closed_loop_joint_state(float(dt), par, vec[0], vec[1], vec[2], phi, phid,
                                        phidd)
        x_next = np.empty(2 * n + 4)
        x_next[:n] = y[0] - dbar @ phi
        x_next[n:n + 2] = y[1:3]
        x_next[n + 2:2 * n + 2] = y[3] - dbar @ phid
        x_next[2 * n + 2:] = y[4:6]
        return x_next
    return advance
