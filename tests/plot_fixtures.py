"""Synthetic inputs for tests/test_plot.py: a cyclo-schema results database built with the
CREATE statements read from db/results.cpp (so a schema change cannot silently diverge),
a `cyclo simulate` directory and a `cyclo profile` CSV, all with known values."""
import hashlib
import json
import math
import os
import re
import sqlite3

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
F_IN = 500 / 60  # input speed [Hz] of the synthetic runs
MESH_AMPLITUDE = 1.5  # [N m] of the output torque ripple at z_k f_in
STEPS = [1e-4, 1e-3, 1e-2, 1e-1, 1.0]  # profile.fd_step values
DAMPINGS = [200, 300]  # contact.damping values
METRICS = ["converged", "convergence_time", "torque_out_p2p", "torque_out_mean"]
POINTS = 1000  # profile.points of the synthetic runs' case: point passing at N f_in / 15
R_MAXES = [0.1, 1, None]  # stiffness.r_max of study bounds; None = unset (SQL NULL)
K_MAXES = [None, 50_000_000_000]  # stiffness.k_max of study bounds (an integer, as in cyclo's)


def _source(path):
    with open(os.path.join(ROOT, path)) as f:
        return f.read()


def schema_sql():
    m = re.search(r'kSchemaSql = R"sql\((.*?)\)sql"', _source("db/schema.cpp"), re.S)
    assert m, "kSchemaSql not found in db/schema.cpp"
    return m.group(1)


def schema_ids():
    app = re.search(r"kApplicationId = (0x[0-9a-fA-F]+)", _source("db/schema.cpp"))
    version = re.search(r"kSchemaVersion = (\d+)", _source("db/results.h"))
    return int(app.group(1), 16), int(version.group(1))


def view_sql(study_id, study, swept, metrics):
    """The view db/schema.cpp Schema::refresh_view() creates."""
    cols = ["sj.idx AS idx", "j.hash AS job", "j.status AS status"]
    cols += [f"sj.p{i} AS \"{k.replace('.', '_')}\"" for i, k in enumerate(swept)]
    cols += [f'j."m_{m}" AS "{m}"' for m in metrics]
    cols += ["0 AS stale_metrics"]
    return (f'CREATE VIEW "v_{study}" AS SELECT\n  ' + ",\n  ".join(cols) +
            f"\nFROM study_jobs sj JOIN jobs j ON j.id = sj.job\nWHERE sj.study = {study_id}")


def job_id(name):
    return hashlib.sha256(name.encode()).hexdigest()


def empty_db(path):
    app, version = schema_ids()
    con = sqlite3.connect(path)
    con.executescript(schema_sql())
    con.execute(f"PRAGMA application_id = {app}")
    con.execute(f"PRAGMA user_version = {version}")
    con.execute("INSERT INTO provenance VALUES (1, 'p1', '0.1', 'abc', 0, 'g++', '-O2', "
                "'Release', '3.4', '3.40', '0.7', 'host', 1)")
    for name in METRICS:
        con.execute("INSERT INTO metric_definitions (name, version, column_name, label, unit, "
                    "meaning) VALUES (?, 1, ?, ?, '', '')", (name, "m_" + name, name))
        con.execute(f'ALTER TABLE jobs ADD COLUMN "m_{name}" REAL')
    con.commit()
    return con


def _job_row(con, jid):
    return con.execute("SELECT id FROM jobs WHERE hash = ?", (jid,)).fetchone()[0]


def add_study(con, name, swept, jobs):
    """jobs: list of (id, params dict, status, metrics dict, case dict)."""
    cur = con.execute("INSERT INTO studies (name, description, yaml_text, sets_json, case_text, "
                      "definition_sha256, swept_json, base, created) VALUES (?, '', '', '[]', "
                      "'', '', ?, NULL, '2024-01-01T00:00:00Z')", (name, json.dumps(swept)))
    study_id = cur.lastrowid
    for idx, (jid, params, status, metrics, case) in enumerate(jobs):
        con.execute("INSERT OR IGNORE INTO jobs (hash, case_diff, status, provenance, "
                    "metric_set) VALUES (?, ?, ?, ?, ?)",
                    (jid, json.dumps(case), status, None if status == "pending" else 1,
                     1 if metrics else None))
        row = _job_row(con, jid)
        for k, v in metrics.items():
            con.execute(f'UPDATE jobs SET "m_{k}" = ? WHERE id = ?', (v, row))
        values = [params.get(k) for k in swept]
        con.execute(f"INSERT INTO study_jobs (study, idx, job"
                    f"{''.join(f', p{i}' for i in range(len(swept)))}) VALUES "
                    f"({', '.join('?' * (3 + len(swept)))})", [study_id, idx, row] + values)
    con.execute(view_sql(study_id, name, swept, METRICS))


def p2p(h, c):
    return 2 + math.log10(h) + c / 100


def case_of(h, c):
    return {"gearbox": {"sleeves": 16}, "profile": {"fd_step": h, "points": POINTS},
            "contact": {"damping": c}, "drive": {"speed_rpm": 500},
            "metrics": {"window": [0.25, 0.5]}}


def bounds_p2p(r_max, k_max, c):
    """torque_out_p2p of study bounds: different for every combination."""
    return (3 if r_max is None else r_max) * (1 if k_max is None else 0.5) + c / 1000


def series(seed, rows=5001, t_end=0.5):
    """Columns and rows of a run: torque_out = 22 + ripple at the mesh frequency + noise
    (no ripple at the point-passing frequency: its marker must not need one)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, t_end, rows)
    ramp = np.minimum(t / 0.2, 1)
    omega = 2 * np.pi * F_IN * np.where(t < 0.2, ramp, 1)
    mesh = np.sin(2 * np.pi * 16 * F_IN * t)
    cols = {"t": t, "phi_in": np.cumsum(omega) * (t[1] - t[0]), "omega_in": omega,
            "torque_out": 22 + MESH_AMPLITUDE * mesh + 0.2 * rng.standard_normal(rows),
            "torque_in": 1.5 + 0.1 * rng.standard_normal(rows),
            "penetration_ext_max": 2e-6 * (1 + 0.1 * mesh)}
    for k in range(1, 17):
        cols[f"force_ext_{k:02d}"] = np.maximum(0, 300 * np.sin(2 * np.pi * F_IN * t + k))
    for k in range(1, 17):
        cols[f"fn_w1_{k:02d}"] = cols[f"force_ext_{k:02d}"] / 2
    return list(cols), np.column_stack(list(cols.values()))


def study_db(path):
    """Study h_sensitivity (fd_step x damping, one diverged and one failed job, two with a
    time series), study laws (a text parameter), study idle (pending jobs only), study bounds
    (r_max x k_max x damping, some values unset: SQL NULL). Returns {(h, C): job id} of
    h_sensitivity."""
    con = empty_db(path)
    jobs, ids = [], {}
    for h in STEPS:
        for c in DAMPINGS:
            jid = job_id(f"h={h},C={c}")
            ids[(h, c)] = jid
            status = "diverged" if (h, c) == (1e-4, 300) else "failed" if (h, c) == (1.0, 200) \
                else "done"
            metrics = {"converged": 1.0, "convergence_time": 0.5, "torque_out_p2p": p2p(h, c),
                       "torque_out_mean": 22.0}
            if status == "diverged":
                metrics.update(converged=0.0, convergence_time=0.12, torque_out_p2p=None)
            if status == "failed":
                metrics = {}
            jobs.append((jid, {"profile.fd_step": h, "contact.damping": c}, status, metrics,
                         case_of(h, c)))
    add_study(con, "h_sensitivity", ["profile.fd_step", "contact.damping"], jobs)
    for seed, key in enumerate([(1e-2, 200), (1e-2, 300)]):
        columns, rows = series(seed)
        con.execute("INSERT INTO timeseries VALUES (?, 10, ?, ?)",
                    (_job_row(con, ids[key]), json.dumps(columns), rows.astype("<f8").tobytes()))
    laws = [(job_id(f"{law},{n}"), {"contact.law": law, "profile.points": n}, "done",
             {"torque_out_mean": 22 + i + n / 4000}, {})
            for i, law in enumerate(["impact", "hunt_crossley", "flores"]) for n in (1000, 4000)]
    add_study(con, "laws", ["contact.law", "profile.points"], laws)
    idle = [(job_id(f"idle{i}"), {"load.torque": 10 * i}, "pending", {}, {}) for i in (1, 2)]
    add_study(con, "idle", ["load.torque"], idle)
    bounds = [(job_id(f"bounds{r},{k},{c}"),  # None is stored as SQL NULL, as cyclo does
               {"stiffness.r_max": r, "stiffness.k_max": k, "contact.damping": c}, "done",
               {"torque_out_p2p": bounds_p2p(r, k, c)}, {})
              for r in R_MAXES for k in K_MAXES for c in DAMPINGS]
    add_study(con, "bounds", ["stiffness.r_max", "stiffness.k_max", "contact.damping"], bounds)
    con.commit()
    con.close()
    return ids


def simulate_dir(path):
    os.makedirs(path, exist_ok=True)
    columns, rows = series(7)
    np.savetxt(os.path.join(path, "timeseries.csv"), rows, delimiter=",", fmt="%.10g",
               header=",".join(columns), comments="")
    with open(os.path.join(path, "metrics.json"), "w") as f:
        json.dump({"metrics": {}, "termination": "completed", "case": case_of(1e-2, 300)}, f)


def profile_points(n, e=0.0028, z_k=16, m=0.7, q=0.006):
    """Eq. 1 at n parametric points with its signed curvature radius (negative = concave)."""
    z_s, r_p = z_k - 1, e * z_k / m

    def xy(t):
        g = np.arctan(np.sin(z_s * t) / (1 / m + np.cos(z_s * t)))
        return (r_p * np.cos(t) + e * np.cos(z_k * t) - q * np.cos(t + g),
                r_p * np.sin(t) + e * np.sin(z_k * t) - q * np.sin(t + g))

    t = 2 * np.pi * np.arange(n) / n
    h = 1e-4
    (x, y), (xp, yp), (xm, ym) = xy(t), xy(t + h), xy(t - h)
    dx, dy = (xp - xm) / (2 * h), (yp - ym) / (2 * h)
    ddx, ddy = (xp - 2 * x + xm) / h ** 2, (yp - 2 * y + ym) / h ** 2
    r_exact = (dx ** 2 + dy ** 2) ** 1.5 / (dx * ddy - dy * ddx)
    return t, x, y, r_exact


def profile_csv(path, n=600, r_max=1.0):
    t, x, y, r_exact = profile_points(n)
    r = np.clip(r_exact, -r_max, r_max)
    s = np.concatenate([[0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    rows = np.column_stack([np.arange(n), t, x, y, s, r, r_exact])
    np.savetxt(path, rows, delimiter=",", fmt="%.12g", header="i,t,x,y,s,R,R_exact",
               comments="")
