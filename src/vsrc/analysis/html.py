"""Write a study's report page: one self-contained HTML document.

The drawing side of ``vsrc study analyze DIR`` for text: :func:`render_html` turns the
``stats.json`` document, the comparison with the paper and the PNG figures into one
page (figures embedded as base64 data URIs, inline CSS, no scripts). It reads no
files and computes no statistic; each section of the page is one function.
"""

from __future__ import annotations

import base64
import html
import math
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING, Any

from vsrc.analysis.stats import (
    ALPHA,
    INCOMPLETE_POLICY,
    METRIC_NAMES,
    METRIC_UNITS,
    METRICS,
    rate_limited_pairs,
)

if TYPE_CHECKING:
    from vsrc.analysis.paper import Comparison

__all__ = ["describe_missing", "render_html"]

_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; max-width: 70rem;
       margin: 2rem auto; padding: 0 1.5rem; color: #222; line-height: 1.45; }
h1 { font-size: 1.7rem; margin-bottom: .2rem; } h2 { margin-top: 2.2rem;
     border-bottom: 1px solid #ddd; padding-bottom: .2rem; } h3 { margin-top: 1.4rem; }
.lead { font-size: 1.05rem; color: #444; }
table { border-collapse: collapse; margin: .6rem 0 1rem; font-size: .9rem; }
th, td { border: 1px solid #ddd; padding: .25rem .55rem; text-align: left; vertical-align: top; }
th { background: #f5f5f5; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
figure { margin: 1rem 0; } figure img { max-width: 100%; border: 1px solid #eee; }
figcaption { font-size: .9rem; color: #444; margin-top: .3rem; }
.yes { background: #e3f4e1; } .no { background: #fbe3e1; } .partly { background: #fdf3d7; }
.na, .untestable { background: #eee; color: #666; }
.note { color: #555; font-size: .88rem; }
.headline { background: #f5f7fb; border: 1px solid #ccd6e6; padding: .5rem .8rem; }
.sig { font-weight: 600; }
.missing { background: #fbe3e1; border: 1px solid #e6b3ae; padding: .5rem .8rem; }
pre { background: #f7f7f7; border: 1px solid #e3e3e3; padding: .5rem .7rem; font-size: .82rem;
      overflow-x: auto; }
"""


def _e(x: Any) -> str:
    return html.escape(str(x), quote=True)


def _f(x: Any, digits: int = 3) -> str:
    """A number to ``digits`` significant digits; '–' for None/NaN."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return str(x)
    if abs(x) >= 10**digits:
        return f"{x:.0f}"
    text = f"{x:#.{digits}g}"  # keep trailing zeros: 60.0, 0.500
    return text.rstrip(".") if "e" not in text else f"{x:.{digits}g}"


def _p(p: Any) -> str:
    if p is None or not math.isfinite(p):
        return "–"
    return "&lt; 0.001" if p < 0.001 else f"{p:.3f}"


def _dfs(x: Any) -> str:
    if x is None:
        return "?"
    return f"{x:.0f}" if float(x).is_integer() else f"{x:.2f}"


def _table(header: Sequence[str], rows: Iterable[Sequence[str]], num_from: int = 1) -> str:
    """An HTML table; cells are HTML already; columns from ``num_from`` right-aligned."""
    out = ["<table><thead><tr>", *(f"<th>{h}</th>" for h in header), "</tr></thead><tbody>"]
    for row in rows:
        out.append("<tr>")
        for i, cell in enumerate(row):
            cls = ' class="num"' if i >= num_from else ""
            out.append(f"<td{cls}>{cell}</td>")
        out.append("</tr>")
    out.append("</tbody></table>")
    return "".join(out)


def _figure(png: bytes | None, alt: str, caption: str) -> str:
    if not png:
        return ""
    data = base64.b64encode(png).decode("ascii")
    return (
        f'<figure><img src="data:image/png;base64,{data}" alt="{_e(alt)}">'
        f"<figcaption>{caption}</figcaption></figure>"
    )


def _anova_cells(a: dict | None) -> list[str]:
    if not a:
        return ["–"] * 7
    F = (
        "–"
        if a.get("F") is None
        else f"F({_dfs(a.get('df1'))}, {_dfs(a.get('df2'))}) = {a['F']:.2f}"
    )
    sig = a.get("significant")
    return [
        ", ".join(a.get("methods") or []),
        str(a.get("n_subjects", "–")),
        F,
        _p(a.get("p")),
        _f(a.get("eps_gg")),
        f'<span class="sig">{_p(a.get("p_gg"))}</span>' if sig else _p(a.get("p_gg")),
        _f(a.get("partial_eta_squared"), 2),
    ]


def _tukey_table(pairs: list[dict], unit: str) -> str:
    rows = []
    for t in pairs:
        sig = "yes" if t.get("significant") else "no"
        ci = "–"
        if t.get("ci_low") is not None:
            ci = f"[{_f(t['ci_low'])}, {_f(t['ci_high'])}]"
        rows.append(
            [
                f"{_e(t['a'])} − {_e(t['b'])}",
                _f(t.get("diff")),
                _f(t.get("se")),
                _f(t.get("q")),
                _dfs(t.get("df")) if t.get("df") is not None else "–",
                _p(t.get("p")),
                ci,
                _f(t.get("d_z"), 2),
                f'<span class="sig">{sig}</span>' if sig == "yes" else sig,
            ]
        )
    return _table(
        [
            "pair a − b",
            f"diff [{unit}]",
            f"se [{unit}]",
            "q",
            "df",
            "p",
            f"{100 * (1 - ALPHA):.0f}% CI [{unit}]",
            "d<sub>z</sub>",
            "significant",
        ],
        rows,
    )


def _friedman_cells(f: dict | None) -> list[str]:
    """n, χ²(df), p and Kendall's W of one Friedman test (``–`` where not computed)."""
    if not f or f.get("chi2") is None:
        return [str((f or {}).get("n_subjects", "–")), "–", "–", "–"]
    p = _p(f.get("p"))
    return [
        str(f["n_subjects"]),
        f"χ²({_dfs(f.get('df'))}) = {f['chi2']:.2f}",
        f'<span class="sig">{p}</span>' if f.get("significant") else p,
        _f(f.get("kendall_w"), 2),
    ]


def _wilcoxon_table(pairs: list[dict], unit: str = "") -> str:
    """One row per pair of methods: Wilcoxon's T, p, Holm's p and the rank-biserial r."""
    rows = []
    for w in pairs:
        sig = "yes" if w.get("significant") else "no"
        rows.append(
            [
                f"{_e(w['a'])} − {_e(w['b'])}",
                f"{w.get('n_nonzero', '–')} of {w.get('n_subjects', '–')}",
                _f(w.get("median_diff")),
                _f(w.get("T")),
                _p(w.get("p")),
                _p(w.get("p_holm")),
                _f(w.get("rank_biserial"), 2),
                f'<span class="sig">{sig}</span>' if sig == "yes" else sig,
            ]
        )
    median = f"median diff [{unit}]" if unit else "median diff"
    header = ["pair a − b", "ranked", median, "T", "p", "p (Holm)", "r", "significant"]
    return _table(header, rows)


_RANK_TESTS_NOTE = (
    "Rank tests for ordinal answers: Friedman's test over the methods (χ², tie-corrected) "
    "with Kendall's W (0: no agreement among subjects on an order, 1: all order the "
    "methods alike), then Wilcoxon's signed-rank test for each pair of methods on the "
    "same subjects (zero differences dropped: “ranked” counts the others; T = min(R+, R−); "
    "exact p with ties or zeros by every sign flip up to 13 subjects, else the normal "
    "approximation), Holm-corrected over the pairs (significant: p (Holm) &lt; "
    f"{ALPHA}), with the matched-pairs rank-biserial r = (R+ − R−) / (R+ + R−), positive "
    "when a is higher."
)


def _notes_of(doc: dict) -> list[str]:
    notes = list(doc.get("notes") or [])
    for name, m in (doc.get("metrics") or {}).items():
        for n in m.get("notes") or []:
            notes.append(f"{name}: {n}")
        for key in ("anova", "ttest_C_H"):
            if (m.get(key) or {}).get("note"):
                notes.append(f"{name} {key}: {m[key]['note']}")
        for t in m.get("tukey") or []:
            if t.get("note"):
                notes.append(f"{name} Tukey {t['a']}–{t['b']}: {t['note']}")
    for part in ("tlx", "rankings"):
        sub = doc.get(part) or {}
        notes += [f"{part}: {n}" for n in sub.get("notes") or []]
        if (sub.get("anova") or {}).get("note"):
            notes.append(f"{part} anova: {sub['anova']['note']}")
        for key, f in (sub.get("friedman") or {}).items():
            if (f or {}).get("note"):
                notes.append(f"{part} {key} Friedman: {f['note']}")
    return list(dict.fromkeys(notes))


class _Figures:
    """Figures of the page, numbered in the order they are placed (absent ones skipped)."""

    def __init__(self, pngs: dict[str, bytes], files: dict[str, list[str]] | None = None) -> None:
        self.pngs = pngs
        self.files = files or {}  # the files of each figure (stats.json's figure_files)
        self.count = 0

    def __call__(self, name: str, alt: str, caption: str) -> str:
        if not self.pngs.get(name):
            return ""
        self.count += 1
        vector = [f for f in self.files.get(name, []) if not f.endswith(".png")]
        also = f' <span class="note">Also {", ".join(vector)} beside this page.</span>'
        return _figure(
            self.pngs[name], alt, f"<b>Fig. {self.count}.</b> {caption}" + (also if vector else "")
        )


_EXIT_PROFILE_ALT = "risk scale, speed and stick past the hallway exit, per method"
_EXIT_PROFILE_CAPTION = (
    "The risk scale σ = |V| / |V_0| (top: the commanded speed as a share of what the same "
    "law would command with no risk for the same stick, V_0 = S_c·S_h·P, or S_c·P for C; "
    "C and H are 1, a risk law its scale), "
    "the robot's speed (middle) and the stick's deflection |P| (bottom, each axis at most 1) "
    "against the distance past the hallway exit, along the "
    "direction from the exit's midpoint to the last target, on every trial's last leg, "
    "pooled over worlds and subjects: median over the 100 Hz ticks in 0.25 m bins (line; "
    "dashed: rate-limited methods) and quartiles (band); ticks with |V_0| &lt; 0.05 m/s "
    "(stick near centre) are left out of σ. Dashed line: the exit; red: the last target; "
    "triangles, if any: medians above the σ axis. <b>Reading it:</b> a jump of σ at 0 is what the "
    "limiter removes; a flat σ ≈ 1 means there is no jump to limit; a stick held at its stop "
    "while σ rises is what surges the robot."
)


def _exit_profile_table(profile: dict, methods: Sequence[str], from_s: float = -0.5) -> str:
    """σ's median per method in the bins from ``from_s`` [m] on (where any method has data)."""
    methods = [m for m in methods if m in profile]
    if not methods:
        return ""
    s = profile[methods[0]]["s"]
    has_data = [
        any(profile[m]["sigma_median"][i] is not None for m in methods) for i in range(len(s))
    ]
    cols = [i for i, x in enumerate(s) if x >= from_s and has_data[i]]

    def cell(x: float | None) -> str:
        return "–" if x is None else f"{x:.2f}"

    rows = [[_e(m), *(cell(profile[m]["sigma_median"][i]) for i in cols)] for m in methods]
    return (
        '<p class="note">Median σ [1] by distance past the exit (bin centres [m]); '
        "the numbers behind the top panel, also in stats.json (exit_profile).</p>"
        + _table(["method", *(f"{s[i]:+.3f}" for i in cols)], rows)
    )


def _pair_rows(doc: dict, a: str, b: str) -> list[list[str]]:
    """The rows of one (X, X-RL) block: each metric's means, change and Tukey p."""
    rows = []
    for metric in ("t_trial", "d_total", "d_overshoot"):
        m = doc["metrics"].get(metric, {})
        means = m.get("means", {})
        x, y = means.get(a), means.get(b)
        change = "—"
        if x is not None and y is not None and x != 0:
            change = f"{100 * (y - x) / x:+.1f} %"
        elif x == 0 and y == 0:
            change = "no change (both 0)"
        pair = next((t for t in m.get("tukey", []) if {t["a"], t["b"]} == {a, b}), None)
        paired = (doc.get("rate_limited") or {}).get(b, {}).get(metric) or {}
        label = f"<b>{_e(a)} → {_e(b)}</b>" if not rows else ""
        cells = [_f(x), _f(y), change, _p(pair["p"]) if pair else "—",
                 _p(paired["p"]) if paired.get("p") is not None else "—",
                 _f(paired["d_z"], 2) if paired.get("d_z") is not None else "—"]  # fmt: skip
        rows.append([label, f"{metric} [{METRIC_UNITS[metric]}]", *cells])
    return rows


def _rate_limit_section(doc: dict, pairs: Sequence[tuple[str, str]], fig: _Figures) -> list[str]:
    """Each X against X-RL (the paper's proposed fix for overshoot), from the numbers."""
    title = ", ".join(f"{_e(a)} against {_e(b)}" for a, b in pairs)
    limited = ", ".join(_e(b) for _, b in pairs)
    rows = [row for a, b in pairs for row in _pair_rows(doc, a, b)]
    share = doc.get("overshoot_share", {})
    parts = [
        f"<h2>Rate-limited scale: {title}</h2>",
        "<p>X-RL is law X with a rate-limited risk scale: the scale may fall at once but "
        f"rise at most {doc.get('scale_rate', 1.0):g} per second (the paper's proposed fix "
        "for the overshoot at the "
        f"hallway exit); here {limited}. Means over subjects; the change is X-RL relative "
        "to X; p from the Tukey comparison of all methods, and from a paired t-test of "
        "X-RL against X over subjects (the only test of d_overshoot here; — where every "
        "paired difference is the same, e.g. no overshoot under either), with its "
        "d<sub>z</sub> (mean of X-RL − X over its sd).</p>",
        _table(
            ["pair", "metric", "X", "X-RL", "change", "Tukey p", "paired t p", "d<sub>z</sub>"],
            rows,
            num_from=2,
        ),  # fmt: skip
    ]
    if share:
        parts.append(
            "<p>Trials that overshot the last target: "
            + ", ".join(f"{_e(m)} {100 * v:.0f} %" for m, v in share.items())
            + ".</p>"
        )
    shown = ", ".join(_e(m) for pair in pairs for m in pair)
    parts.append(
        fig(
            "exit",
            f"paths at the hallway exit, {shown}",
            f"Every trial's path near the hallway exit under {shown}.",
        )
    )
    parts.append(fig("exit_profile", _EXIT_PROFILE_ALT, _EXIT_PROFILE_CAPTION))
    if fig.pngs.get("exit_profile"):
        parts.append(_exit_profile_table(doc.get("exit_profile") or {}, doc["methods"]))
    return parts


def _exit_profile_section(doc: dict, fig: _Figures) -> list[str]:
    """The exit profile on its own, for a study without rate-limited methods."""
    if not fig.pngs.get("exit_profile"):
        return []
    return [
        "<h2>Scale at the hallway exit</h2>",
        "<p>The paper saw subjects overshoot the last target just past the hallway exit, "
        "where the risk scale jumps up as the hallway opens. This shows whether the scale "
        "does jump there under each method, and whether the subjects were still pushing "
        "when it did.</p>",
        fig("exit_profile", _EXIT_PROFILE_ALT, _EXIT_PROFILE_CAPTION),
        _exit_profile_table(doc.get("exit_profile") or {}, doc["methods"]),
    ]


def render_html(
    doc: dict,
    comparisons: Sequence[Comparison],
    figures: dict[str, bytes],
    *,
    title: str,
    kind: str = "user",
) -> str:
    """The report page: one self-contained HTML document.

    The page opens with a notice of the planned trials that are missing, when
    ``doc["missing_trials"]`` lists any (:func:`describe_missing`).

    Parameters
    ----------
    doc : dict
        The ``stats.json`` document (:func:`vsrc.analysis.report.analyze`).
    comparisons : sequence of Comparison
        From :func:`~vsrc.analysis.paper.compare_with_paper`; their headline
        (:func:`~vsrc.analysis.paper.paper_headline`) opens the page, after the lead.
        Empty for a study not compared with the paper: the page opens with
        ``doc["headline"]`` (what the study found) and says why it is not compared
        (``doc["paper_protocol"]``).
    figures : dict of str to bytes
        PNG data by name (``metrics``, ``trajectories``, ``exit``, ``exit_profile``,
        ``tlx``, ``rankings``); missing names are left out. Figures are numbered in
        the order they appear.
    title : str
        The report's title (``doc["title"]``).
    kind : str
        ``simulated`` for a simulated study (changes the wording only).

    Returns
    -------
    str
        HTML with the figures as base64 data URIs, inline CSS and no scripts.
    """
    fig = _Figures(figures, doc.get("figure_files"))
    pairs = rate_limited_pairs(doc["methods"])
    parts = [
        *_head(doc, title, kind),
        _headline(comparisons) if comparisons else _study_headline(doc),
        *_trials_section(doc),
        *_performance_section(doc, fig),
        *(_paper_section(comparisons, kind) if comparisons else _no_paper_section(doc)),
        *_population_section(doc),
        *_trajectories_section(fig),
        # the scale at the exit: each X against X-RL, or the profile alone
        *(_rate_limit_section(doc, pairs, fig) if pairs else _exit_profile_section(doc, fig)),
        *_tlx_section(doc, fig),
        *_rankings_section(doc, fig),
        *_citation_section(doc),
        *_notes_section(doc),
        _footer(),
    ]
    return "\n".join(p for p in parts if p)


def _head(doc: dict, title: str, kind: str) -> list[str]:
    """The document's head, the title and the lead paragraph: who, which methods, how many."""
    methods = doc["methods"]
    n_trials, n_done = doc.get("n_trials", 0), doc.get("n_completed", 0)
    share = 100 * n_done / n_trials if n_trials else math.nan
    who = "simulated subjects" if kind == "simulated" else "subjects"
    return [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{_e(title)}</title><style>{_CSS}</style></head><body>",
        f"<h1>{_e(title)}</h1>",
        _missing_notice(doc),
        f'<p class="lead">{"Simulated" if kind == "simulated" else "User"} study of '
        f"variable-scaling rate control: {doc['n_subjects']} {who}, {len(methods)} methods "
        f"({_e(', '.join(methods))}), {n_trials} trials, of which {n_done} completed "
        f"({share:.1f}%).</p>",
    ]


def _headline(comparisons: Sequence[Comparison]) -> str:
    """How many of the paper's findings the study reproduces, which not, which untestable
    (:func:`~vsrc.analysis.paper.paper_headline`): one bold line, then one line per verdict."""
    from vsrc.analysis.paper import paper_headline

    if not comparisons:
        return ""
    head = paper_headline(comparisons)
    claims = {c.key: c.claim for c in comparisons}
    lines = [
        f"<b>Against the paper: {head['counts']['yes']} of {head['n_findings']} findings "
        "reproduced (yes).</b>"
    ]
    for verdict, label in (("partly", "Partly"), ("no", "Not reproduced"),
                           ("untestable", "Untestable")):  # fmt: skip
        keys = head[verdict]
        if keys:
            lines.append(
                f'<span class="{verdict}">&nbsp;{label} ({len(keys)})&nbsp;</span> '
                + _e("; ".join(claims[k] for k in keys))
                + "."
            )
    apart = head.get("by_construction") or {}
    if apart:
        lines.append(
            '<span class="note">By construction of the law, not counted: '
            + _e("; ".join(f"{claims[k]} ({v})" for k, v in apart.items()))
            + ".</span>"
        )
    lines.append(
        '<span class="note">Each finding is in “Against the paper” below, scored as the '
        "paper states it (counts where it gives counts, the named method's direction, "
        "significance only where it reports a test).</span>"
    )
    return '<p class="headline">' + "<br>".join(lines) + "</p>"


def _study_headline(doc: dict) -> str:
    """What the study found (:func:`~vsrc.analysis.findings.study_headline`), for a
    study not compared with the paper, and why it is not."""
    head = doc.get("headline") or {}
    lines = ["<b>What this study found.</b>", *map(_e, head.get("lines") or [])]
    why = (doc.get("paper_headline") or {}).get("text")
    if why:
        lines.append(f'<span class="note">{_e(why)}</span>')
    return '<p class="headline">' + "<br>".join(lines) + "</p>"


def _no_paper_section(doc: dict) -> list[str]:
    """Why this study is not scored against the paper's findings."""
    protocol = doc.get("paper_protocol") or {}
    differences = protocol.get("differences") or []
    if differences:
        why = (
            "This study is not the paper's experiment, so its results are not scored "
            "against the paper's findings: " + _e("; ".join(differences)) + ". "
            "(<code>vsrc study analyze --paper-comparison</code> scores them anyway.)"
        )
    else:
        why = "The comparison with the paper's findings was turned off (--no-paper-comparison)."
    return ["<h2>Against the paper</h2>", f'<p class="note">{why}</p>']


def _citation_section(doc: dict) -> list[str]:
    """How to cite the paper and vsrc (:func:`~vsrc.analysis.citation.citations`)."""
    refs = doc.get("citations") or {}
    if not refs:
        return []
    paper, vsrc = refs.get("paper") or {}, refs.get("vsrc") or {}
    parts = [
        "<h2>How to cite</h2>",
        "<p>The method and the user study are the paper's; cite it, and vsrc for the "
        "software that ran and analysed this study.</p>",
    ]
    if paper:
        parts += [
            f"<p><b>The paper.</b> {_e(paper.get('text', ''))} "
            f'<span class="note">({_e(paper.get("missing", ""))}.)</span></p>',
            f"<pre>{_e(paper.get('bibtex', ''))}</pre>",
        ]
    if vsrc:
        parts += [
            f"<p><b>vsrc.</b> {_e(vsrc.get('text', ''))} "
            '<span class="note">(CITATION.cff at the root of vsrc\'s repository says the '
            "same.)</span></p>",
            f"<pre>{_e(vsrc.get('bibtex', ''))}</pre>",
        ]
    return parts


def _missing_notice(doc: dict) -> str:
    """The planned trials that are missing, compact; empty when none are (or no plan)."""
    missing, n_planned = doc.get("missing_trials") or [], doc.get("n_planned")
    if not missing:
        return ""
    verb = "trial is" if len(missing) == 1 else "trials are"
    return (
        f'<p class="missing"><b>{len(missing)} of {n_planned} planned {verb} missing:</b> '
        f"{_e(describe_missing(missing))}.</p>"
    )


def describe_missing(missing: Sequence[dict], max_subjects: int = 8) -> str:
    """Missing trials in few words: by subject, blocks with the same trials together.

    Examples
    --------
    >>> describe_missing([{"subject": 3, "block": 2, "trial": t} for t in (1, 2, 3, 4, 7)]
    ...                  + [{"subject": 5, "block": b, "trial": t} for b in (1, 2) for t in (1, 2)])
    'subject 3 block 2 trials 1–4, 7; subject 5 blocks 1–2 trials 1–2'
    """
    by_subject: dict[int, dict[int, list[int]]] = {}
    for t in missing:
        by_subject.setdefault(t["subject"], {}).setdefault(t["block"], []).append(t["trial"])
    parts = []
    for subject, blocks in sorted(by_subject.items()):
        groups: dict[tuple[int, ...], list[int]] = {}
        for block, trials in sorted(blocks.items()):
            groups.setdefault(tuple(sorted(trials)), []).append(block)
        pieces = [
            f"{_counted('block', bs)} {_counted('trial', list(ts))}" for ts, bs in groups.items()
        ]
        parts.append(f"subject {subject} " + " and ".join(pieces))
    if len(parts) > max_subjects:
        parts = [*parts[:max_subjects], f"… ({len(parts) - max_subjects} more subjects)"]
    return "; ".join(parts)


def _counted(word: str, numbers: Sequence[int]) -> str:
    """``trial 3`` or ``trials 1–4, 7``: the numbers with runs as ranges."""
    ns = sorted(set(numbers))
    runs: list[list[int]] = []
    for n in ns:
        if runs and n == runs[-1][-1] + 1:
            runs[-1].append(n)
        else:
            runs.append([n])
    text = ", ".join(str(r[0]) if len(r) == 1 else f"{r[0]}–{r[-1]}" for r in runs)
    return f"{word}{'s' if len(ns) > 1 else ''} {text}"


def _trials_section(doc: dict) -> list[str]:
    """Subjects, trials, completed and incomplete trials per method, and the rule for them."""
    per = doc.get("trials_per_method") or {}
    rows = []
    for m in doc["methods"]:
        c = per.get(m, {})
        n_m, done_m = c.get("n", 0), c.get("completed", 0)
        subjects = doc["metrics"]["t_collision"]["n"].get(m, 0)
        rows.append([_e(m), str(subjects), str(n_m), str(done_m), str(n_m - done_m)])
    return [
        "<h2>Trials</h2>",
        _table(["method", "subjects", "trials", "completed", "incomplete"], rows),
        f'<p class="note"><b>Incomplete trials.</b> {_e(INCOMPLETE_POLICY)}</p>',
    ]


_METRICS_ALT = "box plots of the four metrics by method"
_METRICS_CAPTION = (
    "(a) trial time, (b) total distance, (c) collision time, (d) "
    "overshoot distance, by method. Boxes: quartiles of the subject means, "
    "whiskers 1.5 IQR, points: one subject's mean each. Brackets: significant "
    "pairwise differences (Tukey's test after a significant rANOVA; collision time: "
    "paired t-test C vs H; overshoot: among R1–R3 only); * p &lt; 0.05, "
    "** p &lt; 0.01, *** p &lt; 0.001. Lower is better for every metric."
)


def _performance_section(doc: dict, fig: _Figures) -> list[str]:
    """Fig. 5, the means per method, the rANOVAs, Tukey's pairs and the C–H t-test."""
    return [
        "<h2>Performance</h2>",
        fig("metrics", _METRICS_ALT, _METRICS_CAPTION),
        *_means_table(doc),
        *_comparison_table(doc),
        *_anova_table(doc),
        *_tukey_tables(doc),
        *_ttest_paragraph(doc),
    ]


def _means_table(doc: dict) -> list[str]:
    """Mean ± sd over subjects of each metric and method, with n."""
    methods, rows = doc["methods"], []
    for name in METRICS:
        m = doc["metrics"][name]
        cells = [f"{METRIC_NAMES[name]} [{METRIC_UNITS[name]}]"]
        for method in methods:
            mean, sd, n = m["means"].get(method), m["sds"].get(method), m["n"].get(method, 0)
            cells.append(f"{_f(mean)} ± {_f(sd)} <span class='note'>({n})</span>")
        rows.append(cells)
    return [
        "<h3>Means per method</h3>",
        '<p class="note">Mean ± sd over subjects of each subject\'s mean; n = subjects.</p>',
        _table(["metric", *map(_e, methods)], rows),
    ]


def _comparison_table(doc: dict) -> list[str]:
    """The filter-comparison metrics (min clearance, intent deviation, time blocked,
    command jerk; :mod:`vsrc.analysis.comparison`) per method, when the logs gave them."""
    from vsrc.analysis.comparison import COMPARISON_METRICS, COMPARISON_NAMES, COMPARISON_UNITS

    present = [n for n in COMPARISON_METRICS if n in doc["metrics"]]
    if not present:
        return []
    methods, rows = doc["methods"], []
    for name in present:
        m = doc["metrics"][name]
        cells = [f"{_e(COMPARISON_NAMES[name])} [{_e(COMPARISON_UNITS[name])}]"]
        for method in methods:
            mean, sd, n = m["means"].get(method), m["sds"].get(method), m["n"].get(method, 0)
            cells.append(f"{_f(mean)} ± {_f(sd)} <span class='note'>({n})</span>")
        rows.append(cells)
    return [
        "<h3>Comparison metrics</h3>",
        '<p class="note">Beside the paper\'s four (docs/baselines.md): the smallest clearance '
        "to a wall, the deviation of the command from the stick's intent "
        "(mean |V − V_H| / |V_H| while the stick is deflected), the time the stick was "
        "deflected past 0.3 with the robot below 0.05 m/s, and the RMS jerk of the command; "
        "mean ± sd over subjects, every trial; rANOVA and Tukey in stats.json.</p>",
        _table(["metric", *map(_e, methods)], rows),
    ]


def _anova_table(doc: dict) -> list[str]:
    """One row per metric with an rANOVA, and raw TLX's."""
    rows = []
    for name in METRICS:
        m = doc["metrics"][name]
        if "anova" in m:
            rows.append([f"{METRIC_NAMES[name]}", *_anova_cells(m["anova"])])
    if doc.get("tlx") and doc["tlx"].get("anova"):
        rows.append(["raw TLX", *_anova_cells(doc["tlx"]["anova"])])
    return [
        "<h3>Repeated-measures ANOVA</h3>",
        '<p class="note">One-way, method within subjects, complete cases; ε_GG: '
        "Greenhouse–Geisser ε; p_GG: p with both degrees of freedom scaled by ε (bold: "
        f"significant at α = {ALPHA}); η²p: partial eta squared, SS_method / (SS_method + "
        "SS_error), the share of the within-subject variance the method explains.</p>",
        _table(
            ["metric", "methods", "subjects", "F", "p", "ε_GG", "p_GG", "η²p"], rows, num_from=2
        ),
    ]


def _tukey_tables(doc: dict) -> list[str]:
    """How Tukey's test is computed, then one table per metric that has pairs."""
    parts = [
        "<h3>Tukey's pairwise comparisons</h3>",
        '<p class="note">As MATLAB\'s multcompare on a repeated-measures model: diff = '
        "mean(a) − mean(b) of the subject means, se = sd(d)/√n of the paired differences d, "
        "q = |diff|/se·√2, p from the studentized range with k methods and n − 1 degrees "
        "of freedom; d<sub>z</sub> = mean(d)/sd(d), Cohen's effect size of the paired "
        "differences (within subjects, so not a between-subjects d or Hedges' g: it is the "
        "standardised difference these tests use, and what a power analysis of a "
        "replication needs).</p>",
    ]
    for name in METRICS:
        m = doc["metrics"][name]
        if m.get("tukey"):
            parts.append(f"<h4>{METRIC_NAMES[name]}</h4>")
            parts.append(_tukey_table(m["tukey"], METRIC_UNITS[name]))
    return parts


def _ttest_paragraph(doc: dict) -> list[str]:
    """The paired t-test C vs H of the collision time, or why it was not computed."""
    t = doc["metrics"]["t_collision"].get("ttest_C_H") or {}
    if t.get("t") is not None:
        line = (
            f"t({_dfs(t['df'])}) = {t['t']:.3f}, p = {_p(t['p'])}, d<sub>z</sub> = "
            f"{_f(t.get('d_z'), 2)}; mean C − H = "
            f"{_f(t.get('mean_diff'))} s over {t.get('n_subjects')} subjects "
            f"({'significant' if t.get('significant') else 'not significant'} at α = {ALPHA})."
        )
    else:
        line = f"Not computed: {_e(t.get('note') or 'no C and H data')}."
    return ["<h3>Collision time: paired t-test C vs H</h3>", f"<p>{line}</p>"]


def _paper_section(comparisons: Sequence[Comparison], kind: str) -> list[str]:
    """Each of the paper's findings against this study, then the departures explained."""
    shows = "simulation shows" if kind == "simulated" else "this study shows"
    rows = []
    for c in comparisons:
        cls = "na" if c.agrees == "n/a" else c.agrees
        study = _e(c.study)
        if c.paper_F is not None or c.study_F is not None:
            study += (
                f'<br><span class="note">F: paper '
                f"{'–' if c.paper_F is None else format(c.paper_F, 'g')}, "
                f"{'simulation' if kind == 'simulated' else 'study'} {_f(c.study_F, 4)}</span>"
            )
        rows.append(
            [
                _e(c.claim),
                _e(c.paper) + f' <span class="note">({_e(c.source)})</span>',
                study,
                f'<span class="{cls}">&nbsp;{_e(c.agrees)}&nbsp;</span>',
            ]
        )
    parts = [
        "<h2>Against the paper</h2>",
        '<p class="note">Each finding of the paper (its §III-F; docs/method.md §11) checked by a '
        "fixed rule on this study's numbers: a difference counts when Tukey's test "
        f"(after a significant rANOVA) gives p &lt; {ALPHA}, and a right-signed difference "
        "without significance does not; “partly” means some but not all parts of a finding "
        "hold; “untestable” means the data cannot decide it (every value it concerns is "
        "zero or missing, a method is absent, or a questionnaire file is).</p>",
        _table(["finding", "paper says", shows, "agrees"], rows, num_from=99),
    ]
    return parts + _departures(comparisons)


def _population_section(doc: dict) -> list[str]:
    """Which synthetic population flew a simulated study, where it comes from, and (for
    a calibrated one) at how many development seeds each finding held."""
    population = doc.get("population")
    if not isinstance(population, dict):
        return []
    provenance = population.get("provenance") or {}
    name = population.get("name", "?")
    sha = str(population.get("sha256", ""))[:12]
    spec = _e(population.get("spec", name))
    text = (f"The simulated subjects were drawn from the population <b>{_e(name)}</b> "
            f"(spec <code>{spec}</code>, sha256 {_e(sha)}…)")  # fmt: skip
    if provenance.get("source") == "vsrc study calibrate":
        text += (
            f", fitted by <code>vsrc study calibrate</code> to the paper's results: loss "
            f"{_f(provenance.get('loss'), 3)} after {provenance.get('candidates_evaluated', '?')} "
            f"candidates on calibration seeds {_e(provenance.get('calibration_seeds', ''))} "
            "(docs/calibration.md)"
        )
    elif provenance.get("source"):
        text += f" ({_e(provenance['source'])})"
    parts = ["<h2>The synthetic subjects</h2>", f"<p>{text}.</p>"]
    validation = provenance.get("validation")
    if isinstance(validation, dict) and validation.get("findings"):
        n = len(validation.get("seeds", []))
        rows = [
            [_e(v.get("claim", k)), f"{100 * v.get('yes', 0.0):.0f}%",
             f"{100 * v.get('untestable', 0.0):.0f}%"]
            for k, v in validation["findings"].items()
        ]  # fmt: skip
        parts += [
            f"<p>The development set: on {n} seeds never used to fit the population (but "
            "looked at while choosing the model, so these shares are optimistic), the share "
            "of simulated studies in which each finding of the paper holds, scored as when the "
            "population was fitted (by tests and pluralities, not yet as the paper states "
            "each finding). The same seeds scored as above, and the lockbox (20 unseen "
            "seeds, opened once per release), are in docs/calibration.md.</p>",
            _table(["finding", "holds (yes)", "untestable"], rows),
        ]
        f_rows = [
            [_e(m), _f(v.get("paper"), 4), f"{100 * v.get('within_3x', 0.0):.0f}%"]
            for m, v in (validation.get("F") or {}).items()
        ]
        if f_rows:
            parts.append(_table(["rANOVA", "paper F", "simulated F within 3× of it"], f_rows))
    return parts


def _departures(comparisons: Sequence[Comparison]) -> list[str]:
    """Where the study departs from the paper, and what could not be checked."""
    parts = []
    departures = [c for c in comparisons if c.agrees != "yes" and c.explanation]
    if departures:
        parts.append("<h3>Where the study departs from the paper</h3>")
        for c in departures:
            parts.append(f"<p><b>{_e(c.claim)}</b> ({_e(c.agrees)}). {_e(c.explanation)}</p>")
    unchecked = [c for c in comparisons if c.agrees in ("n/a", "untestable") and not c.explanation]
    if unchecked:
        parts.append(
            '<p class="note">Not checked (no data): '
            + _e("; ".join(f"{c.claim} — {c.study}" for c in unchecked))
            + ".</p>"
        )
    return parts


def _trajectories_section(fig: _Figures) -> list[str]:
    """Every trial's path, when the study has logs."""
    if not fig.pngs.get("trajectories"):
        return []
    return [
        "<h2>Trajectories</h2>",
        fig(
            "trajectories",
            "every trial's path per world and method",
            "Every trial's path (thin lines) over its world; rows: worlds, "
            "columns: methods. Targets in red, numbered in visiting order; the exit "
            "dashed; the start in green.",
        ),
    ]


def _tlx_section(doc: dict, fig: _Figures) -> list[str]:
    """NASA-TLX: Fig. 6, mean ± sd of each subscale per method, the rANOVA on raw TLX."""
    tlx = doc.get("tlx")
    if not tlx:
        return ["<h2>NASA-TLX</h2>", '<p class="note">No tlx.csv in this study.</p>']
    parts = [
        "<h2>NASA-TLX</h2>",
        fig(
            "tlx",
            "NASA-TLX bars per method",
            "NASA-TLX ratings per method, mean ± sd over subjects; raw "
            "TLX is the mean of the six subscales. Lower is less workload "
            "(performance: 0 = perfect).",
        ),
    ]
    rows = []
    for m in tlx["methods"]:
        rows.append(
            [_e(m), str(tlx["n"][m])]
            + [f"{_f(tlx['means'][m][s])} ± {_f(tlx['sds'][m][s])}" for s in tlx["scales"]]
        )
    parts.append(_table(["method", "n", *map(_e, tlx["scales"])], rows))
    a = tlx.get("anova") or {}
    if a.get("F") is not None:
        parts.append(
            f"<p>rANOVA on raw TLX: F({_dfs(a['df1'])}, {_dfs(a['df2'])}) = {a['F']:.2f}, "
            f"p = {_p(a['p'])}, p_GG = {_p(a['p_gg'])}, "
            f"η²p = {_f(a.get('partial_eta_squared'), 2)}.</p>"
        )
    return parts + _tlx_rank_tests(tlx)


def _tlx_rank_tests(tlx: dict) -> list[str]:
    """Friedman per scale, then the Wilcoxon pairs of raw TLX (the subscales' are in
    stats.json)."""
    friedman = tlx.get("friedman") or {}
    if not friedman:
        return []
    label = {s: "raw TLX" if s == "raw" else s for s in tlx["scales"]}
    rows = [[_e(label[s]), *_friedman_cells(friedman.get(s))] for s in tlx["scales"]]
    parts = [
        "<h3>Rank tests</h3>",
        f'<p class="note">{_RANK_TESTS_NOTE} Ratings are ordinal (0–100 in steps of 5); '
        "each subject's ratings of a method are averaged first. The pairs of each subscale "
        "are in stats.json (tlx.wilcoxon).</p>",
        _table(["scale", "subjects", "Friedman χ²", "p", "Kendall's W"], rows),
    ]
    pairs = (tlx.get("wilcoxon") or {}).get("raw") or []
    if pairs:
        parts += ["<h4>raw TLX: Wilcoxon signed-rank pairs</h4>", _wilcoxon_table(pairs)]
    return parts


def _rankings_section(doc: dict, fig: _Figures) -> list[str]:
    """The rankings: the histograms, then per question the counts of each rank."""
    rk = doc.get("rankings")
    if not rk:
        return ["<h2>Rankings</h2>", '<p class="note">No rankings.csv in this study.</p>']
    parts = [
        "<h2>Rankings</h2>",
        fig(
            "rankings",
            "ranking histograms",
            "How many subjects gave each rank to each method: (a) "
            "favourite, (b) for a more complicated task, (c) to finish a task quickly.",
        ),
    ]
    ranks = [f"rank {r}" for r in range(1, rk["n_ranks"] + 1)]
    if rk.get("friedman"):
        parts.append(
            f'<p class="note">Under each question: {_RANK_TESTS_NOTE} On ranks (1 = first '
            "choice) a negative difference a − b means a was preferred.</p>"
        )
    for q in rk["questions"]:
        rows = [
            [_e(m), *map(str, rk["counts"][q][m]), _f(rk["mean_rank"][q][m])] for m in rk["methods"]
        ]
        parts.append(f"<h4>{_e(q)} (n = {rk['n_subjects'][q]})</h4>")
        parts.append(_table(["method", *ranks, "mean rank"], rows))
        f = (rk.get("friedman") or {}).get(q)
        if f:
            n, chi2, p, w = _friedman_cells(f)
            parts.append(
                f"<p>Friedman: {chi2}, p = {p}, Kendall's W = {w} ({n} subjects).</p>"
                if f.get("chi2") is not None
                else f'<p class="note">Friedman: not computed ({_e(f.get("note") or "")}).</p>'
            )
            parts.append(_wilcoxon_table((rk.get("wilcoxon") or {}).get(q) or []))
    return parts


def _notes_section(doc: dict) -> list[str]:
    """Every note of the analysis, each once."""
    notes = _notes_of(doc)
    if not notes:
        return []
    return ["<h2>Notes</h2>", "<ul>", *(f"<li>{_e(n)}</li>" for n in notes), "</ul>"]


def _footer() -> str:
    from vsrc import __version__

    return (
        f'<hr><p class="note">Made by vsrc {_e(__version__)}; the numbers are in '
        "stats.json and subject_means.csv beside this page.</p></body></html>"
    )
