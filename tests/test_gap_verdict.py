"""The verdict's rule for effects it cannot tell apart (compare.gap.verdict.verdict_of): two effects whose scores
lie within TIE of each other are both stated, neither named as the cause; an effect ahead by TIE is named, and an
effect is not tied with a candidate that holds it and another."""

from compare.gap.verdict import TIE, verdict_of

THRESHOLD = 6.0


def _entry(effect: str, score: float) -> dict:
    return {"effect": effect, "title": effect, "score": score, "params": {}, "k": 1, "shrink_pct": 50.0,
            "held_out_shrink_pct": None, "moved_outside_signature": []}


def test_two_effects_within_the_tie_are_stated_and_neither_is_named():
    v, messages = verdict_of([_entry("friction", 11.7), _entry("loading_rate", 11.3)], {"none": None}, {},
                             THRESHOLD, [])
    assert v["status"] == "cannot_tell" and not v["diagnosed"] and v["effect"] is None
    assert v["tied"] == ["friction", "loading_rate"] and v["suspected"] == "friction"
    assert "cannot tell apart" in v["text"] and "loading_rate (score 11.3)" in v["text"]
    assert any(m.startswith("cannot tell apart: friction") for m in messages)


def test_an_effect_ahead_by_the_tie_is_named():
    v, _ = verdict_of([_entry("friction", 11.7 + TIE), _entry("loading_rate", 11.7)], {"none": None}, {},
                      THRESHOLD, [])
    assert v["status"] == "diagnosed" and v["diagnosed"] and v["effect"] == "friction"


def test_an_effect_is_not_tied_with_itself_and_another():
    v, _ = verdict_of([_entry("compliance+seating", 20.0), _entry("compliance", 19.5)], {"none": None}, {},
                      THRESHOLD, [])
    assert v["status"] == "diagnosed" and v["effect"] == "compliance+seating"
