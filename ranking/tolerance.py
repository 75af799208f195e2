"""Every numeric tolerance of the ranking package, in one place.

The force-closure threshold is the SPEC's (section 5), shared with the enumerator;
the others are about solver accuracy and input checking. All are relative.
"""

from __future__ import annotations

from enumerator.tolerance import FC_REL, LENGTH_REL

__all__ = [
    "AGREE_REL",
    "ARC_DRAW_REL",
    "CONTACT_REL",
    "COVER_BOUND_SLACK",
    "COVER_ROUND_SLACK",
    "DRAW_EXTENT_MIN",
    "FC_REL",
    "FORCE_DRAW_REL",
    "GAP_REL",
    "LAMBDA_MIN",
    "LENGTH_REL",
    "RESIDUAL_REL",
    "SOLVER_TOL_FEAS",
    "SOLVER_TOL_GAP",
    "SUPPORT_MIN",
]

# SPEC 4: every metric is reported to this relative accuracy; the fast and the conic
# path must agree to it.
AGREE_REL = 1e-6

# Clarabel's own stopping tolerances, far tighter than AGREE_REL: a batch stops on its
# total gap and residuals, so each block's share must stay well below GAP_REL and
# RESIDUAL_REL (measured: with 1e-10 a tenth of the blocks of a batch fail our checks).
SOLVER_TOL_GAP = 1e-12
SOLVER_TOL_FEAS = 1e-14

# Our own acceptance of a conic answer, per configuration (block): equality residual
# and cone violation relative to the data's scale, and duality gap relative to the
# objective. Anything worse marks the configuration unranked.
RESIDUAL_REL = 1e-8
GAP_REL = 1e-8

# A peg of a result file touches its edge when |n . (c - a) - r| <= CONTACT_REL * D
# and the contact parameter lies in [-CONTACT_REL, 1 + CONTACT_REL]. Looser than the
# enumerator's eps: results are also written by hand, with rounded numbers.
CONTACT_REL = 1e-6

# Force closure also needs max |lambda_k| > LAMBDA_MIN. The SPEC's test is relative
# (min |lambda| > FC_REL max |lambda|), which rank-deficient contacts (all normals
# parallel, say) pass with minors made of round-off. The scaled wrenches of SPEC 4 have
# |g_k| <= sqrt(2) (|p - o| <= rho), so a genuine 3x3 minor is far above round-off.
LAMBDA_MIN = 1e-12

# A facet support value below SUPPORT_MIN (relative to the generators' scale) means
# the origin is on the zonotope's boundary: not force closure.
SUPPORT_MIN = 1e-12

# Family cover (ranking.family.cover): a solver's lower bound on the number of plans
# (HiGHS's MILP dual bound, the LP optimum) may overshoot the true one by the solver's own
# feasibility tolerances, so it is lowered by this before rounding up.
COVER_BOUND_SLACK = 1e-6

# ... and the greedy bound (greedy size / harmonic number) by this, for the rounding of
# one float division that is exact in reals.
COVER_ROUND_SLACK = 1e-9

# Pictures (viz), kept here beside the ranking whose answers they draw (the enumerator's
# tolerance module belongs to geometry). An arc is drawn as chords within ARC_DRAW_REL
# * D of it: a tenth of a pixel when D spans the API's pictures (960 pixels wide at most).
ARC_DRAW_REL = 1e-4

# A contact force below FORCE_DRAW_REL of the largest of its configuration is a zero
# force (round-off of the LP or closed form): it gets its label but no arrow.
FORCE_DRAW_REL = 1e-9

# A scene's extent (in the part's units) is at least DRAW_EXTENT_MIN across, so that a
# degenerate scene (one point) still has a finite scale.
DRAW_EXTENT_MIN = 1e-9
