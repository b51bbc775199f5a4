"""Default tolerances, all in one place.

Every length is in millimetres, every angle in radians.  Solvers take these as
defaults for their keyword options; never hard-code a bare ``1e-6`` elsewhere.
"""

#: Tip error (mm) at or below which the exact solver reports ``Status.REACHED``.
EXACT_TOL_MM = 1e-6

#: Tip error (mm) used by the iterative baselines to declare convergence.
ITERATIVE_TOL_MM = 1e-3

#: Tip error (mm) at or below which the paper's geometric method counts a target as reached.
PAPER_TOL_MM = 1.0

#: Lengths (mm) below which a vector is treated as zero (direction undefined).
LENGTH_EPS_MM = 1e-12

#: Angles (rad) below which two directions are treated as parallel.
ANGLE_EPS_RAD = 1e-12

#: Reachability thresholds (mm) the paper reports in Tables 4 and 5.
PAPER_THRESHOLDS_MM = (1.0, 3.0)

#: Default capsule radius (mm) of every link in the collision checks (safety issue;
#: the paper gives no link diameter -- see docs/safety.md for the choice).
LINK_RADIUS_MM = 3.0
#: Tolerance of the mesh clearance inside the solvers' searches (criterion "clearance"), mm: the fast
#: conservative path of snakeik/mesh.hpp, at most this much below the exact clearance, never above it.
#: Reported clearances (``extras["min_clearance_mm"]``, ``check_collisions``) are exact.
SEARCH_MESH_TOL_MM = 0.1
#: The conservative distance field of a mesh (snakeik/mesh_field.hpp, ``MeshObstacle.field``), which the
#: solvers' searches use when it is built: grid spacing, margin beyond the mesh's box and the band of exact
#: nodes around the surface, mm.  Its bound is at most sqrt(3) s / 2 + s / 2 = 1.37 mm below the exact
#: clearance within the band, never above it.
FIELD_SPACING_MM = 1.0
FIELD_MARGIN_MM = 30.0
FIELD_BAND_MM = 6.0

#: Transition sampling resolution (mm): consecutive joint-space samples move no
#: point of the chain by more than twice this, so a penetration deeper than it is
#: always caught (docs/safety.md, "Transitions").
SWEEP_TOL_MM = 0.25

#: Minimum improvement (mm) of the best tip error that resets an iterative baseline's
#: stall counter (used only when ``stall_iterations`` is set).
ITERATIVE_STALL_TOL_MM = 1e-6

#: Tip error (mm) at or below which the exact solver treats a candidate configuration
#: as exact; such candidates are preferred over ones merely within ``tol_mm``.
EXACT_CANDIDATE_MM = 1e-9

#: Largest entry of ``|R R^T - I|`` (and of the last row's deviation from ``0 0 0 1``)
#: accepted for a base pose's rotation ``R`` (dimensionless); ``det R`` must also be
#: within this of +1 (a proper rotation, no reflection).
ROTATION_TOL = 1e-9
