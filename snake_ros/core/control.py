"""
Joint control laws: (12) with the linearising law, (8) + (12), and torque PD.

Every law maps (state, references) to the plant input, using its own model
parameters (which may differ from the plant's, to study model mismatch):

* ``linearizing``: ubar from (12), torques from the complex model's partial
  feedback linearisation, u = (D M^-1 D^T)^-1 (ubar + D M^-1 r).
* ``simplified``: ubar from (12), forces from law (8) (simplified plant).
* ``pd``: u = Kp (phi_ref - phi) + Kd (phidot_ref - phidot) + Kff phiddot_ref,
  model-free, as on a real robot.

References ``refs`` = (phi_ref, phidot_ref, phiddot_ref), each shape (N-1,).
"""

from dataclasses import dataclass
from functools import lru_cache
import math

import numpy as np
from numpy.typing import ArrayLike

from . import complex_model as cm
from . import kernels
from . import simplified_model as sm
from .gait import law12
from .params import check_finite, check_nonnegative, ControllerGains, FrozenParams
from .params import SimplifiedCoeffs, SnakeParams

LAWS = ('linearizing', 'simplified', 'pd')


@dataclass(frozen=True)
class PDGains(FrozenParams):
    """
    Gains of the model-free ``pd`` law (torque PD with feedforward).

    u = kp (phi_ref - phi) + kd (phidot_ref - phidot) + kff phiddot_ref. The units are
    those of the complex model (torques from angles); for the simplified model read
    [N/m], [N s/m], [N s^2/m] (forces from displacements).

    Parameters
    ----------
    kp : float
        Proportional gain [N m/rad], >= 0.
    kd : float
        Derivative gain [N m s/rad], >= 0.
    kff : float
        Feedforward gain on the reference acceleration [N m s^2/rad], >= 0.

    """

    kp: float = 2.0
    kd: float = 0.5
    kff: float = 0.0

    def __post_init__(self):
        check_finite(self)
        check_nonnegative(self, 'kp', 'kd', 'kff')


def joint_state(x: np.ndarray, model: str, n_links: int) -> tuple[np.ndarray, np.ndarray]:
    """
    Return (phi, phidot) of a plant state of the given model.

    Parameters
    ----------
    x : ndarray, shape (2N + 4,)
        Plant state of ``model``: (theta, p, thetadot, pdot) of (4) or (phi, theta,
        p, v_phi, v_theta, v_t, v_n) of (7).
    model : str
        ``'complex'`` (4) (joint angles [rad], rates [rad/s]) or ``'simplified'``
        (7) (joint displacements [m], rates [m/s]).
    n_links : int
        Number of links N.

    Returns
    -------
    phi, phidot : ndarray, shape (N-1,)
        phi_i = theta_{i+1} - theta_i [rad] (counter-clockwise positive) and its rate
        [rad/s]; the prismatic joints' [m] and [m/s] for (7).

    """
    if model == 'complex':
        v = cm.state_views(x, n_links)
        return cm.joint_angles(v.theta), cm.joint_angles(v.thetadot)
    v = sm.state_views(x, n_links)
    return v.phi, v.v_phi


@lru_cache(maxsize=16)
def _law_data(model_params):
    return kernels.full_data(model_params)


def linearizing_torques(x: ArrayLike, ubar: ArrayLike,
                        model_params: SnakeParams) -> np.ndarray:
    """
    Compiled partial feedback linearisation (= :func:`complex_model.linearizing_torques`).

    u = (D M^-1 D^T)^-1 (ubar + D M^-1 r) gives phiddot = ubar in (4).

    Parameters
    ----------
    x : array_like, shape (2N + 4,)
        Complex-model state (4): theta [rad], p [m], thetadot [rad/s], pdot [m/s].
    ubar : array_like, shape (N - 1,)
        Desired joint accelerations [rad/s^2].
    model_params : SnakeParams
        The model the law uses.

    Returns
    -------
    ndarray, shape (N - 1,)
        Joint torques [N m].

    """
    out = np.empty(model_params.n_links - 1)
    kernels.linearizing_torques(np.ascontiguousarray(x, dtype=float),
                                np.ascontiguousarray(ubar, dtype=float),
                                _law_data(model_params), out)
    return out


def saturate(u: np.ndarray, limit: float) -> np.ndarray:
    """
    Clip each input to [-limit, limit]; ``limit`` = inf disables.

    Parameters
    ----------
    u : ndarray
        Plant input [N m] or [N].
    limit : float
        Saturation, the input's unit.

    Returns
    -------
    ndarray
        ``u`` itself when ``limit`` is infinite, else a clipped copy.

    """
    if math.isinf(limit):
        return u
    return np.clip(u, -limit, limit)


def compute_input(law: str, x: ArrayLike, refs: tuple, model_params: SnakeParams,
                  gains: ControllerGains | None = None, pd_gains: PDGains | None = None,
                  coeffs: SimplifiedCoeffs | None = None, limit: float = math.inf,
                  model: str = 'complex') -> np.ndarray:
    """
    Compute the plant input of ``law`` for state ``x`` and references ``refs``.

    Parameters
    ----------
    law : str
        One of :data:`LAWS`.
    x : ndarray, shape (2N + 4,)
        Complex-model state for 'linearizing' and 'pd'; simplified-model state
        for 'simplified'.
    refs : tuple of 3 ndarray, each shape (N - 1,)
        (phi_ref, phidot_ref, phiddot_ref) of (9)-(11): [rad], [rad/s], [rad/s^2]
        ([m], [m/s], [m/s^2] for the simplified model).
    model_params : SnakeParams
        The controller's model of the robot (may differ from the plant's).
    gains : ControllerGains, optional
        k_p, k_d of (12); default the paper's (20, 5).
    pd_gains : PDGains, optional
        Gains of the 'pd' law; default ``PDGains()``.
    coeffs : SimplifiedCoeffs, optional
        c1..c4 for law (8) ('simplified' only).
    limit : float
        Input saturation |u_i| <= ``limit`` [N m] or [N]; inf: none.
    model : {'complex', 'simplified'}
        The plant model whose state ``x`` is, for the 'pd' law.

    Returns
    -------
    ndarray, shape (N - 1,)
        Joint torques [N m] (forces [N] for the simplified model).

    """
    return Law(law, model_params, gains=gains, pd_gains=pd_gains, coeffs=coeffs, limit=limit,
               model=model)(x, refs)


class Law:
    """
    A control law with its model and gains fixed: ``Law(...)(x, refs)`` is the plant input.

    The arguments are those of :func:`compute_input`; everything that does not change
    from one state to the next (the compiled law's data, gains as floats, sizes) is
    prepared once, for a controller that evaluates the law every control period.
    Calling it is :func:`compute_input` (which builds one for each call).

    Parameters
    ----------
    law : {'linearizing', 'simplified', 'pd'}
        The law (:data:`LAWS`): (12) with the complex model's partial feedback
        linearisation, (12) with law (8), or the model-free torque PD.
    model_params : SnakeParams
        The controller's model of the robot (may differ from the plant's).
    gains : ControllerGains, optional
        k_p, k_d of (12); default the paper's (20, 5).
    pd_gains : PDGains, optional
        Gains of the 'pd' law; default ``PDGains()``.
    coeffs : SimplifiedCoeffs, optional
        c1..c4 for law (8) ('simplified' only).
    limit : float
        Input saturation |u_i| <= ``limit`` [N m] or [N]; inf: none.
    model : {'complex', 'simplified'}
        The plant model whose state the 'pd' law reads.

    Raises
    ------
    ValueError
        At construction for an unknown ``law``; at a call for a state or
        references of the wrong size.

    """

    def __init__(self, law: str, model_params: SnakeParams,
                 gains: ControllerGains | None = None, pd_gains: PDGains | None = None,
                 coeffs: SimplifiedCoeffs | None = None, limit: float = math.inf,
                 model: str = 'complex') -> None:
        if law not in LAWS:
            raise ValueError(f'law must be one of {LAWS}, got {law!r}')
        self.law = law
        self.model_params = model_params
        self.gains = gains or ControllerGains()
        self.pd_gains = pd_gains or PDGains()
        self.coeffs = coeffs
        self.limit = float(limit)
        self.model = model
        n = model_params.n_links
        self._n = n
        self._shapes = ((2 * n + 4,), (n - 1,))
        self._kp, self._kd = float(self.gains.kp), float(self.gains.kd)
        self._data = _law_data(model_params) if law == 'linearizing' else None

    def __call__(self, x: ArrayLike, refs: tuple) -> np.ndarray:
        """
        Return the input (N - 1) for state ``x`` and references ``refs``.

        Parameters
        ----------
        x : ndarray, shape (2N + 4,)
            Plant state (complex model for 'linearizing'; ``model``'s for 'pd').
        refs : tuple of ndarray, each shape (N - 1,)
            (phi_ref, phidot_ref, phiddot_ref) [rad], [rad/s], [rad/s^2].

        Returns
        -------
        ndarray, shape (N - 1,)
            Joint torques [N m] (forces [N] for the simplified model).

        """
        x = np.asarray(x, float)
        n = self._n
        if self.law == 'linearizing':
            # (12) and the linearisation in one compiled call (kernels.linearizing_law12)
            xs, rs = self._shapes
            if len(refs) != 3:
                raise ValueError(f'references must be (phi_ref, phidot_ref, phiddot_ref), got '
                                 f'{len(refs)} arrays')
            r0, r1, r2 = (np.asarray(r, float) for r in refs)
            if x.shape != xs or r0.shape != rs or r1.shape != rs or r2.shape != rs:
                raise ValueError(f'linearizing law for N = {n}: state needs {xs[0]} entries '
                                 f'and each reference {rs[0]}')
            u = np.empty(n - 1)
            kernels.linearizing_law12(x, r0, r1, r2, self._kp, self._kd, self._data, u)
        elif self.law == 'simplified':
            phi, phid = joint_state(x, 'simplified', n)
            u = sm.linearizing_forces(x, law12(phi, phid, refs, self.gains), n, self.coeffs,
                                      self.model_params.mass)
        else:
            pd = self.pd_gains
            phi, phid = joint_state(x, self.model, n)
            u = pd.kp * (refs[0] - phi) + pd.kd * (refs[1] - phid) + pd.kff * refs[2]
        return saturate(u, self.limit)
