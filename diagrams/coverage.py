"""Coverage of a workpiece: the planner's boustrophedon path and the polished-area map's
geometry and metrics, in plain numpy (no simulator).

The path is planned from what a planner is given about the part, :class:`PartFootprint`
(its x-y footprint and height range in the world), never from its surface: on a stroke the
pad's height is the force axis's business, so a stroke's waypoints carry ``z = nan``.

The map is a grid over the workpiece's upper surface in its body frame (:class:`DoseGrid`),
whose surface the map does know (read from the model, diagrams/polishing_dose.py): each
cell's area measured on the surface and its normal's tilt from vertical.
"""

import math
from dataclasses import dataclass

import numpy as np

from mobile_osf.controllers.checks import Config, rng

FOOTPRINT_SHAPES = ("ellipse", "rectangle")
STROKE_AXES = ("x", "y")


@dataclass(kw_only=True)
class PartFootprint(Config, prefix="footprint"):
    """What the planner is told about the part: an axis-aligned footprint in the world's
    x-y plane and the part's height range. The defaults are the canopy's
    (models/canopy.sdf on its stand, models/canopy_scene.dmd.yaml)."""

    # "ellipse" (size = the two diameters) or "rectangle" (size = the two side lengths).
    shape: str = rng("ellipse", choices=FOOTPRINT_SHAPES)
    # Centre of the footprint [x, y] in the world, m, each in [-100, 100].
    center_W: list[float] = rng([0.0, 0.0], low=-100, high=100, unit="m", size=2)
    # Full extent along world x and y, m, each in (0, 100].
    size_m: list[float] = rng([2.0, 0.8], low=0, low_open=True, high=100, unit="m", size=2)
    # Lowest and highest point of the part, world z, m, each in [-100, 100], low <= high.
    height_m: list[float] = rng([0.45, 0.85], low=-100, high=100, unit="m", size=2)

    def _cross_checks(self) -> None:
        if self.height_m[0] > self.height_m[1]:
            raise ValueError(f"height_m must be [low, high] with low <= high, got {self.height_m}")


@dataclass(kw_only=True)
class CoveragePathConfig(Config, prefix="coverage_path"):
    """A boustrophedon over the footprint: parallel strokes spaced by the pad's width less
    an overlap, alternating in direction."""

    # The pad's width across a stroke (the disc's diameter, models/polishing_tool.sdf), m,
    # in (0, 1].
    pad_width_m: float = rng(0.10, low=0, low_open=True, high=1, unit="m")
    # How much adjacent strokes' pad tracks overlap, m, in [0, 1], less than pad_width_m:
    # the strokes are pad_width_m - overlap_m apart.
    overlap_m: float = rng(0.02, low=0, high=1, unit="m")
    # The world axis the strokes run along: "x" (the canopy's length: fewer, longer
    # strokes) or "y".
    stroke_axis: str = rng("x", choices=STROKE_AXES)
    # How far inside the footprint's edge a stroke ends, m, in [0, 10]: 0 runs the pad's
    # centre to the edge (the pad reaches half its width beyond a stroke's end).
    edge_margin_m: float = rng(0.0, low=0, high=10, unit="m")
    # True: the pad lifts off between strokes (a planned lift-off, counted); False: it
    # stays on the surface through the turn to the next stroke.
    lift_between_strokes: bool = True
    # Height of a lift-off's transfer above the part's top (height_m[1]), m, in [0, 1].
    clearance_m: float = rng(0.03, low=0, high=1, unit="m")

    def _cross_checks(self) -> None:
        if not self.overlap_m < self.pad_width_m:
            raise ValueError(
                f"overlap_m must be below pad_width_m ({self.pad_width_m:g} m), got "
                f"{self.overlap_m!r}"
            )

    @property
    def spacing_m(self) -> float:
        """The distance between adjacent strokes, m."""
        return self.pad_width_m - self.overlap_m


SEGMENT_KINDS = ("stroke", "turn", "lift", "transfer", "land")


@dataclass(frozen=True)
class CoveragePath:
    """A planned coverage path: waypoints joined by straight segments.

    ``waypoints_W`` (K x 3, world, m): x, y, and z where the planner sets it (a lift-off's
    transfer height); ``z = nan`` where the pad is on the surface, whose height the force
    axis finds. ``kind`` (K - 1): each segment's :data:`SEGMENT_KINDS` entry: ``stroke``
    (on the surface, polishing), ``turn`` (on the surface, to the next stroke), ``lift``
    (a planned lift-off, from the surface up to the transfer height), ``transfer`` (in the
    air), ``land`` (down to the next stroke's start). ``stroke`` (K - 1): the stroke index
    of a stroke segment, -1 for the others. It starts at the first stroke's start: the
    approach to it is the task's."""

    waypoints_W: np.ndarray
    kind: tuple[str, ...]
    stroke: np.ndarray
    spacing_m: float

    @property
    def in_contact(self) -> np.ndarray:
        """Per segment: True where the pad is planned on the surface."""
        return np.array([k in ("stroke", "turn") for k in self.kind])

    @property
    def num_strokes(self) -> int:
        return int(self.stroke.max()) + 1 if self.stroke.size else 0

    @property
    def planned_liftoffs(self) -> int:
        """How many times the plan lifts the pad off the surface."""
        return sum(k == "lift" for k in self.kind)

    def strokes_xy(self) -> np.ndarray:
        """(strokes x 2 x 2): each stroke's start and end [x, y], in the order flown."""
        index = np.flatnonzero(self.stroke >= 0)
        xy = self.waypoints_W[:, :2]
        return np.stack([np.stack([xy[i], xy[i + 1]]) for i in index])


def _stroke_offsets(width_m: float, spacing_m: float) -> np.ndarray:
    """Stroke positions across a band of ``width_m`` centred on 0: exactly ``spacing_m``
    apart, as few as put every point of the band within half a spacing of one."""
    # The 1e-9: a width that is a whole number of spacings needs no extra stroke.
    count = max(1, math.ceil(width_m / spacing_m - 1e-9))
    return (np.arange(count) - 0.5 * (count - 1)) * spacing_m


def plan_coverage_path(footprint: PartFootprint, config: CoveragePathConfig) -> CoveragePath:
    """The boustrophedon over ``footprint``: strokes along ``config.stroke_axis``, spaced
    ``config.spacing_m`` apart, centred across the footprint (every point of its width
    within half a spacing of a stroke), alternating in direction, each spanning the
    footprint along the stroke (an ellipse's chord at the stroke) less the edge margin.
    Between strokes either a planned lift-off (lift to ``clearance_m`` above the part's
    top, transfer, land) or a turn on the surface."""
    footprint.validate()
    config.validate()
    along = 0 if config.stroke_axis == "x" else 1
    across = 1 - along
    half = 0.5 * np.asarray(footprint.size_m, float)
    center = np.asarray(footprint.center_W, float)
    offsets = _stroke_offsets(2.0 * half[across], config.spacing_m)
    z_air = footprint.height_m[1] + config.clearance_m
    points: list[tuple[float, float, float]] = []
    kinds: list[str] = []
    strokes: list[int] = []
    for k, u in enumerate(offsets):
        if footprint.shape == "ellipse":
            # The chord at the stroke (0 if the stroke lies beyond the footprint, which a
            # centred stroke never does).
            reach = half[along] * math.sqrt(max(0.0, 1.0 - (u / half[across]) ** 2))
        else:
            reach = half[along]
        reach = max(0.0, reach - config.edge_margin_m)
        ends = (-reach, reach) if k % 2 == 0 else (reach, -reach)
        stroke = []
        for s in ends:
            p = np.empty(2)
            p[along], p[across] = s, u
            stroke.append(center + p)
        if points:
            if config.lift_between_strokes:
                last = points[-1]
                points.append((last[0], last[1], z_air))
                kinds.append("lift")
                strokes.append(-1)
                points.append((stroke[0][0], stroke[0][1], z_air))
                kinds.append("transfer")
                strokes.append(-1)
                kinds.append("land")
            else:
                kinds.append("turn")
            strokes.append(-1)
        points.append((stroke[0][0], stroke[0][1], math.nan))
        points.append((stroke[1][0], stroke[1][1], math.nan))
        kinds.append("stroke")
        strokes.append(k)
    return CoveragePath(
        waypoints_W=np.array(points),
        kind=tuple(kinds),
        stroke=np.array(strokes, dtype=int),
        spacing_m=config.spacing_m,
    )


# ---------------------------------------------------------------------------------------
# The map's grid over a workpiece's upper surface.

SURFACE_KINDS = ("ellipsoid", "box_top")

# Below this |n_z| (87 deg from vertical) a rim sample's area density 1/n_z is clamped: the
# ellipsoid's rim is vertical, its area density infinite (integrable). Rim cells are far
# outside any upper-surface mask; only their area on the map is underestimated.
_MIN_NORMAL_Z = 0.05
# Samples per cell side for the cells' surface areas.
_AREA_SAMPLES = 8


@dataclass(frozen=True)
class WorkpieceSurface:
    """The upper surface of a workpiece in its body frame B: the top half of an ellipsoid
    (``size`` = its three radii) or the top face of a box (``size`` = its three side
    lengths), centred at ``center_B`` with the body's axes."""

    kind: str
    center_B: np.ndarray
    size: np.ndarray

    def footprint_half(self) -> np.ndarray:
        """Half extents of the footprint along B's x and y, m."""
        return self.size[:2] if self.kind == "ellipsoid" else 0.5 * self.size[:2]

    def inside(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Whether each (x, y) in B lies over the surface."""
        u, v = x - self.center_B[0], y - self.center_B[1]
        a, b = self.footprint_half()
        if self.kind == "ellipsoid":
            return (u / a) ** 2 + (v / b) ** 2 < 1.0
        return (np.abs(u) <= a) & (np.abs(v) <= b)

    def height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The surface's z in B above each (x, y) (its lowest, the rim, outside)."""
        if self.kind == "box_top":
            return np.full(np.broadcast(x, y).shape, self.center_B[2] + 0.5 * self.size[2])
        a, b, c = self.size
        u, v = x - self.center_B[0], y - self.center_B[1]
        return self.center_B[2] + c * np.sqrt(np.clip(1.0 - (u / a) ** 2 - (v / b) ** 2, 0, 1))

    def normal(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The outward unit normal (..., 3) in B of the surface above each (x, y) (at the
        rim, horizontal, outside)."""
        shape = np.broadcast(x, y).shape
        if self.kind == "box_top":
            n = np.zeros((*shape, 3))
            n[..., 2] = 1.0
            return n
        a, b, c = self.size
        u, v = x - self.center_B[0], y - self.center_B[1]
        w = np.sqrt(np.clip(1.0 - (u / a) ** 2 - (v / b) ** 2, 0, 1)) * c
        n = np.empty((*shape, 3))
        n[..., 0] = u / a**2
        n[..., 1] = v / b**2
        n[..., 2] = w / c**2
        n /= np.sqrt(np.einsum("...k,...k->...", n, n))[..., None]
        return n


@dataclass(frozen=True)
class DoseGrid:
    """A grid of ``ny`` x ``nx`` cells over the x-y of a workpiece's surface, in its body
    frame B; cell (j, i) is ``y_edges[j:j+2]`` x ``x_edges[i:i+2]``, flat index
    ``j * nx + i``.

    ``cell_area_m2`` (ny x nx): each cell's area measured on the surface (the part of the
    cell over it: 0 for a cell beside the footprint). ``normal_z`` (ny x nx): the vertical
    component of the surface normal at the cell's centre (0 outside the footprint).
    ``upper`` (ny x nx): the cells whose centre lies over the surface with the normal
    within ``max_tilt_deg`` of vertical, the upper surface the coverage metrics count."""

    surface: WorkpieceSurface
    x_edges: np.ndarray
    y_edges: np.ndarray
    cell_area_m2: np.ndarray
    normal_z: np.ndarray
    upper: np.ndarray
    max_tilt_deg: float

    @property
    def nx(self) -> int:
        return self.x_edges.size - 1

    @property
    def ny(self) -> int:
        return self.y_edges.size - 1

    @property
    def num_cells(self) -> int:
        return self.nx * self.ny

    def centers(self) -> tuple[np.ndarray, np.ndarray]:
        """Cell centres (ny x nx each), x and y in B."""
        xc = 0.5 * (self.x_edges[:-1] + self.x_edges[1:])
        yc = 0.5 * (self.y_edges[:-1] + self.y_edges[1:])
        return np.meshgrid(xc, yc)

    def cell_index(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The flat cell index of each (x, y) in B, -1 off the grid."""
        i = np.floor((x - self.x_edges[0]) / (self.x_edges[1] - self.x_edges[0])).astype(int)
        j = np.floor((y - self.y_edges[0]) / (self.y_edges[1] - self.y_edges[0])).astype(int)
        on = (i >= 0) & (i < self.nx) & (j >= 0) & (j < self.ny)
        return np.where(on, j * self.nx + i, -1)

    def deposit(self, x: np.ndarray, y: np.ndarray, weights: np.ndarray) -> np.ndarray:
        """Loads ``weights`` (N, or K x N for K loads at once) at points (x, y) in B, each
        shared among the four cells around it, bilinearly by the distance to their
        centres ("cloud in cell"; beyond the outermost centres, to the edge cells); points
        off the grid are dropped. Returns the loads per cell, flat (``num_cells``, or K x
        ``num_cells``); the sum of the kept weights is kept exactly. A contact face is
        about as large as a cell: binned whole at one point, a stroke's map comes out
        striped by where the points happen to run."""
        dx = self.x_edges[1] - self.x_edges[0]
        dy = self.y_edges[1] - self.y_edges[0]
        on = (
            (x >= self.x_edges[0]) & (x < self.x_edges[-1])
            & (y >= self.y_edges[0]) & (y < self.y_edges[-1])
        )  # fmt: skip
        fx = (x[on] - self.x_edges[0]) / dx - 0.5
        fy = (y[on] - self.y_edges[0]) / dy - 0.5
        i0, j0 = np.floor(fx).astype(int), np.floor(fy).astype(int)
        tx, ty = fx - i0, fy - j0
        # The neighbour beyond an outermost centre is the edge cell itself.
        i1 = np.minimum(i0 + 1, self.nx - 1)
        j1 = np.minimum(j0 + 1, self.ny - 1)
        i0 = np.maximum(i0, 0)
        j0 = np.maximum(j0, 0)
        cells = np.concatenate(
            [j0 * self.nx + i0, j0 * self.nx + i1, j1 * self.nx + i0, j1 * self.nx + i1]
        )
        share = np.concatenate([(1 - tx) * (1 - ty), tx * (1 - ty), (1 - tx) * ty, tx * ty])
        loads = np.atleast_2d(weights)[:, on]
        out = np.stack(
            [
                np.bincount(cells, weights=np.tile(w, 4) * share, minlength=self.num_cells)
                for w in loads
            ]
        )
        return out if np.ndim(weights) == 2 else out[0]


def make_dose_grid(surface: WorkpieceSurface, cell_m: float, max_tilt_deg: float) -> DoseGrid:
    """Square-ish cells of at most ``cell_m`` over the surface's footprint; each cell's
    surface area from an 8 x 8 sampling of its area density 1 / n_z."""
    half = surface.footprint_half()
    lo = surface.center_B[:2] - half
    hi = surface.center_B[:2] + half
    counts = np.maximum(1, np.ceil((hi - lo) / cell_m - 1e-9).astype(int))
    x_edges = np.linspace(lo[0], hi[0], counts[0] + 1)
    y_edges = np.linspace(lo[1], hi[1], counts[1] + 1)
    dx, dy = x_edges[1] - x_edges[0], y_edges[1] - y_edges[0]
    k = _AREA_SAMPLES
    sub = (np.arange(k) + 0.5) / k
    xs = (x_edges[:-1, None] + dx * sub[None, :]).ravel()  # nx*k
    ys = (y_edges[:-1, None] + dy * sub[None, :]).ravel()  # ny*k
    X, Y = np.meshgrid(xs, ys)
    density = np.where(
        surface.inside(X, Y),
        1.0 / np.maximum(surface.normal(X, Y)[..., 2], _MIN_NORMAL_Z),
        0.0,
    )
    area = density.reshape(counts[1], k, counts[0], k).sum(axis=(1, 3)) * dx * dy / k**2
    xc, yc = np.meshgrid(0.5 * (x_edges[:-1] + x_edges[1:]), 0.5 * (y_edges[:-1] + y_edges[1:]))
    over = surface.inside(xc, yc)
    normal_z = np.where(over, surface.normal(xc, yc)[..., 2], 0.0)
    upper = over & (normal_z >= math.cos(math.radians(max_tilt_deg)) - 1e-12)
    return DoseGrid(
        surface=surface,
        x_edges=x_edges,
        y_edges=y_edges,
        cell_area_m2=area,
        normal_z=normal_z,
        upper=upper,
        max_tilt_deg=float(max_tilt_deg),
    )


def per_area(integral: np.ndarray, grid: DoseGrid) -> np.ndarray:
    """A per-cell integral over the cell's surface (ny x nx, or flat) divided by the cell's
    surface area: the cell's average per unit area (0 where a cell has no surface)."""
    area = grid.cell_area_m2.reshape(np.shape(integral))
    return np.divide(integral, area, out=np.zeros(np.shape(integral)), where=area > 0)


def coverage_metrics(grid: DoseGrid, dose: np.ndarray, threshold: float) -> dict:
    """``coverage_fraction``: the share of the upper surface's area (``grid.upper``) whose
    cell's dose (per unit area, ny x nx) exceeds ``threshold``; ``dose_cv``: the
    coefficient of variation (standard deviation / mean, both area-weighted) of the dose
    over the covered cells (None when none is covered); ``upper_surface_area_m2``."""
    area = grid.cell_area_m2
    upper = grid.upper
    covered = upper & (dose > threshold)
    total = float(area[upper].sum())
    fraction = float(area[covered].sum() / total) if total > 0 else None
    cv = None
    if covered.any():
        w = area[covered]
        d = dose[covered]
        mean = float(np.sum(w * d) / np.sum(w))
        std = float(np.sqrt(np.sum(w * (d - mean) ** 2) / np.sum(w)))
        cv = std / mean if mean > 0 else None
    return {"coverage_fraction": fraction, "dose_cv": cv, "upper_surface_area_m2": total}
