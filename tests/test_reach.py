"""The reach check of diagrams/reach.py (IK on the robot alone): the pad reaches the crown
and a flank normal to the surface from the flank's own side, not a far flank from a base
kept beside the near one, and the coarse reachability map covers the upper surface (what
the README states for polish_canopy)."""

import math

import numpy as np

from mobile_osf.diagrams.coverage import WorkpieceSurface, make_dose_grid
from mobile_osf.diagrams.reach import ik_plant, reachability_map, reachable
from mobile_osf.diagrams.scenario import DEFAULT_Q0

CANOPY = WorkpieceSurface(kind="ellipsoid", center_B=np.zeros(3), size=np.array([1.0, 0.4, 0.4]))
# The canopy's frame in the world (models/canopy_scene.dmd.yaml).
P_WB = np.array([0.0, 0.0, 0.45])


def surface_point(x: float, y: float) -> tuple[np.ndarray, np.ndarray]:
    """The canopy's surface point over (x, y) in the world and its inward normal."""
    z = float(CANOPY.height(np.array(x), np.array(y)))
    n = CANOPY.normal(np.array(x), np.array(y))
    return np.array([x, y, z]) + P_WB, -np.asarray(n, float)


def guess_from(side: float, x: float) -> np.ndarray:
    q = np.array(DEFAULT_Q0, float)
    q[0], q[1], q[2] = x, side * 0.72, -side * math.pi / 2
    return q


def test_the_far_flank_is_out_of_reach_from_beside_the_near_one():
    """From the -y side (base at y <= -0.82 m) the pad reaches the near flank (y = -0.30 m)
    but not the far one (y = +0.30 m), which it reaches from the +y side."""
    plant = ik_plant()
    near, n_near = surface_point(0.0, -0.30)
    far, n_far = surface_point(0.0, 0.30)
    ok, q = reachable(plant, near, n_near, -1.0, guess_from(-1.0, 0.0), clearance_y_m=0.82)
    assert ok and q[1] <= -0.82 + 1e-6
    ok, _ = reachable(plant, far, n_far, -1.0, guess_from(-1.0, 0.0), clearance_y_m=0.82)
    assert not ok
    ok, q = reachable(plant, far, n_far, 1.0, guess_from(1.0, 0.0), clearance_y_m=0.82)
    assert ok and q[1] >= 0.82 - 1e-6


def test_coarse_reachability_map_covers_the_upper_surface():
    """At 20 cm cells every upper-surface cell is reached from its own side."""
    grid = make_dose_grid(CANOPY, 0.2, 60.0)
    reached = reachability_map(grid, P_WB)
    assert grid.upper.sum() > 10
    assert (reached == grid.upper).all()
