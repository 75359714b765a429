#!/usr/bin/python3
"""Tests of tools/plot: every plot kind through the command line on synthetic inputs
(tests/plot_fixtures.py), checking the PNG's header and size; the options' effects on the
drawn data (in process, the figure kept) and on the PNG's pixels; every user error gives
exit code 2 and one line; a few of the computations directly. With a built cyclo
($CYCLO_EXE, else build/release/runner/cyclo) also a real database of a tiny study.

Run from the repository root: /usr/bin/python3 tests/test_plot.py [NAME_SUBSTRING]
Prints 'N passed, N failed' at the end; exit 0 when none failed."""
import contextlib
import io
import json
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
PROFILE_BOUNDED = os.path.join(TMP, "profile_bounded.csv")  # R cut off at 0.02 m
PROFILE_NO_S = os.path.join(TMP, "profile_no_s.csv")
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
    fx.profile_csv(PROFILE_BOUNDED, r_max=0.02)
    with open(PROFILE) as f, open(PROFILE_NO_S, "w") as g:
        for line in f:
            g.write(",".join(v for i, v in enumerate(line.split(",")) if i != 4))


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
    ("not_a_boundary_study", ["boundary", *DB_ARGS, "--study", "h_sensitivity", "--x",
                              "contact.damping"], "not a boundary study"),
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
    ("labels_count_runs", ["timeseries", *DB_ARGS, "--job", "JOB1", "JOB2", "--channels",
                           "torque_out", "--labels", "a,b,c"],
     "--labels a,b,c: 3 names given, 2 expected (one per run)"),
    ("labels_count_lines", SWEEP + ["--x", "profile.fd_step", "--y", "torque_out_p2p", "--by",
                                    "contact.damping", "--labels", "one"],
     "--labels one: 1 names given, 2 expected (one per line)"),
    ("labels_count_two_by", ["sweep", *DB_ARGS, "--study", "bounds", "--x", "stiffness.r_max",
                             "--y", "torque_out_p2p", "--by", "stiffness.k_max,contact.damping",
                             "--labels", "a,b"], "2 names given, 4 expected"),
    ("labels_empty", SWEEP + ["--x", "profile.fd_step", "--y", "torque_out_p2p", "--by",
                              "contact.damping", "--labels", "a,"], "an empty name"),
    ("ylim_order", ["timeseries", "--dir", SIM, "--channels", "torque_out", "--ylim", "3,1"],
     "--ylim 3,1: expected LO,HI with LO < HI"),
    ("ylim_text", SWEEP + ["--x", "profile.fd_step", "--y", "torque_out_p2p", "--ylim", "a,b"],
     "--ylim a,b: expected LO,HI (two numbers"),
    ("ylim_one_number", ["spectrum", "--dir", SIM, "--ylim", "1"], "--ylim 1: expected LO,HI"),
    ("ylim_log", ["spectrum", "--dir", SIM, "--logy", "--ylim", "-1,2"],
     "--ylim -1,2: the axis is logarithmic, expected LO > 0"),
    ("ylim_two_units", ["timeseries", "--dir", SIM, "--channels", "torque_out,omega_in",
                        "--ylim", "0,1"], "2 units (one panel each)"),
    ("xlim_text_x", ["sweep", *DB_ARGS, "--study", "laws", "--x", "contact.law", "--y",
                     "torque_out_mean", "--xlim", "0,1"], "--xlim 0,1: contact.law is not numeric"),
    ("xlim_nan", ["spectrum", "--dir", SIM, "--xlim", "0,nan"], "both finite"),
    ("xlim_and_fmax", ["spectrum", "--dir", SIM, "--xlim", "0,100", "--fmax", "200"],
     "expected one of them"),
    ("xlim_empty_range", ["spectrum", "--dir", SIM, "--xlim", "100,100.5"],
     "fewer than 2 frequencies"),
    ("by_three_keys", ["sweep", *DB_ARGS, "--study", "bounds", "--x", "stiffness.r_max", "--y",
                       "torque_out_p2p", "--by", "a,b,c"], "expected one or two swept keys"),
    ("by_same_twice", ["sweep", *DB_ARGS, "--study", "bounds", "--x", "stiffness.r_max", "--y",
                       "torque_out_p2p", "--by", "contact.damping,contact_damping"],
     "two different keys"),
    ("by_unknown_second", ["sweep", *DB_ARGS, "--study", "bounds", "--x", "stiffness.r_max",
                           "--y", "torque_out_p2p", "--by", "contact.damping,nope"],
     "--by nope: not a swept parameter"),
    ("radius_without_s", ["profile", "--csv", PROFILE_NO_S, "--radius"],
     "--radius needs the arc length column s"),
    ("radius_bad_r_max", ["profile", "--csv", PROFILE, "--radius", "--r-max", "0"],
     "--r-max 0: expected a positive radius"),
]


def _error_args(args):
    named = {"JOB1": job(1e-2, 200)[:12], "JOB2": job(1e-2, 300)[:12],
             "AMBIGUOUS": _ambiguous_prefix(),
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


# --- options: the data drawn (in process, the figure kept) and the PNG's pixels ----------

def drawn(*args):
    """Runs tools/plot in this process and returns the figure it saved (the PNG is written
    too: args end with -o FILE)."""
    from plot_lib import cli, draw
    figs, save = [], draw.save

    def keep(fig, a):
        figs.append(fig)
        save(fig, a)
    draw.save, err = keep, io.StringIO()
    try:
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
            code = cli.main([str(a) for a in args])
    finally:
        draw.save = save
    assert code == 0 and figs, f"exit {code}: {err.getvalue().strip()}"
    return figs[0]


def pixels(path):
    """The PNG as an integer RGB array (rows from the top)."""
    import matplotlib.image
    return (matplotlib.image.imread(path)[..., :3] * 255).round().astype(int)


def near(img, color, tol=12):
    """Mask of the pixels within tol (per channel, 0-255) of a matplotlib colour."""
    from matplotlib.colors import to_rgb
    return (np.abs(img - np.array(to_rgb(color)) * 255) <= tol).all(axis=-1)


def pixel_of(fig, ax, x, y):
    """(column, row) of the data point (x, y) in the saved PNG."""
    px, py = ax.transData.transform((x, y))
    return px, fig.bbox.height - py


def inside(fig, ax, mask):
    """The part of a pixel mask within the axes' box (legends outside it excluded)."""
    box = ax.get_window_extent()
    top, bottom = int(fig.bbox.height - box.y1) + 2, int(fig.bbox.height - box.y0) - 2
    left, right = int(box.x0) + 2, int(box.x1) - 2
    part = np.zeros_like(mask)
    part[top:bottom, left:right] = mask[top:bottom, left:right]
    return part


def radius_axes(fig):
    return next(ax for ax in fig.axes if ax.get_xlabel() == "Arc length s [mm]")


def legend_texts(ax):
    return [t.get_text() for t in ax.get_legend().get_texts()]


def test_labels_timeseries():
    """--labels names the runs: the legend shows them (one run too), not the swept values."""
    jobs = [job(1e-2, 200)[:10], job(1e-2, 300)[:10]]
    fig = drawn("timeseries", *DB_ARGS, "--job", *jobs, "--channels", "torque_out",
                "--labels", "uniform, parametric", "-o", out("labels_ts.png"))
    assert legend_texts(fig.axes[0]) == ["uniform", "parametric"], legend_texts(fig.axes[0])
    auto = drawn("timeseries", *DB_ARGS, "--job", *jobs, "--channels", "torque_out",
                 "-o", out("labels_ts_auto.png"))
    assert legend_texts(auto.axes[0]) == ["C = 200 N s/m", "C = 300 N s/m"]
    one = drawn("timeseries", "--dir", SIM, "--channels", "torque_out,torque_in", "--labels",
                "mine", "-o", out("labels_ts_one.png"))
    assert legend_texts(one.axes[0]) == ["mine: Output torque", "mine: Input torque"]


def test_labels_sweep():
    """--labels names the lines of --by in legend order (sorted by value); the diverged and
    failed entries stay."""
    path = out("labels_sweep.png")
    fig = drawn(*SWEEP, "--x", "profile.fd_step", "--y", "torque_out_p2p", "--by",
                "contact.damping", "--labels", "soft,hard", "-o", path)
    ax = fig.axes[0]
    texts = legend_texts(ax)
    assert texts[:2] == ["soft", "hard"] and len(texts) == 4, texts
    assert texts[2].startswith("diverged") and texts[3].startswith("failed"), texts
    soft = next(ln for ln in ax.get_lines() if ln.get_label() == "soft")
    assert list(soft.get_xdata()) == fx.STEPS[:-1], soft.get_xdata()  # C = 200, h = 1 failed
    assert np.allclose(soft.get_ydata(), [fx.p2p(h, 200) for h in fx.STEPS[:-1]])
    assert ax.get_legend().get_title().get_text() == ""  # the key's name would mislead
    png_size(path)


def test_ylim_timeseries():
    """--ylim sets the value range: a range above the data leaves no line pixel in the PNG."""
    counts = {}
    for name, lim in (("in", "-10,40"), ("above", "30,40")):
        path = out(f"ylim_{name}.png")
        fig = drawn("timeseries", "--dir", SIM, "--channels", "torque_out", "--ylim", lim,
                    "-o", path)
        ax = fig.axes[0]
        assert ax.get_ylim() == tuple(float(v) for v in lim.split(",")), ax.get_ylim()
        counts[name] = inside(fig, ax, near(pixels(path), "C0", tol=40)).sum()
    assert counts["in"] > 2000 and counts["above"] == 0, counts


def test_limits_sweep_spectrum():
    """--xlim/--ylim on a sweep (numeric x) and a spectrum: the axes get exactly them, the
    spectrum's curve spans the --xlim range, harmonics outside it are not marked."""
    fig = drawn(*SWEEP, "--x", "profile.fd_step", "--y", "torque_out_p2p", "--xlim", "1e-3,0.5",
                "--ylim", "0,5", "-o", out("lim_sweep.png"))
    assert fig.axes[0].get_xlim() == (1e-3, 0.5) and fig.axes[0].get_ylim() == (0, 5)
    fig = drawn("spectrum", "--dir", SIM, "--xlim", "200,700", "--ylim", "0,2",
                "-o", out("lim_spectrum.png"))
    ax = fig.axes[0]
    assert ax.get_xlim() == (200, 700) and ax.get_ylim() == (0, 2)
    f = ax.get_lines()[0].get_xdata()
    step = f[1] - f[0]
    assert 200 <= f.min() < 200 + step and 700 - step < f.max() <= 700, (f.min(), f.max())
    marked = sorted(round(ln.get_xdata()[0], 3) for ln in ax.get_lines()[1:]
                    if ln.get_color() == "C3")
    assert marked == [round(k * 16 * fx.F_IN, 3) for k in (2, 3, 4, 5)], marked


def test_null_parameter_is_none():
    """An unset optional key (SQL NULL) is the value 'none': a legend entry of --by, a
    category of x (after the numbers), a heatmap row; --where KEY=none picks it."""
    con = sqlite3.connect(DB)
    assert con.execute("SELECT count(*) FROM v_bounds WHERE stiffness_k_max IS NULL"
                       ).fetchone() == (6,)
    con.close()
    study = ["--db", DB, "--study", "bounds"]
    fig = drawn("sweep", *study, "--x", "stiffness.k_max", "--by", "stiffness.r_max", "--y",
                "torque_out_p2p", "--where", "contact.damping=200", "-o", out("none_sweep.png"))
    ax = fig.axes[0]
    assert legend_texts(ax) == ["R_max = 0.1 m", "R_max = 1 m", "R_max = none"], \
        legend_texts(ax)
    assert [t.get_text() for t in ax.get_xticklabels()] == ["5e+10", "none"]
    none_line = next(ln for ln in ax.get_lines() if ln.get_label() == "R_max = none")
    assert list(none_line.get_xdata()) == [0, 1]
    assert np.allclose(none_line.get_ydata(),
                       [fx.bounds_p2p(None, k, 200) for k in reversed(fx.K_MAXES)])
    path = out("none_heatmap.png")
    fig = drawn("heatmap", *study, "--x", "stiffness.r_max", "--y", "stiffness.k_max", "--z",
                "torque_out_p2p", "--where", "contact.damping=300", "-o", path)
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["0.1", "1", "none"]
    assert [t.get_text() for t in ax.get_yticklabels()] == ["5e+10", "none"]
    grid = ax.collections[0].get_array()
    want = [[fx.bounds_p2p(r, k, 300) for r in fx.R_MAXES] for k in reversed(fx.K_MAXES)]
    assert not np.ma.is_masked(grid) and np.allclose(grid.reshape(2, 3), want), grid
    assert not inside(fig, ax, near(pixels(path), "0.85", tol=3)).any()  # no grey "no value"
    fig = drawn("sweep", *study, "--x", "contact.damping", "--y", "torque_out_p2p", "--where",
                "stiffness.k_max=none", "--where", "stiffness.r_max=none",
                "-o", out("none_where.png"))
    assert np.allclose(fig.axes[0].get_lines()[0].get_ydata(),
                       [fx.bounds_p2p(None, None, c) for c in fx.DAMPINGS])


def test_sweep_by_two_keys():
    """--by KEY1,KEY2: one line per combination, labelled 'a = .., b = ..', each with its
    own colour in the PNG."""
    path = out("by_two.png")
    fig = drawn("sweep", "--db", DB, "--study", "bounds", "--x", "stiffness.r_max", "--y",
                "torque_out_p2p", "--by", "stiffness.k_max,contact_damping", "-o", path)
    ax = fig.axes[0]
    want = [(k, c) for k in (fx.K_MAXES[1], None) for c in fx.DAMPINGS]
    labels = [f"K_max = {'none' if k is None else '5e+10 N/m$^{1.5}$'}, C = {c} N s/m"
              for k, c in want]
    assert legend_texts(ax) == labels, legend_texts(ax)
    for line, (k, c) in zip(ax.get_lines(), want):
        assert np.allclose(line.get_ydata(), [fx.bounds_p2p(r, k, c) for r in fx.R_MAXES])
    png = pixels(path)
    for color in ("C0", "C1", "C2", "C3"):
        assert inside(fig, ax, near(png, color, tol=30)).sum() > 200, color


def test_spectrum_point_passing():
    """The point-passing frequency N f_in / z_s (N from the run's case) is a labelled green
    line at its place in the PNG, beside the mesh harmonics; above the range it is left out."""
    f_p = fx.POINTS * fx.F_IN / 15
    for source in (["--dir", SIM], [*DB_ARGS, "--job", job(1e-2, 300)[:10]]):
        path = out("point_passing.png")
        fig = drawn("spectrum", *source, "-o", path)
        ax = fig.axes[0]
        texts = legend_texts(ax)
        assert len(texts) == 2 and texts[0].startswith("mesh frequency"), texts
        assert texts[1] == "point passing $N f_{in} / z_s$ = 1000 x 8.333 / 15 Hz = " \
            f"{f_p:.4g} Hz", texts
        green = inside(fig, ax, near(pixels(path), "C2", tol=30))
        columns = np.flatnonzero(green.sum(axis=0) > 50)
        col, _ = pixel_of(fig, ax, f_p, 0)
        assert len(columns) and np.all(np.abs(columns - col) <= 2), (columns, col)
    path = out("point_passing_above.png")
    fig = drawn("spectrum", "--dir", SIM, "--fmax", "500", "-o", path)
    assert not any(t.startswith("point passing") for t in legend_texts(fig.axes[0]))
    assert not inside(fig, fig.axes[0], near(pixels(path), "C2", tol=30)).any()


def test_spectrum_several_runs():
    """Several runs: one curve each in its own colour, named by --labels, each the run's own
    spectrum; a discretized run's point-passing line in its colour and named; none for a
    run of contact.search: exact (no points pass)."""
    exact = out("sim_exact")
    shutil.copytree(SIM, exact, dirs_exist_ok=True)
    meta_path = os.path.join(exact, "metrics.json")
    with open(meta_path) as f:
        meta = json.load(f)
    meta["case"]["contact"]["search"] = "exact"
    with open(meta_path, "w") as f:
        json.dump(meta, f)
    single = drawn("spectrum", "--dir", SIM, "--fmax", "1000", "-o", out("spectrum_one.png"))
    fig = drawn("spectrum", "--dir", SIM, exact, "--labels", "discretized,exact", "--fmax",
                "1000", "-o", out("spectrum_two.png"))
    ax = fig.axes[0]
    curves = [ln for ln in ax.get_lines() if ln.get_label() in ("discretized", "exact")]
    assert [c.get_label() for c in curves] == ["discretized", "exact"]
    assert curves[0].get_color() != curves[1].get_color()
    assert np.allclose(curves[0].get_ydata(), single.axes[0].get_lines()[0].get_ydata())
    f_p = fx.POINTS * fx.F_IN / 15
    passing = [t for t in legend_texts(ax) if "point passing" in t]
    assert passing == ["discretized: point passing $N f_{in} / z_s$ = 1000 x 8.333 / 15 Hz = "
                       f"{f_p:.4g} Hz"], passing
    line = next(ln for ln in ax.get_lines() if ln.get_label().startswith("discretized: point"))
    assert line.get_color() == curves[0].get_color()
    alone = drawn("spectrum", "--dir", exact, "--fmax", "1000", "-o", out("spectrum_exact.png"))
    assert not any("point passing" in t for t in legend_texts(alone.axes[0]))


def test_profile_radius_panel():
    """--radius: a panel of |R| against s below the profile, on a log axis; its dots are red
    where R < 0 (concave) and blue where convex; the bound as a dashed line, found in the
    CSV (R cut at 0.02 m) or given by --r-max, none when no point is bounded."""
    path = out("radius.png")
    fig = drawn("profile", "--csv", PROFILE_BOUNDED, "--radius", "--no-detail", "-o", path)
    assert png_size(path) == (800, 750)
    ax = radius_axes(fig)
    assert ax.get_yscale() == "log" and ax.get_ylabel() == "|R| [m]"
    assert ax.get_window_extent().y1 < min(a.get_window_extent().y0 for a in fig.axes
                                           if a.get_xlabel() == "x [mm]")  # below the profile
    data = np.loadtxt(PROFILE_BOUNDED, delimiter=",", skiprows=1)
    s, r = data[:, 4] * 1e3, data[:, 5]
    png = pixels(path)
    red, blue = inside(fig, ax, near(png, "tab:red")), inside(fig, ax, near(png, "tab:blue"))
    assert red.sum() > 200 and blue.sum() > 200, (red.sum(), blue.sum())
    to_col = np.array([pixel_of(fig, ax, v, 0.01)[0] for v in s])
    for mask, sign, name in ((red, -1, "red"), (blue, 1, "blue")):
        cols = np.flatnonzero(mask.any(axis=0))  # each within 2 px of a point of that sign
        apart = np.abs(to_col[np.sign(r) == sign][None, :] - cols[:, None]).min(axis=1)
        assert (apart <= 2).all(), f"{name} at columns {cols[apart > 2]}, far from such points"
        assert len(cols) > 0.3 * len(set(to_col[np.sign(r) == sign].astype(int))), name
    bound = [ln for ln in ax.get_lines() if ln.get_linestyle() == "--"]
    assert len(bound) == 1 and list(bound[0].get_ydata()) == [0.02, 0.02]
    _, row = pixel_of(fig, ax, s.mean(), 0.02)
    grey = inside(fig, ax, near(png, "0.3", tol=20))[int(row) - 1:int(row) + 2]
    assert grey.sum() > 150, grey.sum()
    fig = drawn("profile", "--csv", PROFILE, "--radius", "-o", out("radius_detail.png"))
    assert not [ln for ln in radius_axes(fig).get_lines() if ln.get_linestyle() == "--"]
    fig = drawn("profile", "--csv", PROFILE, "--radius", "--r-max", "1", "-o", out("radius1.png"))
    bound = [ln for ln in radius_axes(fig).get_lines() if ln.get_linestyle() == "--"]
    assert len(bound) == 1 and list(bound[0].get_ydata()) == [1, 1]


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
    for table in ("studies", "jobs", "provenance", "study_jobs", "metric_definitions",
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


# What cyclo reads from its environment, left out of its runs here so that the caller's
# never changes an outcome (tests/command.h does the same for the C++ tests).
CYCLO_ENVIRONMENT = ("CYCLO_LOG", "OMP_NUM_THREADS", "OMP_THREAD_LIMIT", "OMP_DYNAMIC",
                     "OMP_MAX_ACTIVE_LEVELS")


def run_cyclo(*args, timeout):
    env = {k: v for k, v in os.environ.items() if k not in CYCLO_ENVIRONMENT}
    return subprocess.run([_cyclo(), *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, env=env)


def test_real_database():
    study = os.path.join(TMP, "tiny.yaml")
    with open(study, "w") as f:
        f.write(f"study: tiny\ndescription: tools/plot test\n"
                f"case: {os.path.join(ROOT, 'studies/cases/paper.yaml')}\n"
                "set: {solver.t_end: 0.01, profile.points: 400, metrics.window: [0.005, 0.01]}\n"
                "sweep:\n  - grid: {contact.damping: [200, 300],\n"
                "            profile.fd_step: [1.0e-3, 1.0e-2]}\n"
                "timeseries: {every: 10, channels: [torque_out, torque_in, omega_in]}\n")
    db = out("real.db")
    r = run_cyclo("run", study, "--db", db, "-j", "2", timeout=600)
    if r.returncode != 0:
        raise Skip(f"cyclo run failed ({r.returncode}): {r.stderr.strip()[-200:]}")
    first = sqlite3.connect(db).execute("SELECT j.hash FROM timeseries t JOIN jobs j ON "
                                        "j.id = t.job LIMIT 1").fetchone()
    assert first, "the tiny study stored no time series"
    check_png(["sweep", "--db", db, "--study", "tiny", "--x", "profile.fd_step", "--y",
               "torque_out_p2p", "--by", "contact.damping"], "real_sweep.png")
    check_png(["timeseries", "--db", db, "--job", first[0][:12], "--channels",
               "torque_out,torque_in"], "real_ts.png")
    check_png(["heatmap", "--db", db, "--study", "tiny", "--x", "profile.fd_step", "--y",
               "contact.damping", "--z", "torque_in_mean"], "real_heatmap.png")
    check_png(["spectrum", "--db", db, "--job", first[0][:12]], "real_spectrum.png")
    _check_point_passing(drawn("spectrum", "--db", db, "--job", first[0][:12], "-o",
                               out("real_spectrum_fp.png")), 400)


def test_real_boundary_study():
    """The bars are the brackets of b_<study>, one per design point at its damping."""
    study = os.path.join(TMP, "edge.yaml")
    with open(study, "w") as f:
        f.write(f"study: edge\ncase: {os.path.join(ROOT, 'studies/cases/paper.yaml')}\n"
                "set: {solver.t_end: 0.01, profile.points: 400, metrics.window: [0, 0.01]}\n"
                "sweep:\n  - grid: {contact.damping: [200, 300, 600]}\n"
                "  - boundary: {key: failure.penetration, range: [1.0e-7, 1.0e-4], scale: log,\n"
                "               criterion: converged, tol: 0.05}\n")
    db = out("edge.db")
    r = run_cyclo("run", study, "--db", db, "-j", "2", timeout=600)
    if r.returncode != 0:
        raise Skip(f"cyclo run failed ({r.returncode}): {r.stderr.strip()[-200:]}")
    rows = sqlite3.connect(db).execute(
        "SELECT contact_damping, low, high FROM b_edge WHERE outcome = 'found' "
        "ORDER BY contact_damping").fetchall()
    assert len(rows) == 3, rows
    check_png(["boundary", "--db", db, "--study", "edge", "--x", "contact.damping"],
              "real_boundary.png")
    fig = drawn("boundary", "--db", db, "--study", "edge", "--x", "contact_damping", "-o",
                out("real_boundary.png"))
    from matplotlib.collections import LineCollection
    bars = [c for c in fig.axes[0].collections if isinstance(c, LineCollection)]
    drawn_rows = sorted((s[0][0], min(s[0][1], s[1][1]), max(s[0][1], s[1][1]))
                        for c in bars[:1] for s in c.get_segments())
    assert np.allclose(drawn_rows, rows, rtol=1e-12, atol=0), (drawn_rows, rows)
    assert fig.axes[0].get_yscale() == "linear"  # the brackets span less than 1.5 decades


def test_real_ensemble_sweep():
    """A study with members: the sweep draws each design point's mean over its members with
    the band mean +- ci95 and, with --whiskers, the members' min and max, all as the
    members' own values give them (numpy here, from v_<study>)."""
    study = os.path.join(TMP, "ens.yaml")
    with open(study, "w") as f:
        f.write(f"study: ens\ncase: {os.path.join(ROOT, 'studies/cases/paper.yaml')}\n"
                "set: {solver.t_end: 0.01, profile.points: 400, metrics.window: [0.005, 0.01]}\n"
                "sweep:\n  - grid: {contact.damping: [200, 300]}\nensemble: {members: 3}\n")
    db = out("ens.db")
    r = run_cyclo("run", study, "--db", db, "-j", "2", timeout=600)
    if r.returncode != 0:
        raise Skip(f"cyclo run failed ({r.returncode}): {r.stderr.strip()[-200:]}")
    rows = sqlite3.connect(db).execute(
        "SELECT contact_damping, torque_out_p2p FROM v_ens WHERE status = 'done'").fetchall()
    members = {c: np.array([v for d, v in rows if d == c]) for c in (200, 300)}
    assert all(len(x) == 3 for x in members.values()), members
    t975 = 4.302652729749464  # Student's t, 97.5%, 2 degrees of freedom
    fig = drawn("sweep", "--db", db, "--study", "ens", "--x", "contact.damping", "--y",
                "torque_out_p2p", "--whiskers", "-o", out("ens_sweep.png"))
    ax = fig.axes[0]
    line = [ln for ln in ax.get_lines() if ln.get_marker() == "o"]  # not the caps
    assert len(line) == 1, "one line of the means"
    assert list(line[0].get_xdata()) == [200, 300]
    assert np.allclose(line[0].get_ydata(), [members[c].mean() for c in (200, 300)],
                       rtol=1e-12, atol=0)
    band = ax.collections[0].get_paths()[0].vertices
    for c, x in members.items():
        ci = t975 * x.std(ddof=1) / np.sqrt(3)
        ys = band[np.isclose(band[:, 0], c), 1]
        assert np.isclose(ys.min(), x.mean() - ci) and np.isclose(ys.max(), x.mean() + ci), \
            (c, ys, x)
    whiskers = [seg for coll in ax.collections[1:] for seg in coll.get_segments()
                if len(seg) == 2 and seg[0][0] == seg[1][0]]
    for c, x in members.items():
        ends = [sorted((seg[0][1], seg[1][1])) for seg in whiskers if seg[0][0] == c]
        assert any(np.allclose(e, [x.min(), x.max()]) for e in ends), (c, ends, x)
    check_png(["sweep", "--db", db, "--study", "ens", "--x", "contact.damping", "--y",
               "efficiency"], "ens_sweep_plain.png")


def _check_point_passing(fig, points):
    """The point-passing line of a real run: N f_in / 15, f_in from the drawn mesh line."""
    lines = fig.axes[0].get_lines()
    mesh = next(ln for ln in lines if ln.get_label().startswith("mesh")).get_xdata()[0]
    f_p = [ln.get_xdata()[0] for ln in lines if ln.get_label().startswith("point passing")]
    assert len(f_p) == 1 and np.isclose(f_p[0], points * mesh / 16 / 15), (f_p, mesh)


def test_real_simulate_and_profile():
    case = os.path.join(ROOT, "studies/cases/paper.yaml")
    sim = out("real_sim")
    r = run_cyclo("simulate", case, "--set", "solver.t_end=0.01", "--set", "profile.points=400",
                  "--set", "metrics.window=[0.005, 0.01]", "-q", "-o", sim, timeout=600)
    if r.returncode != 0:
        raise Skip(f"cyclo simulate failed ({r.returncode}): {r.stderr.strip()[-200:]}")
    check_png(["timeseries", "--dir", sim, "--channels", "stiffness_w1_??,penetration_ext_max",
               "--window", "0.004", "0.006"], "real_sim.png")
    check_png(["spectrum", "--dir", sim], "real_sim_spectrum.png")
    _check_point_passing(drawn("spectrum", "--dir", sim, "-o", out("real_sim_fp.png")), 400)
    csv = out("real_profile.csv")
    r = run_cyclo("profile", case, "--set", "profile.points=600", "-o", csv, timeout=120)
    assert r.returncode == 0, r.stderr
    check_png(["profile", "--csv", csv], "real_profile.png")
    r = run_cyclo("profile", case, "--set", "profile.points=600", "--set", "stiffness.r_max=0.02",
                  "-o", csv, timeout=120)
    assert r.returncode == 0, r.stderr
    fig = drawn("profile", "--csv", csv, "--radius", "-o", out("real_radius.png"))
    bound = [ln for ln in radius_axes(fig).get_lines() if ln.get_linestyle() == "--"]
    assert len(bound) == 1 and list(bound[0].get_ydata()) == [0.02, 0.02], bound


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
