"""The plan sheet of a study: each subject's method order and world orders (``vsrc study plan``).

The orders are the ones a session (``vsrc study run``) and a simulated study
(``vsrc study simulate``) give, from the same functions:
:func:`~vsrc.study.protocol.subject_order` (the Williams row of the subject) and
:func:`~vsrc.study.protocol.subject_plan` (the worlds of each block, shuffled from the
study's seed). So a researcher can print the sheet before the first subject comes and
check every session against it.

**plan CSV** — one row per subject and method block, :data:`PLAN_COLUMNS`:

============  ==========================================================================
``subject``   subject number, from 1
``order``     the subject's row of the Williams design, from 1 (:func:`design_rows` rows)
``block``     the method block, from 1 (presentation order)
``method``    the method flown in the block
``label``     what the subject is told: ``Method <block>``
``worlds``    the block's worlds in flight order, separated by ``"; "`` (a world file
              goes by its ``name``, as in ``trials.csv``)
============  ==========================================================================

**plan PDF** — the design, the warnings (:func:`balance_warnings`), then a table
(subject, order, block, method, label, the worlds by trial, an empty *done* box),
as many landscape A4 pages as needed, a subject's blocks never split across pages.
It needs matplotlib (``pip install 'vsrc[plot]'``).
"""

from __future__ import annotations

import io
import os
import textwrap
from dataclasses import dataclass, field
from pathlib import Path

from vsrc.files import write_atomic
from vsrc.study.protocol import check_design, subject_order, subject_plan, williams_design

__all__ = [
    "PLAN_COLUMNS",
    "StudyPlan",
    "balance_warnings",
    "design_rows",
    "make_plan",
    "write_plan",
    "write_plan_csv",
    "write_plan_pdf",
]

PLAN_COLUMNS: tuple[str, ...] = ("subject", "order", "block", "method", "label", "worlds")
"""Columns of the plan CSV (one row per subject and block)."""

_TRIALS_PER_LINE = 12  # worlds per table line of the PDF; a longer block goes on
_ROWS_PER_PAGE = 30  # table lines per PDF page


def design_rows(n_methods: int) -> int:
    """How many method orders the Williams design has: ``k`` for even ``k``, ``2k`` for odd.

    Examples
    --------
    >>> design_rows(4), design_rows(5)
    (4, 10)
    """
    return len(williams_design(n_methods))


def _times(n: int) -> str:
    return {0: "never", 1: "once", 2: "twice"}.get(n, f"{n} times")


def _span(a: int, b: int) -> str:
    return f"order {a}" if a == b else f"orders {a}–{b}"


def balance_warnings(subjects: int, n_methods: int) -> list[str]:
    """What is uneven about ``subjects`` subjects in the Williams design of ``n_methods``.

    Subject ``s`` takes order ``(s − 1) mod R`` + 1 of the design's ``R`` orders
    (:func:`design_rows`). Each method stands in each position, and follows each other
    method, equally often only when every order is used equally often: when
    ``subjects`` is a multiple of ``R``. Otherwise one warning says which orders are
    used more often, and which numbers of subjects would balance the design.

    Examples
    --------
    >>> print(*balance_warnings(15, 5))  # doctest: +NORMALIZE_WHITESPACE
    15 subjects fill the 10 orders unevenly: orders 1–5 twice, 6–10 once; 10 or 20
    subjects would balance the positions and carry-over of the methods
    >>> balance_warnings(20, 5), balance_warnings(7, 1)
    ([], [])
    >>> print(*balance_warnings(3, 4))  # doctest: +NORMALIZE_WHITESPACE
    3 subjects fill the 4 orders unevenly: orders 1–3 once, order 4 never; 4 subjects
    would balance the positions and carry-over of the methods
    """
    rows = design_rows(n_methods)
    if n_methods < 2 or subjects % rows == 0:
        return []
    q, r = divmod(subjects, rows)
    more = _span(1, r)
    less = _span(r + 1, rows)
    less = less.replace("orders ", "", 1) if more.startswith("orders") and less.startswith(
        "orders") else less  # fmt: skip
    balanced = [n for n in (q * rows, (q + 1) * rows) if n > 0]
    which = " or ".join(str(n) for n in balanced)
    noun = "subject fills" if subjects == 1 else "subjects fill"
    return [
        f"{subjects} {noun} the {rows} orders unevenly: {more} {_times(q + 1)}, "
        f"{less} {_times(q)}; {which} subjects would balance the positions and carry-over "
        "of the methods"
    ]


@dataclass(frozen=True)
class StudyPlan:
    """Every subject's orders, as a session and a simulated study give them.

    Attributes
    ----------
    subjects : int
    methods, worlds : tuple of str
        As given (``worlds``: built-in names or TOML paths).
    seed, repetitions : int
    rows : list of dict
        One per subject and block, keys :data:`PLAN_COLUMNS` (``worlds`` a list here).
    warnings : list of str
        :func:`balance_warnings`.
    """

    subjects: int
    methods: tuple[str, ...]
    worlds: tuple[str, ...]
    seed: int
    repetitions: int
    rows: list[dict] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    @property
    def n_orders(self) -> int:
        """The number of method orders of the design (:func:`design_rows`)."""
        return design_rows(len(self.methods))

    def describe(self) -> str:
        """One sentence on the design."""
        k = len(self.methods)
        how = ("one Latin square" if k % 2 == 0 else
               "two Latin squares: the rows and their reverses")  # fmt: skip
        per_block = len(self.worlds) * self.repetitions
        return (
            f"Williams design of {k} methods, {self.n_orders} orders ({how}); subject s "
            f"takes order (s − 1) mod {self.n_orders} + 1. Each block flies each of the "
            f"{len(self.worlds)} worlds {self.repetitions}× ({per_block} trials), in an "
            f"order drawn from seed {self.seed}."
        )


def make_plan(
    subjects: int,
    methods: tuple[str, ...],
    worlds: tuple[str, ...],
    *,
    seed: int = 0,
    repetitions: int = 2,
    labels: dict[str, str] | None = None,
) -> StudyPlan:
    """The plan of ``subjects`` subjects (:func:`~vsrc.study.protocol.subject_plan`).

    ``labels`` maps a world entry to the name the sheet gives it
    (:func:`~vsrc.study.storage.world_labels`); orders do not depend on it.

    Raises
    ------
    ValueError
        A bad design (:func:`~vsrc.study.protocol.check_design`) or subject count.
    """
    methods, worlds = tuple(methods), tuple(worlds)
    check_design(methods, worlds, repetitions)
    if not isinstance(subjects, int) or subjects < 1:
        raise ValueError(f"subjects must be an integer >= 1, got {subjects!r}")
    names = tuple((labels or {}).get(w, w) for w in worlds)
    rows = []
    n_orders = design_rows(len(methods))
    for s in range(1, subjects + 1):
        order = subject_order(s, methods)
        specs = subject_plan(s, methods, names, seed=seed, repetitions=repetitions)
        for block, method in enumerate(order, start=1):
            rows.append({
                "subject": s,
                "order": (s - 1) % n_orders + 1,
                "block": block,
                "method": method,
                "label": f"Method {block}",
                "worlds": [t.world for t in specs if t.block == block],
            })  # fmt: skip
    return StudyPlan(subjects, methods, worlds, seed, repetitions, rows,
                     balance_warnings(subjects, len(methods)))  # fmt: skip


def write_plan_csv(path: str | os.PathLike, plan: StudyPlan) -> None:
    """Write the plan CSV (:data:`PLAN_COLUMNS`), atomically."""
    import csv

    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(PLAN_COLUMNS)
    for row in plan.rows:
        writer.writerow([*(row[c] for c in PLAN_COLUMNS[:-1]), "; ".join(row["worlds"])])
    write_atomic(path, buffer.getvalue())


def _pages(plan: StudyPlan) -> list[list[list[str]]]:
    """The PDF's table lines, page by page; a subject's lines stay on one page."""
    per_block = len(plan.worlds) * plan.repetitions
    width = min(per_block, _TRIALS_PER_LINE)
    subjects: list[list[list[str]]] = []
    for row in plan.rows:
        if row["block"] == 1:
            subjects.append([])
        worlds = row["worlds"]
        for start in range(0, len(worlds), width):
            chunk = worlds[start : start + width]
            first = start == 0
            head = [str(row["subject"]) if first and row["block"] == 1 else "",
                    str(row["order"]) if first and row["block"] == 1 else "",
                    str(row["block"]) if first else "", row["method"] if first else "",
                    row["label"] if first else
                    f"trials {start + 1}–{start + len(chunk)}"]  # fmt: skip
            subjects[-1].append(head + chunk + [""] * (width - len(chunk)) + [""])
    pages: list[list[list[str]]] = [[]]
    for lines in subjects:
        if pages[-1] and len(pages[-1]) + len(lines) > _ROWS_PER_PAGE:
            pages.append([])
        pages[-1].extend(lines)
    return pages


def write_plan_pdf(path: str | os.PathLike, plan: StudyPlan, *, title: str | None = None) -> int:
    """Write the plan as a PDF sheet (landscape A4, several pages if needed); the pages.

    Raises
    ------
    ImportError
        Without matplotlib, naming the extra to install.
    """
    try:
        import matplotlib

        matplotlib.use("Agg", force=False)
        from matplotlib.backends.backend_pdf import PdfPages
        from matplotlib.figure import Figure
    except ImportError as exc:
        raise ImportError("the PDF sheet needs matplotlib: pip install 'vsrc[plot]'") from exc

    per_block = len(plan.worlds) * plan.repetitions
    width = min(per_block, _TRIALS_PER_LINE)
    header = ["Subject", "Order", "Block", "Method", "Label",
              *[str(i + 1) for i in range(width)], "Done"]  # fmt: skip
    col_w = [0.055, 0.045, 0.04, 0.065, 0.075]
    rest = 1.0 - sum(col_w) - 0.04
    col_w += [rest / width] * width + [0.04]
    pages = _pages(plan)
    title = title or f"Study plan: {plan.subjects} subjects"
    buffer = io.BytesIO()
    with PdfPages(buffer, metadata={"Title": title, "Creator": "vsrc study plan"}) as pdf:
        for n, lines in enumerate(pages, start=1):
            fig = Figure(figsize=(11.69, 8.27))
            ax = fig.add_axes((0.04, 0.05, 0.92, 0.9))
            ax.set_axis_off()
            top = (0.925 - 0.05) / 0.9  # axes coordinates of the table's top
            fig.text(0.04, 0.955, title, fontsize=14, weight="bold", va="top")
            fig.text(0.96, 0.955, f"page {n} of {len(pages)}", fontsize=9, ha="right",
                     va="top", color="0.4")  # fmt: skip
            if n == 1:
                info = [plan.describe(),
                        f"Methods: {', '.join(plan.methods)}.  Worlds: {', '.join(plan.worlds)}."
                        f"  Trials by number within the block; 'Label' is what the subject "
                        "sees."]  # fmt: skip
                notes = [(line, {}) for text in info for line in textwrap.wrap(text, 175)]
                notes += [(line, {"color": "#b00020", "weight": "bold"})
                          for w in plan.warnings
                          for line in textwrap.wrap(f"Warning: {w}.", 160)]  # fmt: skip
                y = 0.925
                for line, style in notes:
                    fig.text(0.04, y, line, fontsize=8.5, va="top", **style)
                    y -= 0.022
                top = (y - 0.01 - 0.05) / 0.9  # below the notes
            height = min(top, 0.032 * (len(lines) + 1))
            table = ax.table(cellText=lines, colLabels=header, colWidths=col_w,
                             bbox=(0.0, top - height, 1.0, height), cellLoc="center")  # fmt: skip
            table.auto_set_font_size(False)
            table.set_fontsize(7.5 if width > 8 else 8.5)
            shade = False
            for (r, _c), cell in table.get_celld().items():
                cell.set_edgecolor("0.75")
                cell.set_linewidth(0.5)
                if r == 0:
                    cell.set_facecolor("0.88")
                    cell.set_text_props(weight="bold")
            for r, line in enumerate(lines, start=1):
                if line[0]:
                    shade = not shade
                for c in range(len(header)):
                    if shade:
                        table[r, c].set_facecolor("0.96")
                    if line[0] and c < 2:
                        table[r, c].set_text_props(weight="bold")
            pdf.savefig(fig)
    write_atomic(path, buffer.getvalue())
    return len(pages)


def write_plan(path: str | os.PathLike, plan: StudyPlan) -> int:
    """Write the plan as ``.csv`` or ``.pdf`` (by the suffix); the PDF's pages (CSV: 1).

    Raises
    ------
    ValueError
        Another suffix.
    """
    suffix = Path(path).suffix.lower()
    if suffix == ".csv":
        write_plan_csv(path, plan)
        return 1
    if suffix == ".pdf":
        return write_plan_pdf(path, plan)
    raise ValueError(f"{path}: the plan is written as .pdf or .csv, not {suffix or 'no suffix'}")
