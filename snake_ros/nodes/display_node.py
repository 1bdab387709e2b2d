"""
display_node: markers and odometry of the snake for RViz and Foxglove, at a display rate.

It takes ``model_state`` (the full plant state the simulator publishes every period
for the controller: no output of the simulator is built for it) and keeps only the
newest one; when the state's stamp has advanced by 1 / ``display_rate`` of sim time
since the last display (and 1 / ``max_display_wall_rate`` of wall time: a lockstep
run at many times real time is not drawn more often than a screen shows), it
computes the links, CM, heading and CM velocity with
:meth:`snake_ros.core.plant.Plant.measure` (what ``link_poses``, ``cm_pose`` and
``cm_velocity`` hold) and publishes ``markers`` (in ``frame_id``, the frame of
``cm_pose``) and ``odom`` (``odom_frame`` -> ``base_frame``)
(:mod:`snake_ros.transport.display`: frames, marker namespaces). ``model_state``
is subscribed best effort, keep last 1: the display never holds the lockstep back
(a reliable reader that lags costs its writer resends). On the middleware with a
wall-rate limit the newest state is polled at ``max_display_wall_rate`` and the
states in between wake nothing (:meth:`DisplayNode._take_states`); on the
intra-process bus or with no limit (0) every state is taken and only its stamp read
until a display is due. On the middleware ``markers`` and ``odom``
go out serialised (:func:`snake_ros.transport.encode.robot_markers`, the trail held
in one array: 39-44 us a MarkerArray of N = 10 with a trail of 100-2000 points,
against 0.65-1.8 ms built as objects and serialised by rclpy; in a realtime run at
500 Hz in one process that was the steps' late tail, docs/benchmarks.md). The path drawn is the
one guidance follows: ``guidance/path`` (nav_msgs/Path, latched, published by
``guidance_node`` only when it accepts a path, so that a path guidance rejected
is never drawn); an empty one removes the drawn path. A path with NaN, a single
pose or a frame other than ``frame_id`` (the simulator's, of ``cm_pose``) or
``odom_frame`` is rejected with a warning, the previous path kept. A stamp going
back (a new run) clears the trail.
"""

import math
import time

from nav_msgs.msg import Odometry, Path
from rclpy.clock import Clock, ClockType
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray

from . import parameters as P
from .intra_process import IntraProcessMixin
from .runner import run
from ..core.plant import Plant
from ..transport import convert, display, qos, wire

# newest state only, lossy: a display reader must never slow its writer
DISPLAY_INPUT = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                           reliability=ReliabilityPolicy.BEST_EFFORT,
                           durability=DurabilityPolicy.VOLATILE)


class DisplayNode(IntraProcessMixin, Node):
    """The display node; see the module docstring and docs/nodes.md."""

    NODE_NAME = 'display_node'
    DESCRIPTION = 'Markers (links, head, CM trail, path) and odometry of the snake.'
    PARAMETERS = P.SNAKE_PARAMS + ('model', 'frame_id', 'display_rate', 'max_display_wall_rate',
                                   'trail_length', 'odom_frame', 'base_frame')
    TOPICS = (
        ('sub', 'model_state', 'sensor_msgs/JointState',
         'the plant state (best effort, newest only)'),
        ('sub', 'guidance/path', 'nav_msgs/Path',
         'latched: the path guidance follows, drawn (empty: none)'),
        ('pub', 'markers', 'visualization_msgs/MarkerArray',
         'links (length L), head, CM trail, path'),
        ('pub', 'odom', 'nav_msgs/Odometry',
         'CM pose in odom_frame, twist in base_frame (the CM frame)'),
    )

    def __init__(self, **kwargs):
        super().__init__(kwargs.pop('node_name', self.NODE_NAME), **kwargs)
        P.declare(self, self.PARAMETERS, read_only=P.SNAKE_PARAMS + ('model',))
        P.without_time_source(self)  # its times are the stamps of model_state
        self._wire = wire.codec(self)
        self._next = -math.inf
        self._next_wall = -math.inf
        self._last = None
        self._path = None
        self.rejected = 0
        self.published = 0
        self.last_stamp = None  # ns of the newest model_state taken
        self.taken = 0  # model_state messages taken (polled: one a poll at most)
        self._pub_markers = self.create_publisher(MarkerArray, 'markers', qos.STATE)
        self._pub_odom = self.create_publisher(Odometry, 'odom', qos.STATE)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._taking = None  # how states are taken: ('each', subscription) or ('poll', ...)
        P.install(self, self.PARAMETERS, self._validate, self._apply)
        self._take_states()
        self.create_subscription(Path, 'guidance/path', self._on_path, qos.LATCHED)

    def _validate(self, values):
        P.snake_from(values)

    def _apply(self, values):
        snake = P.snake_from(values)
        self._values = dict(values)
        self._plant = Plant(snake, values['model'])
        self._period_ns = int(round(1e9 / values['display_rate']))
        wall = values['max_display_wall_rate']
        self._wall_period = 1.0 / wall if wall > 0 else 0.0
        trail = self._trail.xyz() if hasattr(self, '_trail') else ()
        self._trail = display.Trail(values['trail_length'], trail)
        if getattr(self, '_taking', None) is not None:
            self._take_states()

    # taking model_state
    def _take_states(self):
        """
        Subscribe to ``model_state`` as the wall rate and the transport ask (again if changed).

        On the middleware with ``max_display_wall_rate`` > 0 the states are polled:
        the subscription (best effort, keep last 1) is on a reader node of its own
        (``_<name>_states``, hidden, its own global arguments off: it subscribes the
        display's resolved ``model_state``) that no executor waits for, and a steady
        timer at ``max_display_wall_rate`` spins it once without waiting, which takes
        the newest state (:meth:`_on_polled`), so that the states in between wake
        nothing here. Measured fed alone at 1000 states/s: 90-130 us of the process's
        CPU a state when each one woke it, 60-70 us polled, 23-33 us the middleware's
        delivery to a reader nothing spins (docs/benchmarks.md). On the intra-process
        bus, where a state costs one call, or without a wall-rate limit, every state
        is taken (:meth:`_on_state`).
        """
        poll = self.intra_process_bus is None and self._wall_period > 0
        want = ('poll', self._wall_period) if poll else ('each', None)
        if self._taking is not None and self._taking[:2] == want:
            return
        self._stop_taking()
        if not poll:
            sub = self.create_subscription(JointState, 'model_state', self._on_state,
                                           DISPLAY_INPUT, raw=self._wire.raw)
            self._taking = want + (sub,)
            return
        reader = Node(f'_{self.get_name()}_states', namespace=self.get_namespace(),
                      context=self.context, use_global_arguments=False, enable_rosout=False,
                      start_parameter_services=False)
        reader.create_subscription(JointState, self.resolve_topic_name('model_state'),
                                   self._on_polled, DISPLAY_INPUT, raw=self._wire.raw)
        executor = SingleThreadedExecutor(context=self.context)
        executor.add_node(reader)
        timer = self.create_timer(self._wall_period, lambda: executor.spin_once(timeout_sec=0),
                                  clock=self._steady)
        self._taking = want + ((reader, executor, timer),)

    def _stop_taking(self):
        if self._taking is None:
            return
        kind, _, held = self._taking
        self._taking = None
        if kind == 'each':
            self.destroy_subscription(held)
            return
        reader, executor, timer = held
        self.destroy_timer(timer)
        executor.remove_node(reader)
        executor.shutdown(timeout_sec=0.0)
        reader.destroy_node()

    def destroy_node(self):
        """As rclpy's, after the reader node of polled states (if any)."""
        self._stop_taking()
        return super().destroy_node()

    def _on_path(self, msg):
        try:
            frames = {msg.header.frame_id} | {p.header.frame_id for p in msg.poses}
            frames.discard('')
            if frames - {self._values['frame_id'], self._values['odom_frame']}:
                raise ValueError(f'frame {sorted(frames)} is neither frame_id nor odom_frame')
            points = [(p.pose.position.x, p.pose.position.y) for p in msg.poses]
            if len(points) == 1:
                raise ValueError('1 pose, a path needs two or more')
            if not all(math.isfinite(v) for xy in points for v in xy):
                raise ValueError('not finite')
        except ValueError as exc:
            self.rejected += 1
            self.get_logger().warning(f'rejected a path ({exc}); the previous one is kept')
            return
        self._path = points or None  # empty: guidance has no path
        if self._last is not None:
            self._publish(*self._last)

    def _stamp(self, msg):
        """Return the stamp [ns] of a state (a new run if it went back), None if unreadable."""
        try:
            ns = self._wire.stamp_ns(msg)
        except convert.ConversionError:
            self._reject('bad stamp')
            return None
        self.last_stamp = ns
        self.taken += 1
        if self._last is not None and ns < self._last[0]:
            self._trail.clear()  # a new run
            self._next = -math.inf
        return ns

    def _on_state(self, msg):
        """Take every state: displayed when due in sim time and in wall time."""
        ns = self._stamp(msg)
        if ns is None or ns < self._next:
            return  # between two displays: nothing but the stamp is read
        now = time.monotonic()
        if now < self._next_wall:
            return  # a fast lockstep run: no more displays than a screen shows
        self._next_wall = now + self._wall_period
        self._display(msg, ns)

    def _on_polled(self, msg):
        """Take the newest state at a poll (the poll rate is the wall-rate limit)."""
        ns = self._stamp(msg)
        if ns is not None and ns >= self._next:
            self._display(msg, ns)

    def _display(self, msg, ns):
        try:
            ns, x = self._wire.model_state_from(msg)
            if x.size != self._plant.state_size:
                raise convert.ConversionError(f'state has {x.size} entries, not '
                                              f'{self._plant.state_size}')
            m = self._plant.measure(x)
        except (convert.ConversionError, ValueError) as exc:
            return self._reject(str(exc))
        # the next display is due one period after this one was (display_rate on average
        # when polled, whatever the phase of the polls), or one period after this state
        # when that was more than a period late (a run faster than the displays)
        due = self._next + self._period_ns
        self._next = due if due > ns else ns + self._period_ns
        self._trail.append(m['cm'])
        self._publish(ns, m)

    def _reject(self, reason):
        self.rejected += 1
        self.get_logger().warning(f'rejected a model_state ({reason})', throttle_duration_sec=5.0)

    def _publish(self, ns, m):
        self._last = (ns, m)
        stamp = convert.ns_to_stamp(ns)
        header = Header(stamp=stamp, frame_id=self._values['frame_id'])
        thetas = m.get('theta')
        if thetas is None:  # simplified model: the display layout, every link along theta
            thetas = [m['heading']] * len(m['link_positions'])
        self._pub_markers.publish(self._wire.robot_markers(
            header, m['link_positions'], thetas, self._values['link_length'], self._trail,
            self._path))
        odom = Header(stamp=stamp, frame_id=self._values['odom_frame'])
        self._pub_odom.publish(self._wire.odometry(odom, self._values['base_frame'], m['cm'],
                                                   m['heading'], m['cm_velocity'],
                                                   m['turn_rate']))
        self.published += 1


def main(argv=None):
    """Console script ``display_node``."""
    return run(DisplayNode, argv)


if __name__ == '__main__':
    raise SystemExit(main())
