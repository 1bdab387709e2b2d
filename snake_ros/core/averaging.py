"""
Averaging (23)-(29): k_delta, its maximiser, the averaged system, (27)/(28).

The averaged velocity v = (v_t, v_n, v_theta) of the simplified model obeys
vdot = A(phi0) v + b (23)-(25); its equilibrium (27), written out in (28), is
exponentially stable while c1 > 2 c2 (N-1) |phi0| / N.
"""

from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import minimize_scalar

from .matrices import matrices
from .params import GaitParams, SimplifiedCoeffs


def k_delta(delta: ArrayLike, n_links: int) -> float | np.ndarray:
    """
    Compute the phase-shift function (26): sum_ij a_ij sin((j - i) delta), a_ij = (A Dbar)_ij.

    Parameters
    ----------
    delta : float or ndarray
        Phase shift [rad].
    n_links : int
        Number of links N.

    Returns
    -------
    float or ndarray
        k_delta [-], the shape of ``delta``.

    """
    a = matrices(n_links).ADbar
    n1 = n_links - 1
    idx = np.arange(n1)
    diff = idx[None, :] - idx[:, None]  # j - i
    delta = np.asarray(delta, float)
    out = np.sum(a * np.sin(np.multiply.outer(delta, diff)), axis=(-2, -1))
    return float(out) if out.ndim == 0 else out


def optimal_delta(n_links: int, grid: int = 2000) -> tuple[float, float]:
    """
    Find the delta in (0, pi) that maximises k_delta (26), and the maximum.

    A dense grid brackets the global maximum, then a bounded Brent search
    refines it to about 1e-10 rad.

    Parameters
    ----------
    n_links : int
        Number of links N >= 3 (for N = 2 k_delta is identically 0).
    grid : int
        Number of grid intervals on [0, pi].

    Returns
    -------
    delta : float
        Maximiser [rad].
    k_max : float
        k_delta at the maximiser.

    """
    deltas = np.linspace(0.0, math.pi, grid + 1)[1:-1]
    values = k_delta(deltas, n_links)
    i = int(np.argmax(values))
    lo, hi = deltas[max(i - 1, 0)], deltas[min(i + 1, len(deltas) - 1)]
    res = minimize_scalar(lambda d: -k_delta(d, n_links), bounds=(lo, hi), method='bounded',
                          options={'xatol': 1e-11})
    return float(res.x), float(-res.fun)


def averaged_system(n_links: int, gait: GaitParams, coeffs: SimplifiedCoeffs,
                    mass: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the averaged velocity dynamics vdot = A v + b, (23)-(25).

    Parameters
    ----------
    n_links : int
        Number of links N.
    gait : GaitParams
        alpha and phi0 in metres (prismatic joints of the simplified model).
    coeffs : SimplifiedCoeffs
        Friction coefficients c1..c4 of the simplified model (7).
    mass : float
        Link mass m [kg].

    Returns
    -------
    A : ndarray, shape (3, 3)
        [1/s]; acts on v = (v_t [m/s], v_n [m/s], v_theta [rad/s]).
    b : ndarray, shape (3,)
        [m/s^2, m/s^2, rad/s^2].

    """
    n, m = n_links, mass
    c1, c2, c3, c4 = coeffs.c1, coeffs.c2, coeffs.c3, coeffs.c4
    cross = 2.0 * c2 * (n - 1) * gait.phi0 / (n * m)
    A = np.array([[-c1 / m, cross, 0.0],
                  [cross, -c1 / m, 0.0],
                  [c4 * gait.phi0, 0.0, -c3]])
    b = np.array([c2 * gait.beta * k_delta(gait.delta, n) / (2.0 * n * m), 0.0, 0.0])
    return A, b


def stability_margin(n_links: int, phi0: float, coeffs: SimplifiedCoeffs) -> float:
    """
    Return c1 - 2 c2 (N-1) |phi0| / N: the equilibrium of (23) is stable while > 0.

    Parameters
    ----------
    n_links : int
        Number of links N.
    phi0 : float
        Joint offset [m] (prismatic joints of the simplified model).
    coeffs : SimplifiedCoeffs
        Friction coefficients c1..c4 of (7).

    Returns
    -------
    float
        [kg/s] (c1's unit; with m = 1 kg, [1/s]).

    """
    return coeffs.c1 - 2.0 * coeffs.c2 * (n_links - 1) * abs(phi0) / n_links


def phi0_threshold(n_links: int, coeffs: SimplifiedCoeffs) -> float:
    """
    Return the |phi0| [m] below which (23) is exponentially stable: c1 N / (2 c2 (N-1)).

    Parameters
    ----------
    n_links : int
        Number of links N.
    coeffs : SimplifiedCoeffs
        Friction coefficients c1..c4 of (7).

    Returns
    -------
    float
        [m]; ``math.inf`` for c2 = 0.

    """
    if coeffs.c2 == 0.0:
        return math.inf
    return coeffs.c1 * n_links / (2.0 * coeffs.c2 * (n_links - 1))


class UnstablePrediction(ValueError):
    """Raised when (28) is asked for beyond the stability threshold of (23)."""


@dataclass(frozen=True)
class Prediction:
    """
    The steady state (27)/(28) of the averaged velocity.

    Attributes
    ----------
    v_t, v_n : float
        Forward and normal velocity in the robot frame [m/s], (28a), (28b).
    v_theta : float
        Turning rate [rad/s], (28c); > 0 is counter-clockwise.
    k_delta : float
        (26) at the gait's delta.
    stable : bool
        Always True for a returned prediction (unstable ones raise).
    margin : float
        Stability margin c1 - 2 c2 (N-1) |phi0| / N.

    """

    v_t: float
    v_n: float
    v_theta: float
    k_delta: float
    stable: bool
    margin: float

    def to_dict(self) -> dict:
        """
        Return the fields as a plain dict.

        Returns
        -------
        dict
            ``v_t``, ``v_n`` [m/s], ``v_theta`` [rad/s], ``k_delta``, ``stable``,
            ``margin`` [kg/s], as the attributes.

        """
        return dict(v_t=self.v_t, v_n=self.v_n, v_theta=self.v_theta, k_delta=self.k_delta,
                    stable=self.stable, margin=self.margin)


def predict(n_links: int, gait: GaitParams, coeffs: SimplifiedCoeffs,
            mass: float = 1.0) -> Prediction:
    """
    Steady-state averaged velocity (28a)-(28c) of the simplified model.

    Parameters
    ----------
    n_links : int
        Number of links N.
    gait : GaitParams
        alpha, phi0 in metres; omega [rad/s]; delta [rad].
    coeffs : SimplifiedCoeffs
        Friction coefficients c1..c4 of the simplified model (7).
    mass : float
        Link mass m [kg]. (28) as printed assumes m = 1; the general form
        divides c1 by m, which is what :func:`averaged_system` does, and the
        result here is its equilibrium -A^-1 b.

    Returns
    -------
    Prediction

    Raises
    ------
    UnstablePrediction
        If |phi0| is at or beyond the stability threshold, where (23) has no
        stable equilibrium and (28) predicts nothing.

    """
    margin = stability_margin(n_links, gait.phi0, coeffs)
    if not margin > 0.0:
        raise UnstablePrediction(
            f'|phi0| = {abs(gait.phi0):.6g} m is beyond the stability threshold '
            f'{phi0_threshold(n_links, coeffs):.6g} m of the averaged system (23) '
            f'(c1 = {coeffs.c1:g} must exceed 2 c2 (N-1) |phi0| / N = '
            f'{coeffs.c1 - margin:.6g}): no stable steady state to predict')
    A, b = averaged_system(n_links, gait, coeffs, mass)
    v = -np.linalg.solve(A, b)
    return Prediction(v_t=float(v[0]), v_n=float(v[1]), v_theta=float(v[2]),
                      k_delta=k_delta(gait.delta, n_links), stable=True, margin=float(margin))


def predict_closed_form(n_links: int, gait: GaitParams,
                        coeffs: SimplifiedCoeffs) -> tuple[float, float, float]:
    """
    Return (28a)-(28c) exactly as printed (m = 1), for checking :func:`predict`.

    Parameters
    ----------
    n_links : int
        Number of links N.
    gait : GaitParams
        alpha, phi0 in metres; omega [rad/s]; delta [rad].
    coeffs : SimplifiedCoeffs
        Friction coefficients c1..c4 of (7).

    Returns
    -------
    tuple of float
        v_t [m/s], v_n [m/s], v_theta [rad/s].

    """
    n, c1, c2, c3, c4 = n_links, coeffs.c1, coeffs.c2, coeffs.c3, coeffs.c4
    kd = k_delta(gait.delta, n)
    beta, phi0 = gait.beta, gait.phi0
    X = 4.0 * (n - 1) ** 2 * c2 ** 2 * phi0 ** 2 / n ** 2
    den = c1 ** 2 - X
    return (c1 * c2 * beta * kd / (2.0 * n * den),
            (n - 1) * c2 ** 2 * beta * kd * phi0 / (n ** 2 * den),
            c1 * c2 * c4 * beta * kd * phi0 / (2.0 * n * c3 * den))


VALIDITY_TOLERANCE = 0.1
"""Relative error of (28) against a measured average velocity within which it holds [-]."""


def validity_range(alphas: ArrayLike, relative_errors: ArrayLike,
                   tolerance: float = VALIDITY_TOLERANCE) -> dict:
    """
    Amplitude up to which a measured average velocity stays within ``tolerance`` of (28).

    (28) is the small-amplitude limit of the averaging (23)-(27): its relative error
    e(alpha) = v_measured / v_(28) - 1 vanishes as alpha -> 0 and grows as alpha^2 at
    first (the velocity is even in alpha). Given e at the amplitudes of runs (those of
    :func:`snake_ros.core.fitting.fit_coefficients`), the range ends where |e| first
    exceeds ``tolerance``, interpolated linearly in alpha^2 between the last amplitude
    within it and the first beyond it. Nothing is extrapolated: when |e| stays within
    ``tolerance`` at every amplitude the bound is the largest one, as a lower bound.

    Parameters
    ----------
    alphas : array_like, shape (k,)
        Gait amplitudes of the runs [rad], > 0.
    relative_errors : array_like, shape (k,)
        v_measured / v_(28) - 1 at each [-] (inf or NaN: not within at any tolerance).
    tolerance : float
        The bound on |e| [-], > 0.

    Returns
    -------
    dict
        ``tolerance``; ``alpha_max`` [rad] (None when ``kind`` is 'none'); ``kind``:
        'measured' (|e| crosses ``tolerance`` between two of the amplitudes),
        'at_least' (within at every amplitude: alpha_max is the largest, the range may
        go further) or 'none' (beyond already at the smallest amplitude);
        ``alpha_min_run``, ``alpha_max_run`` [rad], the amplitudes' extent.

    """
    a = np.asarray(alphas, dtype=float)
    e = np.abs(np.asarray(relative_errors, dtype=float))
    if a.size == 0 or a.shape != e.shape or not np.all(np.isfinite(a) & (a > 0.0)):
        raise ValueError('alphas must be finite amplitudes > 0, one per relative error')
    if not (math.isfinite(tolerance) and tolerance > 0.0):
        raise ValueError(f'tolerance must be a finite number > 0, got {tolerance!r}')
    order = np.argsort(a)
    a, e = a[order], np.where(np.isfinite(e[order]), e[order], np.inf)
    out = dict(tolerance=float(tolerance), alpha_min_run=float(a[0]),
               alpha_max_run=float(a[-1]))
    beyond = np.nonzero(e > tolerance)[0]
    if beyond.size == 0:
        out.update(alpha_max=float(a[-1]), kind='at_least')
    elif beyond[0] == 0:
        out.update(alpha_max=None, kind='none')
    else:
        k = int(beyond[0])
        a0, a1, e0, e1 = a[k - 1] ** 2, a[k] ** 2, e[k - 1], e[k]
        frac = 0.0 if not math.isfinite(e1) else (tolerance - e0) / (e1 - e0)
        out.update(alpha_max=float(math.sqrt(a0 + frac * (a1 - a0))), kind='measured')
    return out


def validity_statement(validity: dict | None, gait: GaitParams,
                       unknown_reason: str = 'c1..c4 not fitted to this robot') -> dict:
    """
    Say plainly whether a gait is inside the range where (28) holds, for readouts.

    Parameters
    ----------
    validity : dict or None
        :func:`validity_range` of the robot's runs, with the ``omega`` and ``delta``
        [rad/s, rad] they ran at when known; None when no such runs exist.
    gait : GaitParams
        The gait whose prediction is shown (alpha, omega, delta in rad, rad/s).
    unknown_reason : str
        Why the range is not known, for ``validity`` None.

    Returns
    -------
    dict
        ``status``: 'within', 'beyond', 'unmeasured' (beyond the largest amplitude of
        runs that were all within), 'none' (within at no amplitude) or 'unknown';
        ``alpha_max`` [rad] or None, ``alpha`` [rad], ``tolerance`` [-] and ``text``,
        one sentence, e.g. "(28) holds within 10 % up to alpha ~ 7.7 deg for this
        robot; this gait (alpha = 30 deg) is beyond it, so a gap to the measured speed
        is expected".

    """
    alpha = float(gait.alpha)
    deg = math.degrees(alpha)
    out = dict(alpha=alpha, alpha_max=None, tolerance=None)
    if not validity:
        out.update(status='unknown', text='the range where (28) holds is not known '
                   f'({unknown_reason})')
        return out
    tol = float(validity['tolerance'])
    amax = validity.get('alpha_max')
    out.update(alpha_max=amax, tolerance=tol)
    pct = f'{100.0 * tol:.3g} %'
    kind = validity['kind']
    if kind == 'none':
        status = 'none'
        text = (f"(28) is not within {pct} of this robot's measured speed even at alpha = "
                f'{math.degrees(validity["alpha_min_run"]):.3g} deg, the smallest amplitude '
                'its fit ran (Proposition 1 does not describe this robot), so a gap to the '
                'measured speed is expected at any amplitude')
    else:
        adeg = math.degrees(amax)
        if kind == 'measured':
            head = f'(28) holds within {pct} up to alpha \u2248 {adeg:.2g} deg for this robot'
        else:
            head = (f'(28) holds within {pct} up to at least alpha = {adeg:.3g} deg for this '
                    'robot (the largest amplitude its fit ran)')
        if alpha <= amax * (1.0 + 1e-9):
            status = 'within'
            text = (f'{head}; this gait (alpha = {deg:.3g} deg) is within it, so the measured '
                    f'speed is expected within about {pct} of (28)')
        elif kind == 'measured':
            status = 'beyond'
            text = (f'{head}; this gait (alpha = {deg:.3g} deg) is beyond it, so a gap to the '
                    'measured speed is expected, not a fault')
        else:
            status = 'unmeasured'
            text = (f'{head}; this gait (alpha = {deg:.3g} deg) is beyond what the fit '
                    'measured, so (28) may be off here')
    omega, delta = validity.get('omega'), validity.get('delta')
    if omega is not None and delta is not None and (
            abs(omega - gait.omega) > 0.01 * omega
            or abs(delta - gait.delta) > math.radians(0.5)):
        text += (f' (the range is from runs at omega {math.degrees(omega):.3g} deg/s, delta '
                 f'{math.degrees(delta):.3g} deg; this gait runs at omega '
                 f'{math.degrees(gait.omega):.3g} deg/s, delta {math.degrees(gait.delta):.3g} '
                 'deg)')
    out.update(status=status, text=text)
    return out
