"""Node-set benchmarks: lockstep real-time factor, realtime step jitter.

Usage::

    python benchmarks/bench_nodes.py [--duration 2] [--rt-duration 5] [--domain 91]
                                     [--repeat 1]

* lockstep, N = 10, at 100 Hz and 1 kHz: in-process (one executor, single and
  events; with the intra-process bus, and through the middleware side by side)
  and as four processes (the console scripts); the real-time factor is sim time /
  wall time from the simulator's first step to its end, as sim_node logs it (in
  process: as run_in_process measures it). With ``--repeat R`` each lockstep
  figure is the median of R runs, and ``<figure> runs`` lists them all.
* realtime mode at 500 Hz, in-process (bringup's node set, display_node among
  them; once more without it, the four nodes of earlier releases, with the
  EventsExecutor): the wall intervals between steps,
  median and p99 of |interval - period|, the steps more than 0.5 ms late counted by
  cause (start-up, garbage collection, preempted by another process, own work,
  late wake-up) and the load average before and after: under load the absolute
  figures say how busy the machine was, the counts say why.
* the median JointState round trip between two processes (ping and echo, no
  computation): the floor of a lockstep period across processes.
* ``--display-ab`` (alone): the cost of display_node beside the multi-process
  lockstep (100 Hz, EventsExecutor, as ``snake-ros bringup`` runs it): bringup's
  node set with and without display_node, interleaved over ``--repeat`` rounds
  (order swapped every round); the real-time factors, the ratio with / without of
  each round, their median and range, and the CPU time per step of each node
  (display_node's among them) over the run.

Every process runs with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST.
"""

import argparse
import gc
import json
import os
import resource
import struct
import time

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

import numpy as np  # noqa: E402
import rclpy  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from snake_ros.cli.bringup import create_nodes, run_in_process, start_processes  # noqa: E402
from snake_ros.cli.bringup import stop_processes  # noqa: E402
from snake_ros.core.config import default_config_path  # noqa: E402
from snake_ros.nodes.runner import make_executor  # noqa: E402
from snake_ros.transport import qos  # noqa: E402


def lockstep_in_process(duration, rate, executor, domain, output_rate=0.0, intra_process=True):
    params = dict(sim_node=dict(control_rate=float(rate), output_rate=float(output_rate)))
    s = run_in_process(default_config_path(), duration, executor=executor, domain_id=domain,
                       node_params=params, timeout=600, intra_process=intra_process)
    return s['real_time_factor']


def _cpu_seconds(pid):
    """User + system CPU time [s] of a live process (/proc/PID/stat), or None."""
    try:
        with open(f'/proc/{pid}/stat') as f:
            fields = f.read().rsplit(')', 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def lockstep_processes(duration, rate, executor, domain, output_rate=0.0, monitor_params=None,
                       display=True, cpu=None):
    """
    Real-time factor of the node set's console scripts in lockstep, as sim_node reports it.

    The four loop nodes, and display_node unless ``display`` is false (bringup's set).
    sim_node logs its sim time over the wall time from its first step to the end
    (its own steady clock: a listener's arrival times would include the listener's lag).
    With a dict ``cpu``, the CPU time [s] each node but the simulator took from the
    simulator's start-up line to its end is stored under the node's name (the run,
    without the start-up of the processes: a figure that the machine's load does not
    scale as it scales the real-time factor).
    """
    import re
    import tempfile
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    procs = []
    with tempfile.NamedTemporaryFile(mode='w+') as log:
        try:
            procs = start_processes(
                default_config_path(), duration, env=env, executor=executor,
                node_params=dict(sim_node=dict(control_rate=float(rate),
                                               output_rate=float(output_rate)),
                                 monitor_node=dict(monitor_params or {})),
                stdout=log, stderr=log, display=display)
            sim = procs[-1][1]
            start = {}
            if cpu is not None:
                deadline = time.monotonic() + 600
                with open(log.name) as reader:
                    text = ''
                    while sim.poll() is None and time.monotonic() < deadline and \
                            '[sim_node]: complex model' not in text:
                        text += reader.read()
                        time.sleep(0.01)
                start = {name: _cpu_seconds(p.pid) for name, p in procs[:-1]}
            sim.wait(timeout=600)
            for name, p in procs[:-1]:
                end = _cpu_seconds(p.pid)
                if end is not None and start.get(name) is not None:
                    cpu[name] = end - start[name]
        finally:
            stop_processes(procs, grace=3.0)
        with open(log.name) as reader:
            found = re.findall(r'\[sim_node\]: stopped at .*\(([0-9.eE+-]+)x real time\)',
                               reader.read())
    return float(found[-1]) if found else float('nan')


class _Endpoint:
    """One end of :func:`round_trip`: a context, a node publishing ``out`` and taking ``inp``."""

    def __init__(self, domain, executor, name, out, inp, on_message, raw=False):
        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.node = rclpy.create_node(name, context=self.ctx)
        self.pub = self.node.create_publisher(JointState, out, qos.STATE)
        self.node.create_subscription(JointState, inp, on_message, qos.STATE, raw=raw)
        self.ex = make_executor(executor, self.ctx)
        self.ex.add_node(self.node)

    def close(self):
        self.node.destroy_node()
        self.ex.shutdown()
        rclpy.shutdown(context=self.ctx)


def _frame_id(msg):
    """header.frame_id of a JointState object, or of its CDR bytes."""
    if isinstance(msg, bytes):
        (n,) = struct.unpack_from('<I', msg, 12)
        return msg[16:16 + n - 1].decode()
    return msg.header.frame_id


def _echo(domain, executor, raw=False):
    """The far end of :func:`round_trip`: answer every ping with the same message."""
    done = []

    def on_ping(msg):
        end.pub.publish(msg)
        if _frame_id(msg) == 'stop':
            done.append(True)

    end = _Endpoint(domain, executor, 'bench_echo', 'pong', 'ping', on_ping, raw)
    deadline = time.monotonic() + 120
    while not done and time.monotonic() < deadline:
        end.ex.spin_once(timeout_sec=0.1)
    for _ in range(10):
        end.ex.spin_once(timeout_sec=0.01)
    end.close()


def round_trip(domain, executor='events', count=3000, raw=False):
    """
    Median wall time of one JointState round trip between two processes [ms].

    The floor of a lockstep period across processes: state to the controller and
    its command back is one such round trip, before any computation. With ``raw``
    both ends publish and take CDR bytes (as the nodes do without a bus, see
    snake_ros.transport.wire) instead of message objects.
    """
    import subprocess
    import sys
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    echo = subprocess.Popen([sys.executable, os.path.abspath(__file__), '--echo', str(domain),
                             '--echo-executor', executor] + (['--echo-raw'] if raw else []),
                            env=env)
    times = []
    pings = []  # built before: the round trip is the middleware's alone
    for i in range(count):
        out = JointState(position=[0.1] * 22)
        out.header.frame_id = 'stop' if i == count - 1 else str(i)
        pings.append(serialize_message(out) if raw else out)

    def on_pong(msg):
        if times and _frame_id(msg) != str(len(times) - 1):
            return  # an answer to a ping resent while waiting for the match
        times.append(time.perf_counter())
        if len(times) <= count:
            pub.publish(pings[len(times) - 1])

    end = _Endpoint(domain, executor, 'bench_ping', 'ping', 'pong', on_pong, raw)
    node, pub, ex = end.node, end.pub, end.ex
    try:
        deadline = time.monotonic() + 60
        while (pub.get_subscription_count() < 1 or node.count_publishers('pong') < 1) and \
                time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        while not times and time.monotonic() < deadline:
            # the first pings can go before the echo's subscription is matched both ways
            pub.publish(JointState(position=[0.1] * 22))
            for _ in range(5):
                ex.spin_once(timeout_sec=0.1)
        # until the stop ping is sent (its answer may be lost with the echo's exit)
        while len(times) < count and time.monotonic() < deadline + 60:
            ex.spin_once(timeout_sec=0.1)
    finally:
        echo.wait(timeout=30)
        end.close()
    return float(np.median(np.diff(times)) * 1e3)


class _TickLog(list):
    """
    The simulator's ``tick_times`` with, at each step, what makes a late step late.

    Per step: the main thread's CPU time and its involuntary context switches
    (``getrusage(RUSAGE_THREAD)``: the scheduler gave the core to another process);
    with :func:`_gc_log` the garbage collections. Counting late steps per cause holds
    under load, where absolute intervals only say how busy the machine was.
    """

    def __init__(self):
        super().__init__()
        self.cpu = []
        self.preempted = []

    def append(self, t):
        ru = resource.getrusage(resource.RUSAGE_THREAD)
        self.cpu.append(time.thread_time())
        self.preempted.append(ru.ru_nivcsw)
        super().append(t)


def late_causes(log, collections, period, late=0.5e-3, startup=20):
    """
    Count the steps later than ``late`` [s] by cause, the first cause that applies.

    ``startup``: one of the first steps (numba's first calls, discovery); ``gc``: a
    collection ran in the interval; ``preempted``: the stepping thread was switched
    out involuntarily (another process had the core); ``cpu``: the interval's own
    work took more than a period; ``wake-up``: none of these (the thread slept and
    woke late: timer or scheduling latency).
    """
    t = np.asarray(log)
    cpu = np.diff(np.asarray(log.cpu))
    switched = np.diff(np.asarray(log.preempted)) > 0
    counts = dict(startup=0, gc=0, preempted=0, cpu=0, wake_up=0)
    for i in np.nonzero(np.diff(t) - period > late)[0]:
        if i < startup:
            counts['startup'] += 1
        elif any(end > t[i] and start < t[i + 1] for start, end in collections):
            counts['gc'] += 1
        elif switched[i]:
            counts['preempted'] += 1
        elif cpu[i] > period:
            counts['cpu'] += 1
        else:
            counts['wake_up'] += 1
    return counts


def _gc_log(collections):
    """A ``gc.callbacks`` entry appending (start, end) perf_counter times to ``collections``."""
    started = []

    def callback(phase, info):
        if phase == 'start':
            started[:] = [time.perf_counter()]
        elif started:
            collections.append((started[0], time.perf_counter()))
    return callback


def realtime_jitter(duration, rate, domain, executor='single', output_rate=0.0, display=True):
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain,
               args=['--ros-args', '--params-file', default_config_path()])
    params = dict(sim_node=dict(mode='realtime', control_rate=float(rate),
                                output_rate=float(output_rate)))
    nodes = create_nodes(ctx, duration=duration, node_params=params, display=display)
    ex = make_executor(executor, ctx)
    for n in nodes.values():
        ex.add_node(n)
    collections = []
    on_gc = _gc_log(collections)
    gc.callbacks.append(on_gc)
    load = os.getloadavg()[0]
    try:
        sim = nodes['sim_node']
        sim.tick_times = log = _TickLog()
        while not sim.finished:
            ex.spin_once(timeout_sec=0.1)
        iv = sim.step_intervals()
    finally:
        gc.callbacks.remove(on_gc)
        for n in nodes.values():
            ex.remove_node(n)
            n.destroy_node()
        ex.shutdown()
        rclpy.shutdown(context=ctx)
    dev = np.abs(iv - 1.0 / rate)
    return dict(steps=len(iv) + 1, median_interval_ms=float(np.median(iv) * 1e3),
                median_jitter_ms=float(np.median(dev) * 1e3),
                p99_jitter_ms=float(np.percentile(dev, 99) * 1e3),
                timeouts=int(sim.counters['command_timeouts']),
                late_steps_over_0_5_ms=late_causes(log, collections, 1.0 / rate),
                gc_collections=len(collections),
                load_1min=[round(load, 1), round(os.getloadavg()[0], 1)])


def display_ab(duration, rounds, domain, rate=100, executor='events'):
    """
    Real-time factors of the multi-process lockstep with and without display_node.

    Interleaved: round k runs on then off (k even) or off then on (k odd), so that
    a drift of the machine's speed falls on both alike; the ratio on / off of each
    round is what is compared.
    """
    load = os.getloadavg()[0]
    on, off, shown = [], [], []
    steps = duration * rate
    for k in range(max(1, rounds)):
        for display in ((True, False) if k % 2 == 0 else (False, True)):
            cpu = {}
            rtf = lockstep_processes(duration, rate, executor, domain, display=display, cpu=cpu)
            (on if display else off).append(rtf)
            if display:
                shown.append({name: round(1e6 * t / steps, 1) for name, t in cpu.items()})
        print(json.dumps(dict(round=k, on=on[-1], off=off[-1], cpu_us_per_step=shown[-1])),
              flush=True)
    ratios = [a / b for a, b in zip(on, off)]
    return {'lockstep processes, display on [x real time]': on,
            'lockstep processes, display off [x real time]': off,
            'median on / off': [float(np.median(on)), float(np.median(off))],
            'ratio on / off per round': ratios,
            'median ratio': float(np.median(ratios)),
            'ratio range': [min(ratios), max(ratios)],
            'CPU per step with display on [us] (each node but sim_node, each round)': shown,
            'load average (1 min) before / after': [round(load, 1),
                                                    round(os.getloadavg()[0], 1)]}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--duration', type=float, default=2.0, help='lockstep sim time [s]')
    ap.add_argument('--rt-duration', type=float, default=5.0, help='realtime run [s]')
    ap.add_argument('--domain', type=int, default=91)
    ap.add_argument('--skip-processes', action='store_true')
    ap.add_argument('--realtime-only', action='store_true',
                    help='only the realtime jitter runs (--repeat of each)')
    ap.add_argument('--echo', type=int, default=None, help=argparse.SUPPRESS)
    ap.add_argument('--echo-executor', default='events', help=argparse.SUPPRESS)
    ap.add_argument('--echo-raw', action='store_true', help=argparse.SUPPRESS)
    ap.add_argument('--repeat', type=int, default=1,
                    help='runs per figure (the median is reported, and each run)')
    ap.add_argument('--display-ab', action='store_true',
                    help='only display_node on / off beside the 100 Hz multi-process lockstep')
    args = ap.parse_args()
    if args.echo is not None:
        return _echo(args.echo, args.echo_executor, args.echo_raw)
    if args.display_ab:
        return print(json.dumps(display_ab(args.duration, args.repeat, args.domain), indent=2))
    out = {}

    def measure(key, fn, *fn_args, **fn_kwargs):
        runs = [fn(*fn_args, **fn_kwargs) for _ in range(max(1, args.repeat))]
        out[key] = float(np.median(runs))
        if len(runs) > 1:
            out[f'{key} runs'] = runs
    if not args.skip_processes and not args.realtime_only:
        for ex in ('single', 'events'):
            for raw in (False, True):
                how = 'serialised' if raw else 'message objects'
                out[f'round trip between two processes, {ex}, {how} [ms]'] = round_trip(
                    args.domain, ex, raw=raw)
        print(json.dumps(out), flush=True)
    for rate in () if args.realtime_only else (100, 1000):
        dur = args.duration if rate == 100 else args.duration / 4
        for ex in ('single', 'events'):
            for intra in (False, True):
                how = 'intra-process bus' if intra else 'middleware'
                measure(f'lockstep {rate} Hz in-process {ex}, {how}', lockstep_in_process,
                        dur, rate, ex, args.domain, intra_process=intra)
                print(json.dumps(out), flush=True)
        for intra in (False, True):
            how = 'intra-process bus' if intra else 'middleware'
            measure(f'lockstep {rate} Hz in-process events, {how}, outputs 10 Hz',
                    lockstep_in_process, dur, rate, 'events', args.domain, output_rate=10.0,
                    intra_process=intra)
        if not args.skip_processes:
            for ex in ('single', 'events'):
                measure(f'lockstep {rate} Hz 4 processes {ex}', lockstep_processes,
                        dur, rate, ex, args.domain)
                print(json.dumps(out), flush=True)
    for ex, orate, shown in (('single', 0.0, True), ('single', 10.0, True), ('events', 0.0, True),
                             ('events', 10.0, True), ('events', 0.0, False)):
        key = (f'realtime 500 Hz jitter in-process {ex}, outputs {orate or 500:g} Hz'
               + ('' if shown else ', without display_node'))
        runs = [realtime_jitter(args.rt_duration, 500, args.domain, ex, orate, shown)
                for _ in range(max(1, args.repeat))]
        out[key] = runs[0] if len(runs) == 1 else dict(
            p99_jitter_ms=float(np.median([r['p99_jitter_ms'] for r in runs])),
            median_jitter_ms=float(np.median([r['median_jitter_ms'] for r in runs])),
            runs=runs)
        print(json.dumps({key: out[key]}), flush=True)
    print(json.dumps(out, indent=2))


if __name__ == '__main__':
    main()
