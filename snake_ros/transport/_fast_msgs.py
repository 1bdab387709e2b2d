"""
The one place that fills private slots of generated messages: constructor-free builders.

rosidl's generated constructors build a default for every field, even one that is
given (a ``JointState(header=h)`` makes a ``Header()`` and a ``Time()`` first), import
their field types on every call and copy every double sequence. The builders here fill the
slots of ``object.__new__`` instances instead. Per message, with
``benchmarks/bench_transport.py`` (Kilted, rclpy 9; these builders against their twins
with the generated constructors, the same messages; medians of 7 and 9 interleaved
rounds in two sessions on a loaded 2-core machine):

==============================  ==========  ===========  =====
message                         these [us]  public [us]  ratio
==============================  ==========  ===========  =====
Clock                           0.8         6.9-9.3      9-11
JointState (9 joints)           6.9-8.3     29-51        4-6
JointTrajectory (1 point)       12-18       48-78        4
JointTrajectory (50 points)     376-554     1262-1646    3
Pose                            0.7         20-24        28-32
Twist                           0.7         14-22        21-31
PoseStamped (given the Pose)    1.2         32-58        28-50
TwistStamped (given the Twist)  1.2-1.3     30-54        26-43
PoseArray (given 10 Poses)      1.1-1.2     22-34        19-28
==============================  ==========  ===========  =====

On Jazzy (rclpy 7.1, the same slots) one session gave 2.8-31x (Clock 8.5x, JointState
4.2x, JointTrajectory 3.1x and 2.8x, PoseStamped 31x).
A ``builtin_interfaces/Time`` alone: 0.5 against 1.1 us (2.2x, 0.6 us), a small
difference, so :func:`snake_ros.transport.convert.ns_to_stamp` uses the constructor.
The others are built every control period on the intra-process bus, which hands
message objects to its subscribers.

Each builder has a twin with the same signature built with the generated
constructors, in :data:`snake_ros.transport.messages.PUBLIC_BUILDERS`. :func:`choose`
uses the builder here only if every message class it fills has exactly the slots it
fills (the fields, and ``_check_fields`` where the generator has it, as on Jazzy and
Kilted) and it builds what the twin builds, equal and with the same type in every
field, on sample arguments; otherwise the twin. A rosidl that names, adds or types
slots otherwise therefore gets the public constructors, only slower.
"""

import array
import math
import types
from typing import Callable, Dict

from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Point, Pose, PoseArray, PoseStamped, Quaternion, Twist
from geometry_msgs.msg import TwistStamped, Vector3
import numpy as np
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

NS = 1_000_000_000
_new = object.__new__
_CHECK = getattr(Time(), '_check_fields', None)  # what the constructors set, if the slot exists


def _checked(*msgs):
    if _CHECK is not None:
        for m in msgs:
            m._check_fields = _CHECK


def _doubles(values):
    """``array.array('d')`` of ``values`` (the type the generated setters store)."""
    return array.array('d', np.asarray(values, float).tobytes())


def _stamp(ns):
    t = _new(Time)
    t._sec, t._nanosec = divmod(int(ns), NS)
    _checked(t)
    return t


def _header(ns, frame_id):
    h = _new(Header)
    h._stamp = _stamp(ns)
    h._frame_id = frame_id
    _checked(h)
    return h


def clock(ns):
    """``rosgraph_msgs/Clock`` at ``ns`` [ns] (twin: ``PUBLIC_BUILDERS['clock']``)."""
    c = _new(Clock)
    c._clock = _stamp(ns)
    _checked(c)
    return c


def joint_state(ns, frame_id, names, position, velocity, effort):
    """``sensor_msgs/JointState``: stamp [ns], frame, names, three double sequences."""
    msg = _new(JointState)
    msg._header = _header(ns, frame_id)
    msg._name = list(names)
    msg._position = _doubles(position)
    msg._velocity = _doubles(velocity)
    msg._effort = _doubles(effort)
    _checked(msg)
    return msg


def trajectory(ns, names, phi, phid, phidd, step_ns):
    """``trajectory_msgs/JointTrajectory``: point j from row j, at j * ``step_ns`` [ns]."""
    points = []
    for j in range(len(phi)):
        d = _new(Duration)
        d._sec, d._nanosec = divmod(j * step_ns, NS)
        pt = _new(JointTrajectoryPoint)
        pt._positions = _doubles(phi[j])
        pt._velocities = _doubles(phid[j])
        pt._accelerations = _doubles(phidd[j])
        pt._effort = array.array('d')
        pt._time_from_start = d
        _checked(d, pt)
        points.append(pt)
    msg = _new(JointTrajectory)
    msg._header = _header(ns, '')
    msg._joint_names = list(names)
    msg._points = points
    _checked(msg)
    return msg


def planar_pose(x, y, qz, qw):
    """``geometry_msgs/Pose`` at (x, y, 0) [m], orientation (0, 0, qz, qw)."""
    pt = _new(Point)
    pt._x, pt._y, pt._z = x, y, 0.0
    q = _new(Quaternion)
    q._x, q._y, q._z, q._w = 0.0, 0.0, qz, qw
    p = _new(Pose)
    p._position, p._orientation = pt, q
    _checked(pt, q, p)
    return p


def planar_twist(vx, vy, wz):
    """``geometry_msgs/Twist``: linear (vx, vy, 0) [m/s], angular (0, 0, wz) [rad/s]."""
    lin = _new(Vector3)
    lin._x, lin._y, lin._z = vx, vy, 0.0
    ang = _new(Vector3)
    ang._x, ang._y, ang._z = 0.0, 0.0, wz
    tw = _new(Twist)
    tw._linear, tw._angular = lin, ang
    _checked(lin, ang, tw)
    return tw


def _stamped(cls, field):
    """Builder of ``cls``, a message of a Header and one ``field``: (ns, frame_id, value)."""
    slot = '_' + field

    def build(ns, frame_id, value):
        """``cls`` with a header at ``ns`` [ns] in ``frame_id`` and ``value`` as the field."""
        msg = _new(cls)
        msg._header = _header(ns, frame_id)
        setattr(msg, slot, value)
        _checked(msg)
        return msg
    build.__name__ = build.__qualname__ = field
    return build


pose_stamped = _stamped(PoseStamped, 'pose')
twist_stamped = _stamped(TwistStamped, 'twist')
pose_array = _stamped(PoseArray, 'poses')

FAST = {'clock': clock, 'joint_state': joint_state, 'trajectory': trajectory,
        'planar_pose': planar_pose, 'planar_twist': planar_twist,
        'pose_stamped': pose_stamped, 'twist_stamped': twist_stamped,
        'pose_array': pose_array}
"""The builders here by name; :data:`CLASSES` the message classes each fills."""

CLASSES = {'clock': (Clock, Time), 'joint_state': (JointState, Header, Time),
           'trajectory': (JointTrajectory, JointTrajectoryPoint, Duration, Header, Time),
           'planar_pose': (Pose, Point, Quaternion), 'planar_twist': (Twist, Vector3),
           'pose_stamped': (PoseStamped, Header, Time),
           'twist_stamped': (TwistStamped, Header, Time),
           'pose_array': (PoseArray, Header, Time)}


def _samples():
    """Sample arguments of each builder: empty and non-empty sequences, several stamps."""
    stamps = (0, 1_500_000_001, 12_345_678_901)
    pose = Pose(position=Point(x=1.0, y=2.0), orientation=Quaternion(w=1.0))
    twist = Twist(linear=Vector3(x=0.5, y=-0.25), angular=Vector3(z=1.5))
    return {
        'clock': [(ns,) for ns in stamps],
        'joint_state': [(5, 'world', ('a', 'b'), [0.5, -1.0], np.array([2.0, 3.0]), ()),
                        (1_000_000_007, '', ('j',), (), (), np.array([-0.25]))],
        'trajectory': [(3, ('j1', 'j2'), np.array([[0.1, 0.2]]), np.array([[1.0, 2.0]]),
                        np.array([[-1.0, -2.0]]), 0),
                       (5, ('j1',), np.ones((3, 1)), np.zeros((3, 1)), -np.ones((3, 1)),
                        1_250_000_000)],
        'planar_pose': [(0.25, -1.5, math.sin(0.3), math.cos(0.3))],
        'planar_twist': [(0.5, -0.25, 1.5)],
        'pose_stamped': [(ns, f, pose) for ns, f in zip(stamps, ('world', '', 'odom'))],
        'twist_stamped': [(ns, f, twist) for ns, f in zip(stamps, ('world', '', 'odom'))],
        'pose_array': [(stamps[1], 'world', [pose]), (stamps[2], '', [])],
    }


def slots_are_fields(cls: type) -> bool:
    """
    Return True if the slots of message class ``cls`` are its fields (and ``_check_fields``).

    Parameters
    ----------
    cls : type
        A generated message class.

    Returns
    -------
    bool

    """
    fields = {'_' + f for f in cls.get_fields_and_field_types()}
    return set(cls.__slots__) - {'_check_fields'} == fields


def same_build(a: object, b: object) -> bool:
    """
    Return True if ``a`` and ``b`` hold equal values with the same type in every field.

    Parameters
    ----------
    a, b : message, list or field value
        Compared recursively, messages field by field (``_check_fields`` too).

    Returns
    -------
    bool

    """
    if type(a) is not type(b):
        return False
    if isinstance(a, list):
        return len(a) == len(b) and all(map(same_build, a, b))
    if hasattr(type(a), 'get_fields_and_field_types'):
        return (getattr(a, '_check_fields', None) == getattr(b, '_check_fields', None)
                and all(same_build(getattr(a, '_' + f), getattr(b, '_' + f))
                        for f in type(a).get_fields_and_field_types()))
    return a == b


def agrees(fast: Callable, public: Callable, classes, samples) -> bool:
    """
    Return True if ``fast`` may stand in for ``public``.

    Parameters
    ----------
    fast, public : callable
        Builders with the same signature.
    classes : iterable of type
        The message classes ``fast`` fills: each must pass :func:`slots_are_fields`.
    samples : iterable of tuple
        Arguments on which both must build equal messages (:func:`same_build`).

    Returns
    -------
    bool
        False also when ``fast`` raises.

    """
    try:
        return all(map(slots_are_fields, classes)) and all(
            fast(*args) == public(*args) and same_build(fast(*args), public(*args))
            for args in samples)
    except Exception:  # noqa: B902 - any surprise in generated code: the public path
        return False


def choose(public: Dict[str, Callable], fast: Dict[str, Callable] = None
           ) -> types.SimpleNamespace:
    """
    Return the builders to use: the ones here where they agree with ``public``, else ``public``.

    Parameters
    ----------
    public : dict of str to callable
        The public builders by name (the keys of :data:`FAST`).
    fast : dict of str to callable, optional
        The candidates instead of :data:`FAST` (tests).

    Returns
    -------
    types.SimpleNamespace
        One attribute per name of ``public``.

    """
    fast = FAST if fast is None else fast
    samples = _samples()
    return types.SimpleNamespace(**{
        name: fast[name] if name in fast and agrees(fast[name], build, CLASSES[name],
                                                    samples[name]) else build
        for name, build in public.items()})
