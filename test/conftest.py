"""Shared pytest fixtures: DDS confined to localhost, a unique ROS domain per test.

Domain ids are taken with an exclusive file lock (``/tmp/snake_ros_domains``),
so two test runs on one machine, even in parallel, never share a domain.
"""

import fcntl
import os

import pytest

# every process started by the tests inherits this: no traffic leaves loopback
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.pop('ROS_STATIC_PEERS', None)
os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')

LOCK_DIR = os.path.join('/tmp', 'snake_ros_domains')
DOMAIN_RANGE = range(1, 101)


_TAKEN = [0]  # domains this run has taken so far


def _acquire_domain():
    os.makedirs(LOCK_DIR, exist_ok=True)
    # each test of a run on the next domain id: a Fast DDS shared-memory port that a
    # killed process of one test left locked in /dev/shm is not the next test's port
    start = (os.getpid() + _TAKEN[0]) % len(DOMAIN_RANGE)
    _TAKEN[0] += 1
    ids = list(DOMAIN_RANGE)
    for k in range(len(ids)):
        dom = ids[(start + k) % len(ids)]
        fd = os.open(os.path.join(LOCK_DIR, f'{dom}.lock'), os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue
        return dom, fd
    raise RuntimeError('no free ROS domain id in 1..100')


@pytest.fixture
def domain_id():
    """A ROS domain id no other test (in this or another run) holds meanwhile."""
    dom, fd = _acquire_domain()
    try:
        yield dom
    finally:
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)


@pytest.fixture
def ros_context(domain_id):
    """An initialised rclpy Context on this test's own domain, shut down afterwards."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        yield context
    finally:
        if context.ok():
            rclpy.shutdown(context=context)


@pytest.fixture
def ros_env(domain_id):
    """Environment for child processes: this test's domain, localhost only."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['PYTHONUNBUFFERED'] = '1'
    return env


@pytest.fixture(scope='session', autouse=True)
def compiled_kernels():
    """
    Compile the numba kernels the nodes call once, before the first test.

    On a fresh clone the cache is empty and the first step takes 20-30 s to
    compile; inside a node's callback that would run past a test's bounded wait.
    """
    import numpy as np

    from snake_ros.core import complex_model, control
    from snake_ros.core.params import SnakeParams
    from snake_ros.core.plant import Plant

    snake = SnakeParams()
    x = complex_model.straight_state(snake)
    Plant(snake).step(x, np.zeros(snake.n_links - 1), 0.01)
    control.linearizing_torques(x, np.zeros(snake.n_links - 1), snake)
