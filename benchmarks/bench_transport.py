"""Transport benchmarks: message builders, private slots against public constructors.

Usage: ``python benchmarks/bench_transport.py [--rounds R] [--number K]``.

* Per loop message (N = 10 links): the constructor-free builder of
  ``snake_ros.transport._fast_msgs`` against its twin with the generated constructors
  (``messages.PUBLIC_BUILDERS``), the same arguments and the same message, in R
  interleaved rounds of K calls each; the median time per call of each and their ratio.
* The simulator's four outputs as bytes: ``encode.ComplexOutputs.encode`` against the four
  encoders of ``encode`` from ``Plant.measure``.
"""

import argparse
import statistics
import timeit

from builtin_interfaces.msg import Time
import numpy as np

from snake_ros.core.params import SnakeParams
from snake_ros.core.plant import Plant
from snake_ros.transport import _fast_msgs, encode, fields, messages


def builder_cases(n=10, horizon=50):
    """(label, name, arguments) of each builder timed, for N = ``n`` links."""
    rng = np.random.default_rng(1)
    nj = n - 1
    names = fields.joint_names(nj)
    phi = rng.normal(size=nj)
    one = tuple(np.atleast_2d(rng.normal(size=nj)) for _ in range(3))
    many = tuple(rng.normal(size=(horizon, nj)) for _ in range(3))
    poses = [messages.PUBLIC_BUILDERS['planar_pose'](*p) for p in fields.link_pose_values(
        rng.normal(size=(n, 2)), rng.normal(size=n))]
    pose = messages.PUBLIC_BUILDERS['planar_pose'](1.0, 2.0, 0.1, 0.99)
    twist = messages.PUBLIC_BUILDERS['planar_twist'](1.0, 2.0, 0.3)
    return [
        ('Clock', 'clock', (1_500_000_001,)),
        (f'JointState ({nj} joints)', 'joint_state', (5, '', names, phi, phi, phi)),
        ('JointTrajectory (1 point)', 'trajectory', (5, names, *one, 0)),
        (f'JointTrajectory ({horizon} points)', 'trajectory', (5, names, *many, 10_000_000)),
        ('Pose', 'planar_pose', (1.0, 2.0, 0.1, 0.99)),
        ('Twist', 'planar_twist', (1.0, 2.0, 0.3)),
        ('PoseStamped (given the Pose)', 'pose_stamped', (5, 'world', pose)),
        ('TwistStamped (given the Twist)', 'twist_stamped', (5, 'world', twist)),
        (f'PoseArray (given {n} Poses)', 'pose_array', (5, 'world', poses)),
    ]


def per_call(fn, args, number):
    """Seconds per call of ``fn(*args)``: the best of 3 runs of ``number`` calls."""
    return min(timeit.repeat(lambda: fn(*args), number=number, repeat=3)) / number


def time_builders(rounds, number):
    """Print the median us per call of the fast and the public builder, and their ratio."""
    cases = builder_cases()
    times = {label: ([], []) for label, _, _ in cases}
    for _ in range(rounds):
        for label, name, args in cases:
            fast, public = _fast_msgs.FAST[name], messages.PUBLIC_BUILDERS[name]
            assert _fast_msgs.same_build(fast(*args), public(*args)), label
            k = max(1, number // (20 if 'points' in label else 1))
            times[label][0].append(per_call(fast, args, k))
            times[label][1].append(per_call(public, args, k))
    stamp = ([per_call(_fast_msgs._stamp, (1_500_000_001,), number) for _ in range(rounds)],
             [per_call(lambda ns: Time(sec=ns // 10**9, nanosec=ns % 10**9),
                       (1_500_000_001,), number) for _ in range(rounds)])
    print(f'{"message":<30}{"private slots [us]":>20}{"constructors [us]":>20}{"ratio":>8}')
    for label, (fast, public) in [('Time', stamp)] + list(times.items()):
        f, p = statistics.median(fast) * 1e6, statistics.median(public) * 1e6
        print(f'{label:<30}{f:>20.2f}{p:>20.2f}{p / f:>8.1f}')


def time_outputs(rounds, number, n=10):
    """Print ComplexOutputs.encode against the four encoders of Plant.measure."""
    snake = SnakeParams(n_links=n)
    plant = Plant(snake)
    x = np.random.default_rng(2).normal(size=plant.state_size)
    u = np.ones(n - 1)
    outputs = encode.ComplexOutputs(n, snake.half_length, 'world')

    def separate():
        m = plant.measure(x)
        return (encode.joint_state(5, m['phi'], m['phidot'], u),
                encode.pose(5, 'world', m['cm'][0], m['cm'][1], m['heading']),
                encode.twist(5, 'world', m['cm_velocity'][0], m['cm_velocity'][1],
                             m['turn_rate']),
                encode.pose_array(5, 'world', m['link_positions'], m['theta']))

    assert outputs.encode(5, x, u) == separate()
    fused, apart = [], []
    for _ in range(rounds):
        fused.append(per_call(outputs.encode, (5, x, u), number))
        apart.append(per_call(separate, (), number))
    f, a = statistics.median(fused) * 1e6, statistics.median(apart) * 1e6
    print(f'the four outputs as bytes, N = {n}: ComplexOutputs {f:.2f} us, Plant.measure and '
          f'the four encoders {a:.2f} us ({a / f:.1f}x)')


def main():
    """Print the builder table, then the outputs' comparison."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--rounds', type=int, default=7, metavar='R')
    parser.add_argument('--number', type=int, default=2000, metavar='K')
    args = parser.parse_args()
    time_builders(args.rounds, args.number)
    time_outputs(args.rounds, args.number)


if __name__ == '__main__':
    main()
