"""
The parameter options of ``simulate`` and ``predict``, and the core parameters they give.

Units: on the command line angles are in degrees and omega in deg/s, as in the
paper; the parameters built here are SI and radians. In the simplified model
(7) the joints are prismatic, so there the gait amplitude ``--alpha`` and
offset ``--phi0`` are lateral displacements in METRES.
"""

import math

from .args import finite_float, links_type, nonnegative_float, positive_float
from ..core.averaging import optimal_delta
from ..core.config import load_parameters, params_from_mapping

# default gait amplitude of the simplified model [m]: the paper gives no value for it
SIMPLIFIED_ALPHA_M = 0.05

# flag destination -> config key, for the physical parameters
SNAKE_FLAGS = (('links', 'n_links'), ('friction', 'friction'), ('ct', 'c_t'), ('cn', 'c_n'),
               ('mu_t', 'mu_t'), ('mu_n', 'mu_n'), ('mass', 'mass'), ('inertia', 'inertia'),
               ('link_length', 'link_length'), ('gravity', 'gravity'),
               ('coulomb_eps', 'coulomb_eps'), ('kp', 'kp'), ('kd', 'kd'),
               ('c1', 'c1'), ('c2', 'c2'), ('c3', 'c3'), ('c4', 'c4'))


# ---------------------------------------------------------------- argument groups

def add_gait_arguments(parser, metres):
    g = parser.add_argument_group('gait (9)-(11)')
    if metres:
        g.add_argument('--alpha', type=nonnegative_float, metavar='M',
                       help='amplitude alpha, a lateral displacement in METRES (prismatic '
                            f'joints of the simplified model) [default {SIMPLIFIED_ALPHA_M} m]')
        g.add_argument('--phi0', type=finite_float, metavar='M',
                       help='joint offset phi0 in METRES; > 0 turns counter-clockwise '
                            '[default 0 m]')
    else:
        g.add_argument('--alpha', type=nonnegative_float, metavar='DEG|M',
                       help='amplitude alpha: DEG for --model complex [default 30 deg]; '
                            'METRES for --model simplified (prismatic joints: lateral '
                            f'displacement) [default {SIMPLIFIED_ALPHA_M} m]')
        g.add_argument('--phi0', type=finite_float, metavar='DEG|M',
                       help='joint offset phi0: DEG for --model complex, METRES for '
                            '--model simplified; > 0 turns counter-clockwise [default 0]')
    g.add_argument('--omega', type=positive_float, metavar='DEG_PER_S',
                   help='angular frequency omega [deg/s], > 0 [default 70 deg/s]')
    g.add_argument('--delta', type=finite_float, metavar='DEG',
                   help='phase shift delta between neighbouring joints [deg] '
                        '[default: the k_delta (26) maximiser for N]')


def add_common_arguments(parser):
    parser.add_argument('--links', type=links_type, metavar='N',
                        help='number of links N >= 2 [default 10]')
    parser.add_argument('--config', metavar='FILE',
                        help='parameter YAML (ROS 2 params-file format, SI and radians, as '
                             'config/snake_ros.yaml); command-line flags override it')
    parser.add_argument('--json', action='store_true', help='print the result as JSON')


def add_coeff_arguments(parser):
    g = parser.add_argument_group('simplified model (7) coefficients')
    g.add_argument('--c1', type=positive_float, help='c1, resists link motion [kg/s]')
    g.add_argument('--c2', type=nonnegative_float, help='c2, propels [kg/(m s)]')
    g.add_argument('--c3', type=positive_float, help='c3, opposes rotation [1/s]')
    g.add_argument('--c4', type=nonnegative_float, help='c4, induces rotation [1/(m^2 s)]')


def add_robot_arguments(parser):
    g = parser.add_argument_group("robot (defaults: the paper's Section VI values)")
    g.add_argument('--friction', choices=('viscous', 'coulomb'),
                   help='ground friction: viscous (2) or Coulomb (3) [default viscous]')
    g.add_argument('--ct', type=nonnegative_float, help='viscous c_t [N s/m] [0.5]')
    g.add_argument('--cn', type=nonnegative_float, help='viscous c_n [N s/m] [3]')
    g.add_argument('--mu-t', type=nonnegative_float, help='Coulomb mu_t [-] [0.1]')
    g.add_argument('--mu-n', type=nonnegative_float, help='Coulomb mu_n [-] [0.4]')
    g.add_argument('--mass', type=positive_float, help='link mass m [kg] [1]')
    g.add_argument('--inertia', type=positive_float, help='link inertia J [kg m^2] [0.0016]')
    g.add_argument('--link-length', type=positive_float, help='link length L = 2 l [m] [0.14]')
    g.add_argument('--gravity', type=positive_float, help='g [m/s^2] [9.81]')
    g.add_argument('--coulomb-eps', type=nonnegative_float,
                   help='Coulomb smoothing: 0 exact sign, > 0 tanh(v / eps) [m/s] [0]')
    g.add_argument('--kp', type=positive_float, help='k_p of the joint law (12) [20]')
    g.add_argument('--kd', type=positive_float, help='k_d of the joint law (12) [5]')


# ---------------------------------------------------------------- parameters

def default_delta(n_links):
    """Return the k_delta maximiser [rad] (0 for N = 2, where k_delta is identically 0)."""
    if n_links < 3:
        return 0.0
    return optimal_delta(n_links)[0]


def build_parameters(args, model):
    """
    Core parameters from the defaults, the ``--config`` file and the flags.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed command line: ``--config`` and the parameter flags (``--alpha``,
        ``--omega``, ``--delta``, ``--phi0``, robot flags); None means not given.
    model : str
        ``'complex'`` (alpha, phi0 in degrees on the command line) or
        ``'simplified'`` (alpha, phi0 in metres).

    Returns
    -------
    snake, gait, gains, coeffs
        SI and radians (alpha, phi0 in metres for the simplified model).
    delta_source : str
        Where delta came from: ``'--delta'``, ``'config'`` or ``'k_delta maximiser'``.

    Raises
    ------
    ConfigError
        For an unreadable or invalid config file, or invalid values.

    """
    values = dict(load_parameters(args.config)) if getattr(args, 'config', None) else {}
    for dest, key in SNAKE_FLAGS:
        value = getattr(args, dest, None)
        if value is not None:
            values[key] = value
    to_si = (lambda v: v) if model == 'simplified' else math.radians
    if args.alpha is not None:
        values['amplitude'] = to_si(args.alpha)
    elif model == 'simplified' and 'amplitude' not in values:
        values['amplitude'] = SIMPLIFIED_ALPHA_M
    if args.phi0 is not None:
        values['offset'] = to_si(args.phi0)
    if args.omega is not None:
        values['frequency'] = math.radians(args.omega)
    if args.delta is not None:
        values['phase_shift'] = math.radians(args.delta)
        source = '--delta'
    elif 'phase_shift' in values:
        source = 'config'
    else:
        source = 'k_delta maximiser'
    snake, gait, gains, coeffs = params_from_mapping(values)
    if source == 'k_delta maximiser':
        gait = gait.replace(delta=default_delta(snake.n_links))
    return snake, gait, gains, coeffs, source


def gait_si(gait):
    return dict(alpha=gait.alpha, omega=gait.omega, delta=gait.delta, phi0=gait.phi0)


def fmt_gait(gait, model, delta_source):
    if model == 'simplified':
        amp, off = f'{gait.alpha:.4g} m', f'{gait.phi0:.4g} m'
    else:
        amp, off = f'{math.degrees(gait.alpha):.4g} deg', f'{math.degrees(gait.phi0):.4g} deg'
    return (f'gait: alpha = {amp}, omega = {math.degrees(gait.omega):.4g} deg/s, '
            f'delta = {math.degrees(gait.delta):.4g} deg ({delta_source}), phi0 = {off}')
