"""vsrc.analysis.citation and CITATION.cff: one reference each for the paper and vsrc.

CITATION.cff (Citation File Format 1.2.0) was validated against the schema with
``cffconvert --validate`` (cffconvert 2.0.0); here its fields are tied to the package:
the version to pyproject.toml's, the title, authors and the paper's reference to what the
report's "How to cite" prints.
"""

import re
import tomllib
from pathlib import Path

import pytest

import vsrc
from vsrc.analysis.citation import PAPER, VSRC, citations, paper_bibtex, vsrc_bibtex

ROOT = Path(__file__).resolve().parents[2]
PAPER_TEX = next(
    (p / "shared/paper/variable-scaling-rate-control.tex" for p in (ROOT.parent, Path("/work"))
     if (p / "shared/paper/variable-scaling-rate-control.tex").is_file()),
    Path("shared/paper/variable-scaling-rate-control.tex"),
)  # fmt: skip
"""The paper's LaTeX, beside the repository (the project's shared folder), if it is there."""


@pytest.fixture(scope="module")
def cff():
    yaml = pytest.importorskip("yaml")
    return yaml.safe_load((ROOT / "CITATION.cff").read_text(encoding="utf-8"))


def test_citation_cff_is_cff_1_2_0_with_the_project_s_version(cff):
    for key in ("cff-version", "message", "title", "authors"):  # required by CFF 1.2.0
        assert cff.get(key), key
    assert cff["cff-version"] == "1.2.0" and cff["type"] == "software"
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert str(cff["version"]) == project["version"] == vsrc.__version__
    assert cff["license"] == project["license"] == VSRC["license"]


def test_citation_cff_says_what_the_report_says(cff):
    assert cff["title"] == VSRC["title"]
    assert cff["authors"] == VSRC["authors"]
    (paper,) = cff["references"]
    assert paper["type"] == PAPER["type"]
    assert " ".join(paper["title"].split()) == PAPER["title"]
    names = [{k: a[k] for k in ("given-names", "family-names")} for a in paper["authors"]]
    assert names == PAPER["authors"]


def test_the_paper_s_reference_is_its_latex_source_s():
    if not PAPER_TEX.is_file():
        pytest.skip("the paper's LaTeX is not on this machine")
    tex = PAPER_TEX.read_text(encoding="utf-8")
    title = re.search(r"\\title\{\\LARGE \\bf\s*(.*?)\s*\}", tex, re.S).group(1)
    assert " ".join(title.split()) == PAPER["title"]
    assert "Dawei Zhang" in tex and "Rebecca P. Khurshid" in tex and "Boston University" in tex
    assert "ieeeconf" in tex


def test_bibtex_and_text_name_both_authors_title_and_version():
    refs = citations()
    assert refs["paper"]["text"].startswith("D. Zhang and R. P. Khurshid, “Variable-Scaling")
    assert "author = {Dawei Zhang and Rebecca P. Khurshid}" in paper_bibtex()
    assert f"version = {{{vsrc.__version__}}}" in vsrc_bibtex()
    assert refs["vsrc"]["version"] == vsrc.__version__
    for entry in (paper_bibtex(), vsrc_bibtex()):
        assert entry.count("{") == entry.count("}")
