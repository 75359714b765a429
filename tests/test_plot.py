#!/usr/bin/python3
"""Tests of tools/plot: every plot kind through the command line on synthetic inputs
(tests/plot_fixtures.py), checking the PNG's header and size; every user error gives exit
code 2 and one line; a few of the computations directly. With a built cyclo
($CYCLO_EXE, else build/release/runner/cyclo) also a real database of a tiny study.

Run from the repository root: /usr/bin/python3 tests/test_plot.py [NAME_SUBSTRING]
Prints 'N passed, N failed' at the end; exit 0 when none failed."""
import os
import shutil
import sqlite3
import struct
import subprocess
import sys
import tempfile
import traceback
from concurrent.futures import ThreadPoolExecutor

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import plot_fixtures as fx  # noqa: E402

ROOT = fx.ROOT
PLOT = os.path.join(ROOT, "tools", "plot")
sys.path.insert(0, os.path.join(ROOT, "tools"))
MAX_BYTES = 300_000
TMP = tempfile.mkdtemp(prefix="cyclo-plot-test-")
DB = os.path.join(TMP, "results.db")
SIM = os.path.join(TMP, "sim")
PROFILE = os.path.join(TMP, "profile.csv")
IDS = {}


class Skip(Exception):
    pass


def setup():
    IDS.update(fx.study_db(DB))
    fx.empty_db(os.path.join(TMP, "empty.db")).close()
    other = sqlite3.connect(os.path.join(TMP, "other.db"))
    other.execute("CREATE TABLE notes (text)")
    other.commit()
    other.close()
    with open(os.path.join(TMP, "text.db"), "w") as f:
        f.write("not a database at all\n" * 20)
    fx.simulate_dir(SIM)
    fx.profile_csv(PROFILE)


def plot(*args):
    return subprocess.run([PLOT, *map(str, args)], capture_output=True, text=True, timeout=120)


def out(name):
    return os.path.join(TMP, name)


def png_size(path):
    with open(path, "rb") as f:
        head = f.read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n", f"{path}: not a PNG"
    assert head[12:16] == b"IHDR", f"{path}: no IHDR chunk first"
    return struct.unpack(">II", head[16:24])


def check_png(args, name, size=(800, 450)):
    path = out(name)
    r = plot(*args, "-o", path)
    assert r.returncode == 0, f"exit {r.returncode}: {r.stderr.strip()}"
    assert "Traceback" not in r.stderr, r.stderr
    assert png_size(path) == size, f"{name}: {png_size(path)} pixels, expected {size}"
    assert os.path.getsize(path) < MAX_BYTES, f"{name}: {os.path.getsize(path)} bytes"


def job(h, c):
    return IDS[(h, c)]


# --- each kind through the command line: (name, args, file, pixel size) --------------------

DB_ARGS = ["--db", DB]
SWEEP = ["sweep", *DB_ARGS, "--study", "h_sensitivity"]
FIGURES = [
    ("sweep_by", SWEEP + ["--x", "profile.fd_step", "--y", "torque_out_p2p", "--by",
                          "contact.damping"], "sweep_by.png"),
    ("sweep_columns_names", SWEEP + ["--x", "profile_fd_step", "--y", "convergence_time",
                                     "--by", "contact_damping", "--no-logx"], "sweep_cols.png"),
    ("sweep_omit_where", SWEEP + ["--x", "profile.fd_step", "--y", "torque_out_p2p",
                                  "--omit-failed", "--where", "contact.damping=300", "--logy"],
     "sweep_where.png"),
    ("sweep_flat", SWEEP + ["--x", "contact.damping", "--y", "torque_out_mean"],
     "sweep_flat.png"),
    ("sweep_text_x", ["sweep", *DB_ARGS, "--study", "laws", "--x", "contact.law", "--y",
                      "torque_out_mean", "--by", "profile.points"], "sweep_text.png"),
    ("heatmap_text_y", ["heatmap", *DB_ARGS, "--study", "laws", "--x", "profile_points", "--y",
                        "contact.law", "--z", "torque_out_mean", "--logz"], "heatmap_text.png"),
    ("heatmap", ["heatmap", *DB_ARGS, "--study", "h_sensitivity", "--x", "profile.fd_step",
                 "--y", "contact.damping", "--z", "torque_out_p2p"], "heatmap.png"),
    ("timeseries_one", ["timeseries", *DB_ARGS, "--job", "JOB1", "--channels",
                        "torque_out"], "ts_one.png"),
    ("timeseries_two_jobs_units", ["timeseries", *DB_ARGS, "--job", "JOB1", "JOB2",
                                   "--channels", "torque_out,penetration_ext_max"], "ts_two.png"),
    ("timeseries_window", ["timeseries", *DB_ARGS, "--job", "JOB1", "--channels",
                           "torque_out,torque_in", "--window", "0.30", "0.32"], "ts_window.png"),
    ("timeseries_window_only_glob", ["timeseries", "--dir", SIM, "--channels", "force_ext_*",
                                     "--window", "0.3", "0.4", "--window-only"], "ts_glob.png"),
    ("timeseries_dir_size", ["timeseries", "--dir", SIM, "--channels", "fn_w1_0?,omega_in",
                             "--size", "6", "4", "--dpi", "120"], "ts_dir.png", (720, 480)),
    ("spectrum_db", ["spectrum", *DB_ARGS, "--job", "JOB1"], "spectrum.png"),
    ("spectrum_dir", ["spectrum", "--dir", SIM, "--logy", "--window", "0.2", "0.5"],
     "spectrum_dir.png"),
    ("profile_signed", ["profile", "--csv", PROFILE], "profile.png"),
    ("profile_log", ["profile", "--csv", PROFILE, "--color", "log", "--exact", "--no-detail"],
     "profile_log.png"),
]


def _figure_args(args):
    jobs = {"JOB1": job(1e-2, 200)[:10], "JOB2": job(1e-2, 300)}
    return [jobs.get(a, a) for a in args]


def test_figures():
    """All figures, four at a time (each run starts a Python with matplotlib)."""
    def one(spec):
        name, args, file, *size = spec
        try:
            check_png(_figure_args(args), file, *size)
            return None
        except AssertionError as e:
            return f"{name}: {e}"
    with ThreadPoolExecutor(4) as pool:
        problems = [p for p in pool.map(one, FIGURES) if p]
    assert not problems, "; ".join(problems)


def test_svg():
    path = out("sweep.svg")
    r = plot(*SWEEP, "--x", "profile.fd_step", "--y", "torque_out_p2p", "-o", path)
    assert r.returncode == 0, r.stderr
    with open(path) as f:
        assert "<svg" in f.read(2000)


# --- user errors: exit 2, one line, no traceback -----------------------------------------

def _ambiguous_prefix():
    ids = sorted(IDS.values())
    for a, b in zip(ids, ids[1:]):
        if a[0] == b[0]:
            return a[0]
    raise AssertionError("no two synthetic job ids share a first digit")


ERRORS = [  # (name, args, a part of the message)
    ("missing_job", ["timeseries", *DB_ARGS, "--job", "0000ffff", "--channels", "t"], "no job"),
    ("ambiguous_job", ["timeseries", *DB_ARGS, "--job", "AMBIGUOUS", "--channels", "t"],
     "ambiguous"),
    ("job_without_series", ["timeseries", *DB_ARGS, "--job", "NOSERIES", "--channels", "t"],
     "no stored time series"),
    ("unknown_channel", ["timeseries", *DB_ARGS, "--job", "JOB1", "--channels", "torque_ou"],
     "available: t, phi_in"),
    ("unknown_channel_dir", ["spectrum", "--dir", SIM, "--channel", "nope"], "force_ext_01..16"),
    ("unknown_study", [*SWEEP[:3], "--study", "nope", "--x", "a", "--y", "b"], "studies: "),
    ("unknown_parameter", SWEEP + ["--x", "profile.points", "--y", "torque_out_p2p"],
     "not a swept parameter"),
    ("unknown_metric", SWEEP + ["--x", "profile.fd_step", "--y", "torque_p2p"], "unknown metric"),
    ("unknown_where", SWEEP + ["--x", "profile.fd_step", "--y", "torque_out_p2p", "--where",
                               "contact.damping=250"], "values: 200, 300"),
    ("empty_db", ["sweep", "--db", out("empty.db"), "--study", "s", "--x", "a", "--y", "b"],
     "no study"),
    ("no_finished_jobs", ["heatmap", *DB_ARGS, "--study", "idle", "--x", "load.torque", "--y",
                          "load.torque", "--z", "converged"], "no finished jobs"),
    ("missing_db", ["sweep", "--db", out("absent.db"), "--study", "s", "--x", "a", "--y", "b"],
     "no such"),
    ("missing_csv", ["profile", "--csv", out("absent.csv")], "no such"),
    ("missing_dir", ["timeseries", "--dir", out("absent"), "--channels", "t"], "no such"),
    ("text_file_db", ["sweep", "--db", out("text.db"), "--study", "s", "--x", "a", "--y", "b"],
     "not a SQLite database"),
    ("other_sqlite_db", ["sweep", "--db", out("other.db"), "--study", "s", "--x", "a", "--y",
                         "b"], "not a cyclo results database"),
    ("csv_not_profile", ["profile", "--csv", os.path.join(SIM, "timeseries.csv")],
     "not a `cyclo profile` CSV"),
    ("window_outside", ["timeseries", "--dir", SIM, "--channels", "t", "--window", "2", "3"],
     "outside the recorded time"),
    ("window_only_alone", ["timeseries", "--dir", SIM, "--channels", "t", "--window-only"],
     "needs --window"),
    ("job_without_db", ["spectrum", "--job", "abc"], "--job needs --db"),
]


def _error_args(args):
    named = {"JOB1": job(1e-2, 200)[:12], "AMBIGUOUS": _ambiguous_prefix(),
             "NOSERIES": job(1e-3, 200)[:12]}
    return [named.get(a, a) for a in args]


def check_error(args, expect, output="e.png"):
    r = plot(*_error_args(args), "-o", out(output))
    message = r.stderr.strip()
    assert r.returncode == 2, f"exit {r.returncode}, stderr: {message}"
    assert "Traceback" not in r.stderr, message
    assert "\n" not in message, f"more than one line: {message}"
    assert message.startswith("plot: error: "), message
    assert expect in message, f"'{expect}' not in: {message}"


def test_bad_extension():
    check_error(["profile", "--csv", PROFILE], ".png or .svg", output="e.pdf")


def _error_test(name, args, expect):
    def run():
        check_error(args, expect)
    run.__name__ = f"test_error_{name}"
    return run


# --- the computations --------------------------------------------------------------------

def test_spectrum_finds_mesh_frequency():
    from plot_lib.series_plots import amplitude_spectrum
    columns, rows = fx.series(3)
    t, y = rows[:, 0], rows[:, columns.index("torque_out")]
    sel = t >= 0.25
    f, amp = amplitude_spectrum(t[sel], y[sel])
    peak = f[np.argmax(amp)]
    assert abs(peak - 16 * fx.F_IN) < 2 * (f[1] - f[0]), peak
    assert abs(amp.max() - fx.MESH_AMPLITUDE) < 0.15 * fx.MESH_AMPLITUDE, amp.max()


def test_decimate_keeps_peaks():
    from plot_lib.draw import decimate
    t = np.linspace(0, 1, 100_001)
    y = np.sin(40 * t)
    y[12_345], y[67_890] = 50, -50
    td, yd = decimate(t, y, buckets=500)
    assert len(td) <= 1003 and yd.max() == 50 and yd.min() == -50
    assert np.all(np.diff(td) > 0)


def test_sleeves_touch_the_profile():
    from plot_lib.profile_plot import sleeve_centres
    _, x, y, _ = fx.profile_points(200_000)
    for cx, cy in zip(*sleeve_centres(0.0028, 0.064, 16)):
        gap = np.min(np.hypot(x - cx, y - cy)) - 0.006
        assert abs(gap) < 1e-8, gap


def test_compress_names():
    from plot_lib.labels import compress_names
    names = ["t", "force_ext_01", "force_ext_02", "force_ext_03", "fn_w1_i1", "fn_w1_i2", "x_5"]
    assert compress_names(names) == ["t", "force_ext_01..03", "fn_w1_i1..i2", "x_5"]


def test_labels():
    from plot_lib.labels import axis_label, channel_label
    assert channel_label("torque_out").full() == "Output torque [N m]"
    assert channel_label("penetration_w2_i3").full() == \
        "Penetration, wheel 2, internal sleeve 3 [m]"
    assert axis_label(["torque_out", "torque_in"]) == "Torque [N m]"
    assert axis_label(["force_ext_01", "force_ext_02"]) == "Force [N]"


def test_schema_is_read_from_the_source():
    sql = fx.schema_sql()
    for table in ("studies", "jobs", "provenance", "study_jobs", "parameters", "metrics",
                  "timeseries"):
        assert f"CREATE TABLE {table} " in sql, table
    con = sqlite3.connect(DB)
    rows = con.execute('SELECT idx, profile_fd_step, torque_out_p2p FROM "v_h_sensitivity" '
                       "WHERE status = 'done' ORDER BY idx LIMIT 1").fetchall()
    assert rows and abs(rows[0][2] - fx.p2p(rows[0][1], 200)) < 1e-12, rows


# --- a real database, when cyclo is built --------------------------------------------------

def _cyclo():
    exe = os.environ.get("CYCLO_EXE") or os.path.join(ROOT, "build/release/runner/cyclo")
    if not os.access(exe, os.X_OK):
        raise Skip(f"no cyclo binary at {exe}")
    return exe


def test_real_database():
    exe = _cyclo()
    study = os.path.join(TMP, "tiny.yaml")
    with open(study, "w") as f:
        f.write(f"study: tiny\ndescription: tools/plot test\n"
                f"case: {os.path.join(ROOT, 'studies/cases/paper.yaml')}\n"
                "set: {solver.t_end: 0.01, profile.points: 400, metrics.window: [0.005, 0.01]}\n"
                "sweep:\n  - grid: {contact.damping: [200, 300],\n"
                "            profile.fd_step: [1.0e-3, 1.0e-2]}\n"
                "timeseries: {every: 10, channels: [torque_out, torque_in, omega_in]}\n")
    db = out("real.db")
    r = subprocess.run([exe, "run", study, "--db", db, "-j", "2"], capture_output=True,
                       text=True, timeout=600)
    if r.returncode != 0:
        raise Skip(f"cyclo run failed ({r.returncode}): {r.stderr.strip()[-200:]}")
    first = sqlite3.connect(db).execute("SELECT job FROM timeseries LIMIT 1").fetchone()
    assert first, "the tiny study stored no time series"
    check_png(["sweep", "--db", db, "--study", "tiny", "--x", "profile.fd_step", "--y",
               "torque_out_p2p", "--by", "contact.damping"], "real_sweep.png")
    check_png(["timeseries", "--db", db, "--job", first[0][:12], "--channels",
               "torque_out,torque_in"], "real_ts.png")
    check_png(["heatmap", "--db", db, "--study", "tiny", "--x", "profile.fd_step", "--y",
               "contact.damping", "--z", "torque_in_mean"], "real_heatmap.png")
    check_png(["spectrum", "--db", db, "--job", first[0][:12]], "real_spectrum.png")


def test_real_simulate_and_profile():
    exe = _cyclo()
    case = os.path.join(ROOT, "studies/cases/paper.yaml")
    sim = out("real_sim")
    r = subprocess.run([exe, "simulate", case, "--set", "solver.t_end=0.01", "--set",
                        "profile.points=400", "--set", "metrics.window=[0.005, 0.01]", "-q",
                        "-o", sim], capture_output=True, text=True, timeout=600)
    if r.returncode != 0:
        raise Skip(f"cyclo simulate failed ({r.returncode}): {r.stderr.strip()[-200:]}")
    check_png(["timeseries", "--dir", sim, "--channels", "stiffness_w1_??,penetration_ext_max",
               "--window", "0.004", "0.006"], "real_sim.png")
    check_png(["spectrum", "--dir", sim], "real_sim_spectrum.png")
    csv = out("real_profile.csv")
    r = subprocess.run([exe, "profile", case, "--set", "profile.points=600", "-o", csv],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    check_png(["profile", "--csv", csv], "real_profile.png")


# --- runner ------------------------------------------------------------------------------

def all_tests():
    tests = [v for k, v in globals().items() if k.startswith("test_") and callable(v)]
    return tests + [_error_test(*e) for e in ERRORS]


def main():
    only = sys.argv[1] if len(sys.argv) > 1 else ""
    setup()
    passed = failed = skipped = 0
    for fn in all_tests():
        if only not in fn.__name__:
            continue
        try:
            fn()
            passed += 1
            print(f"ok    {fn.__name__}")
        except Skip as s:
            skipped += 1
            print(f"skip  {fn.__name__}: {s}")
        except Exception:
            failed += 1
            print(f"FAIL  {fn.__name__}\n{traceback.format_exc()}")
    if failed:
        print(f"(the files are in {TMP})")
    else:
        shutil.rmtree(TMP, ignore_errors=True)
    print(f"{passed} passed, {failed} failed" + (f" ({skipped} skipped)" if skipped else ""))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
