"""Every query of the Python tools against the results database's tables (schema version 1,
README "Schema (version 1)"), one function and one SQL text each, so that a new schema is
adapted here alone. Job results are read through the per-study views v_<study> (and the
statistics views s_<study> of ensemble studies), whose columns do not change with the
schema: those queries are built in the callers. The SQL texts are module constants because
tools/report shows each table's query beside it."""
import json

STUDY_NAMES = "SELECT name FROM studies ORDER BY name"

STUDY = """SELECT description, yaml_text, sets_json, case_text, swept_json, metrics_json,
       created
FROM studies WHERE name = ?"""

STATUS_COUNTS = """SELECT j.status, count(*) AS jobs, sum(j.wall_time) AS wall_total,
       avg(j.wall_time) AS wall_mean, max(j.wall_time) AS wall_max,
       min(j.started) AS first_started, max(j.finished) AS last_finished
FROM study_jobs sj JOIN jobs j ON j.id = sj.job
WHERE sj.study = ? GROUP BY j.status"""

FAILURES = """SELECT sj.idx, sj.job, j.status, j.end_time, j.failure_reason
FROM study_jobs sj JOIN jobs j ON j.id = sj.job
WHERE sj.study = ? AND j.status IN ('diverged', 'failed') ORDER BY sj.idx"""

PROVENANCE = """SELECT p.git_commit, p.git_dirty, p.version, p.compiler, p.flags, p.build_type,
       p.eigen, p.sqlite, p.yaml_cpp, p.host, p.threads, count(*) AS jobs
FROM study_jobs sj JOIN jobs j ON j.id = sj.job JOIN provenance p ON p.id = j.provenance_id
WHERE sj.study = ? GROUP BY p.id ORDER BY jobs DESC, p.git_commit"""

STUDY_JOB_METRIC = """SELECT sj.idx, sj.job, j.status,
       (SELECT value FROM metrics m WHERE m.job = sj.job AND m.name = ?)
FROM study_jobs sj JOIN jobs j ON j.id = sj.job WHERE sj.study = ? ORDER BY sj.idx"""

STUDY_PARAMETERS = """SELECT p.job, p.key, p.value
FROM parameters p JOIN study_jobs sj ON sj.job = p.job WHERE sj.study = ?"""

JOBS_BY_PREFIX = "SELECT id FROM jobs WHERE id LIKE ? || '%' ORDER BY id LIMIT ?"

JOB = "SELECT status, case_json FROM jobs WHERE id = ?"

JOB_SERIES = "SELECT columns_json, data FROM timeseries WHERE job = ?"

JOB_PARAMETERS = "SELECT key, value FROM parameters WHERE job = ?"

RELATION = "SELECT type FROM sqlite_master WHERE name = ? AND type IN ('table', 'view')"


def study_names(con):
    return [r[0] for r in con.execute(STUDY_NAMES)]


def study(con, name):
    """A study's stored definition as a dict (swept keys and metric names as lists), or
    None when there is no such study."""
    row = con.execute(STUDY, (name,)).fetchone()
    if row is None:
        return None
    keys = ("description", "yaml_text", "sets_json", "case_text", "swept", "metrics", "created")
    out = dict(zip(keys, row))
    out["swept"], out["metrics"] = json.loads(out["swept"]), json.loads(out["metrics"])
    out["sets"] = json.loads(out.pop("sets_json") or "[]")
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


def study_job_metric(con, name, metric):
    """(idx, job, status, value of metric) of every job of a study."""
    return con.execute(STUDY_JOB_METRIC, (metric, name)).fetchall()


def study_parameters(con, name):
    """(job, key, value) of every swept value of a study's jobs."""
    return con.execute(STUDY_PARAMETERS, (name,)).fetchall()


def jobs_by_prefix(con, prefix, limit):
    return [r[0] for r in con.execute(JOBS_BY_PREFIX, (prefix, limit))]


def job(con, job_id):
    """(status, case_json) of a job."""
    return con.execute(JOB, (job_id,)).fetchone()


def job_series(con, job_id):
    """(columns_json, data) of a job's stored time series, or None."""
    return con.execute(JOB_SERIES, (job_id,)).fetchone()


def job_parameters(con, job_id):
    return dict(con.execute(JOB_PARAMETERS, (job_id,)))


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
