#!/usr/bin/python3
"""Benchmark of tools/report on a study of 10 000 jobs (a script run by hand, not a test; its
figures go into the README). The database is made by the build's own cyclo from a real
study of short runs (1 ms of simulated time, N = 400; about 5 minutes on 2 cores, once: a
second run of the script resumes and finds every job stored), so it needs no adapting when
the schema changes. Reports the page's size and generation time and, with Chromium
(tests/browser.py), the time to load the page and to sort its 10 000 rows.

  /usr/bin/python3 tests/bench/report.py [--db /tmp/cyclo-bench-report.db] [-j 2]"""
import argparse
import os
import re
import resource
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

# 25 x 10 x 40 = 10 000 jobs; failure.force 500 N makes the high loads diverge.
STUDY = f"""study: bench_report
description: 10 000 short jobs for tests/bench/report.py
case: {os.path.join(ROOT, 'studies/cases/paper.yaml')}
set: {{solver.t_end: 0.001, profile.points: 400, metrics.window: [0.0005, 0.001], failure.force: 500}}
sweep:
  - grid:
      contact.damping: {{linspace: [100, 500, 25]}}
      profile.fd_step: {{logspace: [1.0e-4, 1.0, 10]}}
      load.torque: {{linspace: [5, 40, 40]}}
"""


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--db", default=os.path.join(tempfile.gettempdir(), "cyclo-bench-report.db"))
    p.add_argument("-j", "--jobs", type=int, default=2)
    p.add_argument("--cyclo", default=os.environ.get("CYCLO_EXE") or os.path.join(
        ROOT, "build/release/runner/cyclo"))
    p.add_argument("-o", "--output", default=os.path.join(tempfile.gettempdir(),
                                                          "cyclo-bench-report.html"))
    a = p.parse_args()
    with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False) as f:
        f.write(STUDY)
    start = time.monotonic()
    subprocess.run([a.cyclo, "run", f.name, "--db", a.db, "-j", str(a.jobs)], check=True)
    os.unlink(f.name)
    print(f"database: {a.db} ({os.path.getsize(a.db) / 1e6:.1f} MB), cyclo run "
          f"{time.monotonic() - start:.0f} s")

    start, cpu = time.monotonic(), resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run([os.path.join(ROOT, "tools/report"), "--db", a.db, "-o", a.output],
                   check=True)
    took = time.monotonic() - start
    used = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = used.ru_utime + used.ru_stime - cpu.ru_utime - cpu.ru_stime
    with open(a.output) as f:
        text = f.read()
    png = len(re.findall(r'src="data:image/png', text))
    svg = len(re.findall(r'src="data:image/svg', text))
    print(f"report: {a.output}, {os.path.getsize(a.output) / 1e6:.2f} MB, {took:.1f} s "
          f"({cpu:.1f} s of CPU, load average {os.getloadavg()[0]:.1f}); figures: {png} PNG, "
          f"{svg} SVG")

    sys.path.insert(0, os.path.join(ROOT, "tests"))
    try:
        from browser import Browser
    except ImportError:
        print("no selenium: page load not measured")
        return 0
    b = Browser(1280, 900)
    try:
        start = time.monotonic()
        b.open(a.output)
        rows = b.js("return document.querySelector('div.table .count').textContent")
        loaded = time.monotonic() - start
        sort_ms = b.js("""
            const button = document.querySelector("div.table thead th:nth-child(6) button");
            const t0 = performance.now();
            button.click();
            return performance.now() - t0;""")
        print(f"Chromium: page loaded and table built in {loaded:.1f} s ({rows}); sorting a "
              f"column of them {sort_ms:.0f} ms")
    finally:
        b.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
