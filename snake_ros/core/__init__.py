"""
The physics core: the paper's models, gait, control laws and averaging analysis.

Pure Python, numpy, scipy and numba; no ROS (no rclpy) and no plotting. Units
SI and radians (REP 103). The public API, importable from here::

    from snake_ros.core import SnakeParams, GaitParams, run_complex, predict

* parameters (frozen dataclasses): :class:`SnakeParams`, :class:`GaitParams`,
  :class:`ControllerGains`, :class:`SimplifiedCoeffs`; the YAML config file:
  :func:`load_parameters`, :func:`params_from_mapping`,
  :func:`default_config_path`, :class:`ConfigError`;
* runs of the complex model (4): :func:`run_complex` (the paper's Section VI
  experiment), :func:`run_held` (torques held between samples, as the node set
  runs), :func:`run_plain`, :func:`convergence_study`, :class:`RunResult`;
  one step at a time: :class:`Plant`, :class:`Diverged`;
* runs of the simplified model (7): :func:`run_simplified`,
  :class:`SimplifiedRun`, :func:`transient_time`;
* the averaging analysis: :func:`k_delta` (26), :func:`optimal_delta`,
  :func:`predict` (28), :class:`Prediction`, :class:`UnstablePrediction`,
  :func:`phi0_threshold` and :func:`stability_margin` (23); where (28) holds:
  :func:`validity_range`, :func:`validity_statement`;
* gait periods and the averages over them (the demo's, the monitor's and analyze's):
  :func:`gait_period`, :func:`last_periods`, :func:`window_average`,
  :func:`last_period_average`, :func:`period_averages`;
* gait and control: :func:`references` (9)-(11), :class:`Law`,
  :class:`PDGains`, :func:`compute_input`;
* fitting c1..c4 of (7) to the complex model: :func:`fit_coefficients`.

The modules are imported on first use of a name (PEP 562 ``__getattr__``), so
that ``import snake_ros.core.params`` (the CLI's start, the config reader)
does not load numba and scipy: importing every name costs 1.6 s of CPU time,
``import snake_ros.core.params`` 0.1 s (user + sys of the whole interpreter,
``/usr/bin/time``, numba cache warm).
"""

import importlib

# public name -> module of this package that defines it
_EXPORTS = {
    'ControllerGains': 'params', 'GaitParams': 'params', 'SimplifiedCoeffs': 'params',
    'SnakeParams': 'params',
    'ConfigError': 'config', 'default_config_path': 'config', 'load_parameters': 'config',
    'params_from_mapping': 'config',
    'convergence_study': 'simulate', 'run_complex': 'simulate', 'run_held': 'simulate',
    'run_plain': 'simulate', 'RunResult': 'simulate',
    'run_simplified': 'simplified_run', 'SimplifiedRun': 'simplified_run',
    'transient_time': 'simplified_run',
    'k_delta': 'averaging', 'optimal_delta': 'averaging', 'phi0_threshold': 'averaging',
    'predict': 'averaging', 'Prediction': 'averaging', 'stability_margin': 'averaging',
    'UnstablePrediction': 'averaging', 'validity_range': 'averaging',
    'validity_statement': 'averaging',
    'Diverged': 'plant', 'Plant': 'plant',
    'compute_input': 'control', 'Law': 'control', 'PDGains': 'control',
    'references': 'gait',
    'fit_coefficients': 'fitting',
    'gait_period': 'periods', 'last_period_average': 'periods', 'last_periods': 'periods',
    'period_averages': 'periods', 'window_average': 'periods',
}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    """Import the module that defines the public ``name`` and return it (PEP 562)."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    value = getattr(importlib.import_module(f'{__name__}.{module}'), name)
    globals()[name] = value
    return value


def __dir__():
    """List the public API besides the module's own names."""
    return sorted(set(globals()) | set(__all__))
