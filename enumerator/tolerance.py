"""The one tolerance object (SPEC section 5).

Every comparison in the enumerator, the validator and the keys goes through an
instance of :class:`Tolerance`; no other module carries numeric tolerances.
"""

from __future__ import annotations

from dataclasses import dataclass

# Relative factors fixed by the SPEC; only ``eps`` depends on the part.
LENGTH_REL = 1e-9  # eps = LENGTH_REL * D
U_MARGIN = 1e-9  # contact parameter must lie in [U_MARGIN, 1 - U_MARGIN]
FC_REL = 1e-9  # min |lambda| > FC_REL * max |lambda|
PARALLEL = 1e-12  # |n_a x n_b| <= PARALLEL means parallel
COLLINEAR = 1e-12  # cleaning: |d1 x d2| <= COLLINEAR |d1| |d2|
PRELOAD_REL = 1e-9  # sum_right lambda m_x < -PRELOAD_REL * sum lambda
POSE_THETA = 1e-7  # two poses are equal within this angle (rad) ...
POSE_POS_REL = 1e-7  # ... and this fraction of D for the reference point
# Coordinates the model can work with: squares and products of lengths stay finite,
# and a vertex's floating-point spacing (its magnitude times FLOAT_REL) is below eps.
COORD_MAX = 1e100
FLOAT_REL = 2.0**-52
# exact arc poses: companion eigenvalues this close to the unit circle (in |z|) are kept
# as near-real roots (double roots move off it by the square root of rounding)
ARC_ROOT_WINDOW = 0.05
# pruning (never a validity test): normals this far (rad) inside a half-plane rule out V5
CLOSURE_MARGIN = 1e-6
# pruning: the fourth contact's closure/preload parameter range is widened by this
RANGE_MARGIN = 1e-9
ARC_APPROX_REL = 0.25  # chords standing in for arcs deviate by at most this fraction of eps


@dataclass(frozen=True)
class Tolerance:
    """Tolerances for one part, in the kit's length unit."""

    diameter: float

    @property
    def eps(self) -> float:
        return LENGTH_REL * self.diameter

    u_margin: float = U_MARGIN
    fc_rel: float = FC_REL
    parallel: float = PARALLEL
    collinear: float = COLLINEAR
    preload_rel: float = PRELOAD_REL
    pose_theta: float = POSE_THETA
    root_window: float = ARC_ROOT_WINDOW
    closure_margin: float = CLOSURE_MARGIN
    range_margin: float = RANGE_MARGIN

    @property
    def pose_pos(self) -> float:
        return POSE_POS_REL * self.diameter

    @property
    def search_slack(self) -> float:
        """Extra room on search bounds; only makes candidate sets larger, never smaller."""
        return 1e-6 * self.diameter + 10 * self.eps
