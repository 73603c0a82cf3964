"""pinleg.analysis.realism: recorded gait -> toe path -> method -> RMS angle deviation; reproduce's realism outputs."""

from __future__ import annotations

import json

import numpy as np

import pinleg
from pinleg.analysis.realism import IN_SAMPLE, deviation, first_cycle, recorded_path, run_case, write_outputs
from pinleg.motion.gait import load_recordings
from pinleg.solvers.human import held_out_prior, load_prior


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
    figure and JSON-able numbers; human held out (each walker left out of its prior) on every cycle, and beside it
    in-sample, named so; held out, human is still far closer to the recordings than lmdls."""
    leg = pinleg.Leg.from_urdf()
    out = write_outputs(tmp_path, leg, ["lmdls", "human"])
    text = (tmp_path / "realism.md").read_text()
    assert text == out.markdown and "| **worst** |" in text and text.count("\n| ") >= 6 + 2
    assert f"| {IN_SAMPLE} |" in text and "held out" in text
    assert (tmp_path / "figures" / "realism.png").stat().st_size > 10_000
    json.dumps(out.numbers, allow_nan=False)
    per = {m: [v["rms_all_deg"] for k, v in out.numbers.items() if k.endswith("/" + m)]
           for m in ("lmdls", "human", IN_SAMPLE)}
    assert len(per["human"]) == len(per[IN_SAMPLE]) == len(per["lmdls"]) == 7
    assert np.mean(per[IN_SAMPLE]) < np.mean(per["human"]) < 5.0
    assert 3 * np.mean(per["human"]) < np.mean(per["lmdls"])


def test_every_walker_has_a_held_out_prior_fitted_without_it():
    """The shipped fold priors: one per walker of the shipped recordings, each a prior of its own (not the shipped
    one); an unknown walker has none."""
    walkers = {r.who for r in load_recordings()}
    assert walkers == {"group", "fukuchi2018_healthy", "physionet_parkinson", "vancriekinge2023_stroke",
                       "fukuchi2018_slow", "shida2023_parkinson"}
    shipped = load_prior()
    for who in walkers:
        fold = load_prior(held_out_prior(who))
        assert fold.path.reference.shape == shipped.path.reference.shape
        assert not np.allclose(fold.path.weights[0][0], shipped.path.weights[0][0])
    assert held_out_prior("nobody") is None
