"""How to cite what a study report rests on: the paper and vsrc.

The paper's reference is what its LaTeX source says (authors, title, affiliation,
an IEEE conference paper: ``ieeeconf``); the source gives no venue, year or DOI, so
none is made up here: add them from the published version. vsrc's is the one in
``CITATION.cff`` at the repository's root (a test ties the two), with this version.

Examples
--------
>>> PAPER["title"]
'Variable-Scaling Rate Control for Collision-Free Teleoperation of an Unmanned Aerial Vehicle'
>>> vsrc_citation()["version"] == __import__("vsrc").__version__
True
"""

from __future__ import annotations

from typing import Any

__all__ = ["PAPER", "VSRC", "citations", "paper_bibtex", "vsrc_bibtex", "vsrc_citation"]

PAPER: dict[str, Any] = {
    "authors": [
        {"given-names": "Dawei", "family-names": "Zhang"},
        {"given-names": "Rebecca P.", "family-names": "Khurshid"},
    ],
    "title": (
        "Variable-Scaling Rate Control for Collision-Free Teleoperation of an "
        "Unmanned Aerial Vehicle"
    ),
    "affiliation": "Boston University, Boston, MA, USA",
    "type": "conference-paper",
    "note": "IEEE conference paper",
    "missing": "venue, year and DOI: not in the paper's source; add them from the published "
    "version",
}
"""The paper vsrc implements, as its LaTeX source gives it."""

VSRC: dict[str, Any] = {
    "authors": [{"name": "vsrc developers"}],
    "title": "vsrc: variable-scaling rate control for collision-free teleoperation",
    "type": "software",
    "license": "MIT",
}
"""vsrc as software (``CITATION.cff``), without its version (:func:`vsrc_citation`)."""


def vsrc_citation() -> dict[str, Any]:
    """:data:`VSRC` with this vsrc's version."""
    from vsrc import __version__

    return {**VSRC, "version": __version__}


def _names(authors: list[dict[str, str]]) -> str:
    return " and ".join(a.get("name") or f"{a['given-names']} {a['family-names']}" for a in authors)


def _initials(author: dict[str, str]) -> str:
    if "name" in author:
        return author["name"]
    given = " ".join(f"{part[0]}." for part in author["given-names"].replace(".", "").split())
    return f"{given} {author['family-names']}"


def paper_bibtex() -> str:
    """The paper as a BibTeX ``@misc`` entry (the source names no venue for
    ``@inproceedings``)."""
    return (
        "@misc{zhang_khurshid_variable_scaling,\n"
        f"  author = {{{_names(PAPER['authors'])}}},\n"
        f"  title = {{{PAPER['title']}}},\n"
        f"  note = {{{PAPER['note']}, {PAPER['affiliation']}}}\n"
        "}"
    )


def vsrc_bibtex() -> str:
    """vsrc as a BibTeX ``@software`` entry (biblatex; ``@misc`` for BibTeX styles
    without it)."""
    v = vsrc_citation()
    return (
        f"@software{{vsrc_{v['version'].replace('.', '_')},\n"
        f"  author = {{{{{_names(v['authors'])}}}}},\n"
        f"  title = {{{v['title']}}},\n"
        f"  version = {{{v['version']}}},\n"
        f"  license = {{{v['license']}}}\n"
        "}"
    )


def citations() -> dict[str, Any]:
    """Both references for ``stats.json`` (``citations``): each as data, as one line
    of text and as BibTeX."""
    v = vsrc_citation()
    paper_text = (
        f"{' and '.join(_initials(a) for a in PAPER['authors'])}, “{PAPER['title']},” "
        f"{PAPER['note']}, {PAPER['affiliation']}."
    )
    vsrc_text = f"{_names(v['authors'])}, {v['title']}, version {v['version']} (software)."
    return {
        "paper": {**PAPER, "text": paper_text, "bibtex": paper_bibtex()},
        "vsrc": {**v, "text": vsrc_text, "bibtex": vsrc_bibtex()},
    }
