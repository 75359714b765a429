"""Reading cyclo results: a results database (schema in db/results.h and db/results.cpp) or
the output directory of `cyclo simulate` (timeseries.csv, metrics.json). Every problem a
user can cause raises PlotError with a one-line message."""
import csv
import fnmatch
import json
import os
import re
import sqlite3
import urllib.parse
from dataclasses import dataclass, field

import numpy as np

from . import labels, queries
from .labels import compress_names

APPLICATION_ID = 0x6379636C  # "cycl", kApplicationId in db/results.cpp
SCHEMA_VERSION = 2  # kSchemaVersion in db/results.h
FINISHED = ("done", "diverged", "failed")


class PlotError(Exception):
    """A user error: printed as one line, exit code 2."""


def require_file(path, what="file"):
    if not os.path.exists(path):
        raise PlotError(f"{path}: no such {what}")
    if os.path.isdir(path):
        raise PlotError(f"{path}: a directory, not a {what}")
    if not os.access(path, os.R_OK):
        raise PlotError(f"{path}: cannot read the {what} (permissions)")


@dataclass
class Study:
    name: str
    swept: list  # swept keys, in order
    metrics: list  # metric names, in order


@dataclass
class StudyJob:
    idx: int
    job: str
    status: str
    params: dict  # swept key -> value
    value: object = None  # the metric asked for (None = NULL)


@dataclass
class Series:
    """One run's recorded channels; columns are read on demand (a CSV may be large)."""

    label: str  # for legends and messages
    columns: list
    reader: object  # reader(list of column indices) -> 2-D array (rows, len(indices))
    case: dict = field(default_factory=dict)  # resolved case, {} when unknown
    status: str = "done"
    params: dict = field(default_factory=dict)  # swept values, for legends

    def get(self, names):
        """The named channels as a dict name -> 1-D array."""
        idx = [self.columns.index(n) for n in names]
        data = self.reader(idx)
        return {n: data[:, i] for i, n in enumerate(names)}

    def resolve(self, specs):
        """Channel names for names and glob patterns (force_ext_*), in order, no repeats."""
        out = []
        for spec in specs:
            matches = fnmatch.filter(self.columns, spec) if any(c in spec for c in "*?[") else (
                [spec] if spec in self.columns else [])
            if not matches:
                raise PlotError(f"{self.label}: unknown channel '{spec}'; available: "
                                f"{', '.join(compress_names(self.columns))}")
            out += [m for m in matches if m not in out]
        return out

    def case_value(self, dotted, default=None):
        node = self.case
        for part in dotted.split("."):
            if not isinstance(node, dict) or part not in node:
                return default
            node = node[part]
        return node


class Database:
    """A cyclo results database, opened read-only (a study may be running into it)."""

    def __init__(self, path):
        require_file(path, "database file")
        self.path = path
        uri = "file:" + urllib.parse.quote(os.path.abspath(path)) + "?mode=ro"
        try:
            self.con = sqlite3.connect(uri, uri=True)
            app = self._scalar("PRAGMA application_id")
            version = self._scalar("PRAGMA user_version")
            tables = self._scalar("SELECT count(*) FROM sqlite_master")
        except sqlite3.DatabaseError as e:
            raise PlotError(f"{path}: not a SQLite database, or a damaged one ({e})") from None
        if app == 0 and tables == 0:
            raise PlotError(f"{path}: an empty file, not a cyclo results database")
        if app != APPLICATION_ID:
            raise PlotError(f"{path}: a SQLite database, but not a cyclo results database "
                            f"(application_id {app})")
        if version == 1:
            raise PlotError(f"{path}: a results database of schema version 1 (cyclo 0.1.0); "
                            f"upgrade it once with `cyclo migrate {path}`")
        if version != SCHEMA_VERSION:
            raise PlotError(f"{path}: results schema version {version}, but tools/plot reads "
                            f"version {SCHEMA_VERSION}")
        labels.register_metrics(queries.metric_definitions(self.con))

    def _scalar(self, sql, args=()):
        row = self.con.execute(sql, args).fetchone()
        return row[0] if row else None

    # --- studies ---------------------------------------------------------------------

    def study(self, name):
        names = queries.study_names(self.con)
        if not names:
            raise PlotError(f"{self.path}: no study in the database (an empty database; "
                            "`cyclo run STUDY.yaml` fills it)")
        record = queries.study(self.con, name)
        if record is None:
            raise PlotError(f"{self.path}: no study '{name}'; studies: {', '.join(names)}")
        return Study(name, record["swept"], record["metrics"])

    def study_jobs(self, study, metric):
        """The finished jobs of a study with their swept values and one metric."""
        rows = queries.study_job_metric(self.con, study.name, metric)
        if not rows:
            raise PlotError(f"{self.path}: study '{study.name}' has no jobs")
        finished = [r for r in rows if r[2] in FINISHED]
        if not finished:
            raise PlotError(f"{self.path}: study '{study.name}' has no finished jobs "
                            f"({len(rows)} pending; `cyclo run` runs them)")
        params = {}
        for job, key, value in queries.study_parameters(self.con, study.name):
            params.setdefault(job, {})[key] = value
        return [StudyJob(i, j, s, params.get(j, {}), v) for i, j, s, v in finished], \
            len(rows) - len(finished)

    # --- jobs and their time series ---------------------------------------------------

    def resolve_job(self, prefix):
        if not re.fullmatch(r"[0-9a-fA-F]+", prefix):
            raise PlotError(f"'{prefix}': a job id is hexadecimal (a prefix of one will do)")
        ids = queries.jobs_by_prefix(self.con, prefix.lower(), 6)
        if not ids:
            raise PlotError(f"{self.path}: no job {prefix}")
        if len(ids) > 1:
            shown = ", ".join(i[:16] for i in ids[:5]) + (", ..." if len(ids) > 5 else "")
            raise PlotError(f"{self.path}: job prefix {prefix} is ambiguous ({shown}): give "
                            "more digits")
        return ids[0]

    def series(self, prefix):
        job = self.resolve_job(prefix)
        status, case_json = queries.job(self.con, job)
        row = queries.job_series(self.con, job)
        if row is None:
            raise PlotError(f"{self.path}: job {job[:12]} ({status}) has no stored time series "
                            "(a study stores them with `timeseries: {every: N}`)")
        columns = json.loads(row[0])
        values = np.frombuffer(row[1], dtype="<f8")
        if not columns or values.size % len(columns):
            raise PlotError(f"{self.path}: job {job[:12]}: a damaged time series")
        matrix = values.reshape(-1, len(columns))
        params = queries.job_parameters(self.con, job)
        return Series(job[:8], columns, lambda idx: matrix[:, idx], _json_or_empty(case_json),
                      status, params)


def _json_or_empty(text):
    try:
        value = json.loads(text) if text else {}
    except json.JSONDecodeError:
        return {}
    return value if isinstance(value, dict) else {}


def open_dir(path):
    """The output of `cyclo simulate CASE -o DIR`."""
    if not os.path.isdir(path):
        raise PlotError(f"{path}: no such directory (the -o DIR of `cyclo simulate`)")
    csv_path = os.path.join(path, "timeseries.csv")
    require_file(csv_path)
    with open(csv_path, newline="") as f:
        header = next(csv.reader(f), [])
        has_rows = next(f, None) is not None
    if not header or header[0] != "t":
        raise PlotError(f"{csv_path}: not a cyclo time series (its header must start with t)")
    if not has_rows:
        raise PlotError(f"{csv_path}: no rows")
    meta = {}
    meta_path = os.path.join(path, "metrics.json")
    if os.path.isfile(meta_path):
        with open(meta_path) as f:
            meta = _json_or_empty(f.read())

    def reader(idx):
        try:
            return np.loadtxt(csv_path, delimiter=",", skiprows=1, usecols=idx, ndmin=2)
        except ValueError as e:
            raise PlotError(f"{csv_path}: unreadable ({e})") from None

    status = {"completed": "done"}.get(meta.get("termination"), meta.get("termination", "done"))
    label = os.path.basename(os.path.normpath(path))
    return Series(label, header, reader, meta.get("case") or {}, status)


def read_profile_csv(path):
    """The columns of `cyclo profile -o FILE.csv` as a dict of arrays."""
    require_file(path)
    with open(path, newline="") as f:
        header = next(csv.reader(f), [])
    need = ["x", "y", "R", "R_exact"]
    if not set(need) <= set(header):
        raise PlotError(f"{path}: not a `cyclo profile` CSV (columns i,t,x,y,s,R,R_exact)")
    try:
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except ValueError as e:
        raise PlotError(f"{path}: unreadable ({e})") from None
    if data.shape[1] != len(header):
        raise PlotError(f"{path}: rows do not match the header")
    if data.shape[0] < 3:
        raise PlotError(f"{path}: fewer than 3 profile points")
    return {name: data[:, i] for i, name in enumerate(header)}
