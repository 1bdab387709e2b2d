"""Helpers for the node tests: bounded spinning, a message collector, teardown."""

from pathlib import Path
import time

import rclpy
from rclpy.node import Node
from snake_ros.cli.bringup import stop_processes
from snake_ros.recording.ros_distro import installed_ros_distro

# Fast DDS profile of a process on UDPv4 over 127.0.0.1 alone (see udp_loopback_env)
UDP_LOOPBACK_PROFILE = Path(__file__).resolve().parents[1] / 'data' / 'fastdds_udp_loopback.xml'


def spin_until(executor, predicate, timeout=10.0, step=0.05):
    """spin_once until ``predicate()`` is true or ``timeout`` [s] passes; return it."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        executor.spin_once(timeout_sec=step)
    return True


def spin_for(executor, seconds, step=0.02):
    """spin_once for ``seconds`` of wall time."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=step)


class Probe(Node):
    """A test node: publishers and subscriptions that store what they receive."""

    def __init__(self, context, name='probe', namespace=None):
        super().__init__(name, context=context, namespace=namespace)
        self.received = {}
        self.pubs = {}

    def listen(self, msg_type, topic, qos):
        """Store every message on ``topic`` in ``self.received[topic]``."""
        self.received[topic] = []
        self.create_subscription(msg_type, topic, self.received[topic].append, qos)
        return self.received[topic]

    def publisher(self, msg_type, topic, qos):
        """A publisher on ``topic`` (kept in ``self.pubs``)."""
        self.pubs[topic] = self.create_publisher(msg_type, topic, qos)
        return self.pubs[topic]


def wait_matched(executor, publisher, count=1, timeout=10.0):
    """Spin until ``publisher`` has ``count`` subscriptions."""
    return spin_until(executor, lambda: publisher.get_subscription_count() >= count, timeout)


def destroy(executor, nodes):
    """Remove and destroy ``nodes``, shut the executor down."""
    for node in nodes:
        executor.remove_node(node)
        node.destroy_node()
    executor.shutdown(timeout_sec=1.0)


def leave(executor, nodes, context, procs, grace=3.0):
    """
    Tear down a test that started node processes: this process leaves the graph first.

    Destroy ``nodes`` (the probe), shut the executor down and shut ``context`` down
    (its DDS participant goes), and only then stop ``procs`` (``(name, Popen)``
    pairs, bringup's ``stop_processes``: SIGINT, SIGTERM, SIGKILL, ``grace`` s
    each). A participant still in the graph while its peers exit can hang in a
    Fast DDS 3.2 discovery deadlock; left first, it sees none of them go. The waits
    are bounded (1 s for the executor, ``grace`` per signal), and the processes are
    stopped even if the first steps raise.

    Returns
    -------
    dict
        ``{name: exit code}`` of ``procs``.

    """
    try:
        destroy(executor, nodes)
    finally:
        try:
            if context.ok():
                rclpy.shutdown(context=context)
        finally:
            codes = stop_processes(procs, grace=grace)
    return codes


def udp_loopback_env(env):
    """
    ``env`` for a child process whose Fast DDS participant uses UDPv4 on 127.0.0.1 alone.

    For a process a test SIGKILLs. Fast DDS's shared-memory transport has a
    receiving process lock a port in /dev/shm while it takes from it; SIGKILLed
    meanwhile, it leaves the lock taken, and its peers' writers to that port stall
    (seconds, or for good). Without shared memory no other process writes into its
    memory. ``FASTDDS_BUILTIN_TRANSPORTS=UDPv4`` does not do this: with
    ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` rmw_fastrtps (Jazzy 8.4, Kilted
    9.3) turns Fast DDS's builtin transports off and adds its own shared-memory
    and UDPv4 transports. With ``SYSTEM_DEFAULT`` it leaves the transports to the
    profile ``test/data/fastdds_udp_loopback.xml``: UDPv4 bound to 127.0.0.1,
    127.0.0.1 as initial peer, no multicast; DDS stays on loopback all the same.
    Fast DDS 3 (Kilted) reads ``FASTDDS_DEFAULT_PROFILES_FILE``, 2.14 (Jazzy)
    ``FASTRTPS_DEFAULT_PROFILES_FILE`` (on Kilted that one logs a deprecation warning).
    """
    # without the profile SYSTEM_DEFAULT would discover by multicast on every interface
    if not UDP_LOOPBACK_PROFILE.is_file():
        raise FileNotFoundError(f'the loopback-only Fast DDS profile is missing: '
                                f'{UDP_LOOPBACK_PROFILE}')
    profile = str(UDP_LOOPBACK_PROFILE)
    env = dict(env, ROS_AUTOMATIC_DISCOVERY_RANGE='SYSTEM_DEFAULT',
               FASTDDS_DEFAULT_PROFILES_FILE=profile)
    if installed_ros_distro(env) in ('humble', 'jazzy'):
        env['FASTRTPS_DEFAULT_PROFILES_FILE'] = profile
    return env


def shm_ports(pid):
    """The Fast DDS shared-memory ports (``/dev/shm/fastdds_port*``) process ``pid`` maps."""
    with open(f'/proc/{pid}/maps') as fh:
        return sorted({line.split()[-1] for line in fh if '/dev/shm/fastdds_port' in line})
