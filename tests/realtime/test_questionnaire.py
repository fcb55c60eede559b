"""Questionnaires: scoring (NASA-TLX raw, Van der Laan), the form driven by keys or wheel buttons in the
driver's view, scripted answers and their errors."""

import pytest

from coopsteer.realtime.config import QuestionnaireConfig, ViewConfig
from coopsteer.realtime.questionnaire import (
    ITEMS,
    TLX_ITEMS,
    QuestionnaireError,
    QuestionnaireForm,
    ScriptedAnswers,
    ViewQuestionnaire,
    check_answers,
    score,
    vdl_score,
)

ANSWERS = {
    "tlx_mental": 40,
    "tlx_physical": 20,
    "tlx_temporal": 30,
    "tlx_performance": 10,
    "tlx_effort": 50,
    "tlx_frustration": 0,
    **{f"vdl_{i}": 1 for i in range(1, 10)},  # every mark at the left word
    "comment": "fine",
}


def test_scores_follow_the_published_scoring():
    s = score(ANSWERS)
    assert s["tlx_raw"] == pytest.approx(25.0)  # the mean of the six subscales
    # left word is positive except items 3, 6, 8 (bad, irritating, undesirable): +2 x 5 / 5 and
    # (+2 + +2 - 2 - 2) / 4
    assert s["vdl_usefulness"] == pytest.approx((2 - 2 + 2 + 2 + 2) / 5)
    assert s["vdl_satisfying"] == pytest.approx((2 + 2 - 2 - 2) / 4)
    assert [vdl_score(3, p) for p in (1, 3, 5)] == [-2, 0, 2]
    assert [vdl_score(1, p) for p in (1, 3, 5)] == [2, 0, -2]


@pytest.mark.parametrize(
    "change, words",
    [
        ({"tlx_mental": 42}, "not on its scale"),
        ({"vdl_3": 6}, "not on its scale"),
        ({"tlx_speed": 5}, "unknown"),
    ],
)
def test_answers_off_their_scale_are_refused(change, words):
    with pytest.raises(QuestionnaireError, match=words):
        check_answers({**ANSWERS, **change})
    missing = dict(ANSWERS)
    del missing["vdl_9"]
    with pytest.raises(QuestionnaireError, match="'vdl_9' is missing"):
        check_answers(missing)


def test_the_form_moves_clamps_goes_back_and_ends_at_the_comment():
    form = QuestionnaireForm()
    assert form.item is TLX_ITEMS[0] and form.values["tlx_mental"] == 50
    for _ in range(12):
        form.press("right")
    assert form.values["tlx_mental"] == 100  # clamped at the end of the scale
    form.press("confirm")
    form.press("left")
    form.press("back")
    assert form.item is TLX_ITEMS[0]
    for _ in range(len(ITEMS)):
        form.press("confirm")
    assert form.item is None and not form.done
    form.type("ok!")
    form.type("\b")
    form.press("confirm")
    assert form.done and form.answers()["comment"] == "ok" and form.answers()["tlx_physical"] == 45


def test_scripted_answers_per_condition(tmp_path):
    path = tmp_path / "answers.toml"
    lines = [f"{k} = {v}" for k, v in ANSWERS.items() if k != "comment"]
    path.write_text("[default]\n" + "\n".join(lines) + '\ncomment = "ok"\n[tlc]\ntlx_effort = 95\n')
    source = ScriptedAnswers.load(path)
    assert source.ask({"condition": "tlc"})["tlx_effort"] == 95
    assert source.ask({"condition": "none"})["tlx_effort"] == 50
    path.write_text("[default]\ntlx_mental = 40\n")
    with pytest.raises(QuestionnaireError, match="missing"):
        ScriptedAnswers.load(path)
    with pytest.raises(QuestionnaireError, match="does not exist"):
        ScriptedAnswers.load(tmp_path / "nope.toml")


def test_the_questionnaire_in_the_drivers_view_with_keys_and_wheel_buttons(events):
    import ctypes
    import threading

    from coopsteer.realtime.view import View

    s = events.sdl
    view = View(ViewConfig(width=320, height=200), window=False)
    cfg = QuestionnaireConfig()

    def button(n):
        e = s.SDL_Event()
        e.type = s.SDL_JOYBUTTONDOWN
        e.jbutton.button = n
        s.SDL_PushEvent(ctypes.byref(e))

    def answer():  # first item: two steps right with the keys; the rest confirmed with a wheel button
        events.key(s.SDLK_RIGHT)
        events.key(s.SDLK_RIGHT)
        events.key(s.SDLK_RETURN)
        button(cfg.left_button)
        for _ in range(len(ITEMS) - 1):
            button(cfg.confirm_button)
        events.key(s.SDLK_RETURN)  # no comment

    threading.Timer(0.05, answer).start()
    try:
        got = ViewQuestionnaire(view, cfg, frame_s=0.005).ask({"condition": "tlc"})
    finally:
        view.close()
    assert got["tlx_mental"] == 60 and got["tlx_physical"] == 45 and got["vdl_1"] == 3
    assert got["comment"] == ""
