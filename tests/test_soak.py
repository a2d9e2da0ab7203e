"""The short soak: ``make soak``'s run (diagrams/soak.py) for 30 simulated seconds of
polish_moving, in 10 s windows: no drift of the force error between the first window and
the last, nothing non-finite, and flat memory while the log is read and cleared chunk by
chunk. Marked ``soak`` (``pytest -m soak`` runs it alone, ``-m "not soak"`` skips it);
``make soak`` is the 10 minute run."""

import pytest

from mobile_osf.diagrams.soak import soak


@pytest.mark.soak
def test_short_soak_has_no_drift_no_nan_and_flat_memory():
    result = soak("polish_moving", duration_s=30.0, chunk_s=5.0, window_s=10.0, progress=False)
    assert result["status"] == "ok"
    assert result["nonfinite"] == []
    true = result["force_error_true"]
    assert len(true["windows"]) == 3
    # The paper's +-2 N in every window; the last window no worse than the first.
    assert all(window["max_N"] <= 2.0 for window in true["windows"])
    assert true["drift"]["rms_N"] <= 0.1
    assert abs(true["drift"]["mean_N"]) <= 0.1
    # The base stays put: the facing posture's anchor holds its x, y (without it the base
    # is 4.6 cm away by 30 s, and still going).
    assert result["base_wander_max_m"] <= 0.04
    measured = result["force_error_measured"]
    assert measured["drift"]["rms_N"] <= 0.1
    # Flat memory: the log is cleared after every chunk (a 30 s log would be ~45 MB).
    if result["rss_mib_start"] is not None:
        assert result["rss_mib_end"] - result["rss_mib_start"] <= 15.0
