"""
Model, gait and controller parameters as frozen dataclasses.

All values are SI units and radians (REP 103). Defaults are the paper's
Section VI values (Liljebaeck et al., IROS 2010), listed in the README.
"""

from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields, replace
import math
from typing import Any, Type, TypeVar

FRICTION_MODELS = ('viscous', 'coulomb')

_P = TypeVar('_P', bound='FrozenParams')


def check_finite(obj: object) -> None:
    """
    Raise ValueError if a float field of the dataclass ``obj`` is not finite.

    Parameters
    ----------
    obj : dataclass instance
        The parameters to check (every field whose value is a float).

    Raises
    ------
    ValueError
        Naming the first field that is NaN or infinite.

    """
    for f in fields(obj):
        value = getattr(obj, f.name)
        if isinstance(value, float) and not math.isfinite(value):
            raise ValueError(f'{type(obj).__name__}.{f.name} must be finite, got {value!r}')


def check_positive(obj: object, *names: str) -> None:
    """
    Raise ValueError unless the fields ``names`` of ``obj`` are > 0.

    Parameters
    ----------
    obj : dataclass instance
        The parameters to check.
    *names : str
        The fields that must be strictly positive.

    Raises
    ------
    ValueError
        Naming the first field that is not (NaN included).

    """
    for name in names:
        value = getattr(obj, name)
        if not value > 0.0:
            raise ValueError(f'{type(obj).__name__}.{name} must be > 0, got {value!r}')


def check_nonnegative(obj: object, *names: str) -> None:
    """
    Raise ValueError unless the fields ``names`` of ``obj`` are >= 0.

    Parameters
    ----------
    obj : dataclass instance
        The parameters to check.
    *names : str
        The fields that must not be negative.

    Raises
    ------
    ValueError
        Naming the first field that is negative (or NaN).

    """
    for name in names:
        value = getattr(obj, name)
        if not value >= 0.0:
            raise ValueError(f'{type(obj).__name__}.{name} must be >= 0, got {value!r}')


class FrozenParams:
    """Mixin: conversion to and from plain dicts, and functional updates."""

    def to_dict(self) -> dict:
        """
        Return the parameters as a plain ``dict`` (JSON/YAML friendly).

        Returns
        -------
        dict
            Field name -> value, in the fields' units (SI, radians).

        """
        return asdict(self)

    @classmethod
    def from_dict(cls: Type[_P], data: Mapping[str, Any]) -> _P:
        """
        Build from a mapping of field names (SI, radians); missing fields keep their defaults.

        Parameters
        ----------
        data : mapping
            Field name -> value.

        Returns
        -------
        FrozenParams
            An instance of ``cls``, validated.

        Raises
        ------
        ValueError
            For unknown keys, values of the wrong type, or invalid values.

        """
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(f'unknown {cls.__name__} key(s): {", ".join(unknown)}')
        kwargs = {}
        for f in fields(cls):
            if f.name in data:
                value = data[f.name]
                if f.type in ('float', float):
                    if isinstance(value, bool) or not isinstance(value, (int, float)):
                        raise ValueError(f'{cls.__name__}.{f.name} must be a number, '
                                         f'got {value!r}')
                    value = float(value)
                elif f.type in ('int', int):
                    if isinstance(value, bool) or not isinstance(value, int):
                        raise ValueError(f'{cls.__name__}.{f.name} must be an integer, '
                                         f'got {value!r}')
                kwargs[f.name] = value
        return cls(**kwargs)

    def replace(self: _P, **changes: Any) -> _P:
        """
        Return a copy with ``changes`` applied, validated again.

        Parameters
        ----------
        **changes
            Field name -> new value (SI, radians).

        Returns
        -------
        FrozenParams
            A new instance of the same class.

        Raises
        ------
        ValueError
            If a new value is invalid (as the constructor checks); TypeError for an
            unknown field.

        """
        return replace(self, **changes)


@dataclass(frozen=True)
class SnakeParams(FrozenParams):
    """
    Physical parameters of the planar N-link snake robot (complex model (4)).

    Parameters
    ----------
    n_links : int
        Number of links N >= 2 (N - 1 joints).
    link_length : float
        Full link length L = 2 l [m]. The matrices use the half length ``l``.
    mass : float
        Mass m of one link [kg].
    inertia : float
        Moment of inertia J of one link about its CM [kg m^2].
    friction : str
        ``'viscous'`` (2) or ``'coulomb'`` (3).
    c_t, c_n : float
        Viscous friction coefficients, tangential and normal [N s/m].
    mu_t, mu_n : float
        Coulomb friction coefficients, tangential and normal [-].
    gravity : float
        Gravitational acceleration g [m/s^2].
    coulomb_eps : float
        Smoothing velocity [m/s] of the Coulomb law. 0 (default) is the exact
        sign; ``eps > 0`` replaces ``sgn(v)`` by ``tanh(v / eps)``.

    """

    n_links: int = 10
    link_length: float = 0.14
    mass: float = 1.0
    inertia: float = 0.0016
    friction: str = 'viscous'
    c_t: float = 0.5
    c_n: float = 3.0
    mu_t: float = 0.1
    mu_n: float = 0.4
    gravity: float = 9.81
    coulomb_eps: float = 0.0

    def __post_init__(self):
        if isinstance(self.n_links, bool) or not isinstance(self.n_links, int):
            raise ValueError(f'SnakeParams.n_links must be an integer, got {self.n_links!r}')
        if self.n_links < 2:
            raise ValueError(f'SnakeParams.n_links must be >= 2, got {self.n_links}')
        if self.friction not in FRICTION_MODELS:
            raise ValueError(f'SnakeParams.friction must be one of {FRICTION_MODELS}, '
                             f'got {self.friction!r}')
        check_finite(self)
        check_positive(self, 'link_length', 'mass', 'inertia', 'gravity')
        check_nonnegative(self, 'c_t', 'c_n', 'mu_t', 'mu_n', 'coulomb_eps')

    @property
    def half_length(self) -> float:
        """Half link length l = L / 2 [m]."""
        return 0.5 * self.link_length

    @property
    def n_joints(self) -> int:
        """Number of joints N - 1."""
        return self.n_links - 1

    @property
    def state_size(self) -> int:
        """Size 2N + 4 of the complex-model state (theta, p, thetadot, pdot)."""
        return 2 * self.n_links + 4


@dataclass(frozen=True)
class GaitParams(FrozenParams):
    """
    Lateral undulation (9): phi_ref_i = alpha sin(omega t + (i-1) delta) + phi0.

    Parameters
    ----------
    alpha : float
        Amplitude [rad] (complex model) or [m] (simplified model), >= 0.
    omega : float
        Angular frequency [rad/s], > 0.
    delta : float
        Phase shift between neighbouring joints [rad].
    phi0 : float
        Joint offset [rad] or [m]; phi0 > 0 turns counter-clockwise.

    """

    alpha: float = math.radians(30.0)
    omega: float = math.radians(70.0)
    delta: float = math.radians(24.1)
    phi0: float = 0.0

    def __post_init__(self):
        check_finite(self)
        check_nonnegative(self, 'alpha')
        check_positive(self, 'omega')

    @property
    def beta(self) -> float:
        """Return beta = alpha^2 omega (14) [rad^2/s] ([m^2/s] for the simplified model)."""
        return self.alpha ** 2 * self.omega


@dataclass(frozen=True)
class ControllerGains(FrozenParams):
    """
    Gains of the joint law (12).

    ubar = phiddot_ref + k_d (phidot_ref - phidot) + k_p (phi_ref - phi), so that the
    joint error e = phi_ref - phi obeys e'' + k_d e' + k_p e = 0 (13).

    Parameters
    ----------
    kp : float
        Proportional gain k_p [1/s^2], > 0 (paper: 20).
    kd : float
        Derivative gain k_d [1/s], > 0 (paper: 5).

    """

    kp: float = 20.0
    kd: float = 5.0

    def __post_init__(self):
        check_finite(self)
        check_positive(self, 'kp', 'kd')


@dataclass(frozen=True)
class SimplifiedCoeffs(FrozenParams):
    """
    Friction coefficients c1..c4 of the simplified model (7).

    The defaults are illustrative values of the order Liljebaeck et al. use for the
    simplified model; the paper (IROS 2010) gives none. For predictions about the
    complex model, fit them (``snake_ros.core.fitting.fit_coefficients``). The units
    follow from (7e)-(7h), with the joint coordinates phi in metres.

    Parameters
    ----------
    c1 : float
        Resists link motion [kg/s], > 0: the -(c1/m) v terms of (7e), (7g), (7h).
    c2 : float
        Propels [kg/(m s)], >= 0: the c2 terms of (7e), (7g), (7h).
    c3 : float
        Opposes rotation [1/s], > 0: -c3 v_theta in (7f).
    c4 : float
        Induces rotation [1/(m^2 s)], >= 0: (c4 / (N - 1)) v_t ebar^T phi in (7f).

    """

    c1: float = 0.45
    c2: float = 3.0
    c3: float = 0.5
    c4: float = 20.0

    def __post_init__(self):
        check_finite(self)
        check_positive(self, 'c1', 'c3')
        check_nonnegative(self, 'c2', 'c4')
