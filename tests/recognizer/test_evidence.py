"""Evidence accumulation of the speech gate."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from acousticdiffusion.recognizer.evidence import SpeechEvidence, confidence


def test_leaky_sum() -> None:
    ev = SpeechEvidence(leak=0.5)
    assert ev.update(1, 2.0) == 2.0
    assert ev.update(1, 1.0) == pytest.approx(2.0)
    assert ev.update(1, -4.0) == pytest.approx(-3.0)
    assert ev.get(2) is None


def test_one_misread_decision_does_not_open_the_gate() -> None:
    ev = SpeechEvidence(leak=0.7)
    for _ in range(6):
        ev.update(1, -2.0)
    assert ev.update(1, 2.5) < 0.0  # a distractor misread once stays NEUTRAL
    assert ev.update(1, -2.0) < 0.0


def test_a_track_that_stops_being_speech_stops_attracting_within_two_decisions() -> None:
    ev = SpeechEvidence(leak=0.7)
    for _ in range(20):
        ev.update(1, 3.0)
    ev.update(1, -3.0)
    assert ev.update(1, -3.0) < 0.0


def test_a_strong_first_decision_opens_at_once() -> None:
    assert SpeechEvidence().update(4, 1.5) > 0.0


@given(st.lists(st.floats(-30, 30), min_size=1, max_size=50), st.floats(0.0, 0.99))
@settings(max_examples=60, deadline=None)
def test_evidence_is_clipped_and_sign_follows_consistent_margins(margins: list[float], leak: float) -> None:
    ev = SpeechEvidence(leak=leak, clip=20.0)
    for m in margins:
        e = ev.update(1, m)
        assert -20.0 <= e <= 20.0
    if all(m > 0 for m in margins):
        assert e > 0
    if all(m < 0 for m in margins):
        assert e < 0


def test_bad_values_and_confidence() -> None:
    with pytest.raises(ValueError, match="leak"):
        SpeechEvidence(leak=1.0)
    with pytest.raises(ValueError, match="clip"):
        SpeechEvidence(clip=0.0)
    with pytest.raises(ValueError, match="not finite"):
        SpeechEvidence().update(1, float("nan"))
    ev = SpeechEvidence()
    ev.update(1, 1.0)
    ev.update(2, 1.0)
    ev.forget([2])
    assert ev.get(1) is None and ev.get(2) == 1.0
    assert confidence(0.0) == 0.5 and confidence(3.0) > confidence(1.0) > 0.5 > confidence(-1.0)


def test_leaky_mean_weights_recent_values_and_forgets() -> None:
    from acousticdiffusion.recognizer.evidence import LeakyMean

    m = LeakyMean(leak=0.5)
    assert m.update(1, 2.0) == 2.0
    assert m.update(1, -1.0) == pytest.approx((0.5 * 2.0 - 1.0) / 1.5)
    assert LeakyMean(leak=0.0).update(1, 3.0) == 3.0
    m.forget([])
    assert m.update(1, 4.0) == 4.0
    with pytest.raises(ValueError, match="leak"):
        LeakyMean(leak=-0.1)
    with pytest.raises(ValueError, match="not finite"):
        m.update(1, float("inf"))
