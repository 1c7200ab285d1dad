"""The robots' on-board software: no pybullet, no simulator, no ground truth.

Agents see only their own sensor records (:mod:`vision_transport.records`), the messages
they received (:mod:`.messages`) and their own odometry and pan encoder. Their control
parameters come from :mod:`vision_transport.config.control_params`, the one adapter from
a :class:`~vision_transport.config.Scenario` to them.
"""
