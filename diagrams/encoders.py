"""The PUMA 560's joint encoders and the arm computer's velocity estimate.

What the controller sees of the arm: each joint angle rounded to its encoder's count, and
a velocity made from those counts by a backward difference at the servo tick, low-pass
filtered. At 1 kHz one count is 0.07-0.16 rad/s of backward difference, so the raw
difference is unusable by a 45 rad/s PD; the filter trades that noise for lag.

Not modelled: the PUMA's wrist couples joint 6 to joint 5 (a factor -0.18, per the same
source), so encoders on the motors read a mix that the controller has to undo. Here each
encoder reads its own joint, as if the controller undid the coupling exactly.

Built from Drake primitives (C++, no Python per tick): a stateless SymbolicVectorSystem
rounds q to counts, and a discrete LinearSystem holds the sampled counts and runs the
difference filter. Standalone 10 s runs at 1 kHz (a Sine source, its own cost taken off)
cost 1.4 us/step for this pair (1.7 wrapped in ArmEncoders), against 3.8 us/step with a
Python quantizer before the LinearSystem and 7.0 us/step for one Python LeafSystem doing
both; all agree to 5e-14 rad/s.
"""

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydrake.symbolic import MakeVectorVariable, floor
from pydrake.systems.framework import Context, Diagram, DiagramBuilder, InputPort, OutputPort
from pydrake.systems.primitives import LinearSystem, SymbolicVectorSystem

from mobile_osf.controllers.checks import Config, rng
from mobile_osf.controllers.force_sensor import low_pass_coefficient

FloatArray = NDArray[np.float64]

MAX_JOINTS = 64
"""At most this many encoders (one per torque-controlled joint)."""


@dataclass(kw_only=True)
class EncoderConfig(Config, prefix="encoders"):
    """Settings of the arm's encoders and velocity estimate (:class:`ArmEncoders`). Each
    field's range is declared beside it (:func:`mobile_osf.controllers.checks.rng`);
    ``validate(prefix)`` checks them and the cutoff against the sample rate."""

    # Encoder counts per degree of joint angle, one per torque-controlled joint (the PUMA's
    # joints 1-6: 6 numbers), each in (0, 1e12]. The PUMA's, from a
    # 1990 usenet post on the PUMA's Unimation controller (medium confidence; see
    # hardware-realism.md): about 0.7-1.6e-4 rad per count. Far finer counts (1e9) stand
    # for exact angles; the bound keeps the count of |q| <= 100 rad (5.7e15 at 1e12)
    # below 2**53 ~ 9e15, where a double still holds whole counts.
    counts_per_degree: list[float] = rng(
        [173.92, 239.59, 149.18, 211.21, 199.79, 106.51],
        low=0,
        low_open=True,
        high=1e12,
        unit="counts/deg",
        max_size=MAX_JOINTS,
    )
    # Cutoff of the first-order low-pass on the backward-difference velocity, Hz, in
    # (0, 1e5] and below the Nyquist frequency 0.5 / period_s. Modelling choice: the
    # 45 rad/s (zeta 0.9) motion PD crosses over near 85 rad/s (14 Hz) with 74 deg of phase
    # margin on ideal velocity; through this filter and the difference's half-sample delay
    # it keeps 54 deg at 40 Hz (40 at 20 Hz, 63 at 80 Hz; the controller's own delay and
    # hold not counted), while each count's 0.07-0.16 rad/s jump enters the estimate scaled
    # by a = 0.22: noise std 0.005-0.011 rad/s (twice that at 80 Hz). Time constant 4.0 ms.
    velocity_cutoff_hz: float = rng(40.0, low=0, low_open=True, high=1e5, unit="Hz")
    # Sample period of the encoders and the estimate, s, in (0, 1]: the arm computer's
    # servo tick (1 kHz).
    period_s: float = rng(1e-3, low=0, low_open=True, high=1, unit="s")

    def _cross_checks(self) -> None:
        """The cutoff against the sample rate (each field already in its range)."""
        nyquist = 0.5 / self.period_s
        if not self.velocity_cutoff_hz < nyquist:
            raise ValueError(
                f"velocity_cutoff_hz must be in (0, {nyquist:g}) Hz, below the Nyquist "
                f"frequency of period_s = {self.period_s:g} s, got {self.velocity_cutoff_hz!r}"
            )


def counts_per_radian(config: EncoderConfig) -> FloatArray:
    """Encoder counts per radian of each joint (6)."""
    return np.asarray(config.counts_per_degree, dtype=np.float64) * (180.0 / math.pi)


def resolution_rad(config: EncoderConfig) -> FloatArray:
    """Joint angle of one count (6, rad)."""
    return 1.0 / counts_per_radian(config)


def quantize(q: ArrayLike, config: EncoderConfig) -> FloatArray:
    """Joint angles rounded to the nearest count (6, rad): ``floor(q c + 1/2) / c``, the
    same operations, in the same order, as the encoder system's."""
    c = counts_per_radian(config)
    return np.floor(np.asarray(q, dtype=np.float64) * c + 0.5) * (1.0 / c)


def velocity_filter_matrices(config: EncoderConfig) -> tuple[FloatArray, FloatArray]:
    """(A, B) of the discrete filter with state x = [q_prev; v] (12) and input q_k (6):
    ``v += a ((q_k - q_prev) / h - v)``, ``q_prev = q_k``, with a the exact first-order
    low-pass gain of :func:`low_pass_coefficient` (velocity_cutoff_hz, period_s)."""
    a = low_pass_coefficient(config.velocity_cutoff_hz, config.period_s)
    h = config.period_s
    na = len(config.counts_per_degree)
    eye, zero = np.eye(na), np.zeros((na, na))
    A = np.block([[zero, zero], [-(a / h) * eye, (1.0 - a) * eye]])
    B = np.vstack([eye, (a / h) * eye])
    return A, B


class ArmEncoders(Diagram):
    """The arm's encoders and velocity estimate, sampled every ``period_s``.

    .. pydrake_system::

        name: ArmEncoders
        input_ports:
        - arm_state
        output_ports:
        - measured_state

    ``arm_state`` (12) is the true [q1..q6 rad; v1..v6 rad/s], as the plant's
    ``get_state_output_port(arm_instance)``; only q is read. ``measured_state`` (12) is
    [q rounded to the nearest encoder count; v estimated by the low-pass filtered backward
    difference of those counts], both held between samples (offset 0, so the first sample
    is at t = 0). No direct feedthrough: the output is the filter's discrete state.

    Inside: ``quantizer`` (SymbolicVectorSystem, stateless) and ``velocity_filter``
    (discrete LinearSystem with state = output = [q_prev; v]). The filter starts at zero:
    call :meth:`set_initial_state` with the initial q, or the first sample reads a jump
    from 0 to q0 as a velocity of a q0 / period_s.
    """

    def __init__(self, config: EncoderConfig) -> None:
        super().__init__()
        config.validate()
        self._config = config
        counts = counts_per_radian(config)
        step = 1.0 / counts
        na = len(counts)
        self._num_joints = na
        u = MakeVectorVariable(2 * na, "arm_state")
        rounded = [floor(u[j] * counts[j] + 0.5) * step[j] for j in range(na)]
        A, B = velocity_filter_matrices(config)
        C = np.eye(2 * na)
        D = np.zeros((2 * na, na))

        builder = DiagramBuilder()
        quantizer = builder.AddNamedSystem(
            "quantizer", SymbolicVectorSystem(input=u, output=rounded)
        )
        velocity_filter = builder.AddNamedSystem(
            "velocity_filter", LinearSystem(A, B, C, D, time_period=config.period_s)
        )
        builder.Connect(quantizer.get_output_port(), velocity_filter.get_input_port())
        builder.ExportInput(quantizer.get_input_port(), "arm_state")
        builder.ExportOutput(velocity_filter.get_output_port(), "measured_state")
        builder.BuildInto(self)
        self._velocity_filter = velocity_filter

    @property
    def config(self) -> EncoderConfig:
        """The settings this system was built with."""
        return self._config

    def set_initial_state(self, root_context: Context, q0: ArrayLike) -> None:
        """Primes the filter at rest at ``q0`` (one per encoder, rad): it holds
        ``quantize(q0)`` and a zero velocity, so a run starting at q0 estimates zero
        velocity from its first sample. ``root_context`` is the root diagram's context (or
        this system's own, standalone)."""
        q0 = np.asarray(q0, dtype=np.float64)
        na = self._num_joints
        if q0.shape != (na,) or not np.all(np.isfinite(q0)):
            raise ValueError(f"q0 must be {na} finite numbers, got {q0!r}")
        context = self._velocity_filter.GetMyMutableContextFromRoot(root_context)
        context.SetDiscreteState(np.concatenate((quantize(q0, self._config), np.zeros(na))))


def add_arm_encoders(
    builder: DiagramBuilder, config: EncoderConfig, *, name_prefix: str = "encoders"
) -> tuple[InputPort, OutputPort, ArmEncoders]:
    """Adds an :class:`ArmEncoders` named ``name_prefix`` to ``builder``; returns its
    ``arm_state`` input, its ``measured_state`` output and the system (for
    :meth:`ArmEncoders.set_initial_state`)."""
    encoders = builder.AddNamedSystem(name_prefix, ArmEncoders(config))
    return encoders.GetInputPort("arm_state"), encoders.GetOutputPort("measured_state"), encoders
