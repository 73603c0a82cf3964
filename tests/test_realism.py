"""pinleg.analysis.realism: recorded gait -> toe path -> method -> RMS angle deviation; reproduce's realism outputs."""

from __future__ import annotations

import json

import numpy as np

import pinleg
from pinleg.analysis.realism import deviation, first_cycle, recorded_path, run_case, write_outputs
from pinleg.motion.gait import load_recordings


def test_deviation_is_rms_in_degrees():
    q_rec = np.zeros((4, 3))
    q = np.radians(np.array([[1.0, 2.0, 0.0]] * 4))
    per, total = deviation(q, q_rec)
    np.testing.assert_allclose(per, [1.0, 2.0, 0.0])
    assert np.isclose(total, np.sqrt(5.0 / 3.0))


def test_a_case_reads_the_path_only():
    """The recorded path is FK of the recording clipped into the limits; a method given that path recovers the
    recorded postures' tip exactly and is scored against the recorded angles."""
    leg = pinleg.Leg.from_urdf()
    rec = first_cycle(load_recordings()[2], 60)
    q_rec, path = recorded_path(rec, leg)
    assert np.all(leg.within_limits(q_rec)) and path.shape == (60, 2)
    case = run_case(rec, leg, "reference", "analytical")
    assert case.rmse_m < 1e-9 and case.rms_all_deg > 5.0  # exact but not human


def test_write_outputs(tmp_path):
    """reproduce's realism step: the table (one row a recording, one column a method, mean and worst rows), the
    figure and JSON-able numbers; human is closer to the recordings than lmdls."""
    leg = pinleg.Leg.from_urdf()
    out = write_outputs(tmp_path, leg, ["lmdls", "human"])
    text = (tmp_path / "realism.md").read_text()
    assert text == out.markdown and "| **worst** |" in text and text.count("\n| ") >= 5 + 2
    assert (tmp_path / "figures" / "realism.png").stat().st_size > 10_000
    json.dumps(out.numbers, allow_nan=False)
    mean = {m: np.mean([v["rms_all_deg"] for k, v in out.numbers.items() if k.endswith("/" + m)])
            for m in ("lmdls", "human")}
    assert mean["human"] < 3.0 < mean["lmdls"]
