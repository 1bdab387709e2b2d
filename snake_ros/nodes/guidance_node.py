"""
guidance_node: line-of-sight path following on top of the gait's heading controller.

For every ``cm_pose`` (stamp t_k) the node runs the LOS guidance of
:mod:`snake_ros.core.guidance` on the active path: theta_ref = gamma_k -
atan(e / Delta) on the active segment k (its angle gamma_k, the signed
cross-track error e, > 0 left of the path, Delta = ``lookahead_distance``), the
next segment once the CM is within ``acceptance_radius`` of the segment's end
or past the normal there, done at the end of the last one (it then keeps
steering along the last segment's line). It publishes theta_ref on
``gait/heading`` (for the gait in heading mode) and, stamped t_k, on
``guidance/target`` (the look-ahead point, orientation theta_ref: what the gait
waits for with ``heading_sync``, so that a lockstep run is deterministic), e on
``guidance/cross_track_error``, and the latched JSON ``guidance/status``
(segment, e, along-track progress, done, the last rejection) every
``status_period`` of sim time and at every change. Without a path it answers
each pose with theta_ref = the measured heading (phi0 = 0: straight on).
The path it follows is the latched ``guidance/path`` (``nav_msgs/Path`` in
``frame_id``, stamped with the last ``cm_pose`` taken, 0 before the first; an
empty path while there is none), published at start and whenever a path is
accepted (or ``frame_id`` changes): what the display draws.

The path is ``waypoints`` at start (``'X1,Y1 X2,Y2 ...'``) or a ``path``
message (``nav_msgs/Path`` in ``frame_id``, the frame of ``cm_pose``); a new one
replaces it at once, from its first segment. A path with fewer than two poses,
a non-finite coordinate, a zero-length segment or another frame is rejected:
one warning, the reason in the status, the previous path kept (``guidance/path``
unchanged). A ``cm_pose``
that is not finite or in another frame is rejected the same way and answered
with the previous theta_ref (the gait's tick goes on).

The node keeps no time source (``use_sim_time`` false): its time is the stamp
of the poses it takes.
"""

import math
import struct

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path as PathMsg
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64, String

from . import parameters as P
from .intra_process import IntraProcessMixin
from .runner import run
from ..core.guidance import (GuidanceParams, LOSGuidance, parse_waypoints, Path, path_to_text,
                             PathError)
from ..transport import convert, messages, qos, wire

_CDR_LE = b'\x00\x01'


def path_from_msg(msg, frame_id):
    """
    Return the :class:`~snake_ros.core.guidance.Path` of a ``nav_msgs/Path`` in ``frame_id``.

    Raises
    ------
    PathError
        Another frame (of the path or of one of its poses, unless empty), fewer
        than two poses, a non-finite coordinate, a zero-length segment.

    """
    if msg.header.frame_id != frame_id:
        raise PathError(f'path frame_id {msg.header.frame_id!r} is not {frame_id!r} '
                        '(the frame of cm_pose)')
    for i, pose in enumerate(msg.poses):
        if pose.header.frame_id not in ('', frame_id):
            raise PathError(f'path pose {i} has frame_id {pose.header.frame_id!r}, not '
                            f'{frame_id!r}')
    return Path.from_points([(p.pose.position.x, p.pose.position.y) for p in msg.poses])


class GuidanceNode(IntraProcessMixin, Node):
    """The LOS guidance node; see the module docstring and docs/guidance.md."""

    NODE_NAME = 'guidance_node'
    DESCRIPTION = 'LOS path following: heading reference for the gait in heading mode.'
    PARAMETERS = ('lookahead_distance', 'acceptance_radius', 'waypoints', 'frame_id',
                  'status_period')
    TOPICS = (
        ('sub', 'path', 'nav_msgs/Path',
         'waypoints (x, y) [m] in frame_id; replaces the path at once'),
        ('sub', 'cm_pose', 'geometry_msgs/PoseStamped', 'CM [m] and heading [rad]'),
        ('pub', 'gait/heading', 'std_msgs/Float64', 'heading reference theta_ref [rad]'),
        ('pub', 'guidance/target', 'geometry_msgs/PoseStamped',
         'latched: the look-ahead point [m], orientation theta_ref; stamp = the cm_pose'),
        ('pub', 'guidance/cross_track_error', 'std_msgs/Float64',
         'signed cross-track error e [m], > 0 left of the path'),
        ('pub', 'guidance/status', 'std_msgs/String',
         'latched JSON: segment, cross_track_error [m], progress [m], done, rejection'),
        ('pub', 'guidance/path', 'nav_msgs/Path',
         'latched: the path followed, in frame_id (empty: none); a rejected path leaves it'),
    )

    def __init__(self, **kwargs):
        super().__init__(kwargs.pop('node_name', self.NODE_NAME), **kwargs)
        P.declare(self, self.PARAMETERS)
        P.without_time_source(self)  # its times are the stamps of cm_pose
        self.rejected = 0
        self.rejection = None
        self.guidance = None
        self.output = None
        self._source = None
        self._path_text = None
        self._waypoints = ''
        self._last_ref = None
        self._t = None
        self._ns = 0  # stamp of the last cm_pose taken [ns]
        self._last_status = -math.inf
        self._wire = wire.codec(self)
        self._pub_heading = self.create_publisher(Float64, 'gait/heading', qos.COMMAND)
        self._pub_target = self.create_publisher(PoseStamped, 'guidance/target', qos.LATCHED)
        self._pub_error = self.create_publisher(Float64, 'guidance/cross_track_error',
                                                qos.STATE)
        self._pub_status = self.create_publisher(String, 'guidance/status', qos.LATCHED)
        self._pub_path = self.create_publisher(PathMsg, 'guidance/path', qos.LATCHED)
        P.install(self, self.PARAMETERS, self._validate, self._apply)
        if self.guidance is None:
            self._publish_path()  # none yet: an empty path
        self.create_subscription(PathMsg, 'path', self._on_path, qos.COMMAND)
        self.create_subscription(PoseStamped, 'cm_pose', self._on_pose, qos.STATE,
                                 raw=self._wire.raw)

    # parameters
    def _validate(self, values):
        GuidanceParams(values['lookahead_distance'], values['acceptance_radius'])
        if not values['frame_id']:
            raise P.ParameterError('frame_id must not be empty')
        if values['waypoints'].strip():
            parse_waypoints(values['waypoints'])

    def _apply(self, values):
        self._values = dict(values)
        self._params = GuidanceParams(values['lookahead_distance'], values['acceptance_radius'])
        moved = getattr(self, '_frame', values['frame_id']) != values['frame_id']
        self._frame = values['frame_id']
        self._frame_cdr = struct.pack('<I', len(self._frame.encode()) + 1) + \
            self._frame.encode() + b'\0'
        if self.guidance is not None:
            self.guidance.params = self._params
        if values['waypoints'].strip() and values['waypoints'] != self._waypoints:
            self._set_path(parse_waypoints(values['waypoints']), 'waypoints')
        elif moved:
            self._publish_path()  # the same waypoints, now in the new frame
        self._waypoints = values['waypoints']
        if hasattr(self, '_pub_status'):
            self._publish_status()

    # inputs
    def _set_path(self, path, source):
        self.guidance = LOSGuidance(path, self._params)
        self.output = None
        self._source = source
        self._path_text = path_to_text(path)
        self.get_logger().info(
            f'path from {source}: {len(path.points)} waypoints, {path.n_segments} segment(s), '
            f'{path.length:.4g} m in {self._frame!r}: {self._path_text}')
        self._publish_path()

    def _publish_path(self):
        """Publish the path followed on ``guidance/path`` (empty while there is none)."""
        points = () if self.guidance is None else self.guidance.path.points
        self._pub_path.publish(messages.path_msg(self._ns, self._frame, points))

    def _reject(self, what, reason):
        self.rejected += 1
        self.rejection = f'{what}: {reason}'
        self.get_logger().warning(f'rejected {self.rejection} ({self.rejected} rejected so far)',
                                  throttle_duration_sec=1.0)

    def _on_path(self, msg):
        try:
            path = path_from_msg(msg, self._frame)
        except PathError as exc:
            kept = 'previous path kept' if self.guidance is not None else 'no path yet'
            self._reject('path', f'{exc}; {kept}')
        else:
            self._set_path(path, 'path topic')
        self._publish_status()

    def _frame_of(self, msg):
        """frame_id of a cm_pose (bytes or object); checks the CDR bytes without decoding."""
        if not isinstance(msg, (bytes, bytearray, memoryview)):
            return msg.header.frame_id
        data = bytes(msg[:12 + len(self._frame_cdr)])
        if data[:2] == _CDR_LE and data[12:] == self._frame_cdr:
            return self._frame
        return deserialize_message(bytes(msg), PoseStamped).header.frame_id

    def _on_pose(self, msg):
        try:
            ns, x, y, q = self._wire.pose_from(msg)
        except convert.ConversionError as exc:
            self._reject('cm_pose', str(exc))  # no stamp: nothing to answer
            self._publish_status()
            return
        frame = self._frame_of(msg)
        self._ns = ns
        yaw = convert.yaw_of(*q)
        reason = None
        if frame != self._frame:
            reason = f'frame_id {frame!r} is not {self._frame!r}'
        elif not (math.isfinite(x) and math.isfinite(y) and math.isfinite(yaw)):
            reason = f'CM ({x!r}, {y!r}) or heading {yaw!r} is not finite'
        self._t = convert.ns_to_sec(ns)
        if reason is not None:
            self._reject('cm_pose', f'{reason}; theta_ref unchanged')
            ref = 0.0 if self._last_ref is None else self._last_ref
            self._answer(ns, x if math.isfinite(x) else 0.0, y if math.isfinite(y) else 0.0,
                         ref, None)
            self._publish_status()
            return
        if self.guidance is None:
            self._answer(ns, x, y, yaw, None)
            self._status_tick(False)
            return
        before = self.output
        out = self.guidance.update((x, y))
        self.output = out
        self._answer(ns, x, y, out.heading_ref, out)
        changed = before is None or out.segment != before.segment or out.done != before.done
        if changed and before is not None:
            if out.segment != before.segment:
                self.get_logger().info(f'segment {out.segment} of {self.guidance.path.n_segments}'
                                       f' active at t = {self._t:.6g} s')
            if out.done:
                self.get_logger().info(f'path done at t = {self._t:.6g} s (progress '
                                       f'{out.progress:.4g} of {self.guidance.path.length:.4g} m)')
        self._status_tick(changed)

    def _answer(self, ns, x, y, ref, out):
        """Publish theta_ref (and the target for tick ``ns``, and e if a path is active)."""
        self._last_ref = ref
        if out is not None:
            path = self.guidance.path
            k = out.segment
            reach = out.along_track + self._params.lookahead_distance
            lx, ly = path.points[k] + reach * path.tangents[k]
            self._pub_error.publish(Float64(data=out.cross_track_error))
        else:
            lx = x + self._params.lookahead_distance * math.cos(ref)
            ly = y + self._params.lookahead_distance * math.sin(ref)
        self._pub_target.publish(self._wire.pose(ns, self._frame, float(lx), float(ly), ref))
        self._pub_heading.publish(Float64(data=ref))

    # status
    def _status_tick(self, force):
        if force or self._t is None or self._t - self._last_status >= \
                self._values['status_period'] - 1e-9:
            self._publish_status()

    def status(self):
        """Return the status document (what ``guidance/status`` carries)."""
        g, out = self.guidance, self.output
        doc = dict(t=self._t, frame_id=self._frame, path_source=self._source,
                   waypoints=self._path_text,
                   lookahead_distance=self._params.lookahead_distance,
                   acceptance_radius=self._params.acceptance_radius,
                   rejected=self.rejected, rejection=self.rejection,
                   heading_ref=self._last_ref)
        if g is None:
            doc.update(segment=None, segments=0, path_length=0.0, cross_track_error=None,
                       along_track=None, progress=None, done=False)
        else:
            doc.update(segment=g.segment, segments=g.path.n_segments,
                       path_length=g.path.length, done=g.done,
                       cross_track_error=None if out is None else out.cross_track_error,
                       along_track=None if out is None else out.along_track,
                       progress=None if out is None else out.progress)
        return doc

    def _publish_status(self):
        if self._t is not None:
            self._last_status = self._t
        self._pub_status.publish(convert.json_msg(self.status()))


def main(argv=None):
    """Console script ``guidance_node``."""
    return run(GuidanceNode, argv)


if __name__ == '__main__':
    raise SystemExit(main())
