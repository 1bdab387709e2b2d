"""
monitor_node: measured average velocity against the averaging prediction (28).

Measured, from ``cm_pose`` (sim-time stamps):

* (30) since the first pose: vbar = |p(t) - p(t0)| / (t - t0) [m/s];
* per gait period P = 2 pi / omega, consecutive from the first pose taken with a
  gait known (``monitor/period``), and over **the last period** [t - P, t] of the
  poses so far (the summary's ``last_period``, the diagnostics' ``period_*``): the CM
  displacement over the window divided by its duration, projected on the mean heading
  over the window (mean of the unwrapped yaw samples): v_t (forward), v_n (normal)
  [m/s], and the turning rate (change of heading / duration) [rad/s]. These are
  :mod:`snake_ros.core.periods` (``gait_period``, ``last_periods``,
  ``window_average``) on the poses it keeps (the last period's), so ``snake-ros
  analyze`` gives the same last period from a log of the same poses.

Predicted: (28) via :func:`snake_ros.core.averaging.predict` for the gait
on ``gait/parameters``. (28) is derived for the simplified model, whose c1..c4
are the ``c1``..``c4`` parameters. The paper gives none for the complex model;
(28) depends on them only through c2/c1 and c4/c3, so with
``coefficients_source: fit`` (default) the monitor fits those two ratios to
cycle-averaged runs of the complex model with its own robot parameters at
start (:func:`snake_ros.core.fitting.fit_coefficients`, some 10 ms viscous,
0.3 s Coulomb) and says so in its summary; ``given`` uses c1..c4 as set.
Beyond the stability threshold (UnstablePrediction) the prediction is flagged
invalid (NaN, valid = 0).

Beside (28) the monitor states the range where it holds for this robot: with fitted
c1..c4, the amplitude up to which the fit's own runs stay within 10 % of (28)
(:func:`snake_ros.core.averaging.validity_range`, in the fit report), and whether the
current gait is within it (:func:`snake_ros.core.averaging.validity_statement`: summary
``prediction_range``, diagnostics ``prediction_range*``); with given c1..c4 the range is
not known, and it says so.

The monitor keeps no time source (it sets ``use_sim_time`` false): every time it
uses is a message stamp, and its recorder gives messages without a stamp the
newest stamp recorded.

With ``record`` true the monitor owns a
:class:`~snake_ros.recording.ros_recorder.TopicRecorder` writing every topic
of its namespace to MCAP (or those ``record_include`` and ``record_exclude``
select, fnmatch patterns), with the run's configuration (the text of
``config_file`` and all of the monitor's parameters, the coefficients and
their source) in the ``snake_ros`` metadata record. With ``record_writer:
process`` (default) the file is written by a child process
(:class:`~snake_ros.recording.writer_process.BackgroundBagWriter`), with
``inline`` in the monitor's callbacks. With ``foxglove_port`` > 0 the same recorder
feeds a read-only Foxglove WebSocket server
(:class:`~snake_ros.recording.foxglove_server.FoxgloveServer`, on ``foxglove_host``,
loopback by default) with the bytes and schemas it records, with or without ``record``.
"""

import collections
from functools import lru_cache
import json
import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from std_msgs.msg import Float64, Float64MultiArray, String

from . import parameters as P
from .intra_process import IntraProcessMixin
from .runner import failed_take_values, run
from ..core.averaging import phi0_threshold, predict, UnstablePrediction, validity_statement
from ..core.params import GaitParams
from ..core.periods import gait_period, last_period_average, window_average
from ..transport import convert, qos, wire


def _count(value, name):
    """``value`` as a non-negative integer count (an int, or a string or float of one)."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f'{name} {value!r} is not a number') from None
    if not (math.isfinite(number) and number >= 0 and number == int(number)):
        raise ValueError(f'{name} {value!r} is not a count')
    return int(number)


@lru_cache(maxsize=8)
def fitted_coefficients(snake, gains):
    """c1..c4 fitted to the complex model (cached per robot and gains)."""
    from ..core.fitting import fit_coefficients
    return fit_coefficients(snake, gains)


class MonitorNode(IntraProcessMixin, Node):
    """The monitor node; see the module docstring and the README (ROS 2 nodes)."""

    NODE_NAME = 'monitor_node'
    DESCRIPTION = 'Measured average velocity (30) and per-period velocities vs prediction (28).'
    PARAMETERS = P.SNAKE_PARAMS + ('model', 'kp', 'kd') + P.COEFF_PARAMS + (
        'coefficients_source', 'gait_change_periods', 'publish_period', 'record',
        'record_path', 'record_writer', 'record_include', 'record_exclude', 'config_file',
        'foxglove_port', 'foxglove_host')
    TOPICS = (
        ('sub', 'cm_pose', 'geometry_msgs/PoseStamped', 'CM and heading'),
        ('sub', 'gait/parameters', 'std_msgs/String',
         'latched gait JSON (malformed: rejected_gait_parameters)'),
        ('sub', 'diagnostics', 'diagnostic_msgs/DiagnosticArray',
         "the simulator's counters (not integers: rejected_diagnostics)"),
        ('pub', 'monitor/average_velocity', 'std_msgs/Float64', '(30) since start [m/s]'),
        ('pub', 'monitor/period', 'std_msgs/Float64MultiArray',
         '[t_end [s], v_t [m/s], v_n [m/s], turn_rate [rad/s]] per gait period'),
        ('pub', 'monitor/prediction', 'std_msgs/Float64MultiArray',
         '[v_t [m/s], v_n [m/s], v_theta [rad/s], valid (1/0)] of (28)'),
        ('pub', 'diagnostics', 'diagnostic_msgs/DiagnosticArray',
         'measured and predicted side by side, flags, rejection and failed_takes counts'),
    )

    def __init__(self, **kwargs):
        super().__init__(kwargs.pop('node_name', self.NODE_NAME), **kwargs)
        P.declare(self, self.PARAMETERS, read_only=('record', 'record_path', 'record_writer',
                                                    'record_include', 'record_exclude',
                                                    'config_file', 'foxglove_port',
                                                    'foxglove_host'))
        P.without_time_source(self)  # its times are the stamps of cm_pose (sim time)
        self._fit_report = None
        self._recorder = None
        self._writer = None
        self._gait = None
        self._gait_json = {}
        self._prediction = None
        self._validity = None
        self._unstable = False
        self._changed_at = -math.inf
        self._sim = {}
        self.rejected_poses = 0
        self.rejected_gait_parameters = 0
        self.rejected_diagnostics = 0
        self.failed_takes = collections.Counter()  # per topic, counted by runner.spin_once
        self._wire = wire.codec(self)
        self._reset()
        self._pub_avg = self.create_publisher(Float64, 'monitor/average_velocity', qos.STATE)
        self._pub_period = self.create_publisher(Float64MultiArray, 'monitor/period', qos.STATE)
        self._pub_pred = self.create_publisher(Float64MultiArray, 'monitor/prediction',
                                               qos.STATE)
        self._pub_diag = self.create_publisher(DiagnosticArray, 'diagnostics', qos.STATE)
        P.install(self, self.PARAMETERS, self._validate, self._apply)
        self.create_subscription(PoseStamped, 'cm_pose', self._on_pose, qos.STATE,
                                 raw=self._wire.raw)
        self.create_subscription(String, 'gait/parameters', self._on_gait, qos.LATCHED)
        self.create_subscription(DiagnosticArray, 'diagnostics', self._on_diag, qos.STATE)
        if self._values['record'] or self._values['foxglove_port']:
            self._start_recorder()

    def _reset(self):
        self._t0 = None
        self._p0 = None
        self._t = None
        self._p = None
        self._yaw_prev = None
        self._yaw_u = 0.0
        # (t, x, y, unwrapped yaw) back to the newest pose at or before t - P
        self._poses = collections.deque()
        self._period_start = None  # start of the current consecutive period [s]
        self._last_avg_pub = -math.inf
        self.periods = []
        self.average_velocity = math.nan

    # parameters
    def _validate(self, values):
        P.coeffs_from(values)
        P.snake_from(values)
        P.gains_from(values)
        P.patterns_from(values, 'record_include')
        P.patterns_from(values, 'record_exclude')

    def _apply(self, values):
        self._values = dict(values)
        if values['coefficients_source'] == 'fit' and values['model'] == 'complex':
            snake = P.snake_from(values)
            self._coeffs, self._fit_report = fitted_coefficients(snake, P.gains_from(values))
            self.get_logger().info(
                f'c1..c4 fitted to the complex model ({snake.n_links} links, {snake.friction}):'
                f' c2/c1 = {self._fit_report["c2_over_c1"]:.6g}, c4/c3 = '
                f'{self._fit_report["c4_over_c3"]:.6g} (relative residual of the forward fit '
                f'{self._fit_report["forward_relative_residual"]:.2g})')
        else:
            self._coeffs, self._fit_report = P.coeffs_from(values), None
        self._update_prediction()

    def coefficients_label(self):
        """Where c1..c4 come from, for summaries: 'fitted' or 'given'."""
        return 'fitted' if self._fit_report is not None else 'given'

    def _metadata(self):
        text = ''
        path = self._values.get('config_file') or ''
        if path:
            try:
                with open(path, encoding='utf-8') as f:
                    text = f.read()
            except OSError as exc:
                self.get_logger().warning(f'record: cannot read config_file {path!r}: {exc}')
        params = {k: self._values[k] for k in self.PARAMETERS}
        return dict(config_yaml=text, config_file=path, parameters=json.dumps(params),
                    coefficients=json.dumps(self._coeffs.to_dict()),
                    coefficients_source=self.coefficients_label(),
                    coefficient_fit=json.dumps(self._fit_report),
                    node=self.get_fully_qualified_name())

    # recorder hook
    def _start_recorder(self):
        """Own a TopicRecorder (snake_ros.recording.ros_recorder) when it is available."""
        try:
            from ..recording.ros_recorder import TopicRecorder
            from ..recording.writer import default_file_name
            from ..recording.writer_process import open_bag_writer
        except ImportError as exc:
            self.get_logger().warning(f'record: recorder not available ({exc}); not recording')
            return
        path = self._values['record_path'] or default_file_name()
        try:
            # unique: a restarted monitor never writes over an earlier log (NAME_1.mcap, ...)
            if self._values['record']:
                self._writer = open_bag_writer(self._values['record_writer'], path,
                                               snake_ros_metadata=self._metadata(),
                                               unique=True)
            if self._values['foxglove_port']:
                from ..recording.foxglove_server import FoxgloveServer
                self._writer = FoxgloveServer(self._values['foxglove_host'],
                                              self._values['foxglove_port'], self._writer,
                                              logger=self.get_logger())
                self.get_logger().info(f'foxglove server on ws://{self._writer.host}:'
                                       f'{self._writer.port} (read-only)')
            self._recorder = TopicRecorder(
                self, self._writer, discover_period=0.1,
                include=P.patterns_from(self._values, 'record_include'),
                exclude=P.patterns_from(self._values, 'record_exclude'))
        except Exception as exc:  # noqa: BLE001 - recording must not stop the monitor
            self.get_logger().error(f'record: cannot record to {path!r} or serve: {exc}')
            self._recorder = None
            return
        if self._values['record']:
            self.get_logger().info(f'recording to {self._writer.path}')

    def _stop_recorder(self):
        for obj in (self._recorder, self._writer):
            close = getattr(obj, 'close', None)
            if close is not None:
                try:
                    close()
                except Exception as exc:  # noqa: BLE001
                    self.get_logger().error(f'record: closing failed: {exc}')
        self._recorder = self._writer = None

    # inputs
    def _on_gait(self, msg):
        try:
            data = convert.json_from_msg(msg)
            gait = GaitParams(alpha=float(data['amplitude']), omega=float(data['frequency']),
                              delta=float(data['phase_shift']), phi0=float(data['offset']))
            n = _count(data.get('n_links', self._values['n_links']), 'n_links')
            spec = P.SPECS['n_links']
            if not spec.low <= n <= spec.high:
                raise ValueError(f'n_links {n} outside [{spec.low:g}, {spec.high:g}]')
            _count(data.get('rejected', 0), 'rejected')
            changed_at = float(data.get('changed_at', self._t or 0.0))
            if not math.isfinite(changed_at):
                raise ValueError('changed_at is not finite')
        except (convert.ConversionError, KeyError, TypeError, ValueError) as exc:
            self.rejected_gait_parameters += 1
            self.get_logger().warning(f'ignored gait/parameters: {exc} '
                                      f'({self.rejected_gait_parameters} so far)',
                                      throttle_duration_sec=5.0)
            return
        if self._gait is not None and gait != self._gait:
            self._changed_at = changed_at
        self._gait = gait
        self._gait_json = data
        self._update_prediction()

    def _on_diag(self, msg):
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if 'rejected_commands' not in values:
                continue
            try:
                for key in ('rejected_commands', 'command_timeouts'):
                    _count(values.get(key, '0'), key)
            except ValueError as exc:
                self.rejected_diagnostics += 1
                self.get_logger().warning(f'ignored a diagnostics status {status.name!r}: {exc} '
                                          f'({self.rejected_diagnostics} so far)',
                                          throttle_duration_sec=5.0)
                continue
            self._sim = values

    def _n_links(self):
        return _count(self._gait_json.get('n_links', self._values['n_links']), 'n_links')

    def _update_prediction(self):
        if self._gait is None:
            return
        n = self._n_links()
        fit = self._fit_report
        self._validity = validity_statement(
            fit.get('validity') if fit else None, self._gait,
            'c1..c4 given, not fitted to this robot' if fit is None else
            'the fit report has no range')
        try:
            pred = predict(n, self._gait, self._coeffs, self._values['mass'])
            self._prediction = pred
            self._unstable = False
            data = [pred.v_t, pred.v_n, pred.v_theta, 1.0]
        except UnstablePrediction as exc:
            self._prediction = None
            if not self._unstable:
                self.get_logger().warning(f'no prediction: {exc}')
            self._unstable = True
            data = [math.nan, math.nan, math.nan, 0.0]
        self._pub_pred.publish(convert.float_array_msg(data))

    def _on_pose(self, msg):
        try:
            ns, x, y, q = self._wire.pose_from(msg)
            t = convert.ns_to_sec(ns)
            p = (x, y)  # floats: numpy on two numbers costs more than the arithmetic
            yaw = convert.yaw_of(*q)
            if not (math.isfinite(t) and math.isfinite(x) and math.isfinite(y)
                    and math.isfinite(yaw)):
                raise convert.ConversionError('not finite')
        except convert.ConversionError as exc:
            self.rejected_poses += 1
            self.get_logger().warning(f'rejected a cm_pose ({exc}; {self.rejected_poses} so '
                                      'far)', throttle_duration_sec=5.0)
            return
        if self._t is not None and t < self._t:
            self.get_logger().info('time went back: a new run, measurements restarted',
                                   throttle_duration_sec=5.0)
            self._reset()
        if self._t is not None and t == self._t:
            return  # a resent state
        if self._yaw_prev is None:
            self._yaw_u = yaw
        else:
            self._yaw_u += convert.wrap_angle(yaw - self._yaw_prev)
        self._yaw_prev = yaw
        self._t, self._p = t, p
        poses = self._poses
        poses.append((t, x, y, self._yaw_u))
        if self._t0 is None:
            self._t0, self._p0 = t, p
        else:
            self.average_velocity = (math.hypot(p[0] - self._p0[0], p[1] - self._p0[1])
                                     / (t - self._t0))
            if t - self._last_avg_pub >= self._values['publish_period']:
                self._last_avg_pub = t
                self._pub_avg.publish(Float64(data=self.average_velocity))
        if self._gait is None:
            while len(poses) > 1:  # no period to keep poses for
                poses.popleft()
            return
        period = gait_period(self._gait.omega)
        if self._period_start is None:
            self._period_start = t
        start = self._period_start
        if t >= start + period - 1e-9:
            if poses[0][0] <= start + 1e-9:  # else not kept (the period grew)
                self._close_period(start, start + period)
                start += period
            if poses[0][0] > start + 1e-9 or t >= start + period - 1e-9:
                start = t  # a gap of a period or more without poses: start afresh
            self._period_start = start
        horizon = t - period
        while len(poses) > 1 and poses[1][0] <= horizon:
            poses.popleft()

    def _pose_arrays(self):
        """Return the kept poses as sequences: t (k,), p (k, 2), unwrapped heading (k,)."""
        t, x, y, yaw = zip(*self._poses)
        return t, list(zip(x, y)), yaw

    def _close_period(self, start, end):
        t, p, yaw = self._pose_arrays()
        v_t, v_n, turn = window_average(t, p, yaw, start, end)
        period = gait_period(self._gait.omega)
        changed = self._changed_at > start - (self._values['gait_change_periods'] - 1) * period
        self.periods.append(dict(t_start=start, t_end=end, v_t=v_t, v_n=v_n, turn_rate=turn,
                                 gait_changed=changed))
        self._pub_period.publish(convert.float_array_msg([end, v_t, v_n, turn]))
        self._publish_diagnostics()

    def last_period(self):
        """
        Return the average over the last gait period [t - P, t] of the poses so far, or {}.

        :func:`snake_ros.core.periods.last_period_average` of the kept poses (``t_start``,
        ``t_end`` [s], ``v_t``, ``v_n`` [m/s], ``turn_rate`` [rad/s]) with
        ``gait_changed``: the gait changed within ``gait_change_periods`` periods of its
        end. Empty before a whole period or a gait.
        """
        if self._gait is None or len(self._poses) < 2:
            return {}
        t, p, yaw = self._pose_arrays()
        last = last_period_average(t, p, yaw, self._gait.omega)
        if last is None:
            return {}
        period = gait_period(self._gait.omega)
        last['gait_changed'] = bool(
            self._changed_at > last['t_end'] - self._values['gait_change_periods'] * period)
        return last

    def summary(self):
        """Measured vs predicted, as a plain dict (units: s, m/s, rad/s)."""
        pred = self._prediction
        last = self.last_period()
        dur = (self._t - self._t0) if self._t0 is not None else 0.0
        return dict(
            duration=dur, average_velocity=self.average_velocity,
            final_cm=None if self._p is None else [float(v) for v in self._p],
            predicted_v_t=pred.v_t if pred else math.nan,
            predicted_v_n=pred.v_n if pred else math.nan,
            predicted_v_theta=pred.v_theta if pred else math.nan,
            prediction_valid=pred is not None,
            prediction_range=dict(self._validity) if self._validity else None,
            coefficients_source=self.coefficients_label(),
            coefficients=self._coeffs.to_dict(),
            periods=len(self.periods), last_period=last,
            gait_changed_recently=bool(last.get('gait_changed', False)),
            rejected_gait_inputs=_count(self._gait_json.get('rejected', 0), 'rejected'),
            rejected_poses=self.rejected_poses,
            rejected_gait_parameters=self.rejected_gait_parameters,
            rejected_diagnostics=self.rejected_diagnostics,
            failed_takes=dict(self.failed_takes),
            rejected_commands=_count(self._sim.get('rejected_commands', 0), 'rejected_commands'),
            command_timeouts=_count(self._sim.get('command_timeouts', 0), 'command_timeouts'))

    def _publish_diagnostics(self):
        s = self.summary()
        last = s['last_period']
        unstable = self._unstable
        level = DiagnosticStatus.WARN if (unstable or s['gait_changed_recently']) else \
            DiagnosticStatus.OK
        n = self._n_links()
        rng = s['prediction_range'] or {}
        values = dict(
            average_velocity=s['average_velocity'],
            period_t_start=last.get('t_start', math.nan),
            period_t_end=last.get('t_end', math.nan), period_v_t=last.get('v_t', math.nan),
            period_v_n=last.get('v_n', math.nan),
            period_turn_rate=last.get('turn_rate', math.nan),
            predicted_v_t=s['predicted_v_t'], predicted_v_n=s['predicted_v_n'],
            predicted_v_theta=s['predicted_v_theta'], prediction_valid=s['prediction_valid'],
            prediction_range_status=rng.get('status', 'unknown'),
            prediction_range_alpha_max=(math.nan if rng.get('alpha_max') is None
                                        else rng['alpha_max']),
            prediction_range=rng.get('text', ''),
            unstable_prediction=unstable, phi0_threshold=phi0_threshold(n, self._coeffs),
            gait_changed_recently=s['gait_changed_recently'],
            coefficients_source=s['coefficients_source'],
            rejected_gait_inputs=s['rejected_gait_inputs'],
            rejected_commands=s['rejected_commands'], command_timeouts=s['command_timeouts'],
            rejected_poses=s['rejected_poses'],
            rejected_gait_parameters=s['rejected_gait_parameters'],
            rejected_diagnostics=s['rejected_diagnostics'],
            **failed_take_values(self.failed_takes))
        msg = DiagnosticArray()
        msg.header.stamp = convert.ns_to_stamp(convert.sec_to_ns(self._t or 0.0))
        msg.status = [convert.diagnostic_status(
            self.get_fully_qualified_name(), 'snake_ros/monitor', level[0],
            'prediction invalid (beyond the stability threshold)' if unstable else
            ('gait changed within the last period(s)' if s['gait_changed_recently'] else 'ok'),
            values)]
        self._pub_diag.publish(msg)

    def summary_line(self):
        """One line: measured vs predicted."""
        s = self.summary()
        return (f'summary: {s["duration"]:.4g} s, average velocity (30) '
                f'{s["average_velocity"]:.6g} m/s, predicted v_t (28) '
                f'{s["predicted_v_t"]:.6g} m/s ({s["coefficients_source"]} c1..c4'
                f'{"" if s["prediction_valid"] else ", invalid"}), {s["periods"]} periods, '
                f'rejected commands {s["rejected_commands"]}, rejected gait inputs '
                f'{s["rejected_gait_inputs"]}'
                + (f'; {s["prediction_range"]["text"]}' if s['prediction_range'] else ''))

    def on_exit(self):
        """Log the summary and close the recorder (called once at shutdown)."""
        self.get_logger().info(self.summary_line())
        self._stop_recorder()


def main(argv=None):
    """Console script ``monitor_node``."""
    return run(MonitorNode, argv)


if __name__ == '__main__':
    raise SystemExit(main())
