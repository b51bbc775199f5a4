"""Upper bounds on every size parameter, all in one place.

A size parameter (links of a robot, points of a curve, states of a motion plan,
samples of a search) decides how much memory and time a call takes.  Each is
checked against the bound here *before* anything is allocated, and a value
beyond it raises ``ValueError`` naming the parameter and the bound, instead of
a ``MemoryError`` or a process killed for memory.  The bounds are far above any
realistic use (the paper's robots have 4 to 24 links) and small enough that the
largest allowed call fits in a few GB.
"""

#: Most links (joints) of one :class:`~snakeik.model.robot.Robot` (``a`` entries,
#: or ``modules * len(link_lengths)`` of a module file).
MAX_LINKS = 10_000

#: Most points of one curve or polyline that the library builds: a scene path's
#: ``n_points``, a Catmull-Rom spline (``(k - 1) * points_per_segment + 1``), a
#: :func:`~snakeik.motion.curves.resample` result.
MAX_CURVE_POINTS = 1_000_000

#: Most points per span of a Catmull-Rom spline (``points_per_segment``).
MAX_POINTS_PER_SEGMENT = 100_000

#: Most states of one follow-the-lead plan (module steps times sub-steps); a
#: ``step_mm`` that would need more raises.  The plan's metrics compare every state
#: with the tip's trace so far (quadratic in the states): 10,000 states take minutes.
MAX_FOLLOW_STATES = 10_000

#: Most joint-space steps of one transition check (``ceil(V / (2 sweep_tol_mm))``);
#: a ``sweep_tol_mm`` that would need more raises.
MAX_TRANSITION_STEPS = 1_000_000

#: Most theta1 samples of a self-motion search (``samples`` of path planning and
#: collision avoidance).
MAX_THETA1_SAMPLES = 100_000

#: Most threads one call of the compiled core may split a batch over (``threads`` of method "exact").
MAX_THREADS = 1024
