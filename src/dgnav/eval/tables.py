"""Result tables in the paper's layout, as markdown and LaTeX, from evaluation summaries.

A :class:`ResultTable` has label columns (e.g. "Model", "gamma") and one or more column
groups (e.g. "R2R-CE (val_unseen)" and "RxR-CE (val_unseen)"), each with its metric columns
in the paper's order. A cell is a summary entry of
:func:`~dgnav.eval.summary.summarise_records`: ``{"mean", "low", "high"}`` prints as the mean
with its bootstrap 95 % interval; a plain number (e.g. the paper's reference value) prints
alone; a missing entry prints "-".

The paper's column sets (``PAPER_COLUMNS``): Table I ``TL NE OSR SR SPL``, Table III
``N_node NE OSR SR SPL``, Table IV
``N_node TL NE OSR SR SPL`` (R2R) and ``N_node NE SR SPL nDTW SDTW`` (RxR), Table V
``steps TL NE OSR SR SPL``, Table VI ``TL NE OSR SR SPL``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from dgnav.errors import ConfigError
from dgnav.eval.summary import counted
from dgnav.io import atomic_write_bytes

#: metric key in a summary -> (markdown header, LaTeX header)
COLUMN_LABELS = {
    "num_nodes": ("N_node", "$N_{node}$"),
    "steps": ("Steps", "Steps"),
    "TL": ("TL", "TL"),
    "NE": ("NE ↓", "NE$\\downarrow$"),
    "OSR": ("OSR ↑", "OSR$\\uparrow$"),
    "SR": ("SR ↑", "SR$\\uparrow$"),
    "SPL": ("SPL ↑", "SPL$\\uparrow$"),
    "nDTW": ("nDTW ↑", "nDTW$\\uparrow$"),
    "SDTW": ("SDTW ↑", "SDTW$\\uparrow$"),
    "gamma_mean": ("mean gamma", "$\\bar\\gamma$"),
}

PAPER_COLUMNS = {
    "I": ("TL", "NE", "OSR", "SR", "SPL"),
    "III": ("num_nodes", "NE", "OSR", "SR", "SPL"),
    "IV_R2R": ("num_nodes", "TL", "NE", "OSR", "SR", "SPL"),
    "IV_RxR": ("num_nodes", "NE", "SR", "SPL", "nDTW", "SDTW"),
    "V": ("steps", "TL", "NE", "OSR", "SR", "SPL"),
    "VI": ("TL", "NE", "OSR", "SR", "SPL"),
}


@dataclass(frozen=True)
class ColumnGroup:
    title: str  # e.g. "R2R-CE (val_unseen)"
    columns: tuple[str, ...]

    def __post_init__(self):
        unknown = [c for c in self.columns if c not in COLUMN_LABELS]
        if unknown or not self.columns:
            raise ConfigError(f"ColumnGroup {self.title!r}: unknown or no columns {unknown}; "
                              f"choose from {sorted(COLUMN_LABELS)}")


@dataclass(frozen=True)
class ResultTable:
    """``rows``: (labels, one summary per group) pairs; a summary may be None (not run)."""

    caption: str
    label_headers: tuple[str, ...]
    groups: tuple[ColumnGroup, ...]
    rows: list = field(default_factory=list)
    decimals: int = 2
    notes: list = field(default_factory=list)  # lines printed under the table (e.g. its power note)

    def note(self, text: str) -> ResultTable:
        """Add a line under the table (empty text is ignored)."""
        if text:
            self.notes.append(str(text))
        return self

    def add(self, labels, *summaries) -> ResultTable:
        labels = tuple(str(x) for x in labels)
        if len(labels) != len(self.label_headers) or len(summaries) != len(self.groups):
            raise ConfigError(f"table {self.caption!r}: a row needs {len(self.label_headers)} labels and "
                              f"{len(self.groups)} summaries, got {len(labels)} and {len(summaries)}")
        self.rows.append((labels, summaries))
        return self

    def _cell(self, summary, key: str, latex: bool) -> str:
        entry = None if summary is None else summary.get(key)
        if entry is None:
            return "-"
        d = self.decimals
        if isinstance(entry, dict) and "std" in entry:  # several training seeds: mean +- std across them
            pm = "$\\pm$" if latex else "±"
            return f"{entry['mean']:.{d}f} {pm} {entry['std']:.{d}f}"
        if isinstance(entry, dict):
            ci = f"[{entry['low']:.{d}f}, {entry['high']:.{d}f}]"
            return f"{entry['mean']:.{d}f}" + (f"\\,{{\\tiny {ci}}}" if latex else f" {ci}")
        return f"{float(entry):.{d}f}"

    def markdown(self) -> str:
        head = list(self.label_headers)
        for g in self.groups:
            head += [f"{COLUMN_LABELS[c][0]} ({g.title})" if len(self.groups) > 1 else COLUMN_LABELS[c][0]
                     for c in g.columns]
        lines = [f"**{self.caption}**", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for labels, summaries in self.rows:
            cells = list(labels) + [self._cell(s, c, False) for g, s in zip(self.groups, summaries) for c in g.columns]
            lines.append("| " + " | ".join(cells) + " |")
        spread = "mean [95 % CI, bootstrap over paths]" + ("; mean ± std across training seeds where a row has several"
                                                if self._has_seeds() else "")
        counts = [self._episodes(i) for i in range(len(self.groups))]
        if len(self.groups) == 1:
            lines.insert(1, f"({self.groups[0].title}{', ' + counts[0] if counts[0] else ''}; {spread})")
        else:
            sets = "; ".join(f"{g.title}: {n}" for g, n in zip(self.groups, counts) if n)
            lines.insert(1, f"({sets + '; ' if sets else ''}{spread})")
        for note in self.notes:  # a paragraph each
            lines += ["", note]
        return "\n".join(lines) + "\n"

    def _episodes(self, group: int) -> str:
        """What our rows of one column group were measured on ("240 episodes, 240 paths, 16
        houses"; several such when rows differ); the paper's rows carry no count."""
        counts = sorted({counted(s) for _, summaries in self.rows
                         if isinstance(s := summaries[group], dict) and "episodes" in s})
        return " / ".join(counts)

    def _has_seeds(self) -> bool:
        return any(isinstance(s, dict) and "seeds" in s for _, summaries in self.rows for s in summaries)

    def latex(self) -> str:
        n_labels = len(self.label_headers)
        spec = "|".join(["c"] * n_labels + ["c" * len(g.columns) for g in self.groups])
        top = [f"\\multicolumn{{1}}{{c}}{{\\multirow{{2}}{{*}}{{{_tex(h)}}}}}" for h in self.label_headers]
        top += [f"\\multicolumn{{{len(g.columns)}}}{{c}}{{{_tex(g.title)}}}" for g in self.groups]
        sub = [""] * n_labels + [COLUMN_LABELS[c][1] for g in self.groups for c in g.columns]
        total = n_labels + sum(len(g.columns) for g in self.groups)
        lines = ["\\begin{table}[t]", "\\centering", f"\\caption{{{_tex(self.caption)}}}",
                 "\\resizebox{\\columnwidth}{!}{%", f"\\begin{{tabular}}{{{spec}}}", "\\hline",
                 " & ".join(top) + f" \\\\ \\cline{{{n_labels + 1}-{total}}}", " & ".join(sub) + " \\\\ \\hline"]
        for labels, summaries in self.rows:
            cells = [_tex(x) for x in labels]
            cells += [self._cell(s, c, True) for g, s in zip(self.groups, summaries) for c in g.columns]
            lines.append(" & ".join(cells) + " \\\\")
        lines += ["\\hline", "\\end{tabular}%", "}", "\\end{table}"]
        return "\n".join(lines) + "\n"

    def save(self, stem: str | Path) -> tuple[Path, Path]:
        """Write ``<stem>.md`` and ``<stem>.tex`` (atomically); returns both paths."""
        stem = Path(stem)
        stem.parent.mkdir(parents=True, exist_ok=True)
        md, tex = stem.with_suffix(".md"), stem.with_suffix(".tex")
        atomic_write_bytes(md, self.markdown().encode())
        atomic_write_bytes(tex, self.latex().encode())
        return md, tex


def _tex(text: str) -> str:
    out = str(text)
    for a, b in (("\\", "\\textbackslash{}"), ("_", "\\_"), ("%", "\\%"), ("&", "\\&"), ("#", "\\#")):
        out = out.replace(a, b)
    return out.replace("gamma", "$\\gamma$").replace("sigma", "$\\sigma$")
