"""
Plants integrated over control periods with held inputs (zero-order hold).

A :class:`Plant` owns no state: ``x_next = plant.step(x, u, dt)``. The
complex model and the simplified model share the interface, so the simulator
node and the offline :func:`snake_ros.core.simulate.run_held` use the same
code. Integration is the compiled Dormand-Prince 5(4) at tight tolerances.
"""

import math

import numpy as np
from numpy.typing import ArrayLike

from . import complex_model as cm
from . import kernels
from . import simplified_model as sm
from .matrices import matrices
from .params import SimplifiedCoeffs, SnakeParams

MODELS = ('complex', 'simplified')


class Diverged(RuntimeError):
    """The state became non-finite or absurd; the integration was stopped."""


class Plant:
    """
    The complex (4) or simplified (7) model with a zero-order hold on its input.

    Parameters
    ----------
    snake : SnakeParams
        The robot.
    model : str
        ``'complex'`` (joint torques [N m]) or ``'simplified'`` (joint forces [N],
        prismatic joints, coefficients ``coeffs``).
    coeffs : SimplifiedCoeffs, optional
        c1..c4 for the simplified model.
    rtol, atol : float
        Tolerances of the integrator within one period.
    max_speed : float
        A link or CM speed above this [m/s] or a joint rate above 100x this
        [rad/s] counts as divergence.

    """

    def __init__(self, snake: SnakeParams, model: str = 'complex',
                 coeffs: SimplifiedCoeffs | None = None, rtol: float = 1e-8, atol: float = 1e-10,
                 max_speed: float = 100.0) -> None:
        if model not in MODELS:
            raise ValueError(f'model must be one of {MODELS}, got {model!r}')
        self.snake = snake
        self.model = model
        self.coeffs = coeffs or SimplifiedCoeffs()
        self.rtol = float(rtol)
        self.atol = float(atol)
        self.max_speed = float(max_speed)
        n = snake.n_links
        if model == 'complex':
            self._kind = kernels.KIND_FULL
            self._data = kernels.full_data(snake)
        else:
            self._kind = kernels.KIND_SIMPLIFIED
            self._data = kernels.simplified_data(n, self.coeffs, snake.mass)
        self._u = self._data[4][0]
        self._t_eval = np.empty(0)
        self.nfev = 0

    @property
    def n_links(self) -> int:
        """Number of links N."""
        return self.snake.n_links

    @property
    def state_size(self) -> int:
        """2N + 4, the state size of both models."""
        return 2 * self.snake.n_links + 4

    def initial_state(self) -> np.ndarray:
        """
        Return the state straight along +x, CM at the origin, at rest.

        Returns
        -------
        ndarray, shape (2N + 4,)

        """
        if self.model == 'complex':
            return cm.straight_state(self.snake)
        return sm.rest_state(self.n_links)

    def step(self, x: ArrayLike, u: ArrayLike, dt: float, t: float = 0.0) -> np.ndarray:
        """
        Integrate one period ``dt`` with ``u`` held; return the new state.

        Parameters
        ----------
        x : array_like, shape (2N + 4,)
            State of the model at ``t``: (theta, p, thetadot, pdot) of (4), or
            (phi, theta, p, v_phi, v_theta, v_t, v_n) of (7); SI units, radians.
        u : array_like, shape (N - 1,)
            Input held over the period: joint torques [N m] (complex model) or
            forces [N] (simplified model).
        dt : float
            The period [s].
        t : float
            Time at the start of the period [s] (the models are time invariant).

        Returns
        -------
        ndarray, shape (2N + 4,)
            The state at ``t + dt``.

        Raises
        ------
        ValueError
            On wrong sizes or non-finite ``u``.
        Diverged
            If the state becomes non-finite or exceeds ``max_speed``.

        """
        x = np.asarray(x, float)
        u = np.asarray(u, float)
        if x.shape != (self.state_size,):
            raise ValueError(f'state must have shape ({self.state_size},), got {x.shape}')
        if u.shape != (self.n_links - 1,):
            raise ValueError(f'input must have shape ({self.n_links - 1},), got {u.shape}')
        if not kernels.all_finite(u):
            raise ValueError('input must be finite')
        self._u[:] = u
        y, _, stats = kernels.dopri5(self._kind, float(t), x, float(t) + float(dt), self.rtol,
                                     self.atol, np.inf, self._t_eval, self._data)
        self.nfev += int(stats[0])
        if stats[3] != 0:
            raise Diverged(f'integration failed at t = {t:.6g} s (status {int(stats[3])}): '
                           'the state is no longer finite')
        self.check(y)
        return y

    def check(self, x: ArrayLike) -> None:
        """
        Raise :class:`Diverged` if ``x`` is non-finite or its speeds are absurd.

        Parameters
        ----------
        x : array_like, shape (2N + 4,)
            State of the model, (4) or (7).

        Raises
        ------
        Diverged
            Non-finite, or CM speed above ``max_speed`` [m/s], or a joint rate above
            ``100 * max_speed`` [rad/s].
        ValueError
            If ``x`` is not of shape (2N + 4,).

        """
        x = np.asarray(x, float)
        if x.shape != (self.state_size,):  # the compiled check reads by index, unchecked
            raise ValueError(f'state must have shape ({self.state_size},), got {x.shape}')
        n = self.n_links
        if self.model == 'complex':
            finite, rate, speed = kernels.complex_speeds(x, n)
            if not finite:
                raise Diverged('the state is no longer finite')
        else:
            if not kernels.all_finite(x):
                raise Diverged('the state is no longer finite')
            v = sm.state_views(x, n)
            rate = float(np.abs(v.v_phi).max())
            speed = math.hypot(v.v_t, v.v_n)
        if speed > self.max_speed or rate > 100.0 * self.max_speed:
            raise Diverged(f'absurd speed: CM {speed:.3g} m/s, joint rate {rate:.3g} (limit '
                           f'{self.max_speed:g} m/s, {100 * self.max_speed:g} rad/s)')

    def measure(self, x: ArrayLike) -> dict:
        """
        Return what a robot's sensors and a tracker would report.

        Parameters
        ----------
        x : array_like, shape (2N + 4,)
            State of the model, (4) or (7).

        Returns
        -------
        dict
            ``phi``, ``phidot`` (N-1) [rad, rad/s] ([m, m/s] for (7)), ``cm`` (2)
            [m], ``heading`` [rad] (the mean link angle, counter-clockwise from x),
            ``cm_velocity`` (2, global frame) [m/s], ``turn_rate`` [rad/s], and for
            the complex model ``theta`` (N) [rad]; ``link_positions`` (N, 2) [m],
            for the simplified model a display layout.

        """
        n = self.n_links
        if self.model == 'complex':
            x = np.asarray(x, float)
            if x.shape != (self.state_size,):
                raise ValueError(f'state must have shape ({self.state_size},), got {x.shape}')
            nj = n - 1
            # one compiled pass (kernels.measure_complex); the arrays are views of `out`
            out = np.empty(5 * n + 4)
            kernels.measure_complex(x, n, cm.scaled_kt(n, self.snake.half_length), out)
            links = out[2 * nj + n:2 * nj + 3 * n]
            return dict(phi=out[:nj], phidot=out[nj:2 * nj], cm=out[5 * n:5 * n + 2],
                        heading=float(out[5 * n - 2]), cm_velocity=out[5 * n + 2:],
                        turn_rate=float(out[5 * n - 1]), theta=out[2 * nj:2 * nj + n],
                        link_positions=links.reshape(2, n).T)
        v = sm.state_views(x, n)
        c, s = np.cos(v.theta), np.sin(v.theta)
        vel = np.array([v.v_t * c - v.v_n * s, v.v_t * s + v.v_n * c])
        # for display: links spaced L along the robot axis, displaced -Dbar phi normal to it
        along = (np.arange(n) - 0.5 * (n - 1)) * self.snake.link_length
        normal = -matrices(n).Dbar @ v.phi
        links = np.column_stack([v.p[0] + along * c - normal * s, v.p[1] + along * s + normal * c])
        return dict(phi=v.phi.copy(), phidot=v.v_phi.copy(), cm=v.p.copy(),
                    heading=float(v.theta), cm_velocity=vel, turn_rate=float(v.v_theta),
                    link_positions=links)
