"""Contact detection against the plant's exact contact force: the pad in free air is never
taken for a contact, however fast it approaches, however stiff the force gains or noisy the
sensor (issue 12's false contacts: the sensor read the tool's inertia, 2-6 N at t = 2-5 ms,
before the approach's acceleration was capped and contact debounced by default)."""

import numpy as np
import pytest

from mobile_osf.diagrams.force_loop import force_signals, simulate_scenario
from mobile_osf.diagrams.run import TRUE_CONTACT_N

CASES = {
    "fast approach": ["gains.approach_speed_mps=0.25"],
    "10x force gains": ["gains.kp_force=3", "gains.ki_force=20", "gains.kv_force=900"],
    "10x sensor noise": ["force_sensor.noise_std=[6.1e-3,6.1e-3,6.1e-3,0.122,0.122,0.244]"],
}


@pytest.mark.parametrize("hardware", ["ideal", "paper"])
@pytest.mark.parametrize("case", list(CASES))
def test_first_contact_follows_the_real_touch(hardware, case):
    """The controller's first contact comes after the pad really touches the table (exact
    normal force above TRUE_CONTACT_N) and within 40 ms of it (the force rising to
    contact_on_N, then the debounce)."""
    result = simulate_scenario(
        "force_stationary", [f"hardware={hardware}", *CASES[case]], duration_s=1.5
    )
    assert result.metrics["status"] == "ok"
    s = force_signals(result)
    touched = s["t"][np.flatnonzero(np.abs(s["true"]) > TRUE_CONTACT_N)]
    assert touched.size, "the pad never reached the table"
    first = result.metrics["first_contact_s"]
    assert first is not None
    assert touched[0] <= first <= touched[0] + 0.04, (first, touched[0])
