"""transport.display's Trail: the newest points in one array, against a bounded deque."""

import collections

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
from snake_ros.transport import display

ops = st.lists(st.one_of(st.tuples(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3)),
                         st.just('clear'), st.just('points')), max_size=300)


@settings(max_examples=200, deadline=None)
@given(maxlen=st.sampled_from([1, 2, 3, 7, 31, 32, 33, 40, 100]), initial=st.integers(0, 120),
       steps=ops)
def test_trail_is_a_bounded_deque(maxlen, initial, steps):
    """Appends past maxlen drop the oldest; growth and moves to the front keep the order."""
    start = [(float(i), -0.5 * i) for i in range(initial)]
    trail = display.Trail(maxlen, start)
    ref = collections.deque(start, maxlen=maxlen)
    asked = False
    for step in steps:
        if step == 'clear':
            trail.clear()
            ref.clear()
        elif step == 'points':
            asked = True
        else:
            trail.append(step)
            ref.append(step)
        assert len(trail) == len(ref)
        expected = np.array([(x, y, 0.0) for x, y in ref]).reshape(-1, 3)
        assert np.array_equal(trail.xyz(), expected)
        if asked:  # once made, the objects follow every append and clear
            assert [(p.x, p.y, p.z) for p in trail.points()] == [tuple(e) for e in expected]


def test_trail_keeps_the_newest_of_its_initial_points_and_a_third_entry_is_z():
    trail = display.Trail(3, np.arange(12.0).reshape(4, 3))
    assert trail.xyz().tolist() == [[3.0, 4.0, 0.0], [6.0, 7.0, 0.0], [9.0, 10.0, 0.0]]
    assert len(display.Trail(0)) == 0 and display.Trail(0).maxlen == 1
