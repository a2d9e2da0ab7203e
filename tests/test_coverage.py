"""The coverage planner's boustrophedon and the polished-area map's grid and metrics
(diagrams/coverage.py), in plain numpy: the path covers the footprint at the given spacing,
with its lift-offs counted; the grid's cell areas are the surface's; the metrics count the
upper surface."""

import math

import numpy as np
import pytest

from mobile_osf.diagrams.coverage import (
    CoveragePathConfig,
    PartFootprint,
    WorkpieceSurface,
    coverage_metrics,
    make_dose_grid,
    plan_coverage_path,
)


def distance_to_strokes(points: np.ndarray, strokes: np.ndarray) -> np.ndarray:
    """Distance of each point (N x 2) to the nearest stroke segment (S x 2 x 2)."""
    a = strokes[:, 0][None]  # 1 x S x 2
    d = (strokes[:, 1] - strokes[:, 0])[None]
    t = np.einsum(
        "nsk,nsk->ns", points[:, None] - a, np.broadcast_to(d, (len(points), *d.shape[1:]))
    )
    t = np.clip(t / np.maximum(np.einsum("sk,sk->s", d[0], d[0]), 1e-300), 0, 1)
    nearest = a + t[..., None] * d
    return np.linalg.norm(points[:, None] - nearest, axis=-1).min(axis=1)


def inside(footprint: PartFootprint, n: int = 120) -> np.ndarray:
    """A grid of points (N x 2) over the footprint, its edge included."""
    c = np.asarray(footprint.center_W)
    half = 0.5 * np.asarray(footprint.size_m)
    x, y = np.meshgrid(np.linspace(-half[0], half[0], n), np.linspace(-half[1], half[1], n))
    p = np.column_stack([x.ravel(), y.ravel()])
    if footprint.shape == "ellipse":
        p = p[(p[:, 0] / half[0]) ** 2 + (p[:, 1] / half[1]) ** 2 <= 1.0]
    return p + c


@pytest.mark.parametrize(
    "size, spacing, axis",
    [([1.2, 0.5], 0.08, "x"), ([1.2, 0.48], 0.08, "x"), ([0.3, 0.9], 0.05, "x"),
     ([0.7, 0.45], 0.1, "y")],
)  # fmt: skip
def test_strokes_cover_a_rectangle_at_the_spacing(size, spacing, axis):
    """Every point of the rectangle lies within half a spacing of a stroke; the strokes are
    exactly a spacing apart, ceil(width / spacing) of them (0.48 / 0.08: exactly 6), run
    the rectangle's whole length, alternate in direction, and with lift-offs between them
    the plan counts one fewer lift-off than strokes."""
    footprint = PartFootprint(shape="rectangle", center_W=[0.3, -0.2], size_m=size)
    config = CoveragePathConfig(pad_width_m=spacing + 0.02, overlap_m=0.02, stroke_axis=axis)
    path = plan_coverage_path(footprint, config)
    strokes = path.strokes_xy()
    along = 0 if axis == "x" else 1
    width = size[1 - along]
    assert path.num_strokes == len(strokes) == math.ceil(width / spacing - 1e-9)
    assert distance_to_strokes(inside(footprint), strokes).max() <= 0.5 * spacing + 1e-9
    across = strokes[:, 0, 1 - along]
    np.testing.assert_allclose(np.diff(across), spacing, rtol=1e-12)
    np.testing.assert_allclose(np.abs(strokes[:, 1, along] - strokes[:, 0, along]), size[along])
    directions = np.sign(strokes[:, 1, along] - strokes[:, 0, along])
    assert np.all(directions[1:] == -directions[:-1])
    assert path.planned_liftoffs == path.num_strokes - 1
    # The strokes are on the surface (its height unknown to the plan: z is nan), the
    # transfers in the air above the part's top.
    air = path.waypoints_W[~np.isnan(path.waypoints_W[:, 2]), 2]
    np.testing.assert_allclose(air, footprint.height_m[1] + config.clearance_m)
    assert path.in_contact.sum() == path.num_strokes


def test_without_lift_offs_the_turns_stay_on_the_surface():
    """lift_between_strokes false: one on-surface turn between strokes, no lift-off."""
    footprint = PartFootprint(shape="rectangle", size_m=[1.0, 0.4])
    path = plan_coverage_path(footprint, CoveragePathConfig(lift_between_strokes=False))
    assert path.planned_liftoffs == 0
    assert path.kind.count("turn") == path.num_strokes - 1
    assert path.in_contact.all()
    assert np.isnan(path.waypoints_W[:, 2]).all()


def test_strokes_cover_the_canopys_upper_surface_within_the_pad():
    """On the canopy's elliptical footprint the strokes end on its edge (less the margin:
    the pad's centre stays over the part) and every point of the upper surface (normal
    within 60 deg of vertical, what coverage_fraction counts; the planner does not know
    it) is within the pad's half width of the path. The footprint's steep rim between two
    strokes' ends is not: a point on the edge at y = 0.334 m is 5.4 cm from the nearest."""
    footprint = PartFootprint()  # the canopy: 2.0 x 0.8 m
    config = CoveragePathConfig(pad_width_m=0.1, overlap_m=0.02)
    path = plan_coverage_path(footprint, config)
    strokes = path.strokes_xy()
    assert path.num_strokes == 10  # 0.8 / 0.08
    ends = strokes.reshape(-1, 2)
    np.testing.assert_allclose((ends[:, 0] / 1.0) ** 2 + (ends[:, 1] / 0.4) ** 2, 1.0)
    canopy = WorkpieceSurface(
        kind="ellipsoid", center_B=np.zeros(3), size=np.array([1.0, 0.4, 0.4])
    )
    points = inside(footprint, 200)
    upper = canopy.normal(points[:, 0], points[:, 1])[:, 2] >= math.cos(math.radians(60))
    assert distance_to_strokes(points[upper], strokes).max() <= 0.5 * config.pad_width_m
    margin = plan_coverage_path(footprint, CoveragePathConfig(edge_margin_m=0.05))
    lengths = np.abs(np.diff(margin.strokes_xy()[:, :, 0], axis=1)).ravel()
    np.testing.assert_allclose(lengths, np.abs(np.diff(strokes[:, :, 0], axis=1)).ravel() - 0.1)


def test_path_config_refuses_an_overlap_as_wide_as_the_pad():
    with pytest.raises(ValueError, match="overlap_m must be below pad_width_m"):
        plan_coverage_path(PartFootprint(), CoveragePathConfig(pad_width_m=0.1, overlap_m=0.1))


def test_grid_areas_are_the_surfaces():
    """A hemisphere's cells sum to its area 2 pi R^2 (within 3 %: the rim's density is
    clamped), the cells within 60 deg of vertical to its cap's, pi R^2 (within 3 %: whole
    cells at the cap's edge); a box top's cells to the top's area exactly."""
    R = 0.4
    sphere = WorkpieceSurface(kind="ellipsoid", center_B=np.zeros(3), size=np.full(3, R))
    grid = make_dose_grid(sphere, 0.01, 60.0)
    assert grid.cell_area_m2.sum() == pytest.approx(2 * math.pi * R**2, rel=3e-2)
    assert grid.cell_area_m2[grid.upper].sum() == pytest.approx(math.pi * R**2, rel=3e-2)
    box = WorkpieceSurface(
        kind="box_top", center_B=np.array([0.1, 0, -0.025]), size=np.array([0.8, 0.6, 0.05])
    )
    grid = make_dose_grid(box, 0.03, 60.0)
    assert grid.cell_area_m2.sum() == pytest.approx(0.48, rel=1e-12)
    assert grid.upper.all()
    np.testing.assert_allclose(grid.surface.height(np.array([0.0]), np.array([0.0])), 0.0)


def test_deposit_keeps_the_load_and_shares_it_by_distance():
    """A load at a cell centre stays in that cell; halfway between two centres it splits
    evenly; off the grid it is dropped; inside, nothing is lost."""
    box = WorkpieceSurface(kind="box_top", center_B=np.zeros(3), size=np.array([0.2, 0.1, 0.05]))
    grid = make_dose_grid(box, 0.05, 60.0)  # 4 x 2 cells
    out = grid.deposit(np.array([-0.075]), np.array([-0.025]), np.array([2.0]))
    np.testing.assert_allclose(out, [2, 0, 0, 0, 0, 0, 0, 0], atol=1e-12)
    out = grid.deposit(np.array([-0.05]), np.array([-0.025]), np.array([2.0]))
    np.testing.assert_allclose(out, [1, 1, 0, 0, 0, 0, 0, 0], atol=1e-12)
    assert grid.deposit(np.array([0.2]), np.array([0.0]), np.array([1.0])).sum() == 0.0
    rng = np.random.default_rng(0)
    x, y, w = rng.uniform(-0.1, 0.1, 50), rng.uniform(-0.05, 0.05, 50), rng.uniform(0, 1, 50)
    both = grid.deposit(x, y, np.stack([w, 2 * w]))
    np.testing.assert_allclose(both.sum(axis=1), [w.sum(), 2 * w.sum()])


def test_metrics_count_the_upper_surface_by_area():
    """A dose above the threshold over the whole upper surface is full coverage with no
    spread (CV 0); over the half x > 0 it is half; a dose only on the rim (outside the
    upper surface) covers nothing; the CV is the area-weighted one."""
    sphere = WorkpieceSurface(kind="ellipsoid", center_B=np.zeros(3), size=np.full(3, 0.4))
    grid = make_dose_grid(sphere, 0.02, 60.0)
    xc, _ = grid.centers()
    full = coverage_metrics(grid, np.where(grid.upper, 50.0, 0.0), 10.0)
    assert full["coverage_fraction"] == pytest.approx(1.0)
    assert full["dose_cv"] == pytest.approx(0.0, abs=1e-12)
    half = coverage_metrics(grid, np.where(xc > 0, 50.0, 0.0), 10.0)
    assert half["coverage_fraction"] == pytest.approx(0.5, abs=0.02)
    rim = coverage_metrics(grid, np.where(grid.upper, 0.0, 50.0), 10.0)
    assert rim["coverage_fraction"] == 0.0 and rim["dose_cv"] is None
    two = coverage_metrics(grid, np.where(xc > 0, 30.0, 60.0), 10.0)
    w = grid.cell_area_m2[grid.upper]
    d = np.where(xc > 0, 30.0, 60.0)[grid.upper]
    mean = np.average(d, weights=w)
    assert two["dose_cv"] == pytest.approx(np.sqrt(np.average((d - mean) ** 2, weights=w)) / mean)
