"""tools/report: a results page for the browser, one self-contained HTML file from a results
database (style, script and figures inline; nothing fetched, no server), or the history
page of a tools/nightly directory (nightly_index).

Per study: its stored definition, counts by status with wall times, sweep figures of the
chosen metrics against each swept key (report_plots), the view v_<study> as a sortable,
filterable, paged table (report.js), the diverged and failed jobs with their reasons, and
the builds that computed them. Job results come from the views only; everything else
through queries (one function per query), whose SQL each table shows beside it."""
import argparse
import datetime
import os
import sqlite3
import sys
import tempfile

from . import queries
from .labels import metric_label, parameter_column, parameter_label, plain
from .report_page import (data_table, duration, esc, facts, figure, page,
                          sql_details, static_table)
from .source import FINISHED, Database, PlotError, Study, StudyJob

# The paper's questions: does the run converge, how large is the torque ripple, what does
# friction cost, how well is energy balanced (the numerical error).
DEFAULT_METRICS = ("convergence_time", "torque_out_p2p", "efficiency", "energy_balance_error")
STATUSES = ("done", "diverged", "failed", "pending")
JOB_DIGITS = 16  # job ids as cyclo prints them; any unique prefix works in its commands

DESCRIPTION = """\
A results page for the browser: one self-contained HTML file (no server, nothing fetched
from the network) with, for each study, its definition, counts by status and wall time,
sweep figures of the chosen metrics against each swept key, the sortable and filterable
table of its view v_<study>, the diverged and failed jobs with their reasons and the
builds that computed them. With --nightly DIR: the history of a tools/nightly directory.
Exit 0 when the page was written, 2 on bad input."""

EPILOG = """\
examples:
  tools/report --db results.db -o report.html
  tools/report --db results.db --study demo --metrics torque_out_p2p,efficiency -o demo.html
  tools/report --nightly /var/lib/cyclo-nightly          (writes DIR/index.html)"""


def quote_identifier(name):
    return '"' + name.replace('"', '""') + '"'


def read_relation(con, name, order=None):
    """(SQL, column names, rows) of a whole view."""
    sql = f"SELECT * FROM {quote_identifier(name)}" + (f" ORDER BY {order}" if order else "")
    cur = con.execute(sql)
    return sql, [d[0] for d in cur.description], cur.fetchall()


def choose_metrics(name, stored, given, columns, rows):
    if given:
        unknown = [m for m in given if m not in stored]
        if unknown:
            raise PlotError(f"--metrics: {', '.join(unknown)}: not a metric of study '{name}' "
                            f"(metrics: {', '.join(stored)})")
        return given
    # a metric that is NULL or one value in every job says nothing in a sweep figure
    at = {m: columns.index(m) for m in stored if m in columns}
    varying = {m for m, i in at.items() if len({r[i] for r in rows} - {None}) > 1}
    chosen = [m for m in DEFAULT_METRICS if m in varying]
    return chosen or [m for m in stored if m in varying][:4]


class StudyPage:
    """The section of one study."""

    def __init__(self, db, name, metrics_given):
        self.db, self.con, self.name = db, db.con, name
        db.study(name)  # a clear message for an unknown study
        self.record = queries.study(self.con, name)
        self.swept = self.record["swept"]
        view = "v_" + name
        if queries.relation(self.con, view) is None:
            raise PlotError(f"{db.path}: study '{name}' has no view {view}")
        self.view_sql, self.columns, self.rows = read_relation(self.con, view, "idx")
        self.at = {c: i for i, c in enumerate(self.columns)}
        self.metrics = choose_metrics(name, self.record["metrics"], metrics_given, self.columns,
                                      self.rows)
        stats = "s_" + name
        self.stats = read_relation(self.con, stats) if queries.relation(self.con, stats) else None

    def col(self, row, name):
        return row[self.at[name]]

    def html(self):
        anchor = esc("study-" + self.name)
        parts = [f"<section id=\"{anchor}\"><h2>Study {esc(self.name)}</h2>",
                 f"<p>{esc(self.record['description'])}</p>" if self.record["description"] else "",
                 self.status_html(), self.figures_html(), self.jobs_html(),
                 self.failures_html(), self.definition_html(), self.provenance_html(),
                 "</section>"]
        return "\n".join(p for p in parts if p)

    def status_html(self):
        counts = {r[0]: r for r in queries.status_counts(self.con, self.name)}
        total = sum(r[1] for r in counts.values())
        rows = []
        for s in STATUSES:
            r = counts.get(s, (s, 0, None, None, None, None, None))
            rows.append([f"<span class=\"status-{s}\">{s}</span>", str(r[1]), duration(r[2]),
                         duration(r[3]), duration(r[4])])
        wall = sum(r[2] or 0 for r in counts.values())
        started = [r[5] for r in counts.values() if r[5]]
        finished = [r[6] for r in counts.values() if r[6]]
        span = (f"; the first job started {esc(min(started))}, the last finished "
                f"{esc(max(finished))} (UTC)" if started and finished else "")
        summary = ", ".join(f"{counts[s][1]} {s}" for s in STATUSES if s in counts)
        return ("<h3>Jobs by status</h3>"
                f"<p>{total} jobs: {esc(summary)}; wall time {duration(wall)} summed over the "
                f"jobs{span}.</p>"
                + static_table(["status", "jobs", "wall time, total", "mean", "longest"], rows,
                               numeric={1, 2, 3, 4})
                + sql_details(queries.literal(queries.STATUS_COUNTS, self.name)))

    def definition_html(self):
        r = self.record
        sets = "".join(f"<code>--set {esc(s)}</code> " for s in r["sets"]) or "none"
        return ("<h3>Definition</h3>"
                + facts([("stored", esc(r["created"])), ("swept keys", esc(", ".join(
                    self.swept)) or "none"), ("--set overrides", sets)])
                + (f"<pre>{esc(r['yaml_text'])}</pre>" if r["yaml_text"] else "")
                + (f"<details><summary>its case file</summary><pre>{esc(r['case_text'])}</pre>"
                   "</details>" if r["case_text"] else "")
                + sql_details(queries.literal(queries.STUDY, self.name)))

    # --- figures ----------------------------------------------------------------------

    def figures_html(self):
        from . import report_plots  # matplotlib: only for a study's figures
        study = Study(self.name, self.swept, self.record["metrics"])
        out, skipped = [], []
        if self.stats:  # the members' statistics per design point
            keys = [k for k in self.swept if k != report_plots.PERTURBATION]
            points, plot = self.stats_points(keys), report_plots.ensemble_plot
        else:
            keys = list(self.swept)
            points = [StudyJob(self.col(r, "idx"), self.col(r, "job"), self.col(r, "status"),
                               self.params(r), r) for r in self.rows
                      if self.col(r, "status") in FINISHED]
            plot = report_plots.sweep_plot
        for metric in self.metrics:
            if self.stats:
                pts = [StudyJob(p.idx, p.job, p.status, p.params, p.value[metric])
                       for p in points]
                defined = any(p.value[0] is not None for p in pts)
            else:
                pts = [StudyJob(p.idx, p.job, p.status, p.params, self.col(p.value, metric))
                       for p in points]
                defined = any(p.value is not None for p in pts)
            for key in keys:
                if not defined or len({p.params.get(key) for p in pts}) < 2:
                    skipped.append(f"{metric} against {key}")
                    continue
                fig, notes, by = plot(study, key, metric, pts, keys)
                image, mime = report_plots.render(fig, len(pts))
                caption = esc(report_plots.caption_of(key, metric, by, notes))
                used = [parameter_column(k) for k in [key] + ([by] if by else [])]
                caption += sql_details(self.figure_sql(used, metric),
                                       "SQL of the points")
                out.append(figure(image, mime, f"{metric} against {key}", caption))
        text = "<h3>Sweep figures</h3>"
        if not out:
            return text + "<p class=\"muted\">No figure: no finished job with a defined value " \
                          "of the chosen metrics, or nothing swept.</p>"
        note = (f"<p class=\"muted\">Not drawn (one value, or the metric undefined in every "
                f"job): {esc('; '.join(skipped))}.</p>" if skipped else "")
        legend = ("Each point is the mean over the members of a design point, the band its 95% "
                  "confidence interval (view " + esc("s_" + self.name) + ")." if self.stats else
                  "Lines join the mean of the done jobs at each value; diverged jobs are "
                  "crosses (x), failed ones plus signs (+), at the bottom edge when their "
                  "metric is undefined.")
        return (text + f"<p class=\"muted\">Metrics {esc(', '.join(self.metrics))} "
                "(<code>--metrics</code> picks others). " + legend + "</p>"
                + note + "<div class=\"figures\">" + "".join(out) + "</div>")

    def figure_sql(self, used, metric):
        if self.stats:
            cols = used + ["members", "done", "diverged", f"{metric}_mean", f"{metric}_ci95"]
            return f"SELECT {', '.join(cols)} FROM {quote_identifier('s_' + self.name)}"
        cols = used + ["status", metric]
        return (f"SELECT {', '.join(cols)} FROM {quote_identifier('v_' + self.name)} "
                "WHERE status <> 'pending'")

    def params(self, row):
        return {k: self.col(row, parameter_column(k)) for k in self.swept
                if parameter_column(k) in self.columns}

    def stats_points(self, keys):
        _, columns, rows = self.stats
        points = []
        for i, r in enumerate(rows):
            get = dict(zip(columns, r))
            values = {m: (get.get(f"{m}_mean"), get.get(f"{m}_ci95"), get.get("members"),
                          get.get("diverged")) for m in self.metrics}
            points.append(StudyJob(i, "", "done", {k: get.get(parameter_column(k))
                                                   for k in keys}, values))
        return points

    # --- tables -----------------------------------------------------------------------

    def titles(self, columns):
        swept = {parameter_column(k): k for k in self.swept}
        out = []
        for c in columns:
            if c in swept:
                out.append(f"{swept[c]}: {plain(parameter_label(swept[c]))}")
            elif c in self.record["metrics"]:
                out.append(plain(metric_label(c)))
            else:
                out.append(c)
        return out

    def jobs_html(self):
        job = self.columns.index("job")
        rows = [[v[:JOB_DIGITS] if i == job and isinstance(v, str) else v
                 for i, v in enumerate(r)] for r in self.rows]
        text = ("<h3>Jobs (view " + esc("v_" + self.name) + ")</h3>"
                "<p class=\"muted\">One row per job; click a column's name to sort, type in the "
                "box below it to filter (text, or a comparison: <code>&gt;0.5</code>, "
                "<code>=done</code>, <code>!=done</code>, <code>=</code> for empty). Numbers "
                "to 6 significant digits, job ids to 16 hex digits; the SQL gives them in full."
                "</p>"
                + data_table(f"jobs-{self.name}", self.columns, rows, self.titles(self.columns))
                + sql_details(self.view_sql))
        if self.stats:
            sql, columns, rows = self.stats
            text += ("<h3>Statistics per design point (view " + esc("s_" + self.name) + ")</h3>"
                     + data_table(f"stats-{self.name}", columns, rows, self.titles(columns))
                     + sql_details(sql))
        return text

    def failures_html(self):
        rows = queries.failures(self.con, self.name)
        head = "<h3>Diverged and failed jobs</h3>"
        sql = sql_details(queries.literal(queries.FAILURES, self.name))
        if not rows:
            return head + "<p>None: every finished job is done.</p>" + sql
        swept_cols = [parameter_column(k) for k in self.swept
                      if parameter_column(k) in self.columns]
        by_idx = {self.col(r, "idx"): r for r in self.rows}
        table = []
        for idx, job, status, end_time, reason in rows:
            view_row = by_idx.get(idx)
            values = [self.col(view_row, c) if view_row else None for c in swept_cols]
            table.append([idx, job[:JOB_DIGITS], status, end_time, reason, *values])
        columns = ["idx", "job", "status", "end_time", "failure_reason", *swept_cols]
        diverged = sum(r[2] == "diverged" for r in rows)
        return (head + f"<p>{diverged} diverged (the engine's non-convergence: a result, with "
                f"the simulated time reached, end_time [s]), {len(rows) - diverged} failed (an "
                "error or a timeout).</p>"
                + data_table(f"failures-{self.name}", columns, table, self.titles(columns),
                             page_size=25) + sql)

    def provenance_html(self):
        rows = queries.provenance(self.con, self.name)
        head = "<h3>Provenance</h3>"
        sql = sql_details(queries.literal(queries.PROVENANCE, self.name))
        if not rows:
            return head + "<p>No finished job yet.</p>" + sql
        table = [[str(p["jobs"]), esc(p["git_commit"]) + (" (dirty)" if p["git_dirty"] else ""),
                  esc(p["version"]), esc(p["compiler"]), esc(p["build_type"]),
                  esc(p["host"]), str(p["threads"]), esc(p["flags"]),
                  esc(f"Eigen {p['eigen']}, SQLite {p['sqlite']}, yaml-cpp {p['yaml_cpp']}")]
                 for p in rows]
        note = "" if len(rows) == 1 else (f"<p class=\"drift\">{len(rows)} different builds or "
                                          "machines computed this study's jobs.</p>")
        return (head + note + static_table(
            ["jobs", "commit", "version", "compiler", "build type", "host", "threads", "flags",
             "libraries"], table, numeric={0, 6}) + sql)


def study_report(db_path, studies, metrics):
    db = Database(db_path)
    names = list(dict.fromkeys(studies or queries.study_names(db.con)))
    if not names:
        db.study("")  # the message of an empty database
    with db.con:  # one snapshot: a study running into the database changes nothing here
        db.con.execute("BEGIN")
        sections = [StudyPage(db, n, metrics).html() for n in names]
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    nav = ("<nav class=\"studies\">Studies: " + "".join(
        f"<a href=\"#{esc('study-' + n)}\">{esc(n)}</a>" for n in names) + "</nav>"
        if len(names) > 1 else "")
    header = (f"<header class=\"page\"><h1>cyclo results: {esc(os.path.basename(db_path))}</h1>"
              f"<p class=\"muted\">{esc(os.path.abspath(db_path))}, read {now} by tools/report. "
              "Every number on this page is read from that database: the SQL under each table "
              "and figure gives it in full (paste it into <code>sqlite3</code>).</p>"
              f"{nav}</header>")
    return page(f"cyclo results: {os.path.basename(db_path)}", header + "\n".join(sections))


def check_output(output, db_path=None):
    """Before any work: never over a database, and into a directory that exists."""
    if db_path and os.path.exists(output) and os.path.exists(db_path) and \
            os.path.samefile(output, db_path):
        raise PlotError(f"-o {output}: that is the database; give another file")
    if os.path.isfile(output):
        with open(output, "rb") as f:
            if f.read(16) == b"SQLite format 3\x00":
                raise PlotError(f"-o {output}: a SQLite database; the page would replace it")
    parent = os.path.dirname(os.path.abspath(output))
    if not os.path.isdir(parent):
        raise PlotError(f"-o {output}: no such directory {parent}")


def write_page(text, output):
    """Writes through a temporary file beside the output: a failed write leaves the old
    file whole."""
    fd, tmp = tempfile.mkstemp(prefix=".report-", dir=os.path.dirname(os.path.abspath(output)))
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.chmod(tmp, 0o644)
        os.replace(tmp, output)
    except BaseException:
        os.unlink(tmp)
        raise


def build_parser():
    p = argparse.ArgumentParser(prog="tools/report", description=DESCRIPTION, epilog=EPILOG,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--db", metavar="DATABASE", help="a cyclo results database")
    p.add_argument("--study", nargs="+", metavar="S", help="these studies (default: every one)")
    p.add_argument("--metrics", metavar="A,B,...",
                   help="the metrics of the sweep figures (default: those of "
                        f"{', '.join(DEFAULT_METRICS)} that the study defines)")
    p.add_argument("--nightly", metavar="DIR",
                   help="instead: the history page of a tools/nightly directory")
    p.add_argument("-o", "--output", metavar="FILE",
                   help="the page (required with --db; with --nightly default DIR/index.html)")
    return p


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    if bool(args.db) == bool(args.nightly):
        parser.error("give --db DATABASE (a study report) or --nightly DIR (the history page)")
    if args.db and not args.output:
        parser.error("--db needs -o FILE.html")
    if args.nightly and (args.study or args.metrics):
        parser.error("--study and --metrics go with --db, not --nightly")
    try:
        if args.nightly:
            from .nightly_index import nightly_page
            output = args.output or os.path.join(args.nightly, "index.html")
            text = nightly_page(args.nightly)
            check_output(output)
        else:
            metrics = [m.strip() for m in args.metrics.split(",")] if args.metrics else None
            if metrics is not None and not all(metrics):
                raise PlotError(f"--metrics {args.metrics}: an empty name; expected A,B,...")
            output = args.output
            check_output(output, args.db)
            text = study_report(args.db, args.study, metrics)
        write_page(text, output)
    except (PlotError, sqlite3.Error, OSError) as e:
        print(f"report: error: {e}", file=sys.stderr)
        return 2
    print(f"report: wrote {output}")
    return 0

