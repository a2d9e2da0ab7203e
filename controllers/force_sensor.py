"""A JR3-like wrist force/torque sensor read from the plant's weld-joint reaction.

Sign and frame conventions (SPEC section 2):

- Wrenches are 6-vectors ``[torque(3); force(3)]``, the layout of Drake's
  ``SpatialForce.get_coeffs()``.
- S is the sensor frame: the child frame of the ``ft_sensor`` weld, which is the tool body's
  frame. So is its origin.
- The plant reports, for the weld, ``F_L6_Tool``: the spatial force the parent (link6)
  applies on the child (the tool) at So, expressed in S.
- The raw reading is what the strain gauges of a real sensor feel: the load the tool puts
  on the wrist, ``-F_L6_Tool``. It contains the tool's weight and its inertia forces.
- The outputs are the *contact* wrench: the wrench the tool applies to the environment,
  with the tool's weight removed. In static equilibrium
  ``F_L6_Tool + F_Env_Tool + W_Tool = 0``, so
  ``F_Tool_Env = W_Tool - reading``, with ``W_Tool`` the gravity wrench on the tool about So
  for the current orientation of S. Tool inertia forces are not removed (a real sensor
  cannot tell them from contact either); they vanish when the tool is still.
"""

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Context, DiscreteValues, LeafSystem

from mobile_osf.controllers import time_windows
from mobile_osf.controllers.checks import Config, rng
from mobile_osf.controllers.compiled import load_kernel
from mobile_osf.controllers.counter_rng import CounterRng

FloatArray = NDArray[np.float64]

WRENCH_SIZE = 6
"""Entries of a wrench: [torque N m (3); force N (3)]."""

# The sensor's internal state group: the filter (6) then the tick counter (1).
_TICK = WRENCH_SIZE
_FILTER_SIZE = WRENCH_SIZE + 1

NOISE_BLOCK = 1000
"""Samples of noise the sensor draws at a time (see ForceSensor._standard_normals_list)."""


@dataclass(kw_only=True)
class ForceSensorConfig(Config, prefix="force_sensor"):
    """Settings of :class:`ForceSensor`. Each field's range is declared beside it
    (:func:`mobile_osf.controllers.checks.rng`); ``validate(prefix)`` checks them and the
    cutoff against the sample rate."""

    # Sample period of the sensor and its filter, s, in (0, 1] (a JR3 samples at 1 kHz or
    # more).
    period_s: float = rng(1e-3, low=0, low_open=True, high=1, unit="s")
    # Cutoff of the first-order low-pass filter, Hz, in (0, 1e5] and below the Nyquist
    # frequency 0.5 / period_s.
    cutoff_hz: float = rng(30.0, low=0, low_open=True, high=1e5, unit="Hz")
    # Standard deviation of the white Gaussian noise added to each sample, 6 values
    # [torque N m (3), force N (3)] in S, each in [0, 1e3] (five times a JR3's 200 N
    # range); all zero turns the noise off.
    noise_std: list[float] = rng(
        [0.0] * WRENCH_SIZE, low=0, high=1e3, unit="N m or N", size=WRENCH_SIZE
    )
    # Constant offset of the sensor, 6 values [torque N m (3), force N (3)] in S, each in
    # [-1e4, 1e4], in the outputs' sign (tool on environment): a force bias of +1 N along
    # S z makes wrench_sensor read 1 N more along S z.
    bias: list[float] = rng(
        [0.0] * WRENCH_SIZE, low=-1e4, high=1e4, unit="N m or N", size=WRENCH_SIZE
    )
    # Key of the noise generator, integer in [0, 2**64): the same seed gives the same noise.
    seed: int = rng(0, low=0, high=2**64, high_open=True)
    # Size of one count of the sensor's output, 6 values [torque N m (3), force N (3)] in S,
    # each in [0, 100]; the filtered reading is rounded to whole counts. 0 (the default)
    # turns it off. A JR3 maps full scale to +-16384 counts: with 100/100/200 N and 5 N m
    # ranges one count is 0.0061 N (Fx, Fy), 0.0122 N (Fz) and 3.05e-4 N m
    # (hardware-realism notes).
    resolution: list[float] = rng(
        [0.0] * WRENCH_SIZE, low=0, high=100, unit="N m or N", size=WRENCH_SIZE
    )

    def _cross_checks(self) -> None:
        """The cutoff against the sample rate (each field already in its range)."""
        nyquist = 0.5 / self.period_s
        if not self.cutoff_hz < nyquist:
            raise ValueError(
                f"cutoff_hz must be in (0, {nyquist:g}) Hz, below the Nyquist frequency of "
                f"period_s = {self.period_s:g} s, got {self.cutoff_hz!r}"
            )


def _six_finite(name: str, value: ArrayLike) -> FloatArray:
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be {WRENCH_SIZE} finite numbers, got {value!r}") from error
    if array.shape != (WRENCH_SIZE,) or not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be {WRENCH_SIZE} finite numbers, got {value!r}")
    return array


def low_pass_coefficient(cutoff_hz: float, period_s: float) -> float:
    """The gain a of ``y += a (u - y)``: the exact discretization of a first-order low-pass
    with time constant 1 / (2 pi cutoff_hz) sampled every period_s, a = 1 - exp(-2 pi fc h).
    After n samples of a unit step, y = 1 - (1 - a)^n."""
    return 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * period_s)


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """a x b for 3-vectors; np.cross costs ~15 us a call in numpy 2, this ~2 us, and the
    sensor calls it twice every millisecond."""
    a0, a1, a2 = a.tolist()
    b0, b1, b2 = b.tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def gravity_wrench(mass: float, p_SoScm_S: FloatArray, g_S: FloatArray) -> FloatArray:
    """The gravity wrench on a body of ``mass`` with COM at p_SoScm_S, about So, in S.

    ``g_S`` is the gravity vector (m/s^2) expressed in S. Returns [torque; force]."""
    f_S = mass * g_S
    return np.concatenate((_cross(p_SoScm_S, f_S), f_S))


def shift_wrench(F_P: FloatArray, p_PQ: FloatArray) -> FloatArray:
    """Moves the reference point of a wrench [torque; force] from P to Q (same frame):
    torque_Q = torque_P - p_PQ x force, as ``SpatialForce.Shift``."""
    return np.concatenate((F_P[:3] - _cross(p_PQ, F_P[3:]), F_P[3:]))


def rotate_wrench(R_AB: FloatArray, F_B: FloatArray) -> FloatArray:
    """Re-expresses a wrench [torque; force] from frame B to frame A."""
    return np.concatenate((R_AB @ F_B[:3], R_AB @ F_B[3:]))


class ForceSensor(LeafSystem):
    """A JR3-like six-axis force/torque sensor at the ``ft_sensor`` weld.

    .. pydrake_system::

        name: ForceSensor
        input_ports:
        - reaction_forces
        - body_poses
        output_ports:
        - wrench_sensor
        - wrench_tool_tip

    ``reaction_forces`` is the plant's ``get_reaction_forces_output_port()`` (list of
    SpatialForce by JointIndex) and ``body_poses`` its ``get_body_poses_output_port()``
    (list of RigidTransform by BodyIndex), read for the sensor's orientation R_WS.

    Every ``period_s`` (offset 0) the sensor samples the raw reading (the load the tool puts
    on the wrist, ``-F_L6_Tool``; see the module docstring), filters it with a first-order
    low-pass in S (gain :func:`low_pass_coefficient`; a JR3's built-in stages are low-passes
    at 500, 125, 31.25, ... Hz), rounds it to whole counts of ``resolution`` where that is
    > 0 (the sensor's output is an integer count), and stores

    - ``wrench_sensor`` (6): the contact wrench the tool applies to the environment,
      ``[torque N m; force N]`` about So, expressed in S, tool weight removed using the
      tool mass and COM and the current R_WS, plus ``bias`` and, if any ``noise_std`` > 0,
      Gaussian noise (both in this output's sign);
    - ``wrench_tool_tip`` (6): the same wrench about the origin of ``tool_tip``, expressed in
      world: ``R_WS [m_S - p_STip_S x f_S; f_S]``.

    Outputs are discrete state (no direct feedthrough); they and the filter start at zero,
    so the first samples show the tool weight decaying through the filter (time constant
    1 / (2 pi cutoff_hz)) unless the filter is primed with :meth:`set_filter_to_tool_weight`
    or :meth:`set_filter_state`. The noise of sample k depends only on ``seed``
    and k (a tick counter in the state), so runs are reproducible.

    ``compiled`` (default :func:`~mobile_osf.controllers.compiled.compiled_default`): True
    runs the sample's arithmetic, after its Drake calls, in one numba-compiled call
    (:func:`~mobile_osf.controllers.tick_kernels.sensor_sample`); False runs the numpy
    :meth:`_update_reference`, which the kernel matches (the filter bit for bit; with
    gravity along world z wrench_sensor too and the tip wrench to the last bits of its
    rotation, with gravity off z both wrenches to those last bits;
    tests/test_force_sensor.py). The noise generator, its memo of draws and the kernel's
    scratch are shared by every context of one sensor (they hold no state of a run between
    samples), so one sensor serves one thread at a time.

    The tool mass and COM are the weld child body's, read from the finalized plant at
    construction: that body must be everything the sensor carries.

    Injected faults (:mod:`mobile_osf.diagrams.faults`), windows ``[start, end)`` of
    simulated time acting on the samples inside them (:mod:`time_windows`): ``spikes``
    ``(start, end, value)``: both outputs read ``value`` on axis ``fault_axis`` (0..5 of
    ``[m; f]``) of the tool_tip frame (``fault_axis_in_tool_frame``) or of world, the rest
    of the wrench as measured, for every sample in the window and at least one (the first
    at or after ``start``); ``dropouts`` ``(start, end)``: both outputs hold their value
    of the sample before the window (the filter runs on, as the JR3's DSP does when its
    readings stop reaching the controller).
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        config: ForceSensorConfig,
        *,
        joint_name: str = "ft_sensor",
        tip_frame_name: str = "tool_tip",
        spikes: tuple[tuple[float, float, float], ...] = (),
        dropouts: tuple[tuple[float, float], ...] = (),
        fault_axis: int = 5,
        fault_axis_in_tool_frame: bool = True,
        compiled: bool | None = None,
    ) -> None:
        super().__init__()
        config.validate()
        if fault_axis not in range(WRENCH_SIZE):
            raise ValueError(f"fault_axis must be an index 0..5, got {fault_axis!r}")
        spike_values = [float(v) for _, _, v in spikes]
        if not all(math.isfinite(v) for v in spike_values):
            raise ValueError(f"spike values must be finite, got {spike_values!r}")
        spike_spans = time_windows.sample_windows(
            time_windows.windows([(a, b) for a, b, _ in spikes], "spikes"), config.period_s
        )
        order = sorted(range(len(spikes)), key=lambda i: (spikes[i][0], spikes[i][1]))
        self._spikes = spike_spans
        self._spike_values = tuple(spike_values[i] for i in order)
        self._dropouts = time_windows.windows(dropouts, "dropouts")
        self._faulty = bool(self._spikes or self._dropouts)
        self._fault_axis = int(fault_axis)
        self._fault_axis_in_tool_frame = bool(fault_axis_in_tool_frame)
        if not plant.is_finalized():
            raise ValueError("ForceSensor needs a finalized plant")
        joint = plant.GetJointByName(joint_name)
        frame_S = joint.frame_on_child()
        tool = frame_S.body()
        tip = plant.GetFrameByName(tip_frame_name)
        if tip.body().index() != tool.index():
            raise ValueError(
                f"frame {tip_frame_name!r} must be on the sensor's child body {tool.name()!r}, "
                f"is on {tip.body().name()!r}"
            )
        X_BS = frame_S.GetFixedPoseInBodyFrame()
        X_SB = X_BS.inverse()

        self._joint_index = int(joint.index())
        self._tool_index = int(tool.index())
        self._X_BS = X_BS
        self._mass = tool.default_mass()
        self._p_SoScm_S = X_SB.multiply(tool.default_com())
        X_STip = X_SB.multiply(tip.GetFixedPoseInBodyFrame())
        self._p_SoTip_S = X_STip.translation()
        self._R_STip = X_STip.rotation().matrix()
        self._g_W = np.array(plant.gravity_field().gravity_vector())
        self._alpha = low_pass_coefficient(config.cutoff_hz, config.period_s)
        self._bias = np.array(config.bias, dtype=np.float64)
        self._noise_std = np.array(config.noise_std, dtype=np.float64)
        self._noisy = bool(np.any(self._noise_std > 0))
        self._seed = int(config.seed)
        resolution = np.array(config.resolution, dtype=np.float64)
        self._quantized = bool(np.any(resolution > 0))
        # Axes with resolution 0 are left as they are (the count of 1 only avoids 0 / 0).
        self._count = np.where(resolution > 0, resolution, 1.0)
        self._count_mask = resolution > 0
        self._period_s = float(config.period_s)
        # R_WS = R_WB R_BS; R_BS is the identity for a URDF fixed joint (S is the tool's
        # body frame), and then R_WB is R_WS exactly.
        self._R_BS = X_BS.rotation()
        self._R_BS_is_identity = bool(np.array_equal(X_BS.rotation().matrix(), np.eye(3)))
        # Draws as a fresh Philox(key=seed, counter=[0, tick, 0, 0]) per sample would give,
        # from one re-keyed generator (controllers/counter_rng.py).
        self._rng = CounterRng(self._seed)
        self._noise_block_start = -1
        self._noise_block = np.zeros((1, WRENCH_SIZE))
        self._reaction_forces_port = self.DeclareAbstractInputPort(
            name="reaction_forces", model_value=AbstractValue.Make([SpatialForce()])
        )
        self._body_poses_port = self.DeclareAbstractInputPort(
            name="body_poses", model_value=AbstractValue.Make([RigidTransform()])
        )
        zeros = np.zeros(WRENCH_SIZE)
        # [filtered raw reading (6: load of the tool on the wrist, about So, in S); samples
        # taken so far (1: the noise generator's counter)]: one group, read in one call.
        self._filter_state = self.DeclareDiscreteState(_FILTER_SIZE)
        self._sensor_state = self.DeclareDiscreteState(zeros)
        self._tip_state = self.DeclareDiscreteState(zeros)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=config.period_s, offset_sec=0.0, update=self._update
        )
        self._wrench_sensor_port = self.DeclareStateOutputPort(
            name="wrench_sensor", state_index=self._sensor_state
        )
        self._wrench_tool_tip_port = self.DeclareStateOutputPort(
            name="wrench_tool_tip", state_index=self._tip_state
        )
        self._kernel = load_kernel(compiled, "ForceSensor")
        if self._kernel is not None:
            self._params = self._kernel.sensor_params(
                self._alpha,
                self._mass,
                self._g_W,
                self._p_SoScm_S,
                self._p_SoTip_S,
                self._bias,
                self._noise_std,
                resolution,
            )
            # Overwritten whole by each sample, then copied to its discrete_state.
            self._scratch = self.AllocateDiscreteVariables()
            self._scratch_views = tuple(
                self._scratch.get_mutable_value(index)
                for index in (self._filter_state, self._sensor_state, self._tip_state)
            )

    @property
    def low_pass_gain(self) -> float:
        """The filter gain a = 1 - exp(-2 pi cutoff_hz period_s)."""
        return self._alpha

    @property
    def compiled(self) -> bool:
        """True if the sample runs through the compiled kernel, False for the numpy reference."""
        return self._kernel is not None

    @property
    def tool_mass(self) -> float:
        """Mass the sensor carries, kg."""
        return self._mass

    @property
    def p_SoScm_S(self) -> FloatArray:
        """Carried COM in S, m."""
        return self._p_SoScm_S.copy()

    @property
    def p_SoTip_S(self) -> FloatArray:
        """Origin of tool_tip in S, m."""
        return self._p_SoTip_S.copy()

    def set_filter_state(self, context: Context, reading_S: ArrayLike) -> None:
        """Sets the filter to a raw reading (load of the tool on the wrist, [torque; force]
        about So, in S), e.g. the static reading at the initial pose, so that the outputs
        start without the filter's weight transient. The outputs change at the next sample.
        """
        value = _six_finite("reading_S", reading_S)
        self._set_filter(context, value)

    def set_filter_to_tool_weight(self, context: Context) -> None:
        """Sets the filter to the reading of a still tool touching nothing at the current
        pose (from ``body_poses``), so a run that starts out of contact reads zero contact
        from the first sample. Use this rather than :meth:`raw_reading` at t = 0: the
        plant's reaction port is sampled and reads zero until its first step."""
        W_S = self._weight_wrench_S(self._R_WS(context))
        self._set_filter(context, W_S)

    def _set_filter(self, context: Context, reading_S: FloatArray) -> None:
        tick = context.get_discrete_state(self._filter_state).GetAtIndex(_TICK)
        context.SetDiscreteState(self._filter_state, np.append(reading_S, tick))

    def raw_reading(self, context: Context) -> FloatArray:
        """The unfiltered raw reading ``-F_L6_Tool`` at the inputs (6, about So, in S)."""
        reactions = self._reaction_forces_port.Eval(context)
        return -np.asarray(reactions[self._joint_index].get_coeffs())

    def _R_WS(self, context: Context) -> FloatArray:
        X_WB = self._body_poses_port.Eval(context)[self._tool_index]
        return X_WB.rotation().multiply(self._X_BS.rotation()).matrix()

    def _weight_wrench_S(self, R_WS: FloatArray) -> FloatArray:
        return gravity_wrench(self._mass, self._p_SoScm_S, R_WS.T @ self._g_W)

    def _standard_normals(self, tick: int) -> FloatArray:
        """The 6 standard normal draws of sample ``tick``: those of a fresh
        ``Generator(Philox(key=seed, counter=[0, tick, 0, 0]))``. The tick goes in the
        counter's second word: the generator advances the first word as it draws, so
        consecutive samples never share a stream."""
        return self._rng.at(tick).standard_normal(WRENCH_SIZE)

    def _noise_row(self, tick: int) -> tuple[FloatArray, int]:
        """:meth:`_standard_normals` of sample ``tick`` as ``(block, row)``: row ``row`` of a
        memo of ``NOISE_BLOCK`` consecutive ticks drawn together (a pure function of seed
        and tick, so one memo serves every context; drawing them in one loop costs a fifth
        of drawing each inside a step)."""
        start = tick - tick % NOISE_BLOCK
        if start != self._noise_block_start:
            self._noise_block = np.array(
                [self._standard_normals(k) for k in range(start, start + NOISE_BLOCK)]
            )
            self._noise_block_start = start
        return self._noise_block, tick - start

    def _noise(self, tick: int) -> FloatArray:
        """The noise of sample ``tick`` from a freshly built generator (the reference
        :meth:`_standard_normals` must match)."""
        counter = np.array([0, tick, 0, 0], dtype=np.uint64)
        rng = np.random.Generator(np.random.Philox(key=self._seed, counter=counter))
        return self._noise_std * rng.standard_normal(WRENCH_SIZE)

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        # The Drake calls here, the sample's arithmetic in one compiled call
        # (tick_kernels.sensor_sample computes what _update_reference does).
        kernel = self._kernel
        if kernel is None:
            self._update_reference(context, discrete_state)
            return
        state = context.get_discrete_state(self._filter_state).get_value()
        reaction = self._reaction_forces_port.Eval(context)[self._joint_index].get_coeffs()
        rotation = self._body_poses_port.Eval(context)[self._tool_index].rotation()
        if not self._R_BS_is_identity:
            rotation = rotation.multiply(self._R_BS)
        R_WS = rotation.matrix()
        noise, row = self._noise_row(int(state[_TICK])) if self._noisy else (self._noise_block, 0)
        kernel.sensor_sample(state, reaction, R_WS, self._params, noise, row, *self._scratch_views)
        discrete_state.SetFrom(self._scratch)
        if self._faulty:
            self._apply_faults(context, discrete_state, R_WS)

    def _update_reference(self, context: Context, discrete_state: DiscreteValues) -> None:
        """The sensor's sample in plain numpy: the specification :meth:`_update` must match
        bit for bit (kept for the tests; not registered with the system)."""
        state = context.get_discrete_state(self._filter_state).get_value()
        tick = int(state[_TICK])
        filtered = state[:WRENCH_SIZE]
        filtered = filtered + self._alpha * (self.raw_reading(context) - filtered)

        reading = filtered
        if self._quantized:
            # The sensor reports whole counts of its filtered reading.
            counts = np.round(filtered / self._count) * self._count
            reading = np.where(self._count_mask, counts, filtered)
        R_WS = self._R_WS(context)
        F_S = self._weight_wrench_S(R_WS) - reading + self._bias
        if self._noisy:
            F_S = F_S + self._noise(tick)
        F_Tip_W = rotate_wrench(R_WS, shift_wrench(F_S, self._p_SoTip_S))

        discrete_state.set_value(self._filter_state, np.append(filtered, tick + 1.0))
        discrete_state.set_value(self._sensor_state, F_S)
        discrete_state.set_value(self._tip_state, F_Tip_W)
        if self._faulty:
            self._apply_faults(context, discrete_state, R_WS)

    def _apply_faults(
        self, context: Context, discrete_state: DiscreteValues, R_WS: FloatArray
    ) -> None:
        """The injected faults of this sample, on the outputs just computed: a dropout
        puts back the outputs of the sample before; a spike sets the fault axis."""
        t = context.get_time()
        if time_windows.active(t, self._dropouts) >= 0:
            for index in (self._sensor_state, self._tip_state):
                discrete_state.set_value(index, context.get_discrete_state(index).get_value())
            return
        spike = time_windows.active(t, self._spikes)
        if spike < 0:
            return
        # The axis's direction in world: tool_tip's (R_WS R_STip) or world's own.
        axis, block = self._fault_axis % 3, slice(3, 6) if self._fault_axis >= 3 else slice(0, 3)
        d_W = (R_WS @ self._R_STip)[:, axis] if self._fault_axis_in_tool_frame else np.eye(3)[axis]
        F_Tip_W = discrete_state.get_mutable_vector(self._tip_state).get_mutable_value()
        delta_W = (self._spike_values[spike] - float(d_W @ F_Tip_W[block])) * d_W
        F_Tip_W[block] += delta_W
        # The same change of the wrench about So in S: a force added at the tip also adds
        # its moment p_SoTip x df about So.
        F_S = discrete_state.get_value(self._sensor_state).copy()
        delta_S = R_WS.T @ delta_W
        F_S[block] += delta_S
        if self._fault_axis >= 3:
            F_S[:3] += np.cross(self._p_SoTip_S, delta_S)
        discrete_state.set_value(self._sensor_state, F_S)
