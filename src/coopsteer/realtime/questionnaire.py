"""Questionnaires after each condition: NASA-TLX (raw), the Van der Laan acceptance scale, a comment.

- **NASA-TLX, raw** (Hart & Staveland 1988; raw scoring without the pairwise weights, Hart 2006):
  six subscales (mental, physical and temporal demand, performance, effort, frustration) on a
  0-100 scale in steps of 5; performance runs from 0 "perfect" to 100 "failure". The raw TLX is
  the mean of the six.
- **Van der Laan acceptance scale** (Van der Laan, Heino & De Waard 1997): nine five-point items
  between two words, marked at position 1 (left word) to 5 (right word). Scored +2 (positive
  word) to -2; items 3, 6 and 8 have the positive word on the right, so they are mirrored.
  *Usefulness* is the mean of items 1, 3, 5, 7, 9; *satisfying* the mean of items 2, 4, 6, 8.
- a free **comment** (typed on the keyboard; empty when answered with wheel buttons).

Answers come from an :class:`AnswerSource`: :class:`ViewQuestionnaire` in the driver's view
(arrow keys or wheel buttons move the mark, Enter or a button confirms, Backspace goes back) or
:class:`ScriptedAnswers` (a file, for tests and rehearsals).
"""

from __future__ import annotations

import json
import tomllib
from dataclasses import dataclass
from pathlib import Path

from coopsteer.codes import CONDITIONS
from coopsteer.errors import UserError


@dataclass(frozen=True)
class Item:
    """One question: its key, the text, the words at both ends, and the scale (low, high, step)."""

    key: str
    text: str
    left: str
    right: str
    low: int
    high: int
    step: int

    @property
    def start(self) -> int:
        """Where the mark starts: the middle of the scale."""
        return self.low + (self.high - self.low) // (2 * self.step) * self.step


_TLX = (
    ("mental", "How mentally demanding was the task?", "very low", "very high"),
    ("physical", "How physically demanding was the task?", "very low", "very high"),
    ("temporal", "How hurried or rushed was the pace of the task?", "very low", "very high"),
    (
        "performance",
        "How successful were you in accomplishing what you were asked to do?",
        "perfect",
        "failure",
    ),
    (
        "effort",
        "How hard did you have to work to accomplish your level of performance?",
        "very low",
        "very high",
    ),
    (
        "frustration",
        "How insecure, discouraged, irritated, stressed and annoyed were you?",
        "very low",
        "very high",
    ),
)
_VDL = (
    ("useful", "useless"),
    ("pleasant", "unpleasant"),
    ("bad", "good"),
    ("nice", "annoying"),
    ("effective", "superfluous"),
    ("irritating", "likeable"),
    ("assisting", "worthless"),
    ("undesirable", "desirable"),
    ("raising alertness", "sleep-inducing"),
)
#: Van der Laan items (1-based) whose positive word is on the right.
VDL_MIRRORED = (3, 6, 8)
VDL_USEFULNESS = (1, 3, 5, 7, 9)
VDL_SATISFYING = (2, 4, 6, 8)

TLX_ITEMS = tuple(Item(f"tlx_{k}", text, lo, hi, 0, 100, 5) for k, text, lo, hi in _TLX)
VDL_ITEMS = tuple(
    Item(f"vdl_{i}", "My judgement of the assistance is ...", lo, hi, 1, 5, 1)
    for i, (lo, hi) in enumerate(_VDL, 1)
)
ITEMS: tuple[Item, ...] = TLX_ITEMS + VDL_ITEMS
COMMENT = "comment"
#: Columns :func:`score` adds to the session table.
SCORE_COLUMNS = (*(i.key for i in TLX_ITEMS), "tlx_raw", "vdl_usefulness", "vdl_satisfying")


class QuestionnaireError(UserError):
    """Answers that are missing or outside their scale."""


def check_answers(answers: dict) -> dict:
    """``answers`` with every item present and on its scale; :class:`QuestionnaireError` otherwise."""
    out = {}
    for item in ITEMS:
        if item.key not in answers:
            raise QuestionnaireError(f"questionnaire answer '{item.key}' is missing; give every item")
        value = answers[item.key]
        if not (isinstance(value, int | float) and item.low <= value <= item.high and value % item.step == 0):
            raise QuestionnaireError(
                f"questionnaire answer {item.key} = {value!r} is not on its scale "
                f"({item.low} to {item.high} in steps of {item.step})"
            )
        out[item.key] = int(value)
    unknown = set(answers) - {i.key for i in ITEMS} - {COMMENT}
    if unknown:
        raise QuestionnaireError(f"unknown questionnaire item '{sorted(unknown)[0]}'")
    out[COMMENT] = str(answers.get(COMMENT, ""))
    return out


def vdl_score(item_number: int, position: int) -> int:
    """Van der Laan score (+2 positive .. -2 negative) of a mark at ``position`` (1 left .. 5 right)."""
    return position - 3 if item_number in VDL_MIRRORED else 3 - position


def score(answers: dict) -> dict:
    """Subscales and scores: ``tlx_*`` (0-100), ``tlx_raw`` (their mean), ``vdl_usefulness`` and
    ``vdl_satisfying`` (-2..+2)."""
    a = check_answers(answers)
    out = {i.key: float(a[i.key]) for i in TLX_ITEMS}
    out["tlx_raw"] = sum(out.values()) / len(TLX_ITEMS)
    vdl = {n: vdl_score(n, a[f"vdl_{n}"]) for n in range(1, 10)}
    out["vdl_usefulness"] = sum(vdl[n] for n in VDL_USEFULNESS) / len(VDL_USEFULNESS)
    out["vdl_satisfying"] = sum(vdl[n] for n in VDL_SATISFYING) / len(VDL_SATISFYING)
    return out


class QuestionnaireForm:
    """The questionnaire as a small state machine of presses: ``left``, ``right``, ``confirm``,
    ``back``, and typed text for the comment. :attr:`done` once the comment is confirmed."""

    def __init__(self, allow_comment: bool = True):
        self.index = 0
        self.values = {i.key: i.start for i in ITEMS}
        self.comment = ""
        self.allow_comment = allow_comment
        self.done = False

    @property
    def item(self) -> Item | None:
        """The current item, or None at the comment."""
        return ITEMS[self.index] if self.index < len(ITEMS) else None

    def press(self, key: str) -> None:
        item = self.item
        if key == "back":
            self.index = max(0, self.index - 1)
        elif item is None:
            if key == "confirm":
                self.done = True
        elif key in ("left", "right"):
            step = item.step if key == "right" else -item.step
            self.values[item.key] = min(max(self.values[item.key] + step, item.low), item.high)
        elif key == "confirm":
            self.index += 1
            if self.index == len(ITEMS) and not self.allow_comment:
                self.done = True

    def type(self, text: str) -> None:
        """Typed characters (at the comment); a backspace removes one."""
        if self.item is None:
            self.comment = self.comment[:-1] if text == "\b" else (self.comment + text)[:500]

    def answers(self) -> dict:
        return {**self.values, COMMENT: self.comment}


class AnswerSource:
    """Where the answers come from: :meth:`ask` returns a dict of item key -> value (and the comment)."""

    def ask(self, context: dict) -> dict:
        raise NotImplementedError


class ScriptedAnswers(AnswerSource):
    """Answers from a file (TOML or JSON): ``[default]`` for every condition and optionally one table
    per condition (``[gain_tuned]``) overriding it."""

    def __init__(self, tables: dict):
        self.tables = tables
        for name, table in tables.items():
            if not isinstance(table, dict):
                raise QuestionnaireError(f"answers table '{name}' is not a table of item = value")

    @classmethod
    def load(cls, path: str | Path) -> ScriptedAnswers:
        path = Path(path)
        if not path.is_file():
            raise QuestionnaireError(f"answers file {path} does not exist; pass a TOML or JSON file")
        try:
            text = path.read_text()
            data = json.loads(text) if path.suffix == ".json" else tomllib.loads(text)
        except (ValueError, tomllib.TOMLDecodeError) as exc:
            raise QuestionnaireError(f"answers file {path} cannot be read: {exc}") from None
        source = cls(data)
        unknown = set(data) - {"default", *CONDITIONS}
        if unknown:
            raise QuestionnaireError(
                f"answers file {path}: table '{sorted(unknown)[0]}' is neither default nor a condition "
                f"({', '.join(CONDITIONS)})"
            )
        for condition in CONDITIONS:
            source.answers_for(condition)  # every condition's answers complete and on their scales
        return source

    def answers_for(self, condition: str) -> dict:
        merged = {**self.tables.get("default", {}), **self.tables.get(condition, {})}
        return check_answers(merged)

    def ask(self, context: dict) -> dict:
        return self.answers_for(str(context.get("condition", "")))


def mark_fraction(item: Item, value: int) -> float:
    """Where ``value`` sits on the scale, 0 (left) to 1 (right)."""
    span = item.high - item.low
    return 0.5 if span == 0 else (value - item.low) / span


class ViewQuestionnaire(AnswerSource):
    """The questionnaire in the driver's view (a :class:`coopsteer.realtime.view.View`).

    Keys: left/right arrows move the mark, Enter confirms, Backspace goes back; wheel buttons
    (``[questionnaire]`` of the rig file) do the same. The comment is typed, Enter ends it.
    Esc or closing the window ends the session (:class:`QuestionnaireAborted`).
    """

    def __init__(self, view, cfg, frame_s: float = 1 / 30):
        self.view, self.cfg, self.frame_s = view, cfg, frame_s

    def _press(self, form: QuestionnaireForm, event) -> None:
        from coopsteer.realtime.sdl import sdl

        s = sdl()
        kind = event.type
        if kind == s.SDL_KEYDOWN:
            keys = {
                s.SDLK_LEFT: "left",
                s.SDLK_RIGHT: "right",
                s.SDLK_RETURN: "confirm",
                s.SDLK_KP_ENTER: "confirm",
            }
            sym = event.key.keysym.sym
            if sym in keys:
                form.press(keys[sym])
            elif sym == s.SDLK_BACKSPACE:
                if form.item is None and form.comment:
                    form.type("\b")
                else:
                    form.press("back")
        elif kind == s.SDL_TEXTINPUT and form.item is None:
            form.type(event.text.text.decode(errors="replace"))
        elif kind == s.SDL_JOYBUTTONDOWN:
            c = self.cfg
            buttons = {
                c.left_button: "left",
                c.right_button: "right",
                c.confirm_button: "confirm",
                c.back_button: "back",
            }
            if event.jbutton.button in buttons:
                form.press(buttons[event.jbutton.button])

    def ask(self, context: dict) -> dict:
        import time

        from coopsteer.realtime.sdl import sdl

        form = QuestionnaireForm()
        sdl().SDL_StartTextInput()
        try:
            while not form.done:
                draw_form(self.view, form, context)
                self.view.present()
                for action in self.view.poll(lambda e: self._press(form, e)):
                    if action in ("stop", "quit"):
                        raise QuestionnaireAborted(f"the questionnaire was ended ({action})")
                time.sleep(self.frame_s)
        finally:
            sdl().SDL_StopTextInput()
        return check_answers(form.answers())


class QuestionnaireAborted(RuntimeError):
    """The participant or experimenter ended the session during a questionnaire."""


def draw_form(view, form: QuestionnaireForm, context: dict) -> None:
    """Draw the current question of ``form`` with its scale and mark into ``view``."""
    w, h = view.width, view.height
    view.clear((28, 30, 36))
    n = len(ITEMS)
    view.text.draw(
        f"Question {min(form.index + 1, n + 1)} of {n + 1}", w / 2, h * 0.12, 20, (170, 170, 170), "n"
    )
    item = form.item
    if item is None:
        view.text.draw("Any comment? Type it, then press Enter.", w / 2, h * 0.35, 26, (255, 255, 255), "c")
        view.text.draw(form.comment[-70:] + "_", w / 2, h * 0.5, 22, (240, 220, 120), "c")
        return
    view.text.draw(item.text, w / 2, h * 0.3, 26, (255, 255, 255), "c")
    x0, x1, y = w * 0.2, w * 0.8, h * 0.55
    view.rect(x0, y - 2, x1 - x0, 4, (200, 200, 200, 255))
    for value in range(item.low, item.high + 1, item.step):
        x = x0 + (x1 - x0) * mark_fraction(item, value)
        view.rect(x - 1, y - 10, 2, 20, (200, 200, 200, 255))
    x = x0 + (x1 - x0) * mark_fraction(item, form.values[item.key])
    view.rect(x - 8, y - 22, 16, 44, (240, 200, 60, 255))
    view.text.draw(item.left, x0, y + 30, 20, (220, 220, 220), "n")
    view.text.draw(item.right, x1, y + 30, 20, (220, 220, 220), "n")
    view.text.draw(
        "left / right: move    Enter: next    Backspace: back", w / 2, h * 0.85, 18, (150, 150, 150), "n"
    )
