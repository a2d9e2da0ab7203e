"""The polished-area map: Preston's dose and the dwell accumulated per cell of a grid over
the workpiece's surface, from the plant's hydroelastic contact surface.

Preston's equation, the standard model of material removal in polishing: the removal rate
is ``k_p p |v|`` (pressure times sliding speed). Per cell, the map integrates over the
contact surface inside the cell and over time

- the Preston dose ``k_p * int int p |v_slide| dA dt`` (``dose_integral``; with ``k_p`` in
  1/Pa = m^2/N, m^3: the volume removed from the cell), and
- the dwell ``int int p dA dt`` (``dwell_integral``, N s: the normal impulse the cell took).

The contact surface's faces are split into small triangles, each shared among the cells
around its centroid; their areas are projected on the workpiece's surface (a face on the
pad's rim, across the surface, bears on none of it: on a flat surface the dwell's sum is
the normal force's impulse exactly); the sliding velocity is that of the pad body's
material point relative to the workpiece body's at the triangle's centroid, its component
along the surface's normal removed. Divided by each cell's surface area
(:func:`mobile_osf.diagrams.coverage.per_area`) they are the map: the dose per unit area
(m, the depth removed; with the default ``k_p`` = 1 /Pa it reads as ``int p |v| dt`` in
Pa m) and the dwell per unit area (Pa s).
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Box, Ellipsoid, Meshcat, SceneGraphInspector
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.plant import ContactResults, MultibodyPlant
from pydrake.systems.framework import Context, Diagram, DiscreteValues, LeafSystem

from mobile_osf.controllers.checks import Config, rng
from mobile_osf.diagrams.coverage import (
    DoseGrid,
    WorkpieceSurface,
    coverage_metrics,
    make_dose_grid,
    per_area,
)

# The body of each scene that the map is drawn over (a scene's workpiece).
WORKPIECES = {"canopy": "canopy", "table": "table"}


@dataclass(kw_only=True)
class CoverageConfig(Config, prefix="coverage"):
    """The polished-area map (diagrams/polishing_dose.py) and its metrics."""

    # True: the run accumulates the map (scene canopy or table) and writes coverage.npz,
    # coverage.png and the metrics coverage_fraction, dose_cv; False: none of it.
    enabled: bool = False
    # The map's update period, s, in (0, 1]: each update adds the contact it reads times
    # the period. 20 ms: the pad moves 2.5 mm between updates at polish_moving's 0.13 m/s
    # peak, 40 samples over its 10 cm crossing a point (an update on the canopy costs
    # 0.6-1.4 ms, growing with the contact surface: at 50 Hz about 5 % of a run's wall).
    period_s: float = rng(0.02, low=0, low_open=True, high=1, unit="s")
    # Side of the grid's cells (at most; the footprint is split evenly), m, in [0.005, 1].
    cell_m: float = rng(0.02, low=0.005, high=1, unit="m")
    # Preston's coefficient k_p, 1/Pa (m^2/N), in (0, 1e3]: scales the dose only. The
    # default 1 is not a material's (those are ~1e-13 /Pa): the dose then reads as
    # int p |v| dt, Pa m.
    preston_coefficient: float = rng(1.0, low=0, low_open=True, high=1e3, unit="1/Pa")
    # A cell counts as polished when int p |v| dt over it (per unit area; the dose divided
    # by k_p) exceeds this, Pa m, in [0, 1e9]. One pass of the pad deposits about the mean
    # pressure times the pad's chord over the point (10 N on the 5 cm disc: 1.3e3 Pa x
    # 0.1 m = 127 Pa m on its centre line); 10 is a touch, 8 % of that.
    dose_threshold_Pa_m: float = rng(10.0, low=0, high=1e9, unit="Pa m")
    # The upper surface the metrics count: cells whose surface normal is within this angle
    # of vertical, deg, in (0, 90].
    max_tilt_deg: float = rng(60.0, low=0, low_open=True, high=90, unit="deg")


def workpiece_surface(
    plant: MultibodyPlant, inspector: SceneGraphInspector, body_name: str
) -> WorkpieceSurface:
    """The upper surface of ``body_name``'s collision geometry, in its body frame: the top
    half of an Ellipsoid or a Box's top face, the shape as the model declares it (so the
    map knows the surface the controller does not)."""
    body = plant.GetBodyByName(body_name)
    for geometry in plant.GetCollisionGeometriesForBody(body):
        shape = inspector.GetShape(geometry)
        X_BG = inspector.GetPoseInFrame(geometry)
        if not np.allclose(X_BG.rotation().matrix(), np.eye(3), atol=1e-9):
            continue
        if isinstance(shape, Ellipsoid):
            size = np.array([shape.a(), shape.b(), shape.c()])
            return WorkpieceSurface(kind="ellipsoid", center_B=X_BG.translation(), size=size)
        if isinstance(shape, Box):
            size = np.array([shape.width(), shape.depth(), shape.height()])
            return WorkpieceSurface(kind="box_top", center_B=X_BG.translation(), size=size)
    raise ValueError(
        f"{body_name!r} has no collision ellipsoid or box aligned with its frame: the map needs one"
    )


def face_contributions(
    grid: DoseGrid,
    p_WC: np.ndarray,
    area_m2: np.ndarray,
    n_W: np.ndarray,
    pressure_Pa: np.ndarray,
    X_WB: RigidTransform,
    V_WB: SpatialVelocity,
    X_WP: RigidTransform,
    V_WP: SpatialVelocity,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per face of a contact surface (F faces: centroids ``p_WC`` F x 3, areas, normals
    ``n_W`` F x 3, pressures at the centroids), between the pad body P and the workpiece
    body B: (the centroid's [x, y] in B, F x 2; ``p dA`` N, dA the face's area projected
    on the workpiece's surface; the sliding speed ``|v_slide|`` m/s, of P's material point
    relative to B's at the centroid, tangent to the surface)."""
    R_WB = X_WB.rotation().matrix()
    p_WBo = X_WB.translation()
    p_BC = (p_WC - p_WBo) @ R_WB  # R_BW applied to each row
    n_s_W = grid.surface.normal(p_BC[:, 0], p_BC[:, 1]) @ R_WB.T
    dA = area_m2 * np.abs(np.einsum("ij,ij->i", n_W, n_s_W))
    # The velocity of the pad's material point at each centroid relative to the
    # workpiece's, v_P + w_P x (p - p_P) - v_B - w_B x (p - p_B): a constant plus
    # (w_P - w_B) x p.
    w_P, w_B = V_WP.rotational(), V_WB.rotational()
    p_WPo = X_WP.translation()
    v0 = V_WP.translational() - _cross3(w_P, p_WPo) - V_WB.translational() + _cross3(w_B, p_WBo)
    w = w_P - w_B
    v_rel = np.column_stack(
        [
            v0[0] + w[1] * p_WC[:, 2] - w[2] * p_WC[:, 1],
            v0[1] + w[2] * p_WC[:, 0] - w[0] * p_WC[:, 2],
            v0[2] + w[0] * p_WC[:, 1] - w[1] * p_WC[:, 0],
        ]
    )
    v_slide = v_rel - np.einsum("ij,ij->i", v_rel, n_s_W)[:, None] * n_s_W
    return p_BC[:, :2], pressure_Pa * dA, np.sqrt(np.einsum("ij,ij->i", v_slide, v_slide))


# Each contact face is split into _SUBDIVISION^2 equal triangles before it is shared
# among the cells. The pad's face is a fan of 16 triangles 5 cm long (its mesh resolution,
# 2 cm): whole, their load would land on a ring at 2/3 of the radius.
_SUBDIVISION = 4


def _subtriangle_barycentrics(level: int) -> np.ndarray:
    """Barycentric coordinates (level^2 x 3) of the centroids of the level^2 equal
    triangles of a triangle's regular subdivision."""
    points = []
    for i in range(level):
        for j in range(level - i):
            points.append((i + 1 / 3, j + 1 / 3))
            if i + j < level - 1:
                points.append((i + 2 / 3, j + 2 / 3))
    uv = np.array(points) / level
    return np.column_stack([1.0 - uv.sum(axis=1), uv])


# A face whose normal is more than this far from the workpiece surface's normal (its
# cosine below) is the pad's rim, across the surface: it bears on no area of it.
_MIN_FACE_COS = 0.5


def _cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b of two 3-vectors."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise a x b of N x 3 arrays (np.cross costs ten times as much at these sizes)."""
    return np.column_stack(
        [
            a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1],
            a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
            a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0],
        ]
    )


def facing_triangles(surface, n_ref_W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The faces of a ContactSurface whose normal is within 60 deg of ``n_ref_W`` (either
    sense), polygons fanned into triangles: (corners W, T x 3 x 3; the pressure field at
    the corners, T x 3)."""
    # Drake gives faces and vertices one at a time; only the facing faces' vertices are
    # fetched, the rest is vectorised.
    if surface.is_triangle():
        mesh, field = surface.tri_mesh_W(), surface.tri_e_MN()
    else:
        mesh, field = surface.poly_mesh_W(), surface.poly_e_MN()
    normals = np.array([mesh.face_normal(f) for f in range(surface.num_faces())])
    facing = np.abs(normals.reshape(-1, 3) @ n_ref_W) >= _MIN_FACE_COS
    if surface.is_triangle():
        elements = mesh.triangles()
        triangles = np.array(
            [[elements[f].vertex(k) for k in range(3)] for f in np.flatnonzero(facing)],
            dtype=int,
        ).reshape(-1, 3)
    else:
        # face_data: for each polygon its vertex count, then its vertices.
        data = mesh.face_data()
        starts = []
        k = 0
        while k < len(data):
            starts.append(k)
            k += 1 + data[k]
        data = np.asarray(data)
        starts = np.asarray(starts)[facing]
        fan = data[starts] - 2  # triangles per polygon
        first = np.repeat(starts + 1, fan)
        j = np.arange(fan.sum()) - np.repeat(np.cumsum(fan) - fan, fan) + 1
        triangles = np.column_stack([data[first], data[first + j], data[first + j + 1]])
    used, local = np.unique(triangles, return_inverse=True)
    used = used.tolist()
    p_WV = np.array([mesh.vertex(v) for v in used]).reshape(-1, 3)
    pressure_V = np.array([field.EvaluateAtVertex(v) for v in used])
    local = local.reshape(-1, 3)
    return p_WV[local], pressure_V[local]


def subdivided(corners: np.ndarray, pressures: np.ndarray, level: int) -> tuple[np.ndarray, ...]:
    """Triangles (corners T x 3 x 3, pressures at the corners T x 3) split into level^2
    equal triangles each: (centroids, S x 3; areas, S; unit normals, S x 3; pressures at
    the centroids, S). The pressure field is linear on each contact face, so its value at
    a triangle's centroid times the area is its integral over that triangle, exactly."""
    normal = _cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    double_area = np.sqrt(np.einsum("ij,ij->i", normal, normal))
    keep = double_area > 0
    corners, normal, double_area = corners[keep], normal[keep], double_area[keep]
    bary = _subtriangle_barycentrics(level)  # L^2 x 3
    n = bary.shape[0]
    p_S = np.matmul(bary, corners).reshape(-1, 3)
    pressure = (pressures[keep] @ bary.T).reshape(-1)
    area = np.repeat(0.5 * double_area / n, n)
    n_S = np.repeat(normal / double_area[:, None], n, axis=0)
    return p_S, area, n_S, pressure


class PolishingDose(LeafSystem):
    """The polished-area map of a pad on a workpiece.

    .. pydrake_system::

        name: PolishingDose
        input_ports:
        - contact_results
        - body_poses
        - body_spatial_velocities
        output_ports:
        - dose_integral
        - dwell_integral

    Inputs are the plant's ports of those names. Every ``config.period_s`` (offset 0) it
    reads the hydroelastic contact surfaces between the tool's and the workpiece's
    collision geometries and adds, per cell of ``grid`` (flat, ``grid.num_cells``; each
    face facing the workpiece split into 16 triangles, each shared among the four cells
    around its centroid, :meth:`DoseGrid.deposit`), the
    period times ``k_p sum p |v_slide| dA`` to ``dose_integral`` (m^3 with k_p in 1/Pa)
    and times ``sum p dA`` to ``dwell_integral`` (N s) (module docstring). Both are
    discrete state, exposed as state outputs (no direct feedthrough). Point-pair
    (fallback) contacts carry no pressure field and are not counted.
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        grid: DoseGrid,
        config: CoverageConfig,
        *,
        workpiece_body_name: str,
        tool_body_name: str = "tool",
    ) -> None:
        super().__init__()
        config.validate()
        tool = plant.GetBodyByName(tool_body_name)
        workpiece = plant.GetBodyByName(workpiece_body_name)
        self._tool_index = int(tool.index())
        self._workpiece_index = int(workpiece.index())
        self._tool_geometries = frozenset(plant.GetCollisionGeometriesForBody(tool))
        self._workpiece_geometries = frozenset(plant.GetCollisionGeometriesForBody(workpiece))
        self._grid = grid
        self._preston = config.preston_coefficient
        self._period_s = config.period_s
        self._results_port = self.DeclareAbstractInputPort(
            name="contact_results", model_value=AbstractValue.Make(ContactResults())
        )
        self._poses_port = self.DeclareAbstractInputPort(
            name="body_poses", model_value=AbstractValue.Make([RigidTransform()])
        )
        self._velocities_port = self.DeclareAbstractInputPort(
            name="body_spatial_velocities", model_value=AbstractValue.Make([SpatialVelocity()])
        )
        self._dose = self.DeclareDiscreteState(grid.num_cells)
        self._dwell = self.DeclareDiscreteState(grid.num_cells)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=config.period_s, offset_sec=0.0, update=self._update
        )
        self.DeclareStateOutputPort("dose_integral", self._dose)
        self.DeclareStateOutputPort("dwell_integral", self._dwell)

    @property
    def grid(self) -> DoseGrid:
        return self._grid

    @property
    def preston_coefficient(self) -> float:
        return self._preston

    @property
    def workpiece_index(self) -> int:
        """The workpiece body's index (into ``body_poses``)."""
        return self._workpiece_index

    def _faces(self, context: Context, X_WB: RigidTransform) -> tuple[np.ndarray, ...] | None:
        """The pad-workpiece contact surfaces as small triangles: centroids (W), areas,
        normals (W) and pressures at the centroids, or None without contact."""
        results = self._results_port.Eval(context)
        chunks = []
        tool, workpiece = self._tool_geometries, self._workpiece_geometries
        R_WB = X_WB.rotation().matrix()
        for i in range(results.num_hydroelastic_contacts()):
            surface = results.hydroelastic_contact_info(i).contact_surface()
            m, n = surface.id_M(), surface.id_N()
            if not (m in tool and n in workpiece or n in tool and m in workpiece):
                continue
            # The workpiece's normal where the contact is: the faces across it are the
            # pad's rim.
            p_B = X_WB.inverse().multiply(surface.centroid())
            n_ref_W = R_WB @ self._grid.surface.normal(p_B[0], p_B[1])
            corners, pressures = facing_triangles(surface, n_ref_W)
            if corners.size:
                chunks.append(subdivided(corners, pressures, _SUBDIVISION))
        if not chunks:
            return None
        return tuple(np.concatenate(parts) for parts in zip(*chunks, strict=True))

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        poses = self._poses_port.Eval(context)
        X_WB = poses[self._workpiece_index]
        faces = self._faces(context, X_WB)
        if faces is None:
            return
        velocities = self._velocities_port.Eval(context)
        p_BC, force, speed = face_contributions(
            self._grid,
            *faces,
            X_WB=X_WB,
            V_WB=velocities[self._workpiece_index],
            X_WP=poses[self._tool_index],
            V_WP=velocities[self._tool_index],
        )
        h = self._period_s
        dose_added, dwell_added = self._grid.deposit(
            p_BC[:, 0], p_BC[:, 1], np.stack([(h * self._preston) * force * speed, h * force])
        )
        dose = context.get_discrete_state(self._dose).get_value()
        dwell = context.get_discrete_state(self._dwell).get_value()
        discrete_state.set_value(self._dose, dose + dose_added)
        discrete_state.set_value(self._dwell, dwell + dwell_added)


def add_polishing_dose(builder, station: Diagram, config: CoverageConfig, scene: str):
    """Adds a PolishingDose named ``polishing_dose`` over ``scene``'s workpiece to the
    builder of a diagram holding ``station`` (diagrams/station.py), wired to its plant's
    ports; returns it."""
    from mobile_osf.diagrams.station import station_plant

    plant = station_plant(station)
    inspector = station.GetSubsystemByName("scene_graph").model_inspector()
    body = WORKPIECES[scene]
    grid = make_dose_grid(
        workpiece_surface(plant, inspector, body), config.cell_m, config.max_tilt_deg
    )
    dose = builder.AddNamedSystem(
        "polishing_dose", PolishingDose(plant, grid, config, workpiece_body_name=body)
    )
    for name in ("contact_results", "body_poses", "body_spatial_velocities"):
        builder.Connect(station.GetOutputPort(name), dose.GetInputPort(name))
    return dose


@dataclass(frozen=True)
class CoverageMap:
    """A run's accumulated map: the grid, the integrals (flat, as the system holds them),
    the workpiece's pose (its frame is the grid's), ``k_p`` and the threshold."""

    grid: DoseGrid
    dose_integral: np.ndarray
    dwell_integral: np.ndarray
    X_WB: RigidTransform
    preston_coefficient: float
    dose_threshold_Pa_m: float

    @property
    def dose(self) -> np.ndarray:
        """Dose per unit area (ny x nx), m with k_p in 1/Pa."""
        return per_area(self.dose_integral.reshape(self.grid.ny, self.grid.nx), self.grid)

    @property
    def dwell(self) -> np.ndarray:
        """Dwell per unit area (ny x nx), Pa s."""
        return per_area(self.dwell_integral.reshape(self.grid.ny, self.grid.nx), self.grid)

    def metrics(self) -> dict:
        """coverage_fraction, dose_cv (diagrams/coverage.py), on int p |v| dt."""
        return coverage_metrics(
            self.grid, self.dose / self.preston_coefficient, self.dose_threshold_Pa_m
        )

    def save(self, path: Path) -> None:
        """``coverage.npz``: the grid (edges in the workpiece's frame, its pose, cell
        areas, normals), the maps, the upper-surface mask and what is covered."""
        grid = self.grid
        dose = self.dose
        np.savez_compressed(
            path,
            x_edges=grid.x_edges,
            y_edges=grid.y_edges,
            X_WB=self.X_WB.GetAsMatrix4(),
            cell_area_m2=grid.cell_area_m2,
            normal_z=grid.normal_z,
            mask=grid.upper,
            dose=dose,
            dwell=self.dwell,
            covered=grid.upper & (dose / self.preston_coefficient > self.dose_threshold_Pa_m),
            dose_integral=self.dose_integral.reshape(grid.ny, grid.nx),
            dwell_integral=self.dwell_integral.reshape(grid.ny, grid.nx),
            preston_coefficient=self.preston_coefficient,
            dose_threshold_Pa_m=self.dose_threshold_Pa_m,
            max_tilt_deg=grid.max_tilt_deg,
            surface_kind=grid.surface.kind,
            surface_center_B=grid.surface.center_B,
            surface_size=grid.surface.size,
        )


def read_coverage_map(diagram: Diagram, root_context: Context, config: CoverageConfig):
    """The CoverageMap of the diagram's ``polishing_dose`` at ``root_context``."""
    dut: PolishingDose = diagram.GetSubsystemByName("polishing_dose")
    context = dut.GetMyContextFromRoot(root_context)
    X_WB = dut.GetInputPort("body_poses").Eval(context)[dut.workpiece_index]
    return CoverageMap(
        grid=dut.grid,
        dose_integral=dut.GetOutputPort("dose_integral").Eval(context).copy(),
        dwell_integral=dut.GetOutputPort("dwell_integral").Eval(context).copy(),
        X_WB=X_WB,
        preston_coefficient=dut.preston_coefficient,
        dose_threshold_Pa_m=config.dose_threshold_Pa_m,
    )


# How far above the surface the map is drawn in Meshcat, m: above the canopy's own
# (translucent) visual and the pad's 1 mm sink.
_MESHCAT_LIFT_M = 0.004


def show_coverage_map(meshcat: Meshcat, coverage: CoverageMap, path: str = "/coverage") -> None:
    """Draws the dose map on the workpiece's surface in ``meshcat`` (vertex colours,
    viridis from 0 to the largest dose; the cells below the threshold grey): a static
    object, so a replay shows it throughout."""
    from matplotlib import colormaps

    grid = coverage.grid
    xc, yc = grid.centers()
    over = grid.surface.inside(xc, yc)
    n_B = grid.surface.normal(xc, yc)
    p_B = np.stack([xc, yc, grid.surface.height(xc, yc)], axis=-1) + _MESHCAT_LIFT_M * n_B
    dose = coverage.dose / coverage.preston_coefficient
    top = float(dose.max())
    colors = colormaps["viridis"](dose / top if top > 0 else dose)[..., :3]
    colors[dose <= coverage.dose_threshold_Pa_m] = 0.6
    index = np.arange(grid.num_cells).reshape(grid.ny, grid.nx)
    quad = over[:-1, :-1] & over[1:, :-1] & over[:-1, 1:] & over[1:, 1:]
    a, b = index[:-1, :-1][quad], index[:-1, 1:][quad]
    c, d = index[1:, 1:][quad], index[1:, :-1][quad]
    faces = np.concatenate([np.stack([a, b, c]), np.stack([a, c, d])], axis=1).astype(np.int32)
    vertices = coverage.X_WB.multiply(p_B.reshape(-1, 3).T)
    meshcat.SetTriangleColorMesh(
        f"{path}/dose_map", vertices, faces, colors.reshape(-1, 3).T.astype(float)
    )


__all__ = [
    "WORKPIECES",
    "CoverageConfig",
    "CoverageMap",
    "PolishingDose",
    "add_polishing_dose",
    "face_contributions",
    "read_coverage_map",
    "show_coverage_map",
    "workpiece_surface",
]
