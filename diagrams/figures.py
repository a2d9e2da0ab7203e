"""The paper-style figure of one run: errors against time, force against setpoint, and the
base and tool paths seen from above."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only; never needs a display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mobile_osf.controllers.base_velocity_servo import base_axes  # noqa: E402
from mobile_osf.controllers.layouts import TaskReference  # noqa: E402
from mobile_osf.controllers.osf_torque_controller import DIAGNOSTICS  # noqa: E402
from mobile_osf.diagrams.experiment import (  # noqa: E402
    Experiment,
    frame_poses,
    in_task_frame,
    pose_errors,
    reference_used,
    task_frame_rotations,
    tool_poses,
)
from mobile_osf.diagrams.scenario import scenario_robot  # noqa: E402


def plot_run(experiment: Experiment, logs: dict, metrics: dict, path: Path) -> None:
    """Writes ``path`` (PNG): position error per world axis, force and setpoint (force tasks),
    moments about tool X/Y (polishing), and the base and tool paths."""
    scenario = experiment.scenario
    t = logs["t"]
    diag = logs["osf_diagnostics"]
    ix = {name: i for i, name in enumerate(DIAGNOSTICS)}
    task = scenario.task
    has_force = task.force_high_N != 0.0 or task.force_low_N != 0.0
    rows = 3 if has_force else 2
    fig, axes = plt.subplots(rows, 2, figsize=(12, 3.2 * rows), squeeze=False)
    fig.suptitle(
        f"{scenario.name} on {scenario.hardware} hardware: operational-space control, "
        "arm torque + base velocity"
    )

    q = logs["state"][: logs["state"].shape[0] // 2]
    stride = max(1, q.shape[1] // 2000)
    poses = tool_poses(experiment.plant, q[:, ::stride])

    ax = axes[0, 0]
    mask = np.asarray(task.position_mask_W) > 0.5
    # Measured: the controller's own error, from what it reads (the paper's plot). True: the
    # plant's exact tool position against the reference the controller used.
    e_true = pose_errors(poses, reference_used(logs["task_reference"])[:, ::stride])[3:]
    distinct = scenario.hardware != "ideal"
    for axis, label in enumerate("xyz"):
        if mask[axis]:
            line = ax.plot(t, 100 * diag[ix["e" + label]], lw=0.8, label=f"{label}, measured")
            if distinct:
                ax.plot(
                    t[::stride], 100 * e_true[axis], lw=0.8, ls="--", color=line[0].get_color(),
                    label=f"{label}, true",
                )  # fmt: skip
    # Where the metrics' window starts: settle_s after first contact for force tasks.
    first_contact = metrics.get("first_contact_s")
    start = scenario.metrics.settle_s + (first_contact if first_contact is not None else 0.0)
    label = "first contact + settle_s" if first_contact is not None else "settle_s"
    ax.axvline(start, color="0.7", lw=0.8, ls="--", label=label)
    ax.set(xlabel="time (s)", ylabel="position error (cm)", title="Tool position error (world)")
    ax.legend(loc="lower left", fontsize=7, ncol=2)
    ax.grid(alpha=0.3)
    ax = axes[0, 1]
    R_WF = task_frame_rotations(task.task_frame_is_tool, poses)
    e_R = diag[ix["erx"] : ix["erz"] + 1, ::stride]
    e_F = in_task_frame(R_WF, np.concatenate([e_R, np.zeros_like(e_R)]))
    mask = np.asarray(task.motion_mask_F, float)
    motion_rot = np.linalg.norm(mask[:3, None] * e_F[:3], axis=0)
    free_rot = np.linalg.norm((1.0 - mask[:3, None]) * e_F[:3], axis=0)
    t_sub = t[::stride]
    ax.plot(t_sub, np.degrees(motion_rot), color="C3", label="about motion-controlled axes")
    if (mask[:3] < 0.5).any():
        ax.plot(
            t_sub, np.degrees(free_rot), color="C4", lw=0.8,
            label="tilt about moment-controlled axes (follows the surface)",
        )  # fmt: skip
    ax.set(xlabel="time (s)", ylabel="orientation from reference (deg)", title="Orientation")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)

    ax = axes[1, 0]
    p_tool = np.array([X.translation() for X in poses]).T
    robot = scenario_robot(scenario)
    _, body = robot.base_body.split(":", 1)
    plant = experiment.plant
    # The base body's origin (the XR4000's and Ridgeback's chassis: (x, y) itself; a rail's
    # carriage: x along the rail at the rail's y).
    base_frame = plant.GetBodyByName(body).body_frame()
    p_base = np.array([X.translation() for X in frame_poses(plant, base_frame, q[:, ::stride])]).T
    ax.plot(p_base[0], p_base[1], label="base (x, y)")
    ax.plot(p_tool[0], p_tool[1], label="tool tip")
    ax.plot(p_base[0, 0], p_base[1, 0], "ko", ms=4, label="start")
    ax.set(xlabel="x (m)", ylabel="y (m)", title="Paths seen from above")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)

    ax = axes[1, 1]
    n = logs["state"].shape[0] // 2
    joints = robot.velocity_joints
    translational = [n + i for i in base_axes(joints)[0]]
    base_speed = np.linalg.norm(logs["state"][translational], axis=0)
    ax.plot(t, base_speed, label="base speed")
    ax.set(xlabel="time (s)", ylabel="speed (m/s)", title="Base motion")
    handles = ax.get_legend_handles_labels()
    if "theta" in joints:  # a base that turns (a rail does not)
        yaw = ax.twinx()
        yaw.plot(t, np.abs(logs["state"][n + joints.index("theta")]), color="C1", lw=0.8,
                 label="|yaw rate|")  # fmt: skip
        yaw.set_ylabel("yaw rate (rad/s)")
        more = yaw.get_legend_handles_labels()
        handles = (handles[0] + more[0], handles[1] + more[1])
    ax.legend(*handles, loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)

    if has_force:
        s = TaskReference.slices()
        axis = task.wrench_axis_F
        # The sensor's wrench in the task frame against the reference's setpoint, as the
        # metrics take them (the controller ramps its own setpoint in after touch-down).
        desired = logs["task_reference"][s["wrench_d_F"]][axis][::stride]
        measured = in_task_frame(R_WF, logs["wrench_tool_tip"][:, ::stride])[axis]
        in_contact = diag[ix["in_contact"], ::stride] > 0.5
        measured = np.where(in_contact, measured, np.nan)
        error = measured - desired
        t = t_sub
        ax = axes[2, 0]
        ax.plot(t, desired, color="k", lw=1, label="setpoint")
        ax.plot(
            t,
            measured,
            color="C1",
            lw=0.8,
            label=f"measured (filtered sensor, every 1 in {stride} samples)",
        )
        label = "normal force (N)" if axis >= 3 else "moment (N m)"
        ax.set(xlabel="time (s)", ylabel=label, title="Force along the force-controlled axis")
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
        ax = axes[2, 1]
        ax.plot(t, error, color="C1", lw=0.8)
        bound = metrics.get("force_error_max_N")
        if bound is not None:
            ax.axhline(
                bound, color="0.6", ls=":", lw=0.8, label=f"+-{bound:.3g} N: max in steady contact"
            )
            ax.axhline(-bound, color="0.6", ls=":", lw=0.8)
            ax.legend(loc="upper right", fontsize=7)
        ax.set(xlabel="time (s)", ylabel="force error (N)", title="Force error in contact")
        ax.grid(alpha=0.3)

    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_coverage(
    experiment: Experiment,
    logs: dict,
    coverage,
    path: Path,
    *,
    planned=None,
) -> None:
    """Writes ``path`` (PNG): the Preston dose and the dwell over the workpiece's x-y with
    the pad's path on them (solid in contact, dotted in the air; ``planned``, a
    :class:`mobile_osf.diagrams.coverage.CoveragePath`, dashed), the upper surface's
    outline, and the histogram of the dose over the upper surface (area-weighted) with the
    threshold. ``coverage``: the run's :class:`mobile_osf.diagrams.polishing_dose.CoverageMap`."""
    grid = coverage.grid
    k_p = coverage.preston_coefficient
    metrics = coverage.metrics()
    R_WB = coverage.X_WB.rotation().matrix()
    # The grid is in the workpiece's frame; drawn in the world's x-y when the two differ by
    # a translation (the scenes' welds), else in the workpiece's own.
    in_world = np.allclose(R_WB, np.eye(3), atol=1e-9)
    offset = coverage.X_WB.translation()[:2] if in_world else np.zeros(2)
    frame = "world" if in_world else "workpiece frame"

    def to_plot(p_W: np.ndarray) -> np.ndarray:
        if in_world:
            return p_W[:2]
        return (coverage.X_WB.inverse().multiply(p_W))[:2]

    q = logs["state"][: logs["state"].shape[0] // 2]
    stride = max(1, q.shape[1] // 4000)
    poses = tool_poses(experiment.plant, q[:, ::stride])
    p_tool = to_plot(np.array([X.translation() for X in poses]).T)
    ix = {name: i for i, name in enumerate(DIAGNOSTICS)}
    in_contact = logs["osf_diagnostics"][ix["in_contact"], ::stride] > 0.5

    fig = plt.figure(figsize=(13, 8), layout="constrained")
    layout = fig.add_gridspec(2, 2, width_ratios=[2.2, 1.0])
    fig.suptitle(
        f"{experiment.scenario.name}: polished-area map, coverage "
        + (
            f"{100 * metrics['coverage_fraction']:.1f} %"
            if metrics["coverage_fraction"] is not None
            else "n/a"
        )
        + " of the upper surface (normal within "
        + f"{grid.max_tilt_deg:g} deg of vertical), dose CV "
        + (f"{metrics['dose_cv']:.2f}" if metrics["dose_cv"] is not None else "n/a")
    )
    x = grid.x_edges + offset[0]
    y = grid.y_edges + offset[1]
    blank = grid.cell_area_m2 <= 0
    xc, yc = grid.centers()
    maps = (
        (coverage.dose / k_p, "Preston dose: int p |v| dt per area (Pa m)", "viridis"),
        (coverage.dwell, "dwell: int p dt per area (Pa s)", "magma"),
    )
    for row, (values, title, cmap) in enumerate(maps):
        ax = fig.add_subplot(layout[row, 0])
        top = float(values.max())
        mesh = ax.pcolormesh(
            x, y, np.ma.masked_where(blank, values), cmap=cmap, shading="flat",
            vmin=0.0, vmax=top if top > 0 else 1.0,
        )  # fmt: skip
        fig.colorbar(mesh, ax=ax, fraction=0.03, pad=0.01)
        ax.contour(
            xc + offset[0], yc + offset[1], grid.upper.astype(float), levels=[0.5],
            colors="w", linewidths=0.8, linestyles="--",
        )  # fmt: skip
        air = np.where(in_contact, np.nan, p_tool[0])
        ax.plot(air, p_tool[1], color="0.85", lw=0.6, ls=":", label="pad centre, in the air")
        touch = np.where(in_contact, p_tool[0], np.nan)
        ax.plot(touch, p_tool[1], color="w", lw=0.7, label="pad centre, in contact")
        if planned is not None:
            wp = planned.waypoints_W
            for k, on in enumerate(planned.in_contact):
                ax.plot(
                    wp[k : k + 2, 0], wp[k : k + 2, 1], color="C1",
                    lw=0.8 if on else 0.6, ls="--" if on else ":",
                    label=("planned path" if k == 0 else None),
                )  # fmt: skip
        ax.set(xlabel=f"x (m), {frame}", ylabel=f"y (m), {frame}", title=title)
        ax.set_aspect("equal")
        ax.set_facecolor("0.92")
        if row == 0:
            ax.legend(loc="upper right", fontsize=7, framealpha=0.6)

    ax = fig.add_subplot(layout[:, 1])
    upper = grid.upper
    dose = coverage.dose[upper] / k_p
    area = grid.cell_area_m2[upper]
    # The untouched part is one number, not a bar that dwarfs the rest.
    touched = dose > 0
    untouched = 1.0 - area[touched].sum() / area.sum() if area.sum() > 0 else 1.0
    if touched.any():
        top = max(float(dose.max()), coverage.dose_threshold_Pa_m)
        ax.hist(dose[touched], bins=40, range=(0.0, 1.05 * top), weights=area[touched] * 1e4)
    if not touched.any():
        ax.set_xlim(0.0, 1.5 * max(coverage.dose_threshold_Pa_m, 1.0))
    ax.text(
        0.97, 0.85, f"untouched (dose 0): {100 * untouched:.1f} % of the upper surface",
        transform=ax.transAxes, ha="right", fontsize=8,
    )  # fmt: skip
    ax.axvline(
        coverage.dose_threshold_Pa_m, color="C3", lw=1,
        label=f"threshold {coverage.dose_threshold_Pa_m:g} Pa m",
    )  # fmt: skip
    ax.set(
        xlabel="Preston dose int p |v| dt per area (Pa m)",
        ylabel="upper-surface area (cm^2)",
        title="Dose over the touched upper surface",
    )
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    fig.savefig(path, dpi=110)
    plt.close(fig)
