"""Every query of the Python tools against the results database's tables (schema version 2,
README "Schema"), one function and one SQL text each, so that a new schema is
adapted here alone. Job results are read through the per-study views v_<study> (and the
statistics views s_<study> of ensemble studies), whose columns do not change with the
schema: those queries are built in the callers. The SQL texts are module constants because
tools/report shows each table's query beside it."""
import json

STUDY_NAMES = "SELECT name FROM studies ORDER BY name"

STUDY = """SELECT description, yaml_text, sets_json, case_text, swept_json, created
FROM studies WHERE name = ?"""

# The view's metric columns are the current definitions of the metrics (metric_definitions).
METRIC_DEFINITIONS = """SELECT name, version, label, unit, meaning FROM metric_definitions
ORDER BY name, version"""

STATUS_COUNTS = """SELECT j.status, count(*) AS jobs, sum(j.wall_time) AS wall_total,
       avg(j.wall_time) AS wall_mean, max(j.wall_time) AS wall_max,
       min(j.started) AS first_started, max(j.finished) AS last_finished
FROM study_jobs sj JOIN jobs j ON j.id = sj.job
WHERE sj.study = (SELECT id FROM studies WHERE name = ?) GROUP BY j.status"""

FAILURES = """SELECT sj.idx, j.hash AS job, j.status, j.end_time, j.failure_reason
FROM study_jobs sj JOIN jobs j ON j.id = sj.job
WHERE sj.study = (SELECT id FROM studies WHERE name = ?)
  AND j.status IN ('diverged', 'failed') ORDER BY sj.idx"""

PROVENANCE = """SELECT p.git_commit, p.git_dirty, p.version, p.compiler, p.flags, p.build_type,
       p.eigen, p.sqlite, p.yaml_cpp, p.host, p.threads, count(*) AS jobs
FROM study_jobs sj JOIN jobs j ON j.id = sj.job JOIN provenance p ON p.id = j.provenance
WHERE sj.study = (SELECT id FROM studies WHERE name = ?)
GROUP BY p.id ORDER BY jobs DESC, p.git_commit"""

# A study's swept values are the columns p0.. of its links, in the order of its swept keys.
SWEPT_VALUES = """SELECT j.hash, s.swept_json, sj.*
FROM study_jobs sj JOIN studies s ON s.id = sj.study JOIN jobs j ON j.id = sj.job"""

STUDY_PARAMETERS = SWEPT_VALUES + "\nWHERE s.name = ?"

JOB_PARAMETERS = SWEPT_VALUES + "\nWHERE j.hash = ? ORDER BY s.id LIMIT 1"

JOBS_BY_PREFIX = """SELECT hash FROM jobs WHERE substr(hash, 1, length(?1)) = ?1
ORDER BY hash LIMIT ?2"""

# A job's resolved case: its study's base case with the job's difference applied.
JOB = """SELECT j.status, json_patch(coalesce(c.case_json, '{}'), j.case_diff)
FROM jobs j LEFT JOIN cases c ON c.id = j.base WHERE j.hash = ?"""

JOB_SERIES = """SELECT t.columns_json, t.data FROM timeseries t JOIN jobs j ON j.id = t.job
WHERE j.hash = ?"""


RELATION = "SELECT type FROM sqlite_master WHERE name = ? AND type IN ('table', 'view')"


def quote_identifier(name):
    return '"' + name.replace('"', '""') + '"'


def view_columns(con, view):
    return [r[1] for r in con.execute(f"PRAGMA table_info({quote_identifier(view)})")]


def metric_definitions(con):
    """{name: (label, unit, meaning)} of the newest definition of every metric the database
    records."""
    return {name: (label, unit, meaning)
            for name, _version, label, unit, meaning in con.execute(METRIC_DEFINITIONS)}


def study_names(con):
    return [r[0] for r in con.execute(STUDY_NAMES)]


def study(con, name):
    """A study's stored definition as a dict (swept keys and metric names as lists), or
    None when there is no such study."""
    row = con.execute(STUDY, (name,)).fetchone()
    if row is None:
        return None
    keys = ("description", "yaml_text", "sets_json", "case_text", "swept", "created")
    out = dict(zip(keys, row))
    out["swept"] = json.loads(out["swept"])
    out["sets"] = json.loads(out.pop("sets_json") or "[]")
    # The metrics are the view's columns that are metrics.
    known = metric_definitions(con)
    out["metrics"] = [c for c in view_columns(con, "v_" + name) if c in known]
    return out


def status_counts(con, name):
    """Per status: (status, jobs, wall_total, wall_mean, wall_max, first_started,
    last_finished); wall times in s, NULL for pending jobs."""
    return con.execute(STATUS_COUNTS, (name,)).fetchall()


def failures(con, name):
    """The diverged and failed jobs: (idx, job, status, end_time, failure_reason)."""
    return con.execute(FAILURES, (name,)).fetchall()


def provenance(con, name):
    """The builds and machines that computed the study's jobs, as dicts, the most jobs first."""
    cur = con.execute(PROVENANCE, (name,))
    columns = [d[0] for d in cur.description]
    return [dict(zip(columns, row)) for row in cur]


def study_job_metric_sql(name, metric):
    return (f"SELECT idx, job, status, {quote_identifier(metric)} FROM "
            f"{quote_identifier('v_' + name)} ORDER BY idx")


def study_job_metric(con, name, metric):
    """(idx, job, status, value of metric) of every job of a study."""
    return con.execute(study_job_metric_sql(name, metric)).fetchall()


def _swept(row):
    """(key, value) of a SWEPT_VALUES row: its sj.* is study, idx, job, then p0.."""
    return zip(json.loads(row[1]), row[5:])


def study_parameters(con, name):
    """(job, key, value) of every swept value of a study's jobs."""
    return [(row[0], key, value) for row in con.execute(STUDY_PARAMETERS, (name,))
            for key, value in _swept(row)]


def jobs_by_prefix(con, prefix, limit):
    return [r[0] for r in con.execute(JOBS_BY_PREFIX, (prefix, limit))]


def job(con, job_id):
    """(status, case JSON) of a job."""
    return con.execute(JOB, (job_id,)).fetchone()


def job_series(con, job_id):
    """(columns_json, data) of a job's stored time series, or None."""
    return con.execute(JOB_SERIES, (job_id,)).fetchone()


def job_parameters(con, job_id):
    """{key: value} of a job's swept values in the first study that holds it."""
    row = con.execute(JOB_PARAMETERS, (job_id,)).fetchone()
    return dict(_swept(row)) if row else {}


def relation(con, name):
    """'table' or 'view' when the database has one of that name, else None."""
    row = con.execute(RELATION, (name,)).fetchone()
    return row[0] if row else None


def literal(sql, *args):
    """sql with its ? replaced by the arguments as SQL literals: a query to paste into the
    sqlite3 shell."""
    for a in args:
        text = "NULL" if a is None else str(a) if isinstance(a, (int, float)) else \
            "'" + str(a).replace("'", "''") + "'"
        sql = sql.replace("?", text, 1)
    return sql
