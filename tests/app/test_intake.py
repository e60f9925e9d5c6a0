"""The researcher's files: the consent text and the demographics form."""

import hashlib

import pytest
from hypothesis import given
from hypothesis import strategies as st

from vsrc.app.intake import (
    DEFAULT_DEMOGRAPHICS,
    IntakeError,
    consent_blocks,
    load_consent,
    load_demographics,
    parse_demographics,
)


def test_consent_keeps_the_text_and_hashes_the_bytes(tmp_path):
    path = tmp_path / "consent.md"
    data = "\ufeff# Einwilligung\r\n\r\nSie können jederzeit aufhören.\r\n".encode()
    path.write_bytes(data)
    consent = load_consent(path)
    assert consent.sha256 == hashlib.sha256(data).hexdigest()
    assert consent.text.startswith("# Einwilligung")  # the byte-order mark is dropped
    assert consent_blocks(consent.text) == [("h1", "Einwilligung"),
                                            ("p", "Sie können jederzeit aufhören.")]  # fmt: skip


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (None, "no such consent file"),
        (b"ok \xe9t\xe9", "the consent file is not UTF-8 text (byte 0xe9 at offset 3)"),
        (b" \n\t\n", "the consent file is empty"),
    ],
)
def test_consent_errors_are_one_line(tmp_path, data, message):
    path = tmp_path / "consent.txt"
    if data is not None:
        path.write_bytes(data)
    with pytest.raises(IntakeError) as err:
        load_consent(path)
    assert str(err.value) == f"{path}: {message}"


def test_consent_blocks_headings_lists_and_paragraphs():
    text = (
        "# Title\nplain line one\nline two\n\n## Part\n- item **one**\n  goes on\n"
        "2. item __two__\n\nlast *word*"
    )
    assert consent_blocks(text) == [
        ("h1", "Title"), ("p", "plain line one line two"), ("h2", "Part"),
        ("li", "item one goes on"), ("li", "item two"), ("p", "last *word*"),
    ]  # fmt: skip


@given(st.lists(st.lists(st.text("abcxyz", min_size=1, max_size=8), min_size=1, max_size=12),
                min_size=1, max_size=6))  # fmt: skip
def test_consent_blocks_keep_every_word_in_order(paragraphs):
    """Plain paragraphs, wrapped at any width: no word is lost, added or moved."""
    text = "\n\n".join("\n".join(" ".join(p[i : i + 3]) for i in range(0, len(p), 3))
                       for p in paragraphs)  # fmt: skip
    blocks = consent_blocks(text)
    assert [kind for kind, _ in blocks] == ["p"] * len(paragraphs)
    assert [b.split() for _, b in blocks] == paragraphs


def test_the_default_form_asks_what_the_study_needs():
    form = load_demographics()
    assert form.source == DEFAULT_DEMOGRAPHICS and len(form.sha256) == 64
    assert [i.id for i in form.items] == ["age", "gender", "handedness", "games", "drones",
                                          "joysticks"]  # fmt: skip
    for item in form.items:
        assert "Prefer not to say" in item.choices
    assert load_demographics(DEFAULT_DEMOGRAPHICS) == form


def test_a_form_file_replaces_the_default(tmp_path):
    path = tmp_path / "form.toml"
    path.write_text('title = "Vous"\n[[item]]\nid = "age"\nquestion = "Âge ?"\n'
                    'choices = ["18–30", "31+"]\nother = false\n', encoding="utf-8")  # fmt: skip
    form = load_demographics(path)
    assert form.title == "Vous" and form.source == str(path)
    assert form.items[0].options == ("18–30", "31+") and form.items[0].other is None


ITEM = 'id = "hand"\nquestion = "Hand?"\nchoices = ["L", "R"]\n'


@pytest.mark.parametrize(
    ("toml", "message"),
    [
        ("[[item]\n", "not valid TOML"),
        ("itme = 1\n", "unknown key 'itme' (known: title, intro, item)"),
        ("title = 3\n[[item]]\n" + ITEM, "title: must be a string, got 3"),
        ("", "item: the form needs at least one [[item]]"),
        ("item = [1]\n", "item 1: must be a table ([[item]])"),
        ("[[item]]\n" + ITEM + "choice = 1\n", "item 1 (hand): unknown key 'choice'"),
        (
            '[[item]]\nid = "Hand"\nquestion = "?"\nchoices = ["a"]\n',
            "item 1 (Hand): id: must be lower-case letters, digits and _",
        ),
        ("[[item]]\n" + ITEM + "[[item]]\n" + ITEM, "item 2 (hand): id: 'hand' is used by"),
        (
            '[[item]]\nid = "x"\nquestion = " "\nchoices = ["a"]\n',
            "item 1 (x): question: must be a non-empty string",
        ),
        (
            '[[item]]\nid = "x"\nquestion = "?"\nchoices = ["a", ""]\n',
            "item 1 (x): choices: must be a non-empty list of strings",
        ),
        (
            '[[item]]\nid = "x"\nquestion = "?"\nchoices = ["a", "b"]\nother = "a"\n',
            "item 1 (x): choices: 'a' appears twice",
        ),
        (
            '[[item]]\nid = "x"\nquestion = "?"\nchoices = ["a"]\nother = 2\n',
            "item 1 (x): other: must be a non-empty string (or false), got 2",
        ),
        (
            '[[item]]\nid = "x"\nquestion = "?"\nchoices = ' + str([str(i) for i in range(11)]),
            "item 1 (x): choices: at most 10 per item (one page), got 11",
        ),
    ],
)
def test_form_errors_are_one_line_naming_the_field(toml, message):
    with pytest.raises(IntakeError) as err:
        parse_demographics(toml, "form.toml")
    text = str(err.value)
    assert text.startswith("form.toml: ") and message in text and "\n" not in text


def test_form_file_errors_name_the_file(tmp_path):
    with pytest.raises(IntakeError, match="no such demographics form"):
        load_demographics(tmp_path / "none.toml")
    bad = tmp_path / "bad.toml"
    bad.write_bytes(b"\xff\xfe")
    with pytest.raises(IntakeError, match=r"bad.toml: not UTF-8 text"):
        load_demographics(bad)
