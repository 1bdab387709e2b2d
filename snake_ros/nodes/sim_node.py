"""
sim_node: the snake robot plant (complex (4) or simplified (7)) with a zero-order hold.

Lockstep (default): for each t_k = k dt the node publishes the state stamped
t_k (``model_state``, then the outputs it is due to send), then ``/clock``
t_k, waits for the ``joint_commands`` message stamped t_k, then integrates
[t_k, t_k+1) with that input held and publishes the state and ``/clock`` of
t_k+1 in the same order. The loop is as fast as the nodes allow and
deterministic: it reproduces
:func:`snake_ros.core.simulate.run_held`. A state without an answer is resent
every ``resend_period`` (wall) with a throttled warning, and the loop resumes
when a controller answers.

Realtime: a steady wall-clock timer steps every dt / ``real_time_factor`` with
the newest valid command; zero input (and a throttled warning) when that
command is older than ``command_timeout`` in sim time.

The outputs (joint_states, cm_pose, cm_velocity, link_poses) are built only when
they have a subscriber (match counts re-read every ``OUTPUT_RECHECK`` s of wall
time, at start and for the final state); on an intra-process bus an output whose
local subscribers all take bytes (a recorder's) is published serialised.

The node ignores ``use_sim_time``: it is the clock source; every stamp it
publishes is sim time. Without an intra-process bus it publishes and takes the
loop's messages serialised (:mod:`snake_ros.transport.wire`); the same messages on the
wire, without rclpy's conversion of message objects.
"""

import collections
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseArray, PoseStamped, TwistStamped
import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState

from . import parameters as P
from .intra_process import IntraProcessMixin
from .runner import failed_take_values, run
from ..core import kernels
from ..core.plant import Diverged, Plant
from ..transport import convert, encode, qos, wire

EXIT_DIVERGED = 2
OUTPUT_RECHECK = 0.2  # wall time [s] between two reads of the outputs' subscriber counts
# wall time [s] from cm_pose reaching start_subscribers to the first step: the other
# subscriptions a node made with its cm_pose one (a recorder's, to every topic) are matched
# asynchronously, and a volatile reader matched late misses t = 0
START_SETTLE = 0.2


class SimNode(IntraProcessMixin, Node):
    """The simulator node; see the module docstring and the README (ROS 2 nodes)."""

    NODE_NAME = 'sim_node'
    DESCRIPTION = 'Snake robot simulator (complex or simplified model, zero-order hold).'
    PARAMETERS = P.SNAKE_PARAMS + P.COEFF_PARAMS + (
        'model', 'mode', 'control_rate', 'duration', 'real_time_factor', 'command_timeout',
        'frame_id', 'output_rate', 'rtol', 'atol', 'start_subscribers', 'resend_period',
        'max_command')
    READ_ONLY = P.SNAKE_PARAMS + P.COEFF_PARAMS + ('model', 'mode', 'control_rate', 'rtol',
                                                   'atol')
    TOPICS = (
        ('pub', '/clock', 'rosgraph_msgs/Clock', 'sim time t_k (absolute topic)'),
        ('pub', 'model_state', 'sensor_msgs/JointState',
         'full plant state for the controller (names theta_i, p_x, p_y)'),
        ('pub', 'joint_states', 'sensor_msgs/JointState',
         'phi [rad], phidot [rad/s], effort = input applied over the last period [N m]'),
        ('pub', 'cm_pose', 'geometry_msgs/PoseStamped', 'CM [m], yaw = mean link angle'),
        ('pub', 'cm_velocity', 'geometry_msgs/TwistStamped',
         'CM velocity [m/s] (world frame), angular.z = turn rate [rad/s]'),
        ('pub', 'link_poses', 'geometry_msgs/PoseArray', 'link CMs [m] and angles'),
        ('pub', 'diagnostics', 'diagnostic_msgs/DiagnosticArray',
         'counters (failed_takes per topic too), 1 Hz'),
        ('sub', 'joint_commands', 'sensor_msgs/JointState',
         'effort = joint torques [N m] (forces [N]); stamp = the state it answers'),
    )

    def __init__(self, **kwargs):
        super().__init__(kwargs.pop('node_name', self.NODE_NAME), **kwargs)
        P.declare(self, self.PARAMETERS, read_only=self.READ_ONLY)
        P.without_time_source(self)  # the clock source must not follow its own /clock
        self.finished = False
        self.diverged = False
        self._plant = None
        self._step_timer = None
        self.counters = dict(steps=0, rejected_commands=0, stale_commands=0,
                             command_timeouts=0, resent_states=0)
        self.failed_takes = collections.Counter()  # per topic, counted by runner.spin_once
        self.tick_times = collections.deque(maxlen=1_000_000)
        P.install(self, self.PARAMETERS, self._validate, self._apply)

        self._wire = wire.codec(self)
        self._pub_clock = self.create_publisher(ClockMsg, '/clock', qos.CLOCK_PUBLISHER)
        self._pub_model = self.create_publisher(JointState, 'model_state', qos.STATE)
        self._pub_joints = self.create_publisher(JointState, 'joint_states', qos.STATE)
        self._pub_pose = self.create_publisher(PoseStamped, 'cm_pose', qos.STATE)
        self._pub_twist = self.create_publisher(TwistStamped, 'cm_velocity', qos.STATE)
        self._pub_links = self.create_publisher(PoseArray, 'link_poses', qos.STATE)
        self._pub_diag = self.create_publisher(DiagnosticArray, 'diagnostics', qos.STATE)
        self.create_subscription(JointState, 'joint_commands', self._on_command, qos.STATE,
                                 raw=self._wire.raw)

        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._started = False
        self._gate_since = None  # when cm_pose first had start_subscribers (monotonic)
        self._waiting = False
        self._wait_since = 0.0
        self._last_send = 0.0
        self._last_diag = 0.0
        self._latest = None  # (stamp ns, u) of the newest valid command (realtime)
        self._listened_at = -float('inf')
        self._wall_first = None  # steady time of the first step [s]
        self._wall_end = None
        self._listeners = (True, True, True, True)
        self._output_codecs = (self._wire,) * 4
        self._fused = False  # the outputs go as bytes from compiled passes (_listened)
        self._encoder = None
        if self._model == 'complex':  # compile its kernel now (1 s uncached), not in a step
            self._complex_outputs().encode(0, self._x, self._u_applied)
        # the plant's first step costs some 7 ms of CPU (numba's first calls) against
        # 0.1-0.3 ms after: three periods at 500 Hz, the first step's late tick; take it now
        nfev = self._plant.nfev
        self._plant.step(self._x.copy(), np.zeros(self._nj), self._dt)
        self._plant.nfev = nfev
        self._watchdog = self.create_timer(0.02, self._on_watchdog, clock=self._steady)
        self.get_logger().info(
            f'{self._model} model, N = {self._snake.n_links}, {self._snake.friction} friction, '
            f'{self._mode} at {1.0 / self._dt:g} Hz'
            + (f' for {self._duration:g} s' if self._duration > 0 else ''))

    # parameters
    def _validate(self, values):
        P.snake_from(values)
        P.coeffs_from(values)

    def _apply(self, values):
        if self._plant is None:
            self._snake = P.snake_from(values)
            self._model = values['model']
            self._mode = values['mode']
            self._dt = 1.0 / values['control_rate']
            self._plant = Plant(self._snake, model=self._model, coeffs=P.coeffs_from(values),
                                rtol=values['rtol'], atol=values['atol'])
            self._nj = self._snake.n_links - 1
            self._k = 0
            self._x = self._plant.initial_state()
            self._u_applied = np.zeros(self._nj)
            self._last_good = np.zeros(self._nj)
        self._duration = values['duration']
        self._steps_total = int(round(self._duration / self._dt)) if self._duration > 0 else 0
        self._rtf = values['real_time_factor']
        self._timeout_ns = convert.sec_to_ns(values['command_timeout'])
        self._frame = values['frame_id']
        rate = values['output_rate']
        self._output_every = max(1, int(round(1.0 / (rate * self._dt)))) if rate > 0 else 1
        self._start_subs = values['start_subscribers']
        self._resend = values['resend_period']
        self._max_command = values['max_command']
        if self._step_timer is not None and not self.finished:
            self.destroy_timer(self._step_timer)
            self._step_timer = self.create_timer(self._dt / self._rtf, self._on_tick,
                                                 clock=self._steady)

    # time
    def _t(self, k):
        return k * self._dt

    def _ns(self, k):
        return int(round(k * self._dt * 1e9))

    @property
    def t(self):
        """Current sim time t_k [s]."""
        return self._t(self._k)

    @property
    def state(self):
        """Current plant state x(t_k) (a copy)."""
        return self._x.copy()

    @property
    def snake(self):
        """The robot parameters in use (SnakeParams)."""
        return self._snake

    # publishing
    def _publish_clock(self, k):
        self._pub_clock.publish(self._wire.clock(self._ns(k)))

    def _publish_state(self, outputs=None):
        ns = self._ns(self._k)
        out = self._wire
        self._pub_model.publish(out.model_state(ns, self._x, self._model, self._snake.n_links,
                                                self._frame))
        final = outputs is True
        if outputs is None:
            outputs = self._k % self._output_every == 0
        if outputs:
            joints, pose, twist, links = self._listened(force=final)
        if outputs and pose and not (joints or twist or links) and self._model == 'complex':
            # only cm_pose is listened to (the bringup without recording): CM and mean heading
            self._publish_pose(ns, self._output_codecs[1])
        elif outputs and self._fused:
            # the outputs as bytes from two compiled passes (encode.ComplexOutputs); cm_pose as
            # an object if a node of this process takes it so
            pubs = (self._pub_joints, self._pub_pose, self._pub_twist, self._pub_links)
            pose_form = self._output_codecs[1]
            encoded = self._complex_outputs().encode(ns, self._x, self._u_applied)
            for listened, pub, data in zip(self._listeners, pubs, encoded):
                if listened and (pub is not self._pub_pose or pose_form.raw):
                    pub.publish(data)
                elif listened:
                    self._publish_pose(ns, pose_form)
        elif outputs and (joints or pose or twist or links):
            m = self._plant.measure(self._x)
            forms = self._output_codecs
            if joints:
                self._pub_joints.publish(forms[0].joint_state(ns, m['phi'], m['phidot'],
                                                              self._u_applied))
            if pose:
                self._pub_pose.publish(forms[1].pose(ns, self._frame, m['cm'][0], m['cm'][1],
                                                     m['heading']))
            if twist:
                self._pub_twist.publish(forms[2].twist(
                    ns, self._frame, m['cm_velocity'][0], m['cm_velocity'][1], m['turn_rate']))
            if links:
                yaws = m.get('theta', np.full(self._snake.n_links, m['heading']))
                self._pub_links.publish(forms[3].pose_array(ns, self._frame,
                                                            m['link_positions'], yaws))
        self._publish_clock(self._k)
        self._last_send = time.monotonic()

    def _publish_pose(self, ns, form):
        """Publish cm_pose from the state: CM (x[N], x[N+1]) and mean heading, as Plant.measure."""
        n = self._snake.n_links
        x = self._x
        self._pub_pose.publish(form.pose(ns, self._frame, x[n], x[n + 1],
                                         kernels.mean_heading(x, n)))

    def _listened(self, force=False):
        """
        Return which outputs have subscribers: (joint_states, cm_pose, cm_velocity, link_poses).

        Read from the middleware's match counts (every subscriber, in this process or
        another) every ``OUTPUT_RECHECK`` s of wall time, or now with ``force``; an output
        nobody listens to is not built.
        """
        now = time.monotonic()
        if force or now - self._listened_at >= OUTPUT_RECHECK:
            self._listened_at = now
            pubs = (self._pub_joints, self._pub_pose, self._pub_twist, self._pub_links)
            self._listeners = tuple(pub.get_subscription_count() > 0 for pub in pubs)
            self._output_codecs = tuple(wire.codec_for(pub, self._wire) for pub in pubs)
            self._fused = (self._model == 'complex' and any(self._listeners)
                           and all(c.raw for i, c in enumerate(self._output_codecs) if i != 1))
        return self._listeners

    def _complex_outputs(self):
        """Return the encode.ComplexOutputs of this robot and the current frame_id."""
        if self._encoder is None or self._encoder.frame_id != self._frame:
            self._encoder = encode.ComplexOutputs(self._snake.n_links, self._snake.half_length,
                                                  self._frame)
        return self._encoder

    def _publish_diagnostics(self):
        level = DiagnosticStatus.ERROR if self.diverged else DiagnosticStatus.OK
        values = dict(self.counters, t=f'{self.t:.6f}', mode=self._mode, model=self._model,
                      diverged=self.diverged, finished=self.finished,
                      **failed_take_values(self.failed_takes))
        msg = DiagnosticArray()
        msg.header.stamp = convert.ns_to_stamp(self._ns(self._k))
        msg.status = [convert.diagnostic_status(
            self.get_fully_qualified_name(), 'snake_ros/sim', level[0],
            'diverged' if self.diverged else ('finished' if self.finished else 'running'),
            values)]
        self._pub_diag.publish(msg)

    # stepping
    def _start(self):
        self._started = True
        self._listened(force=True)
        self._publish_state()
        if self._mode == 'lockstep':
            self._waiting = True
            self._wait_since = time.monotonic()
        else:
            self._step_timer = self.create_timer(self._dt / self._rtf, self._on_tick,
                                                 clock=self._steady)

    def _advance(self, u):
        """Integrate [t_k, t_k+1) with ``u`` held; publish the new state."""
        self._waiting = False
        k = self._k
        if self._wall_first is None:
            self._wall_first = time.monotonic()
        try:
            x = self._plant.step(self._x, u, self._dt, t=self._t(k))
        except Diverged as exc:
            self.get_logger().error(f'diverged at t = {self._t(k):.6g} s: {exc}; '
                                    'integration stopped')
            self.diverged = True
            self._publish_state(outputs=True)
            self._finish()
            return
        self._x = x
        self._u_applied = np.array(u, float)
        self._k = k + 1
        self.counters['steps'] = self._k
        if self._steps_total and self._k >= self._steps_total:
            self._publish_state(outputs=True)
            self._finish()
            return
        self._publish_state()
        if self._mode == 'lockstep':
            self._waiting = True
            self._wait_since = time.monotonic()

    def _finish(self):
        self.finished = True
        self._waiting = False
        if self._step_timer is not None:
            self._step_timer.cancel()
        self._wall_end = time.monotonic()
        self._publish_diagnostics()
        c = self.counters
        speed = (f', {self.wall_time:.4g} s wall from the first step '
                 f'({self.real_time_factor:.3g}x real time)') if self.wall_time else ''
        self.get_logger().info(
            f'stopped at t = {self.t:.6g} s after {c["steps"]} steps{speed}: '
            f'CM ({self._x[self._snake.n_links]:.6g}, {self._x[self._snake.n_links + 1]:.6g})'
            f' m, rejected commands {c["rejected_commands"]}, '
            f'command timeouts {c["command_timeouts"]}, resent states {c["resent_states"]}, '
            f'stale commands {c["stale_commands"]}')

    def _accept(self, msg):
        """Return the command's input, or None (counted, throttled warning) if invalid."""
        try:
            stamp, u = self._wire.command_from(msg, self._nj)
            peak = max(map(abs, u.tolist()), default=0.0)  # u is finite here
            if peak > self._max_command:
                raise convert.ConversionError(
                    f'|input| {peak:.3g} exceeds max_command {self._max_command:g}')
        except convert.ConversionError as exc:
            self._reject(exc)
            return None, None
        self._last_good = u
        return stamp, u

    def _reject(self, exc):
        self.counters['rejected_commands'] += 1
        self.get_logger().warning(
            f'rejected command ({exc}); using the last good one '
            f'({self.counters["rejected_commands"]} rejected so far)',
            throttle_duration_sec=2.0)

    def _on_command(self, msg):
        if self.finished:
            return
        if self._mode == 'lockstep':
            try:
                stamp = self._wire.stamp_ns(msg)
            except convert.ConversionError as exc:  # no stamp: it cannot answer the state
                self._reject(exc)
                return
            if not self._waiting or stamp != self._ns(self._k):
                self.counters['stale_commands'] += 1
                return
            _, u = self._accept(msg)
            self._advance(self._last_good if u is None else u)
        else:
            stamp, u = self._accept(msg)
            if u is not None and (self._latest is None or stamp >= self._latest[0]):
                self._latest = (stamp, u)

    def _on_tick(self):
        if self.finished:
            return
        self.tick_times.append(time.perf_counter())
        now_ns = self._ns(self._k)
        if self._latest is None or now_ns - self._latest[0] > self._timeout_ns:
            u = np.zeros(self._nj)
            self.counters['command_timeouts'] += 1
            if self._k > 0:
                self.get_logger().warning(
                    f'no command newer than {self._timeout_ns * 1e-9:g} s at t = {self.t:.4f} '
                    's: zero input', throttle_duration_sec=2.0)
        else:
            u = self._latest[1]
        self._advance(u)

    def _on_watchdog(self):
        now = time.monotonic()
        if not self._started:
            if self._mode == 'realtime' or self._start_subs == 0:
                self._start()
            elif self._pub_pose.get_subscription_count() < self._start_subs:
                self._gate_since = None
            elif self._gate_since is None:
                self._gate_since = now
            elif now - self._gate_since >= START_SETTLE:
                self._start()
            return
        if self._waiting and not self.finished and now - self._last_send >= self._resend:
            self.counters['resent_states'] += 1
            self._publish_state(outputs=False)
            if now - self._wait_since > 1.0:
                self.get_logger().warning(
                    f'lockstep: waiting {now - self._wait_since:.1f} s for the command of '
                    f't = {self.t:.4f} s (is controller_node running?)',
                    throttle_duration_sec=5.0)
        if now - self._last_diag >= 1.0:
            self._last_diag = now
            self._publish_diagnostics()

    @property
    def wall_time(self):
        """Wall time [s] from the first step to the end (so far), or 0.0 before it."""
        if self._wall_first is None:
            return 0.0
        return (self._wall_end or time.monotonic()) - self._wall_first

    @property
    def real_time_factor(self):
        """Sim time over wall time since the first step (nan before it)."""
        wall = self.wall_time
        return self.t / wall if wall > 0 else float('nan')

    def exit_code(self):
        """0, or 2 if the plant diverged."""
        return EXIT_DIVERGED if self.diverged else 0

    def step_intervals(self):
        """Wall intervals between realtime steps [s]."""
        t = np.asarray(self.tick_times)
        return np.diff(t)


def main(argv=None):
    """Console script ``sim_node``."""
    return run(SimNode, argv)


if __name__ == '__main__':
    raise SystemExit(main())
