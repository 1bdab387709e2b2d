"""The serialised twins (transport.twins): the object path's parameters and documentation."""

import inspect

import pytest
from snake_ros.transport import decode, messages, parse, twins, wire


def test_every_encoder_takes_its_builders_parameters():
    """Codec swaps one for the other: the same names, kinds and defaults, documented once."""
    for name, (serialised, objects) in wire.BUILDERS.items():
        assert inspect.signature(serialised).parameters.keys() == \
            inspect.signature(objects).parameters.keys(), name
        assert twins.section(objects.__doc__, 'Parameters') in serialised.__doc__, name
        assert 'bytes' in twins.section(serialised.__doc__, 'Returns'), name


def test_an_encoder_with_other_parameters_is_refused():
    with pytest.raises(TypeError, match='parameters of pose_msg'):
        @twins.encoder_of(messages.pose_msg)
        def pose(ns, frame_id, x, y):
            """A pose without its yaw."""
    with pytest.raises(TypeError):
        @twins.encoder_of(messages.references_msg)
        def references(ns, refs, step_ns=1):  # another default
            """References."""


def test_decoder_docs_from_their_parsers():
    doc = decode.command_from.__doc__
    params = twins.section(doc, 'Parameters')
    assert 'data : bytes' in params and 'sensor_msgs/JointState' in params
    assert 'n_joints : int' in params and 'msg :' not in params
    assert twins.section(parse.command_from_msg.__doc__, 'Returns') in doc
    assert 'malformed bytes' in twins.section(doc, 'Raises')
    assert list(inspect.signature(decode.command_from).parameters) == ['data', 'n_joints']
    # a parser that raises nothing: only malformed bytes do
    assert twins.section(decode.pose_from.__doc__, 'Raises').split('\n')[3].strip() \
        .startswith('For malformed bytes')


def test_section():
    doc = """
        Summary.

        Parameters
        ----------
        a : int
            One.

        Returns
        -------
        int
    """
    assert twins.section(doc, 'Parameters') == 'Parameters\n----------\na : int\n    One.\n\n'
    assert twins.section(doc, 'Returns') == 'Returns\n-------\nint\n\n'
    assert twins.section(doc, 'Raises') == ''
