"""Recording benchmarks: writer throughput, and the slowdown recording adds to a lockstep run.

Usage: ``python benchmarks/bench_recording.py [--messages N] [--joints J] [--lockstep S]``.

* Throughput of McapBagWriter with JointState-sized messages, zstd, lz4 and none.
* The lockstep N = 10 run at 100 Hz for S seconds of sim time, without recording and
  with the monitor recording every topic (writer process, the default, and inline), in
  one process (EventsExecutor) and as four processes, side by side: the ratios of the
  real-time factors.
"""

import argparse
import os
import sys
import tempfile
import time

from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from snake_ros.recording import BagReader, McapBagWriter


def sample(joints, i):
    """A JointState like the simulator's, with slowly changing values."""
    msg = JointState(name=[f'joint_{k}' for k in range(joints)],
                     position=[0.01 * i + k for k in range(joints)],
                     velocity=[0.5 * k for k in range(joints)],
                     effort=[0.0] * joints)
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(i * 1_000_000, 10**9)
    msg.header.frame_id = 'base'
    return serialize_message(msg)


def run(compression, payloads, directory):
    """Write all payloads; returns (seconds, file bytes, read-back seconds)."""
    path = os.path.join(directory, f'bench_{compression}.mcap')
    t0 = time.perf_counter()
    with McapBagWriter(path, compression=compression) as writer:
        writer.add_topic('/snake/joint_states', 'sensor_msgs/msg/JointState')
        base = time.time_ns()
        for i, data in enumerate(payloads):
            writer.write('/snake/joint_states', data, base + i * 1000, base + i * 1000)
    dt = time.perf_counter() - t0
    t1 = time.perf_counter()
    with BagReader(path) as reader:
        n = sum(1 for _ in reader.messages())
    assert n == len(payloads)
    return dt, os.path.getsize(path), time.perf_counter() - t1


def _monitor_params(writer, path):
    """Monitor parameters: no recording (``writer`` None) or recording with that writer."""
    params = {'coefficients_source': 'given', 'record': writer is not None,
              'record_path': path}
    if writer is not None:
        params['record_writer'] = writer
    return params


def _rtf_processes(duration, writer, directory, domain):
    """Real-time factor of the four console scripts in lockstep (bench_nodes' measurement)."""
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from bench_nodes import lockstep_processes
    params = _monitor_params(writer, os.path.join(directory, f'p{domain}.mcap'))
    return lockstep_processes(duration, 100.0, 'events', domain, monitor_params=params)


def lockstep_slowdown(duration, repeat=2):
    """
    Lockstep real-time factors without recording and with each writer; prints the ratios.

    Writers: ``process`` (the default: a child process writes the file) and ``inline``
    (the monitor's callbacks write it); the best of ``repeat`` interleaved runs each.
    """
    from snake_ros.bringup import run_in_process
    from snake_ros.config import default_config_path
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    writers = (None, 'process', 'inline')
    with tempfile.TemporaryDirectory() as directory:
        rows = {}
        for mode in ('in-process', '4 processes'):
            best = {}
            for k in range(repeat):
                for j, writer in enumerate(writers):
                    domain = 60 + len(writers) * k + j
                    if mode == 'in-process':
                        path = os.path.join(directory, f'i{k}{j}.mcap')
                        s = run_in_process(default_config_path(), duration, domain_id=domain,
                                           timeout=600, node_params={
                                               'monitor_node': _monitor_params(writer, path)})
                        rtf = s['real_time_factor']
                    else:
                        rtf = _rtf_processes(duration, writer, directory, domain)
                    best[writer] = max(best.get(writer, 0.0), rtf)
            rows[mode] = best
            costs = ', '.join(
                f'{best[w]:.2f}x recording with the {w} writer (costs '
                f'{100 * (1 - best[w] / best[None]):.0f} % of the speed)' for w in writers[1:])
            print(f'lockstep N = 10, 100 Hz, {mode}: real-time factor {best[None]:.2f}x '
                  f'without recording, {costs}', flush=True)
        return rows


def main():
    """Print messages/s and MB/s for zstd, lz4 and none, then the lockstep slowdown."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--messages', type=int, default=50000)
    parser.add_argument('--joints', type=int, default=20)
    parser.add_argument('--lockstep', type=float, default=10.0, metavar='S',
                        help='sim time of the lockstep comparison [s]; 0 skips it')
    args = parser.parse_args()
    payloads = [sample(args.joints, i) for i in range(args.messages)]
    raw_mb = sum(len(p) for p in payloads) / 1e6
    print(f'{args.messages} JointState messages, {args.joints} joints, '
          f'{len(payloads[0])} B each ({raw_mb:.1f} MB payload)')
    print(f'{"compression":<12}{"write msg/s":>14}{"write MB/s":>12}{"file MB":>10}'
          f'{"ratio":>8}{"read msg/s":>13}')
    with tempfile.TemporaryDirectory() as directory:
        for compression in ('zstd', 'lz4', 'none'):
            dt, size, rdt = run(compression, payloads, directory)
            print(f'{compression:<12}{args.messages / dt:>14,.0f}{raw_mb / dt:>12.1f}'
                  f'{size / 1e6:>10.2f}{raw_mb * 1e6 / size:>8.1f}'
                  f'{args.messages / rdt:>13,.0f}')
    if args.lockstep > 0:
        lockstep_slowdown(args.lockstep)


if __name__ == '__main__':
    main()
