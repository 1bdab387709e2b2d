"""
Shared parameter declarations of the snake_ros nodes.

Every parameter is declared once, from :data:`SPECS`, with a
``ParameterDescriptor`` (description with unit, a ``FloatingPointRange`` or
``IntegerRange``, the allowed strings in ``additional_constraints``). Defaults
are the paper's Section VI values (the same as ``config/snake_ros.yaml``).
Each node validates a candidate set of values in its on-set callback
(:func:`install`), so a bad ``ros2 param set`` is rejected with a reason, and
applies the accepted set in its post-set callback. Values given at start
(``--params-file``, ``-p``) are validated by the same function;
:class:`ParameterError` then ends the process with one line (exit code 1).
Types are strict as in ROS 2: a double parameter needs ``-p rate:=100.0``.
A string-array parameter (default ``()``) is declared typed and unset; it reads
as ``()`` until given (``-p 'record_exclude:=[/link_poses]'`` or a YAML list).
"""

from dataclasses import dataclass
import math

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.exceptions import ParameterException, ParameterUninitializedException
from rclpy.parameter import Parameter

from ..core.collision import BODY_WIDTH
from ..core.config import GAIT_KEYS, SNAKE_KEYS
from ..core.control import LAWS, PDGains
from ..core.guidance import GuidanceParams
from ..core.params import ControllerGains, GaitParams, SimplifiedCoeffs, SnakeParams

BIG = 1.0e9


class ParameterError(ValueError):
    """An invalid parameter value; the message is the one-line reason."""


@dataclass(frozen=True)
class Spec:
    """One parameter: default (its type is the parameter's), description, bounds."""

    default: object
    description: str
    low: float = None
    high: float = None
    choices: tuple = ()


_DEF_SNAKE = SnakeParams()
_DEF_GAIT = GaitParams()
_DEF_GAINS = ControllerGains()
_DEF_PD = PDGains()
_DEF_COEFFS = SimplifiedCoeffs()
_DEF_GUIDANCE = GuidanceParams()

SPECS = {
    # robot, complex model (4)
    'n_links': Spec(_DEF_SNAKE.n_links, 'number of links N (N - 1 joints) [-]', 2, 200),
    'link_length': Spec(_DEF_SNAKE.link_length, 'full link length L = 2 l [m]', 1e-6, BIG),
    'mass': Spec(_DEF_SNAKE.mass, 'link mass m [kg]', 1e-9, BIG),
    'inertia': Spec(_DEF_SNAKE.inertia, 'link moment of inertia J [kg m^2]', 1e-12, BIG),
    'friction': Spec(_DEF_SNAKE.friction, 'ground friction: viscous (2) or coulomb (3)',
                     choices=('viscous', 'coulomb')),
    'c_t': Spec(_DEF_SNAKE.c_t, 'viscous tangential coefficient [N s/m]', 0.0, BIG),
    'c_n': Spec(_DEF_SNAKE.c_n, 'viscous normal coefficient [N s/m]', 0.0, BIG),
    'mu_t': Spec(_DEF_SNAKE.mu_t, 'Coulomb tangential coefficient [-]', 0.0, BIG),
    'mu_n': Spec(_DEF_SNAKE.mu_n, 'Coulomb normal coefficient [-]', 0.0, BIG),
    'gravity': Spec(_DEF_SNAKE.gravity, 'gravitational acceleration g [m/s^2]', 1e-9, BIG),
    'coulomb_eps': Spec(_DEF_SNAKE.coulomb_eps,
                        'Coulomb smoothing velocity, 0 = exact sign [m/s]', 0.0, BIG),
    # gait (9)-(11)
    'amplitude': Spec(_DEF_GAIT.alpha, 'gait amplitude alpha [rad] ([m] simplified model)',
                      0.0, BIG),
    'frequency': Spec(_DEF_GAIT.omega, 'gait angular frequency omega [rad/s]', 1e-9, BIG),
    'phase_shift': Spec(_DEF_GAIT.delta, 'phase shift delta between joints [rad]',
                        -2.0 * math.pi, 2.0 * math.pi),
    'offset': Spec(_DEF_GAIT.phi0, 'joint offset phi0 [rad] (> 0 turns counter-clockwise)',
                   -BIG, BIG),
    # joint law (12)
    'kp': Spec(_DEF_GAINS.kp, 'joint law (12) gain k_p [1/s^2]', 1e-9, BIG),
    'kd': Spec(_DEF_GAINS.kd, 'joint law (12) gain k_d [1/s]', 1e-9, BIG),
    # simplified model (7) coefficients
    'c1': Spec(_DEF_COEFFS.c1, 'simplified model c1 [kg/s]', 1e-9, BIG),
    'c2': Spec(_DEF_COEFFS.c2, 'simplified model c2 [kg/(m s)]', 0.0, BIG),
    'c3': Spec(_DEF_COEFFS.c3, 'simplified model c3 [1/s]', 1e-9, BIG),
    'c4': Spec(_DEF_COEFFS.c4, 'simplified model c4 [1/(m^2 s)]', 0.0, BIG),
    # sim_node
    'model': Spec('complex', 'plant model: complex (4) or simplified (7)',
                  choices=('complex', 'simplified')),
    'mode': Spec('lockstep', 'lockstep (wait for the command of each state) or realtime',
                 choices=('lockstep', 'realtime')),
    'control_rate': Spec(100.0, 'control (zero-order hold) rate 1/dt [Hz]', 1.0, 1000.0),
    'duration': Spec(0.0, 'simulated time to run, 0 = until stopped [s]', 0.0, BIG),
    'real_time_factor': Spec(1.0, 'realtime mode: sim time per wall time [-]', 1e-3, 1000.0),
    'command_timeout': Spec(0.1, 'realtime mode: zero torque when the newest command is '
                            'older than this in sim time [s]', 0.0, BIG),
    'frame_id': Spec('world', 'frame of cm_pose, cm_velocity, link_poses'),
    'output_rate': Spec(0.0, 'rate of joint_states, cm_pose, cm_velocity, link_poses in sim '
                        'time, 0 = every control period [Hz]', 0.0, 1000.0),
    'rtol': Spec(1e-8, 'integrator relative tolerance [-]', 1e-14, 1.0),
    'atol': Spec(1e-10, 'integrator absolute tolerance [-]', 1e-16, 1.0),
    'start_subscribers': Spec(0, 'lockstep: wait until cm_pose has this many subscribers '
                              '(then 0.2 s more, for their other subscriptions to match) '
                              'before the first step [-]', 0, 100),
    'resend_period': Spec(0.25, 'lockstep: resend the waiting state after this wall time [s]',
                          0.01, 60.0),
    'max_command': Spec(1.0e6, 'reject joint commands with |u_i| above this [N m] ([N] '
                        'simplified model)', 1e-9, BIG),
    # gait_node
    'max_amplitude': Spec(math.radians(90.0), 'largest accepted amplitude [rad]', 0.0, BIG),
    'body_width': Spec(BODY_WIDTH, 'body width of the self-collision check of a requested gait '
                       '(0: only a crossing body collides) [m]', 0.0, BIG),
    'heading_mode': Spec('offset', "offset: phi0 from 'offset'; heading: phi0 from a heading "
                         'controller tracking gait/heading', choices=('offset', 'heading')),
    'heading_ref': Spec(0.0, 'heading reference theta_ref [rad]', -BIG, BIG),
    'k_theta': Spec(0.5, 'heading controller gain k_theta [rad/rad]', 0.0, BIG),
    'max_offset': Spec(math.radians(30.0), 'largest |phi0| accepted or commanded [rad]',
                       0.0, BIG),
    'transition_time': Spec(1.0, 'blend a gait change over this sim time (quintic '
                            'smoothstep, references stay continuous), 0 = switch at once [s]',
                            0.0, 1000.0),
    'lookahead': Spec(False, 'publish the references of ticks ahead of /clock (the tick plus '
                      'multiples of the tick interval, once the last two intervals were '
                      'equal; how many: horizon): across processes they then reach the '
                      'controller before the state; a gait change publishes them again'),
    'horizon': Spec(1, 'with lookahead, the ticks of references published ahead in one '
                    'message of that many points (the next one when fewer than half remain '
                    'ahead); heading mode publishes one tick ahead whatever this is [-]', 1, 1000),
    'heading_sync': Spec(False, 'heading mode: publish the references of tick t_k once cm_pose '
                         'and guidance/target stamped t_k are in (theta_ref from guidance_node, '
                         'gait/heading unused), none ahead; a guided lockstep run is then '
                         'deterministic'),
    # guidance_node
    'lookahead_distance': Spec(_DEF_GUIDANCE.lookahead_distance,
                               "LOS look-ahead distance Delta [m] (default: half the paper's "
                               'robot length N L)', 1e-3, 1000.0),
    'acceptance_radius': Spec(_DEF_GUIDANCE.acceptance_radius,
                              'the next segment becomes active within this distance of the '
                              "active segment's end (or past the normal there) [m]", 0.0, 1000.0),
    'waypoints': Spec('', "the path at start, 'X1,Y1 X2,Y2 ...' [m] in frame_id ('' = none "
                      'until a path message)'),
    'status_period': Spec(0.1, 'guidance/status period in sim time (and on every change of '
                          'path, segment, done or rejection) [s]', 1e-3, 1000.0),
    # controller_node
    'law': Spec('linearizing', 'control law: linearizing | simplified | pd', choices=LAWS),
    'pd_kp': Spec(_DEF_PD.kp, 'pd law proportional gain [N m/rad]', 0.0, BIG),
    'pd_kd': Spec(_DEF_PD.kd, 'pd law derivative gain [N m s/rad]', 0.0, BIG),
    'pd_kff': Spec(_DEF_PD.kff, 'pd law acceleration feedforward [N m s^2/rad]', 0.0, BIG),
    'torque_limit': Spec(0.0, 'input saturation |u_i| <= limit, 0 = none [N m] or [N]',
                         0.0, BIG),
    'match_stamps': Spec(True, 'answer a state only with references of the same stamp'),
    # monitor_node
    'coefficients_source': Spec('fit', 'c1..c4 of (28): fit = c2/c1 and c4/c3 fitted to the '
                                'complex model for this robot at start (the simplified '
                                'model uses c1..c4 as given); given = the c1..c4 parameters',
                                choices=('fit', 'given')),
    'config_file': Spec('', 'params file whose text is stored in the recording ('' = none)'),
    'gait_change_periods': Spec(1, 'flag gait changes within this many periods [-]', 0, 1000),
    'publish_period': Spec(0.1, 'monitor/average_velocity period in sim time [s]', 1e-3, BIG),
    'record': Spec(False, 'record topics with the TopicRecorder (MCAP)'),
    'record_path': Spec('', "MCAP file; '' = a timestamped name in the working directory"),
    'record_writer': Spec('process', 'process: the MCAP writing runs in a child process fed '
                          'through a pipe (overlaps the loop on another core); inline: in '
                          "the node's callbacks", choices=('process', 'inline')),
    'record_include': Spec((), 'record only the topics that match one of these fnmatch '
                           "patterns (one without a leading '/' or '*' is relative to the "
                           "node's namespace); unset = every topic of the namespace"),
    'record_exclude': Spec((), 'never record the topics that match one of these fnmatch '
                           'patterns (wins over record_include)'),
    'foxglove_port': Spec(0, 'serve the recorded topics live on a Foxglove WebSocket server '
                          'at this TCP port, 0 = no server [-]', 0, 65535),
    'foxglove_host': Spec('127.0.0.1', 'address the Foxglove server listens on (loopback; '
                          "another opens the robot's topics to the network)"),
    # display_node
    'display_rate': Spec(20.0, 'display_node: markers and odom per second of sim time [Hz]',
                         0.1, 1000.0),
    'max_display_wall_rate': Spec(30.0, 'display_node: at most this many displays per second '
                                  'of wall time (a lockstep run is faster than real time), '
                                  '0 = no limit [Hz]', 0.0, 1000.0),
    'trail_length': Spec(2000, 'display_node: CM positions kept in the trail marker (one a '
                         'display) [-]', 1, 1000000),
    'odom_frame': Spec('odom', "display_node: frame of odom's pose (REP 105 'odom': the "
                       "simulator's world frame, drift-free)"),
    'base_frame': Spec('base_link', 'display_node: child frame of odom, the CM frame (origin '
                       'at the CM, x along the mean link angle theta_bar)'),
    # record_node
    'flush_period': Spec(0.5, 'record_node: flush the MCAP file at least this often (wall) '
                         '[s]; a SIGKILL loses at most about this much', 0.01, 60.0),
    'chunk_size': Spec(64 * 1024, 'record_node: MCAP chunk size before compression [B]',
                       1024, 64 * 1024 * 1024),
}

SNAKE_PARAMS = SNAKE_KEYS
GAIT_PARAMS = tuple(GAIT_KEYS)
COEFF_PARAMS = ('c1', 'c2', 'c3', 'c4')


def descriptor(name, read_only=False):
    """Return the ``ParameterDescriptor`` of parameter ``name``."""
    spec = SPECS[name]
    d = ParameterDescriptor(name=name, description=spec.description, read_only=read_only)
    if spec.choices:
        d.additional_constraints = 'one of: ' + ', '.join(spec.choices)
    if spec.low is not None:
        if isinstance(spec.default, int) and not isinstance(spec.default, bool):
            d.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high),
                                            step=1)]
        else:
            d.floating_point_range = [FloatingPointRange(from_value=float(spec.low),
                                                         to_value=float(spec.high), step=0.0)]
    return d


def declare(node, names, read_only=(), defaults=None):
    """
    Declare ``names`` on ``node`` (once each); return their values as a dict.

    Raises
    ------
    ParameterError
        If a value given at start is out of range or of the wrong type.

    """
    defaults = defaults or {}
    for name in names:
        default = defaults.get(name, SPECS[name].default)
        if default == () and isinstance(default, tuple):
            default = Parameter.Type.STRING_ARRAY  # typed, unset: an empty list has no type
        try:
            node.declare_parameter(name, default, descriptor(name, name in read_only))
        except ParameterException as exc:
            raise ParameterError(f'parameter {name!r}: {exc}') from None
    return current(node, names)


def current(node, names):
    """Return the node's current values of ``names`` (an unset string array: ``()``)."""
    values = {}
    for name in names:
        try:
            values[name] = node.get_parameter(name).value
        except ParameterUninitializedException:
            values[name] = SPECS[name].default
    return values


def patterns_from(values, name):
    """
    Return the topic patterns of string-array parameter ``name`` as a tuple.

    Raises
    ------
    ParameterError
        If a pattern is empty or blank.

    """
    patterns = tuple(values[name] or ())
    for pattern in patterns:
        if not pattern.strip():
            raise ParameterError(f'{name}: empty topic pattern in {list(patterns)!r}')
    return patterns


def check_choices(values):
    """Reason string if a string parameter is not one of its choices, else None."""
    for name, value in values.items():
        spec = SPECS.get(name)
        if spec is not None and spec.choices and value not in spec.choices:
            return f'{name} must be one of {", ".join(spec.choices)}, got {value!r}'
    return None


def snake_from(values):
    """Build SnakeParams from the parameter values; ParameterError on invalid ones."""
    try:
        return SnakeParams(**{k: values[k] for k in SNAKE_PARAMS})
    except (ValueError, TypeError) as exc:
        raise ParameterError(str(exc)) from None


def gait_from(values):
    """Build GaitParams from amplitude, frequency, phase_shift, offset."""
    try:
        return GaitParams(**{GAIT_KEYS[k]: float(values[k]) for k in GAIT_PARAMS})
    except (ValueError, TypeError) as exc:
        raise ParameterError(str(exc)) from None


def gains_from(values):
    """Build ControllerGains from kp, kd."""
    try:
        return ControllerGains(kp=values['kp'], kd=values['kd'])
    except (ValueError, TypeError) as exc:
        raise ParameterError(str(exc)) from None


def pd_gains_from(values):
    """Build PDGains from pd_kp, pd_kd, pd_kff."""
    try:
        return PDGains(kp=values['pd_kp'], kd=values['pd_kd'], kff=values['pd_kff'])
    except (ValueError, TypeError) as exc:
        raise ParameterError(str(exc)) from None


def coeffs_from(values):
    """Build SimplifiedCoeffs from c1..c4."""
    try:
        return SimplifiedCoeffs(**{k: values[k] for k in COEFF_PARAMS})
    except (ValueError, TypeError) as exc:
        raise ParameterError(str(exc)) from None


def without_time_source(node):
    """
    Set the node's ``use_sim_time`` false if it is true.

    For the nodes that never read their node clock (they run on the stamps of
    the messages they take, or are the clock source): a time source would only
    take every ``/clock`` message once more.
    """
    if node.get_parameter('use_sim_time').value:
        node.set_parameters([Parameter('use_sim_time', value=False)])


def install(node, names, validate, apply):
    """
    Validate ``names`` now and on every change; apply accepted values.

    Parameters
    ----------
    node : rclpy.node.Node
        The node whose parameters are validated and applied.
    names : sequence of str
        The parameters the node declared.
    validate : callable(dict) -> None
        Raises ParameterError (or ValueError) for an invalid candidate set.
    apply : callable(dict) -> None
        Takes the full, accepted set of values.

    Raises
    ------
    ParameterError
        If the values at start are invalid.

    """
    names = tuple(names)

    def candidate(params):
        values = current(node, names)
        for p in params:
            if p.name in values:
                values[p.name] = p.value
        return values

    def full_check(values):
        reason = check_choices(values)
        if reason:
            raise ParameterError(reason)
        validate(values)

    def on_set(params):
        try:
            full_check(candidate(params))
        except (ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def post_set(params):
        if any(p.name in names for p in params):
            apply(current(node, names))

    values = current(node, names)
    try:
        full_check(values)
    except (ValueError, TypeError) as exc:
        raise ParameterError(str(exc)) from None
    apply(values)
    node.add_on_set_parameters_callback(on_set)
    if hasattr(node, 'add_post_set_parameters_callback'):
        node.add_post_set_parameters_callback(post_set)
    else:  # pragma: no cover - rclpy without post-set callbacks (Humble)
        def on_set_apply(params):
            result = on_set(params)
            if result.successful:
                values = candidate(params)
                apply(values)
            return result
        node.remove_on_set_parameters_callback(on_set)
        node.add_on_set_parameters_callback(on_set_apply)


def help_text(names):
    """Lines 'name (type, default): description' for ``--help``."""
    lines = []
    for name in names:
        spec = SPECS[name]
        kind = 'string[]' if isinstance(spec.default, tuple) else type(spec.default).__name__
        default = 'unset' if spec.default == () else repr(spec.default)
        lines.append(f'  {name} ({kind}, default {default}): {spec.description}')
    return '\n'.join(lines)
