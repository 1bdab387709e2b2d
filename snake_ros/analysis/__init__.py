"""
Analysis and rendering of recorded runs (MCAP logs in the rosbag2 layout), and the figures.

``snake-ros analyze FILE`` reads a log the node set recorded and reports

* the average velocity (30) vbar = |p(T) - p(0)| / T from ``cm_pose``;
* per gait period (2 pi / omega, after the transient) the forward and normal
  velocity v_t, v_n and the turning rate, computed by
  :func:`snake_ros.core.fitting.period_averages`;
* the joint tracking error (max and RMS over all joints after the transient),
  ``joint_states`` matched with ``joint_references`` by header stamp;
* the prediction (28) (:func:`snake_ros.core.averaging.predict`) beside the
  measurement, with c1..c4 from the log's config metadata when it holds them,
  else the default :class:`~snake_ros.core.params.SimplifiedCoeffs` (the output
  says which), or ``no prediction: <reason>`` beyond the stability threshold.

``--plots DIR`` writes PNGs: the CM path with body snapshots, the velocities
against time with the prediction, and the joints against their references.

``snake-ros render FILE -o snake.gif`` animates the robot (links as segments,
CM trail). GIF always works (Pillow); MP4 needs an ffmpeg writer for imageio
(``imageio-ffmpeg`` or ``av``).

Topics are found by name suffix (``cm_pose`` matches ``/cm_pose`` and
``/snake1/cm_pose``; ``--namespace`` picks one robot) and checked by type.
Times are the messages' header stamps (sim time) in seconds. Gait parameters
come from the latched ``gait/parameters`` JSON, else from the ``snake_ros``
metadata record (the run's config), else they are identified from the
``joint_references`` samples (exact for the gait (9)-(11)); the output names
the source. Units: SI and radians throughout (the JSON too).

Bad input: a file that is not MCAP, not the ros2 profile, cut before its
first records, or without the needed topics gives a one-line error and exit
status 2; a file without summary (recorder killed, copy cut short) is
analysed from the messages that could be recovered, with a note.

The modules: :mod:`.logs` (reading a log into :class:`LogData`), :mod:`.bodies`
(link positions from a log), :mod:`.metrics` (:func:`analyze_file`),
:mod:`.plotting` (every figure of the package), :mod:`.render` (animations and
the ``render`` command), :mod:`.command` (the ``analyze`` command).

The names below are imported from their module on first use (PEP 562
``__getattr__``), so that ``snake-ros render`` does not load numba and scipy
(1.5 s of CPU time, for :mod:`.metrics`) and ``snake-ros analyze`` without
``--plots`` does not load matplotlib (0.85 s).
"""

import importlib

# public name -> module of this package that defines it
_EXPORTS = {
    'AnalysisError': 'logs', 'config_from_metadata': 'logs', 'find_topic': 'logs',
    'identify_gait': 'logs', 'load_log': 'logs', 'LogData': 'logs', 'ROLES': 'logs',
    'body_frames': 'bodies', 'link_segments': 'bodies',
    'analyze_data': 'metrics', 'analyze_file': 'metrics', 'default_after': 'metrics',
    'tracking_error': 'metrics',
    'draw_joints': 'plotting', 'draw_path': 'plotting', 'new_figure': 'plotting',
    'plot_joints': 'plotting', 'plot_path': 'plotting', 'plot_run': 'plotting',
    'plot_sweep': 'plotting', 'plot_velocities': 'plotting', 'plot_velocity': 'plotting',
    'save_figure': 'plotting', 'write_plots': 'plotting',
    'add_render_arguments': 'render', 'AnimationFrames': 'render', 'frame_times': 'render',
    'MAX_FRAMES': 'render', 'render_file': 'render', 'run_render': 'render',
    'write_gif': 'render', 'write_mp4': 'render',
    'add_analyze_arguments': 'command', 'json_safe': 'command', 'run_analyze': 'command',
    'summary_text': 'command',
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
