"""The history page of a tools/nightly directory (DIR/index.html): one row per night, newest
first, read from the nights' text reports DIR/YYYY-MM-DD.txt, which are the record
tools/nightly keeps: the `cyclo --version` line (the commit), one section per comparison
("== against the golden file", "== against the previous night (FILE)") holding the output
of `cyclo repro` (its table of differences, job / index / metric / stored / now / rel. diff,
and its verdict line "repro: OK" or "repro: DRIFT"), and the night's verdict."""
import glob
import os
import re
from dataclasses import dataclass, field

from .report_page import esc, page, static_table
from .source import PlotError

NIGHT_FILE = re.compile(r"(\d{4}-\d{2}-\d{2})\.txt$")
COMMIT = re.compile(r"^cyclo \S+ \(commit ([0-9a-f]+(?:-dirty)?)\)", re.M)
SECTION = re.compile(r"^== against (the golden file|the previous night)(?: \((.*)\))?", re.M)
TABLE_HEAD = re.compile(r"^job\s+index\s+metric\s+stored\s+now")


@dataclass
class Comparison:
    verdict: str  # "ok", "drift", "error", or "" when the night made no such comparison
    detail: str = ""  # repro's verdict line, or the error
    drifted: dict = field(default_factory=dict)  # metric -> number of jobs
    against: str = ""  # the previous night's date


@dataclass
class Night:
    date: str
    file: str
    commit: str
    golden: Comparison
    previous: Comparison
    verdict: str  # the night's own line: "ok" or "drift"


def parse_comparison(text, against=""):
    """A section of a night's report: repro's output, or its error."""
    drifted, in_table = {}, False
    verdict, detail = "error", ""
    for line in text.splitlines():
        if TABLE_HEAD.match(line):
            in_table = True
        elif line.startswith("repro: "):
            in_table = False
            verdict = "ok" if line.startswith("repro: OK") else \
                "drift" if line.startswith("repro: DRIFT") else "error"
            detail = line[len("repro: "):]
        elif in_table and line.strip():
            cells = line.split()
            if len(cells) >= 3:
                drifted[cells[2]] = drifted.get(cells[2], 0) + 1
    if verdict == "error":
        lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
        errors = [ln for ln in lines if "error" in ln.lower()]
        detail = (errors or lines or ["no output"])[-1]
    return Comparison(verdict, detail, drifted, against)


def parse_night(path, date):
    with open(path, encoding="utf-8", errors="replace") as f:
        text = f.read()
    m = COMMIT.search(text)
    golden, previous = Comparison(""), Comparison("")
    marks = list(SECTION.finditer(text))
    for i, mark in enumerate(marks):
        end = marks[i + 1].start() if i + 1 < len(marks) else len(text)
        body = text[mark.end():end].split("\nverdict: ")[0]
        if mark.group(1) == "the golden file":
            golden = parse_comparison(body)
        else:
            prev = NIGHT_FILE.search((mark.group(2) or "").replace(".db", ".txt"))
            previous = parse_comparison(body, prev.group(1) if prev else mark.group(2) or "")
    verdict = "ok" if "\nverdict: no drift" in text else \
        "drift" if "\nverdict: DRIFT" in text else "error"
    return Night(date, os.path.basename(path), m.group(1) if m else "", golden, previous,
                 verdict)


def read_nights(directory):
    if not os.path.isdir(directory):
        raise PlotError(f"{directory}: no such directory (the DIR of tools/nightly)")
    nights = []
    for path in glob.glob(os.path.join(directory, "*.txt")):
        m = NIGHT_FILE.search(os.path.basename(path))
        if m:
            nights.append(parse_night(path, m.group(1)))
    return sorted(nights, key=lambda n: n.date, reverse=True)


VERDICT_TEXT = {"ok": "no drift", "drift": "DRIFT", "error": "error", "": "—"}


def verdict_cell(c):
    cls = {"ok": "ok", "drift": "drift", "error": "error"}.get(c.verdict, "muted")
    title = f" title=\"{esc(c.detail)}\"" if c.detail else ""
    text = VERDICT_TEXT[c.verdict]
    if c.against:
        text += f" (vs {c.against})"
    return f"<span class=\"{cls}\"{title}>{esc(text)}</span>"


def drifted_cell(n):
    found = {}
    for c in (n.golden, n.previous):
        for metric, jobs in c.drifted.items():
            found[metric] = max(found.get(metric, 0), jobs)
    if not found:
        return ""
    return "<span class=\"drift\">" + esc(", ".join(
        f"{m} ({j} job{'s' if j > 1 else ''})" for m, j in found.items())) + "</span>"


def nightly_page(directory):
    nights = read_nights(directory)
    name = os.path.abspath(directory)
    if not nights:
        body = (f"<header class=\"page\"><h1>cyclo nightly</h1><p class=\"muted\">{esc(name)}"
                "</p></header><p>No night yet: tools/nightly writes DIR/YYYY-MM-DD.txt.</p>")
        return page("cyclo nightly", body)
    last = nights[0]
    drifting = [n for n in nights if n.verdict != "ok"]
    summary = (f"Last night, {esc(last.date)}: " + ("<span class=\"ok\">no drift</span>"
               if last.verdict == "ok" else "<span class=\"drift\">DRIFT</span>")
               + f". {len(nights)} nights, {len(drifting)} with drift or an error.")
    rows = [[f"<a href=\"{esc(n.file)}\">{esc(n.date)}</a>", verdict_cell(Comparison(n.verdict)),
             drifted_cell(n), verdict_cell(n.golden), verdict_cell(n.previous),
             f"<code>{esc(n.commit)}</code>"] for n in nights]
    table = static_table(["night", "verdict", "drifted metrics", "against the golden file",
                          "against the previous night", "commit"], rows, wrap={2})
    body = (f"<header class=\"page\"><h1>cyclo nightly reproducibility</h1>"
            f"<p class=\"muted\">{esc(name)}: every night of tools/nightly, newest first. Each "
            "night runs studies/nightly/nightly.yaml and compares it bit for bit with the "
            "golden file (studies/nightly/golden.csv) and with the previous night's database; "
            "the date links to the night's text report, where every difference is listed "
            "(job, metric, stored, now).</p></header>"
            f"<p>{summary}</p>{table}")
    return page("cyclo nightly", body)
