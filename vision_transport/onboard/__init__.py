"""The robots' on-board software: no pybullet, no simulator, no ground truth.

Agents see only their own sensor records (:mod:`vision_transport.records`), the messages
they received (:mod:`.messages`) and their own odometry and pan encoder;
:mod:`.params` is the one adapter from a :class:`~vision_transport.config.Scenario` to
the control parameters.
"""
