#!/usr/bin/python3
"""Tests of tools/report and the nightly history page, on databases made by the build's own
cyclo ($CYCLO_EXE, else build/release/runner/cyclo), driven in headless Chromium
(tests/browser.py): the page loads with no console message and no network request (every
resource is the page itself or a data: URI), the jobs table holds one row per job across
its pages, sorts and filters, the SQL shown under each table runs and gives its rows, a
screenshot has content, no horizontal page scroll at 1280 and 375 px. Also: the CI band of
an ensemble study (a hand-made statistics view), the nightly page of two real nights with a
planted drift, the README's Python example run as written, and the user errors.

Run from the repository root: /usr/bin/python3 tests/test_report.py [NAME_SUBSTRING]
Prints 'N passed, N failed' at the end; exit 0 when none failed."""
import io
import math
import os
import re
import shutil
import sqlite3
import subprocess
import sys
import tempfile
import time
import traceback
from contextlib import redirect_stdout

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import plot_fixtures as fx  # noqa: E402

ROOT = fx.ROOT
sys.path.insert(0, os.path.join(ROOT, "tools"))
REPORT = os.path.join(ROOT, "tools", "report")
CYCLO = os.environ.get("CYCLO_EXE") or os.path.join(ROOT, "build/release/runner/cyclo")
TMP = tempfile.mkdtemp(prefix="cyclo-report-test-")
TINY = os.path.join(TMP, "tiny.db")
DEMO_DIR = os.path.join(TMP, "demo")
MAX_BYTES = 20_000_000

# 12 jobs of 0.02 s: a 2 x 5 grid, a job that diverges (contact force above failure.force)
# and one that fails (5 s of simulated time, over --job-timeout 1).
TINY_STUDY = f"""study: tiny
description: tools/report test
case: {os.path.join(ROOT, 'studies/cases/paper.yaml')}
set: {{solver.t_end: 0.02, profile.points: 400, metrics.window: [0.01, 0.02]}}
sweep:
  - grid: {{contact.damping: [200, 300], profile.fd_step: {{logspace: [1.0e-4, 1.0, 5]}}}}
  - list: [{{contact.damping: 250, failure.force: 5.0}}, {{contact.damping: 250, solver.t_end: 5.0}}]
timeseries: {{every: 10, channels: [torque_out, omega_in]}}
"""


def run(args, timeout=300, env=None, ok=(0,)):
    r = subprocess.run(args, capture_output=True, text=True, timeout=timeout, env=env)
    assert r.returncode in ok, f"{args[0]} exit {r.returncode}: {r.stderr.strip()[-800:]}"
    return r


def report(*args):
    return subprocess.run([REPORT, *map(str, args)], capture_output=True, text=True,
                          timeout=300)


def setup():
    assert os.access(CYCLO, os.X_OK), f"no cyclo binary at {CYCLO} (build it, or set CYCLO_EXE)"
    study = os.path.join(TMP, "tiny.yaml")
    with open(study, "w") as f:
        f.write(TINY_STUDY)
    run([CYCLO, "run", study, "--db", TINY, "-j", "2", "--job-timeout", "1"], ok=(3,))
    os.makedirs(DEMO_DIR)
    run([CYCLO, "run", os.path.join(ROOT, "studies/demo.yaml"), "--db",
         os.path.join(DEMO_DIR, "results.db"), "-j", "2", "--set", "solver.t_end=0.02",
         "--set", "metrics.window=[0.01, 0.02]"])


def db_rows(path, sql, args=()):
    con = sqlite3.connect(path)
    try:
        return con.execute(sql, args).fetchall()
    finally:
        con.close()


# --- the browser -------------------------------------------------------------------------

BROWSER = []


def browser():
    if not BROWSER:
        for exe in ("/usr/bin/chromium", "/usr/bin/chromedriver"):
            assert os.path.exists(exe), f"{exe} missing: tools/test's set-up installs " \
                "chromium, chromium-driver and python3-selenium (CYCLO_TEST_PACKAGES)"
        from browser import Browser
        BROWSER.append(Browser(1280, 900))
    return BROWSER[0]


def load(path, width=1280, height=900):
    """Opens path; returns the console messages and the requests of its loading."""
    b = browser()
    b.console(), b.requests()  # drop what came before (Chromium's start page)
    b.resize(width, height)
    b.open(path)
    b.js("return document.readyState")
    return b.console(), b.requests()


def check_clean_load(path, console, requests):
    assert not console, f"console messages: {console}"
    own = "file://" + os.path.abspath(path)
    outside = [u[:80] for u in requests if u != own and not u.startswith("data:")]
    assert not outside, f"requests that are neither the page nor a data: URI: {outside}"
    assert own in requests, f"the page itself was not among the requests: {requests[:5]}"


def check_no_horizontal_scroll(path):
    b = browser()
    for width in (1280, 375):
        b.resize(width, 900)
        b.open(path)
        scroll, client = b.js("return [document.documentElement.scrollWidth, "
                              "document.documentElement.clientWidth]")
        assert client == width and scroll <= client, \
            f"{os.path.basename(path)} at {width} px: scroll width {scroll}, client {client}"


def check_screenshot(png, min_share=0.01):
    """Content, not a blank or one-colour page: enough non-white pixels, many colours."""
    import matplotlib.image as mpimg
    pixels = (mpimg.imread(io.BytesIO(png))[:, :, :3] * 255).round().astype(np.uint8)
    flat = pixels.reshape(-1, 3)
    share = np.mean(flat.min(axis=1) < 235)
    colours = len(np.unique(flat[:: 7], axis=0))
    assert share > min_share, f"screenshot nearly blank: {share:.1%} non-white pixels"
    assert colours > 40, f"screenshot has only {colours} colours"


def column_texts(table_id, name):
    """The texts of a column of an interactive table, on the page shown."""
    return browser().js("""
        const holder = document.getElementById(arguments[0]);
        const names = [...holder.querySelectorAll("thead tr:first-child th")].map(t => t.textContent.replace(/ [\\u25B2\\u25BC]$/, ""));
        const c = names.indexOf(arguments[1]);
        return [...holder.querySelectorAll("tbody tr")].map(tr => tr.children[c].textContent);
    """, table_id, name)


def click(selector, table_id):
    browser().js("document.getElementById(arguments[0]).querySelector(arguments[1]).click()",
                 table_id, selector)


def click_header(table_id, name):
    browser().js("""
        const holder = document.getElementById(arguments[0]);
        [...holder.querySelectorAll("thead tr:first-child th button")]
            .find(b => b.textContent === arguments[1]).click();""", table_id, name)


def set_filter(table_id, name, text):
    browser().js("""
        const holder = document.getElementById(arguments[0]);
        const names = [...holder.querySelectorAll("thead tr:first-child th")].map(t => t.textContent);
        const input = holder.querySelectorAll("thead tr.filters input")[names.indexOf(arguments[1])];
        input.value = arguments[2];
        input.dispatchEvent(new Event("input"));""", table_id, name, text)


def all_pages(table_id, name):
    """A column across every page: first page, then 'next' until it is disabled."""
    b = browser()
    click("button[title='first page']", table_id)
    values, pages = [], 0
    while True:
        values += column_texts(table_id, name)
        pages += 1
        if b.js("return document.getElementById(arguments[0]).querySelector('button.next')"
                ".disabled", table_id):
            return values, pages
        click("button.next", table_id)


def as_number(text):
    return math.inf if text == "" else float(text)


# --- the study report in Chromium ----------------------------------------------------------

def test_study_report_in_chromium():
    page = os.path.join(TMP, "tiny.html")
    r = report("--db", TINY, "--metrics", "torque_out_p2p", "-o", page)
    assert r.returncode == 0, r.stderr
    assert os.path.getsize(page) < MAX_BYTES
    console, requests = load(page)
    check_clean_load(page, console, requests)
    b = browser()
    assert b.js("return [...document.images].every(i => i.complete && i.naturalWidth > 0)"), \
        "an image did not decode"
    assert b.js("return document.images.length") >= 2, "fewer than two sweep figures"

    # one row per job, across the pages (10 a page: two pages for the 12 jobs)
    table = "jobs-tiny"
    jobs = {j[:16] for (j,) in db_rows(TINY, "SELECT job FROM v_tiny")}
    assert len(jobs) == 12
    b.js("const s = document.getElementById(arguments[0]).querySelector('select.page-size');"
         "s.value = '10'; s.dispatchEvent(new Event('change'));", table)
    shown, pages = all_pages(table, "job")
    assert pages == 2, f"{pages} pages of 10 rows for 12 jobs"
    assert sorted(shown) == sorted(jobs), (shown, jobs)

    # sorting a column reorders it: ascending, empty cells last; then descending
    click_header(table, "torque_out_p2p")
    up, _ = all_pages(table, "torque_out_p2p")
    values = [as_number(t) for t in up]
    assert values == sorted(values), f"not ascending: {up}"
    stored = sorted(v for (v,) in db_rows(TINY, "SELECT torque_out_p2p FROM v_tiny")
                    if v is not None)
    assert np.allclose(values[:len(stored)], stored, rtol=1e-5), (values, stored)
    assert up[len(stored):] == ["", ""], "the diverged and failed jobs (no value) come last"
    click_header(table, "torque_out_p2p")
    down, _ = all_pages(table, "torque_out_p2p")
    assert [as_number(t) for t in down[:len(stored)]] == sorted(values[:len(stored)],
                                                                reverse=True), down
    assert down[len(stored):] == ["", ""]
    click_header(table, "idx")
    idx, _ = all_pages(table, "idx")
    assert idx == [str(i) for i in range(12)], idx

    # filters: a status, a comparison, empty cells
    set_filter(table, "status", "=diverged")
    assert column_texts(table, "status") == ["diverged"]
    set_filter(table, "status", "")
    set_filter(table, "torque_out_p2p", ">0.4")
    above = db_rows(TINY, "SELECT count(*) FROM v_tiny WHERE torque_out_p2p > 0.4")[0][0]
    assert len(all_pages(table, "job")[0]) == above
    set_filter(table, "torque_out_p2p", "=")
    assert sorted(column_texts(table, "status")) == ["diverged", "failed"]
    set_filter(table, "torque_out_p2p", "")

    # the failures, with their reasons
    reasons = column_texts("failures-tiny", "failure_reason")
    stored = [r for (r,) in db_rows(TINY, "SELECT failure_reason FROM jobs WHERE status IN "
                                          "('diverged', 'failed') ORDER BY failure_reason")]
    assert sorted(reasons) == stored and any("force" in r for r in reasons), reasons

    # where the numbers come from: every table and figure has its SQL, which runs
    tables = b.js("return document.querySelectorAll('table').length")
    queries = b.js("return [...document.querySelectorAll('details.sql pre')].map(p => p.textContent)")
    assert len(queries) >= tables, f"{tables} tables, {len(queries)} SQL texts"
    for sql in queries:
        db_rows(TINY, sql)
    view_sql = [q for q in queries if q.startswith('SELECT * FROM "v_tiny"')]
    assert view_sql and len(db_rows(TINY, view_sql[0])) == 12
    b.js("document.querySelector('details.sql summary').click()")
    assert b.js("return document.querySelector('details.sql').open"), "SQL not one click away"

    b.resize(1280, 900)
    b.open(page)
    check_screenshot(b.screenshot())
    check_no_horizontal_scroll(page)


# --- the nightly page in Chromium --------------------------------------------------------

def test_nightly_index_in_chromium():
    """Two real nights of tools/nightly: the first night's files renamed to an old date (as
    if it ran then), a metric of its database changed (the planted drift), then a second
    night, which must find that drift against the previous night and none against the
    golden file."""
    directory = os.path.join(TMP, "nightly")
    env = dict(os.environ, CYCLO_EXE=CYCLO)
    nightly = os.path.join(ROOT, "tools", "nightly")
    first = run([nightly, directory], timeout=600, env=env, ok=(0, 1)).stdout
    today = [f for f in os.listdir(directory) if f.endswith(".txt")]
    assert len(today) == 1 and os.path.exists(os.path.join(directory, "index.html")), \
        os.listdir(directory)
    old = "2000-01-01"
    for ext in (".db", ".txt"):
        os.rename(os.path.join(directory, today[0][:-4] + ext),
                  os.path.join(directory, old + ext))
    con = sqlite3.connect(os.path.join(directory, old + ".db"))
    planted = con.execute("UPDATE jobs SET m_energy_elastic_peak = m_energy_elastic_peak * "
                          "(1 + 1e-9) WHERE id = (SELECT job FROM study_jobs WHERE "
                          "idx = 2)").rowcount
    con.commit()
    con.close()
    assert planted == 1
    r = run([nightly, directory], timeout=600, env=env, ok=(1,))
    assert "verdict: DRIFT" in r.stdout, r.stdout

    page = os.path.join(directory, "index.html")
    console, requests = load(page)
    check_clean_load(page, console, requests)
    b = browser()
    rows = b.js("return [...document.querySelectorAll('tbody tr')].map(tr => "
                "[...tr.children].map(td => td.textContent))")
    links = b.js("return [...document.querySelectorAll('tbody a')].map(a => a.getAttribute('href'))")
    assert len(rows) == 2, rows
    newest, oldest = rows
    assert newest[0] == today[0][:-4] and oldest[0] == old, "newest first"
    assert links == [today[0], old + ".txt"], links
    # night, verdict, drifted metrics, against the golden file, against the previous night;
    # the golden file holds the release build's numbers (another preset may differ: then
    # both nights show that drift, and the page must say so)
    golden = "no drift" if "repro: OK" in first.split("verdict:")[0] else "DRIFT"
    assert newest[3] == oldest[3] == golden, (newest, oldest, first)
    if golden == "no drift":
        assert newest[1:3] == ["DRIFT", "energy_elastic_peak (1 job)"], newest
        assert oldest[1:3] == ["no drift", ""], oldest
    assert newest[4] == f"DRIFT (vs {old})" and oldest[4] == "—", (newest, oldest)
    assert "energy_elastic_peak (1 job)" in newest[2], newest
    commit = re.search(r"commit ([0-9a-f]+)", run([CYCLO, "--version"]).stdout).group(1)
    assert newest[5].startswith(commit) and oldest[5].startswith(commit), (newest, commit)
    assert b.js("return document.querySelector('tbody tr td:nth-child(5) span').className") \
        == "drift", "the drift is not marked as drift"
    check_screenshot(b.screenshot())
    check_no_horizontal_scroll(page)


# --- figures and choices, no browser -------------------------------------------------------

def test_default_metrics_demo():
    """Without --metrics: those of the defaults that vary between the study's jobs, in their
    order: in the demo every job converges, so convergence_time (0.02 s in every job) is
    left out; so is a metric NULL in every job (the figures are drawn in Chromium above)."""
    from plot_lib import report as rp
    from plot_lib.source import Database
    page = rp.StudyPage(Database(os.path.join(DEMO_DIR, "results.db")), "demo", None)
    assert {r[page.columns.index("convergence_time")] for r in page.rows} == {0.02}
    assert page.metrics == ["torque_out_p2p", "efficiency", "energy_balance_error"], \
        page.metrics
    rows = [list(r) for r in page.rows]
    for r in rows:
        r[page.columns.index("efficiency")] = None
    assert rp.choose_metrics("demo", page.record["metrics"], None, page.columns, rows) == [
        "torque_out_p2p", "energy_balance_error"]


def ensemble_db(path):
    """A hand-made ensemble study (so that its numbers are known): contact.damping x 5 members
    (solver.perturbation 0..4), the statistics view s_ens as the ensemble issue defines it,
    computed here with numpy; one member diverged at C = 400."""
    con = fx.empty_db(path)
    rng = np.random.default_rng(5)
    jobs, values = [], {}
    for c in (200, 300, 400):
        for k in range(5):
            diverged = (c, k) == (400, 3)
            v = None if diverged else 0.3 + c / 1000 + 0.02 * rng.standard_normal()
            values.setdefault(c, []).append(v)
            metrics = {"converged": 0.0 if diverged else 1.0, "convergence_time": 0.5,
                       "torque_out_p2p": v, "torque_out_mean": 22.0}
            jobs.append((fx.job_id(f"ens{c},{k}"), {"contact.damping": c,
                                                    "solver.perturbation": k},
                         "diverged" if diverged else "done", metrics, {}))
    fx.add_study(con, "ens", ["contact.damping", "solver.perturbation"], jobs)
    t975 = {3: 3.182, 4: 2.776}  # Student's t, 97.5% quantile, by degrees of freedom
    cols = ["contact_damping", "members", "done", "diverged"] + [
        f"{m}_{s}" for m in fx.METRICS for s in ("mean", "std", "min", "max", "ci95")]
    con.execute(f"CREATE TABLE s_ens ({', '.join(cols)})")
    expected = {}
    for c, vs in values.items():
        x = np.array([v for v in vs if v is not None])
        mean, std = x.mean(), x.std(ddof=1)
        ci = t975[len(x) - 1] * std / math.sqrt(len(x))
        expected[c] = (mean, ci)
        row = [c, 5, len(x), 5 - len(x)]
        for m in fx.METRICS:
            row += [mean, std, x.min(), x.max(), ci] if m == "torque_out_p2p" else [1.0] * 5
        con.execute(f"INSERT INTO s_ens VALUES ({', '.join('?' * len(cols))})", row)
    con.commit()
    con.close()
    return expected


def test_ensemble_band():
    """With a statistics view, the sweep figure draws the mean and a band of mean +- ci95."""
    from plot_lib import report as rp
    from plot_lib import report_plots
    from plot_lib.source import Database
    path = os.path.join(TMP, "ens.db")
    expected = ensemble_db(path)
    study = rp.StudyPage(Database(path), "ens", ["torque_out_p2p"])
    points = [p for p in study.stats_points(["contact.damping"])]
    for p in points:
        p.value = p.value["torque_out_p2p"]
    fig, notes, by = report_plots.ensemble_plot(rp.Study("ens", study.swept, []),
                                                "contact.damping", "torque_out_p2p", points,
                                                ["contact.damping"])
    ax = fig.axes[0]
    line = [ln for ln in ax.get_lines() if len(ln.get_xdata()) == 3]
    assert len(line) == 1, "one line of the means"
    assert list(line[0].get_xdata()) == [200, 300, 400]
    assert np.allclose(line[0].get_ydata(), [expected[c][0] for c in (200, 300, 400)])
    band = ax.collections[0].get_paths()[0].vertices
    for c, (mean, ci) in expected.items():
        ys = band[np.isclose(band[:, 0], c), 1]
        assert np.isclose(ys.min(), mean - ci) and np.isclose(ys.max(), mean + ci), (c, ys)
    assert any("1 diverged" in n for n in notes), notes
    report_plots.plt.close(fig)

    page = os.path.join(TMP, "ens.html")
    r = report("--db", path, "--metrics", "torque_out_p2p", "-o", page)
    assert r.returncode == 0, r.stderr
    with open(page) as f:
        text = f.read()
    assert 'id="stats-ens"' in text and "95% confidence interval" in text
    assert text.count("<img ") == 1, "one figure: against contact.damping, not the members"


def test_many_points_are_png():
    """Above report_plots.VECTOR_POINTS points a figure is a PNG, else SVG."""
    from plot_lib import report_plots
    fig = report_plots.plt.figure()
    assert report_plots.render(fig, report_plots.VECTOR_POINTS + 1)[1] == "image/png"
    fig = report_plots.plt.figure()
    image, mime = report_plots.render(fig, 10)
    assert mime == "image/svg+xml" and image.lstrip().startswith(b"<?xml")


# --- the README -------------------------------------------------------------------------

def test_readme_python_example():
    """The README's "From Python" block, as written, in the directory of a (shortened) run
    of studies/demo.yaml: the view has one row per job, the series is the first job's, with
    the demo's channels sampled every 100 steps of dt = 1e-5 s, up to t_end."""
    with open(os.path.join(ROOT, "README.md")) as f:
        readme = f.read()
    section = readme.split("### From Python", 1)[1]
    block = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    cwd = os.getcwd()
    scope = {}
    try:
        os.chdir(DEMO_DIR)
        with redirect_stdout(io.StringIO()) as out:
            exec(compile(block, "README.md", "exec"), scope)
    finally:
        os.chdir(cwd)
    df, series, job = scope["df"], scope["series"], scope["job"]
    jobs = db_rows(os.path.join(DEMO_DIR, "results.db"), "SELECT job FROM v_demo ORDER BY idx")
    assert len(df) == 30 == len(jobs) and set(df["status"]) == {"done"}
    assert job == jobs[0][0], "the first stored series is the first job's"
    assert series.columns[0] == "t" and set(series.columns) == {
        "t", "torque_out", "torque_in", "omega_in", "omega_out"}, list(series.columns)
    t = series["t"].to_numpy()
    assert t[0] == 0 and np.isclose(t[-1], 0.02) and np.allclose(np.diff(t), 100 * 1e-5)
    assert job[:16] in out.getvalue()


# --- user errors -------------------------------------------------------------------------

def test_errors():
    cases = [
        (["--db", os.path.join(TMP, "absent.db"), "-o", "x.html"], "no such"),
        (["--db", TINY, "--study", "nope", "-o", os.path.join(TMP, "x.html")], "no study 'nope'"),
        (["--db", TINY, "--metrics", "torque_p2p", "-o", os.path.join(TMP, "x.html")],
         "not a metric of study 'tiny'"),
        (["--db", TINY, "-o", TINY], "that is the database"),
        (["--db", TINY, "-o", os.path.join(TMP, "absent", "x.html")], "no such directory"),
        (["--nightly", os.path.join(TMP, "absent")], "no such directory"),
    ]
    before = db_rows(TINY, "SELECT count(*) FROM jobs")
    for args, message in cases:
        r = report(*args)
        assert r.returncode == 2, (args, r.returncode, r.stderr)
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and message in lines[0], (args, r.stderr)
    assert db_rows(TINY, "SELECT count(*) FROM jobs") == before


# --- runner ------------------------------------------------------------------------------

def main():
    only = sys.argv[1] if len(sys.argv) > 1 else ""
    tests = [v for k, v in globals().items() if k.startswith("test_") and callable(v)]
    passed = failed = 0
    try:
        start = time.monotonic()
        setup()
        print(f"setup ({time.monotonic() - start:.1f} s)", flush=True)
        for fn in tests:
            if only not in fn.__name__:
                continue
            start = time.monotonic()
            try:
                fn()
                passed += 1
                print(f"ok    {fn.__name__} ({time.monotonic() - start:.1f} s)", flush=True)
            except Exception:
                failed += 1
                print(f"FAIL  {fn.__name__}\n{traceback.format_exc()}", flush=True)
    except Exception:
        failed += 1
        print(f"FAIL  setup\n{traceback.format_exc()}")
    finally:
        if BROWSER:
            BROWSER[0].close()
    if failed:
        print(f"(the files are in {TMP})")
    else:
        shutil.rmtree(TMP, ignore_errors=True)
    print(f"{passed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
