"""What a session takes in from the researcher: the consent text and the demographics form.

Both are files the researcher edits; both are read, checked and hashed here, before a
window opens, so that a mistake in them is one line on the console, never a broken
screen in front of a subject.

* :func:`load_consent` — the consent text (UTF-8 plain text or simple markdown), with
  the sha256 of the file's bytes that the subject's record keeps;
  :func:`consent_blocks` splits it into the headings, paragraphs and list items the
  consent screen draws.
* :func:`load_demographics` — the demographics form (TOML; the default ships as
  ``vsrc/app/data/demographics.toml``), checked field by field.

**The demographics form file** is a TOML table::

    title = "About you"               # optional: the form's heading
    intro = "A few questions ..."     # optional: one line under it

    [[item]]                          # one page of the form per item, in file order
    id = "gender"                     # the answer's name in demographics.csv:
                                      # lower-case letters, digits, _ ; unique
    question = "What is your gender?" # what the subject reads
    choices = ["Woman", "Man", "Non-binary", "Prefer not to say"]
    other = "In another way:"         # optional: one more choice, with a text field

Every item is a single choice and must be answered (offer "Prefer not to say" where
it fits); choosing ``other`` asks for a non-empty text. No other keys are allowed, so
a misspelt one is an error rather than ignored.

Nothing here imports pygame.
"""

from __future__ import annotations

import hashlib
import os
import re
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

__all__ = [
    "DEFAULT_DEMOGRAPHICS",
    "MAX_CHOICES",
    "MAX_TEXT",
    "ChoiceItem",
    "Consent",
    "Demographics",
    "IntakeError",
    "consent_blocks",
    "load_consent",
    "load_demographics",
    "parse_demographics",
]

DEFAULT_DEMOGRAPHICS: str = "default"
"""The name that stands for the shipped form (``vsrc/app/data/demographics.toml``)."""

MAX_TEXT: int = 2000
"""Longest free text a subject may type into one field [characters]."""

MAX_CHOICES: int = 10
"""Most choices of one item, its ``other`` included (they fit one page)."""

MAX_CONSENT_BYTES: int = 1_000_000
"""Largest consent file read [bytes] (a consent text is a few pages)."""

_ID = re.compile(r"^[a-z][a-z0-9_]*$")
_TOP_KEYS = ("title", "intro", "item")
_ITEM_KEYS = ("id", "question", "choices", "other")


class IntakeError(ValueError):
    """A consent or demographics file that cannot be used; the message is one line."""


# --- consent ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Consent:
    """A consent text as the subject reads it.

    Attributes
    ----------
    path : str
        The file, as given.
    text : str
        Its UTF-8 text.
    sha256 : str
        sha256 of the file's bytes [hex]: the record of which text the subject read.
    """

    path: str
    text: str
    sha256: str


def load_consent(path: str | os.PathLike) -> Consent:
    """Read a consent file; :class:`IntakeError` (one line) if it cannot be shown.

    The file must exist, be UTF-8 (a byte-order mark is dropped), at most
    :data:`MAX_CONSENT_BYTES` long and hold some text.
    """
    p = Path(path)
    try:
        data = p.read_bytes()
    except FileNotFoundError:
        raise IntakeError(f"{p}: no such consent file") from None
    except OSError as exc:
        raise IntakeError(f"{p}: cannot read the consent file: {exc.strerror or exc}") from None
    if len(data) > MAX_CONSENT_BYTES:
        raise IntakeError(f"{p}: the consent file is over {MAX_CONSENT_BYTES:,} bytes")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise IntakeError(
            f"{p}: the consent file is not UTF-8 text (byte {data[exc.start]:#04x} at offset "
            f"{exc.start})"
        ) from None
    if not text.strip():
        raise IntakeError(f"{p}: the consent file is empty")
    return Consent(path=str(path), text=text, sha256=hashlib.sha256(data).hexdigest())


_BULLET = re.compile(r"^\s*(?:[-*+]|\d+[.)])\s+")
_EMPHASIS = re.compile(r"(\*\*|__)(.+?)\1")


def consent_blocks(text: str) -> list[tuple[str, str]]:
    """Split plain text or simple markdown into ``(kind, text)`` blocks to draw.

    ``kind`` is ``"h1"`` (a ``#`` heading), ``"h2"`` (``##`` or deeper), ``"li"`` (a
    line starting with ``-``, ``*``, ``+`` or ``1.``) or ``"p"`` (a paragraph: lines up
    to a blank line, joined). ``**bold**`` and ``__bold__`` lose their markers; any
    other markup is shown as written.

    Examples
    --------
    >>> consent_blocks("# Consent\\nYou may stop\\nat any time.\\n\\n- **free**\\n- paid")
    [('h1', 'Consent'), ('p', 'You may stop at any time.'), ('li', 'free'), ('li', 'paid')]
    """
    blocks: list[tuple[str, str]] = []
    paragraph: list[str] = []

    def flush() -> None:
        if paragraph:
            blocks.append(("p", " ".join(paragraph)))
            paragraph.clear()

    for raw in text.replace("\r\n", "\n").replace("\r", "\n").split("\n"):
        line = _EMPHASIS.sub(r"\2", raw.strip())
        if not line:
            flush()
        elif line.startswith("#"):
            flush()
            level = len(line) - len(line.lstrip("#"))
            blocks.append(("h1" if level == 1 else "h2", line.lstrip("#").strip()))
        elif _BULLET.match(line):
            flush()
            blocks.append(("li", _BULLET.sub("", line, count=1)))
        elif blocks and blocks[-1][0] == "li" and not paragraph and raw[:1].isspace():
            blocks[-1] = ("li", f"{blocks[-1][1]} {line}")  # an indented continuation
        else:
            paragraph.append(line)
    flush()
    return blocks


# --- demographics ----------------------------------------------------------------------------


@dataclass(frozen=True)
class ChoiceItem:
    """One single-choice question of the demographics form.

    Attributes
    ----------
    id : str
        The answer's name (``demographics.csv``'s ``item``).
    question : str
    choices : tuple of str
    other : str or None
        The label of a last choice that asks for a typed answer, or None.
    """

    id: str
    question: str
    choices: tuple[str, ...]
    other: str | None = None

    @property
    def options(self) -> tuple[str, ...]:
        """Every choice shown, the ``other`` one last."""
        return self.choices + ((self.other,) if self.other else ())


@dataclass(frozen=True)
class Demographics:
    """A demographics form: its items and where it came from.

    Attributes
    ----------
    items : tuple of ChoiceItem
    title, intro : str
    source : str
        The file, or :data:`DEFAULT_DEMOGRAPHICS` for the shipped one.
    sha256 : str
        sha256 of the file's bytes [hex], recorded with the answers.
    """

    items: tuple[ChoiceItem, ...]
    title: str = "About you"
    intro: str = ""
    source: str = DEFAULT_DEMOGRAPHICS
    sha256: str = ""


def load_demographics(path: str | os.PathLike | None = None) -> Demographics:
    """The demographics form in ``path`` (None or ``"default"``: the shipped one).

    Raises
    ------
    IntakeError
        One line naming the file and, where it is one field's fault, the item and field.
    """
    if path is None or str(path) == DEFAULT_DEMOGRAPHICS:
        data = resources.files("vsrc.app").joinpath("data/demographics.toml").read_bytes()
        return parse_demographics(data, DEFAULT_DEMOGRAPHICS)
    p = Path(path)
    try:
        data = p.read_bytes()
    except FileNotFoundError:
        raise IntakeError(f"{p}: no such demographics form") from None
    except OSError as exc:
        raise IntakeError(f"{p}: cannot read the demographics form: {exc.strerror}") from None
    return parse_demographics(data, str(path))


def parse_demographics(data: bytes | str, source: str = "<form>") -> Demographics:
    """Check and read a demographics form's TOML (see the module docstring).

    Examples
    --------
    >>> form = parse_demographics('[[item]]\\nid = "hand"\\nquestion = "Hand?"\\n'
    ...                           'choices = ["Left", "Right"]\\nother = "Both"')
    >>> form.items[0].options
    ('Left', 'Right', 'Both')
    >>> parse_demographics('[[item]]\\nid = "hand"\\nquestion = "Hand?"\\nchoices = []')
    Traceback (most recent call last):
    ...
    vsrc.app.intake.IntakeError: <form>: item 1 (hand): choices: must be a non-empty list of strings
    """
    raw = data if isinstance(data, bytes) else data.encode("utf-8")
    sha = hashlib.sha256(raw).hexdigest()
    try:
        doc = tomllib.loads(raw.decode("utf-8-sig"))
    except UnicodeDecodeError as exc:
        raise IntakeError(f"{source}: not UTF-8 text (offset {exc.start})") from None
    except tomllib.TOMLDecodeError as exc:
        raise IntakeError(f"{source}: not valid TOML: {exc}") from None
    unknown = [k for k in doc if k not in _TOP_KEYS]
    if unknown:
        raise IntakeError(f"{source}: unknown key {unknown[0]!r} (known: {', '.join(_TOP_KEYS)})")
    for key in ("title", "intro"):
        if key in doc and not isinstance(doc[key], str):
            raise IntakeError(f"{source}: {key}: must be a string, got {doc[key]!r}")
    entries = doc.get("item")
    if not isinstance(entries, list) or not entries:
        raise IntakeError(f"{source}: item: the form needs at least one [[item]]")
    items: list[ChoiceItem] = []
    for n, entry in enumerate(entries, start=1):
        items.append(_item(entry, n, source, {i.id for i in items}))
    return Demographics(
        items=tuple(items),
        title=doc.get("title", "About you").strip() or "About you",
        intro=doc.get("intro", "").strip(),
        source=source,
        sha256=sha,
    )


def _item(entry, n: int, source: str, seen: set[str]) -> ChoiceItem:
    if not isinstance(entry, dict):
        raise IntakeError(f"{source}: item {n}: must be a table ([[item]])")
    name = entry.get("id")
    where = f"{source}: item {n}" + (f" ({name})" if isinstance(name, str) and name else "")
    unknown = [k for k in entry if k not in _ITEM_KEYS]
    if unknown:
        raise IntakeError(f"{where}: unknown key {unknown[0]!r} (known: {', '.join(_ITEM_KEYS)})")
    if not isinstance(name, str) or not _ID.match(name):
        raise IntakeError(
            f"{where}: id: must be lower-case letters, digits and _, starting with a letter, "
            f"got {name!r}"
        )
    if name in seen:
        raise IntakeError(f"{where}: id: {name!r} is used by an earlier item")
    question = entry.get("question")
    if not isinstance(question, str) or not question.strip():
        raise IntakeError(f"{where}: question: must be a non-empty string")
    choices = entry.get("choices")
    if (
        not isinstance(choices, list)
        or not choices
        or not all(isinstance(c, str) and c.strip() for c in choices)
    ):
        raise IntakeError(f"{where}: choices: must be a non-empty list of strings")
    choices = [c.strip() for c in choices]
    other = entry.get("other")
    if other is False:
        other = None
    if other is not None and (not isinstance(other, str) or not other.strip()):
        raise IntakeError(f"{where}: other: must be a non-empty string (or false), got {other!r}")
    other = other.strip() if other else None
    options = [*choices, *([other] if other else [])]
    repeated = next((c for c in options if options.count(c) > 1), None)
    if repeated is not None:
        raise IntakeError(f"{where}: choices: {repeated!r} appears twice")
    if len(options) > MAX_CHOICES:
        raise IntakeError(
            f"{where}: choices: at most {MAX_CHOICES} per item (one page), got {len(options)}"
        )
    return ChoiceItem(id=name, question=question.strip(), choices=tuple(choices), other=other)
