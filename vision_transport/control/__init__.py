"""Pure math of the paper: numpy only; no pybullet, no cv2, no I/O.

Every function that implements an item of the paper says so in its docstring, on a line
``Paper: <item>[, <item>...]`` with items ``Algorithm N``, ``eq. (N)`` or ``Section X-Y``.
An ``Algorithm`` or ``eq.`` item marks exactly one function; a ``Section`` item names
unnumbered displays and text (the Q functions, the tracking law, ...) and may mark several.

Equation numbers are the .tex labels, as the code has always cited them; where the
printed number differs, this is the map (label -> printed -> implementation):

* eq1 -> (1): the unicycle kinematics (:func:`.geometry.unicycle_integrate`);
* eq200 -> (2), eq2 -> (3): payload clearance h_p and the scale bounds R_min .. l + R_s,
  cited as "Section II-B" to avoid the clash (:mod:`.payload`);
* eq2a .. eq2g -> (4a) .. (4g): the constraint set, one function each in
  :mod:`.constraint_set` (``formation_scale_2a`` .. ``scalable_2g``);
* eq51 -> (5): the leader's speed scaling (:func:`.leader.speed_scale`);
* eq6 -> (6): the leader's flag prediction (:func:`.leader.leader_step`);
* eq8 -> (7): the followers' reference velocities (:func:`.follower.reference_velocities`);
* eq4a -> (8): the decoupled mixed constraint (:meth:`.expressions.Expression.bind`);
* the beta_i display -> (9) (:func:`.qfunc.psi_tau`); eq13 -> (10): the Lyapunov
  derivative of Theorem 1 (a test, not code).
"""
