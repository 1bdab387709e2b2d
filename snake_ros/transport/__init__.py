"""
Transport: arrays <-> ROS messages and CDR bytes, and the named QoS profiles.

The one place that knows what the snake_ros messages hold and how they look on the
wire; the nodes (:mod:`snake_ros.nodes`) and the recorder (:mod:`snake_ros.recording`)
both use it. It imports the physics core (:mod:`snake_ros.core`) for array checks and
the sensor measurement, never a node. Which module is for what:

:mod:`.convert`
    Times (integer nanoseconds <-> ``builtin_interfaces/Time``) and angles (yaw <->
    quaternion, wrapping), :class:`~.convert.ConversionError` (what every inbound
    check raises), and the messages outside the control loop (diagnostics, JSON
    strings, float arrays).
:mod:`.fields`
    What each loop message holds, written once: the joint and state names, the
    splits of the state, the quaternions (the ``*_fields`` and ``*_values``
    functions). Both paths below are made from these values.
:mod:`.messages`
    The loop messages as message objects from the nodes' arrays: for a node on an
    intra-process bus (its local subscribers take objects, not bytes), and as the
    reference of the serialised path.
:mod:`.parse`
    Checked arrays from inbound loop messages (``*_from_msg``), and the checks
    themselves, which :mod:`.decode` shares.
:mod:`.encode`, :mod:`.decode`
    The loop messages as CDR bytes written from the same field values, and arrays
    decoded from CDR bytes with the same checks: for a node that talks through the
    middleware (it publishes bytes and takes them with raw subscriptions, a
    JointState round trip between two processes in about two thirds of the time of
    message objects, see :mod:`.wire`). :class:`~.encode.ComplexOutputs` writes the
    simulator's four outputs in one go.
:mod:`.wire`
    :func:`~.wire.codec` picks bytes or objects per node (a :class:`~.wire.Codec`),
    after the import-time check of every encoder and decoder against rclpy.
:mod:`.cdr`
    The CDR layouts (``encode_*`` from field values, used by :mod:`.encode`) and
    :func:`~.cdr.serialize`, the bytes of a message *object*: for a raw subscriber
    (a recorder) that gets objects from the intra-process bus.
:mod:`.outputs`
    The compiled kernel that writes the simulator's output doubles in the order of
    the messages' fields.
:mod:`.display`
    RViz markers and odometry of the robot, for the display node.
:mod:`.qos`
    The named QoS profiles of the topics (``STATE``, ``COMMAND``, ``LATCHED``,
    ``CLOCK``, ``CLOCK_PUBLISHER``).

Every fast path is checked at import against rclpy's own (the generated message
constructors, ``serialize_message``) and falls back to it where they differ. The
only module that touches private parts of the generated messages is
``_fast_msgs`` (constructor-free builders), and it states the measured reason.
"""
