"""
c1..c4 of (28) fitted to the complex model, and the amplitude range where (28) holds.

The paper's prediction (28) is derived from the simplified model; for the
complex model it gives no c1..c4. In (28) they enter only as the ratios
c2/c1 (forward and normal velocity, and the stability threshold) and c4/c3
(turning rate):

    v_t = (c2/c1) beta k_delta / (2 N (1 - x^2)),  x = 2 (N-1) (c2/c1) phi0 / N
    v_n = (N-1) (c2/c1)^2 beta k_delta phi0 / (N^2 (1 - x^2))
    v_theta = (c4/c3) phi0 v_t

so only those two ratios can be identified from measured velocities.
:func:`fit_coefficients` fits them on cycle averages of complex-model runs
and returns a :class:`SimplifiedCoeffs` with c1 and c3 kept at the given values.

c2/c1 is the small-amplitude limit. Averaging (23)-(28) is exact as alpha -> 0,
and the average forward velocity is even in alpha (the gait (9) with -alpha is
the gait with alpha half a period later), so for a smooth (viscous) robot the
measured ratio q(alpha) = v_t / (beta k_delta / (2 N)) is q0 (1 + b alpha^2 +
O(alpha^4)). The fit runs straight gaits at alpha = 2.5, 5, 10 deg (omega 70
deg/s, delta the k_delta maximiser), fits q = q0 + q2 alpha^2 by least squares
and takes c2/c1 = q0 (0 if q0 <= 0: then the robot does not move forward at
small amplitude and (28) describes nothing). The same runs then say how far
(28) holds for this robot: the relative error v_t / v_t(28) - 1 at each
amplitude, and :func:`snake_ros.core.averaging.validity_range` the amplitude
up to which it stays within 10 % (interpolated in alpha^2 between the fit's
amplitudes, never extrapolated beyond them). For the paper's N = 10 viscous robot
that is 7.8 deg (a run at 7.5 deg, not one of the fit's, is 9.7 % below (28)); at the
demo's 30 deg the measured speed is 0.29 of (28), where the paper notes the growth
with alpha becomes more linear. For
Coulomb friction the robot barely moves, or moves backwards, at small amplitude:
(28) is within 10 % at none of the fit's amplitudes, and the range says so.

:func:`period_averages` (the consecutive whole periods of a run) is that of
:mod:`snake_ros.core.periods`, re-exported here.
"""

from collections.abc import Sequence
import math
from typing import TYPE_CHECKING

import numpy as np

from .averaging import k_delta, optimal_delta, validity_range
from .params import ControllerGains, GaitParams, SimplifiedCoeffs, SnakeParams
from .periods import period_averages
from .simulate import run_complex, RunResult

if TYPE_CHECKING:  # for the annotation only: simplified_run is not needed here
    from .simplified_run import SimplifiedRun


def robot_frame_velocity(pdot: np.ndarray,
                         heading: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the CM velocity in the robot frame: (v_t, v_n) along and normal to ``heading``.

    Parameters
    ----------
    pdot : ndarray, shape (k, 2)
        Global CM velocity [m/s].
    heading : ndarray, shape (k,)
        Mean link angle [rad].

    Returns
    -------
    v_t, v_n : ndarray, shape (k,)
        [m/s]; v_n > 0 to the left of the heading.

    """
    c, s = np.cos(heading), np.sin(heading)
    return c * pdot[:, 0] + s * pdot[:, 1], -s * pdot[:, 0] + c * pdot[:, 1]


def cycle_average(result: 'RunResult | SimplifiedRun', after: float) -> tuple[float, float, float]:
    """
    Return the mean (v_t, v_n, turn_rate) over the whole gait periods of a run after ``after``.

    Parameters
    ----------
    result : RunResult or SimplifiedRun
        The run (``t``, ``p``, ``heading``, ``gait``).
    after : float
        Start of the averaging window [s].

    Returns
    -------
    tuple of float
        v_t [m/s], v_n [m/s], turn rate [rad/s], as the averaging analysis (23)-(28)
        predicts them.

    Raises
    ------
    ValueError
        If no whole gait period fits after ``after``.

    """
    rows = period_averages(result.t, result.p, result.heading, result.gait.omega, after)
    if rows.size == 0:
        raise ValueError(f'no complete gait period after t = {after} s')
    return tuple(float(v) for v in rows[:, 1:].mean(axis=0))


def fit_coefficients(snake: SnakeParams, gains: ControllerGains | None = None,
                     gaits: Sequence[GaitParams] | None = None,
                     turning_gaits: Sequence[GaitParams] | None = None, duration: float = 40.0,
                     after: float = 15.0, c1: float = 1.0, c3: float = 1.0,
                     step: float = 5e-3) -> tuple[SimplifiedCoeffs, dict]:
    """
    Fit c2/c1 and c4/c3 of (28) to cycle-averaged complex-model velocities.

    Parameters
    ----------
    snake : SnakeParams
        The robot whose complex model is run.
    gains : ControllerGains, optional
        kp, kd of (12); default :class:`ControllerGains`.
    gaits : sequence of GaitParams, optional
        Straight gaits (phi0 = 0) for c2/c1 and the validity range; default: alpha
        2.5, 5, 10 deg at the k_delta-maximising delta and omega 70 deg/s.
    turning_gaits : sequence of GaitParams, optional
        Gaits with small phi0 != 0 for c4/c3; default alpha 10 deg, phi0 +-2 deg.
    duration, after : float
        Run length and start of the averaging window [s].
    c1, c3 : float
        The values kept for c1 and c3 (only the ratios are identifiable).
    step : float
        Stick-slip step for Coulomb friction [s].

    Returns
    -------
    coeffs : SimplifiedCoeffs
    report : dict
        ``c2_over_c1`` (q0), ``c2_over_c1_alpha2`` (q2 [1/rad^2]), ``c4_over_c3``, the
        residuals (``forward_relative_residual``: of q0 + q2 alpha^2 against the measured
        v_t), ``forward_runs`` (per straight gait: alpha, omega, delta [rad, rad/s],
        measured and predicted v_t [m/s], relative error), ``validity``
        (:func:`~snake_ros.core.averaging.validity_range` of those runs at 10 %, with the
        fit's omega and delta), ``n_runs``, ``duration``, ``after``. JSON-friendly.

    """
    gains = gains or ControllerGains()
    n = snake.n_links
    delta = optimal_delta(n)[0] if n > 2 else math.radians(30.0)
    if gaits is None:
        gaits = [GaitParams(alpha=math.radians(a), omega=math.radians(70.0), delta=delta)
                 for a in (2.5, 5.0, 10.0)]
    if turning_gaits is None:
        turning_gaits = [GaitParams(alpha=math.radians(10.0), omega=math.radians(70.0),
                                    delta=delta, phi0=math.radians(s)) for s in (-2.0, 2.0)]
    xs, ys = [], []
    for g in gaits:
        r = run_complex(snake, g, gains, duration=duration, n_samples=int(duration * 50) + 1,
                        step=step)
        v_t = cycle_average(r, after)[0]
        xs.append(g.beta * k_delta(g.delta, n) / (2.0 * n))
        ys.append(v_t)
    xs, ys = np.array(xs), np.array(ys)
    alphas = np.array([g.alpha for g in gaits], dtype=float)
    q = ys / xs
    if np.unique(alphas).size >= 2:
        q2, q0 = (float(v) for v in np.polyfit(alphas ** 2, q, 1))
    else:
        q2, q0 = 0.0, float(np.mean(q))
    ratio21 = max(q0, 0.0)
    predicted = ratio21 * xs
    with np.errstate(divide='ignore', invalid='ignore'):
        errors = np.where(predicted > 0.0, ys / predicted - 1.0, np.inf)
    model = xs * (q0 + q2 * alphas ** 2)
    runs = [dict(alpha=float(g.alpha), omega=float(g.omega), delta=float(g.delta),
                 v_t=float(y), predicted_v_t=float(p),
                 relative_error=float(e) if math.isfinite(e) else None)
            for g, y, p, e in zip(gaits, ys, predicted, errors)]
    validity = validity_range(alphas, errors, 0.1)
    validity.update(omega=float(gaits[0].omega), delta=float(gaits[0].delta))
    turn_x, turn_y = [], []
    for g in turning_gaits:
        r = run_complex(snake, g, gains, duration=duration, n_samples=int(duration * 50) + 1,
                        step=step)
        v_t, _, w = cycle_average(r, after)
        turn_x.append(g.phi0 * v_t)
        turn_y.append(w)
    turn_x, turn_y = np.array(turn_x), np.array(turn_y)
    ratio43 = float(turn_x @ turn_y / (turn_x @ turn_x)) if turn_x.size else 0.0
    coeffs = SimplifiedCoeffs(c1=c1, c2=ratio21 * c1, c3=c3, c4=max(ratio43, 0.0) * c3)
    report = dict(c2_over_c1=ratio21, c2_over_c1_alpha2=q2, c4_over_c3=ratio43,
                  forward_residual=float(np.linalg.norm(ys - model)),
                  forward_relative_residual=float(np.linalg.norm(ys - model)
                                                  / np.linalg.norm(ys)),
                  turning_residual=float(np.linalg.norm(turn_y - ratio43 * turn_x)),
                  forward_runs=runs, validity=validity,
                  n_runs=len(gaits) + len(turning_gaits), duration=duration, after=after)
    return coeffs, report
