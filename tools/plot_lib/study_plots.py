"""Plot kinds of a study: sweep (a metric against a swept parameter, a line per value of a
second one) and heatmap (a metric over two swept parameters)."""
import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.lines import Line2D

from . import draw
from .labels import metric_label, parameter_column, parameter_label, parameter_value, value_text
from .source import Database, PlotError, StudyJob

BAD_MARKERS = {"diverged": "x", "failed": "+"}
PERTURBATION = "solver.perturbation"  # the member index of an ensemble


def _is_number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def resolve_key(study, given, option):
    """A swept key from its dotted name or its view column (profile_points)."""
    for key in study.swept:
        if given in (key, key.replace(".", "_")):
            return key
    swept = ", ".join(study.swept) or "none"
    raise PlotError(f"{option} {given}: not a swept parameter of study '{study.name}' "
                    f"(swept: {swept})")


def resolve_metric(study, given, option):
    if given not in study.metrics:
        raise PlotError(f"{option} {given}: unknown metric of study '{study.name}' "
                        f"(metrics: {', '.join(study.metrics)})")
    return given


def load_study(args, keys, metric_option):
    """(study, resolved keys, metric, jobs, notes) with --where filters applied."""
    db = Database(args.db)
    study = db.study(args.study)
    resolved = [resolve_key(study, given, option) for option, given in keys]
    metric = resolve_metric(study, getattr(args, metric_option), "--" + metric_option)
    jobs, pending = db.study_jobs(study, metric)
    for clause in args.where or []:
        jobs = _where(study, jobs, clause)
    if all(j.status == "done" and j.value is None for j in jobs):
        raise PlotError(f"study '{study.name}': metric {metric} is undefined (NULL) in every "
                        "finished job")
    notes = [f"{pending} pending jobs not shown"] if pending else []
    return study, resolved, metric, jobs, notes


def _where(study, jobs, clause):
    given, sep, text = clause.partition("=")
    if not sep:
        raise PlotError(f"--where {clause}: expected KEY=VALUE")
    key = resolve_key(study, given, "--where")
    try:
        want = float(text)
        match = [j for j in jobs if _is_number(j.params.get(key))
                 and np.isclose(j.params[key], want, rtol=1e-9, atol=0)]
    except ValueError:  # text, or 'none' for an unset optional key (SQL NULL)
        match = [j for j in jobs if value_text(j.params.get(key)) == text]
    if not match:
        values = sorted({draw.fmt_value(j.params.get(key)) for j in jobs})
        raise PlotError(f"--where {clause}: no finished job has that value "
                        f"(values: {', '.join(values)})")
    return match


class Axis:
    """Positions of a parameter's values: the numbers themselves (sorted), or 0..n-1 for
    text (in the study's order, e.g. rk2, rk4, dopri5). An optional key left unset (SQL
    NULL, None here) is one more category, 'none', after the others; numbers with a none
    among them are categories too (sorted)."""

    def __init__(self, values):
        values = list(dict.fromkeys(values))
        known = [v for v in values if v is not None]
        numbers = all(_is_number(v) for v in known)
        self.numeric = numbers and bool(known) and len(known) == len(values)
        self.values = (sorted(known) if numbers else known) + (
            [None] if len(known) < len(values) else [])

    def position(self, v):
        return v if self.numeric else self.values.index(v)

    def auto_log(self):
        v = self.values
        return self.numeric and v[0] > 0 and v[-1] / v[0] > 10 ** 1.5


# --- sweep -------------------------------------------------------------------------------

def sweep(args):
    by = [k.strip() for k in args.by.split(",")] if args.by else []
    if len(by) > 2 or not all(by):
        raise PlotError(f"--by {args.by}: expected one or two swept keys, KEY or KEY1,KEY2")
    keys = [("--x", args.x)] + [("--by", k) for k in by]
    study, resolved, metric, jobs, notes = load_study(args, keys, "y")
    xkey, bykeys = resolved[0], resolved[1:]
    if xkey in bykeys:
        raise PlotError("--by must name another parameter than --x")
    if len(set(bykeys)) < len(bykeys):
        raise PlotError(f"--by {args.by}: expected two different keys")
    if PERTURBATION in study.swept and PERTURBATION not in resolved:
        return _ensemble_sweep(args, study, xkey, bykeys, metric, jobs, notes)
    jobs, more = _split_bad(jobs, args.omit_failed)
    notes += more
    xaxis = Axis([j.params.get(xkey) for j in jobs])
    groups, order = group_by(jobs, bykeys)
    names = draw.parse_labels(args.labels, len(order), "one per line") if args.labels else None
    fig, axes = draw.new_figure(args, note_band=True)
    ax = axes[0][0]
    for i, (value, color) in enumerate(zip(order, draw.colors(len(groups)))):
        label = names[i] if names else ", ".join(
            parameter_value(k, v) for k, v in zip(bykeys, value)) or None
        notes += draw_group(ax, groups[value], xkey, xaxis, color, label)
    finish_sweep(ax, args, study, xkey, metric, xaxis, groups, bykeys)
    if notes:
        draw.add_note(fig, "; ".join(dict.fromkeys(notes)))
    draw.save(fig, args)


def _ensemble_sweep(args, study, xkey, bykeys, metric, jobs, notes):
    """The sweep of a study with members: per design point the mean over its members with
    the band of its 95% confidence interval, and with --whiskers the members' min and max,
    from the statistics view s_<study>; the design points are those of the jobs --where
    kept."""
    keys = [k for k in study.swept if k != PERTURBATION]
    con = Database(args.db).con
    cols = ", ".join(quote(parameter_column(k)) for k in keys)
    stats = [quote(f"{metric}_{s}") for s in ("mean", "ci95", "min", "max")]
    rows = con.execute(f"SELECT {cols}, members, diverged, {', '.join(stats)} FROM "
                       f"{quote('s_' + study.name)}").fetchall()
    wanted = {tuple(j.params.get(k) for k in keys) for j in jobs}
    points = [StudyJob(i, "", "done", dict(zip(keys, r[:len(keys)])), r[len(keys):])
              for i, r in enumerate(rows) if tuple(r[:len(keys)]) in wanted]
    points = [p for p in points if p.value[2] is not None]  # a mean: some member has a value
    if not points:
        raise PlotError(f"study '{study.name}': metric {metric} is undefined (NULL) in every "
                        "member")
    xaxis = Axis([p.params.get(xkey) for p in points])
    groups, order = group_by(points, bykeys)
    names = draw.parse_labels(args.labels, len(order), "one per line") if args.labels else None
    fig, axes = draw.new_figure(args, note_band=True)
    ax = axes[0][0]
    for i, (value, color) in enumerate(zip(order, draw.colors(len(groups)))):
        label = names[i] if names else ", ".join(
            parameter_value(k, v) for k, v in zip(bykeys, value)) or None
        group = groups[value]
        x = np.array([xaxis.position(p.params.get(xkey)) for p in group], dtype=float)
        if len(set(x)) < len(x):
            raise PlotError(f"study '{study.name}': several design points at one {xkey} "
                            "(another swept key varies): name it with --by or fix it with "
                            "--where")
        o = np.argsort(x)
        x = x[o]
        mean, ci, lo, hi = (np.array([np.nan if p.value[k] is None else p.value[k]
                                      for p in group], dtype=float)[o] for k in (2, 3, 4, 5))
        ax.plot(x, mean, "o-", color=color, ms=4, lw=1.2, label=label)
        ax.fill_between(x, mean - ci, mean + ci, color=color, alpha=0.22, lw=0)
        if args.whiskers:
            ax.errorbar(x, mean, yerr=[mean - lo, hi - mean], fmt="none", ecolor=color,
                        capsize=3, lw=0.8)
        if np.isnan(ci).any():
            notes.append("no band where a design point has fewer than two members with a value")
    finish_sweep(ax, args, study, xkey, metric, xaxis, groups, bykeys)
    ax.set_ylabel(metric_label(metric) + ", mean")
    members = sum(p.value[0] for p in points)
    diverged = sum(p.value[1] or 0 for p in points)
    notes.append(f"band: 95% confidence interval of the mean ({members} members, {diverged} "
                 f"diverged; s_{study.name})" + ("; whiskers: min, max" if args.whiskers else ""))
    draw.add_note(fig, "; ".join(dict.fromkeys(notes)))
    draw.save(fig, args)


def quote(name):
    return '"' + name.replace('"', '""') + '"'


def group_by(jobs, keys):
    """Jobs by their values of keys (one line each), and the lines in the keys' order."""
    groups = {}
    for j in jobs:
        groups.setdefault(tuple(j.params.get(k) for k in keys), []).append(j)
    axes = [Axis([j.params.get(k) for j in jobs]) for k in keys]
    order = sorted(groups, key=lambda g: [a.values.index(v) for a, v in zip(axes, g)])
    return groups, order


def _split_bad(jobs, omit):
    bad = [j for j in jobs if j.status != "done"]
    if not omit or not bad:
        return jobs, []
    counts = {s: sum(j.status == s for j in bad) for s in BAD_MARKERS}
    text = ", ".join(f"{n} {s}" for s, n in counts.items() if n)
    return [j for j in jobs if j.status == "done"], [f"omitted: {text} jobs"]


def draw_group(ax, jobs, xkey, xaxis, color, label):
    """One line: the mean of the done jobs at each x; diverged and failed jobs as crosses
    at their value, or at the bottom edge when their metric is undefined."""
    notes = []
    done = [j for j in jobs if j.status == "done" and j.value is not None]
    undefined = sum(j.status == "done" and j.value is None for j in jobs)
    if undefined:
        notes.append(f"{undefined} done jobs with an undefined metric not shown")
    at = [xaxis.position(j.params.get(xkey)) for j in done]
    values = {}  # x -> the values there, in job order
    for x, j in zip(at, done):
        values.setdefault(x, []).append(j.value)
    xs = sorted(values)
    means = [np.mean(values[x]) for x in xs]
    if len(done) > len(xs):
        notes.append("several jobs per point (other swept keys vary): lines join the means, "
                     "--where KEY=VALUE picks one")
        ax.scatter(at, [j.value for j in done], s=9, color=color, alpha=0.5)
    ax.plot(xs, means, "o-", color=color, ms=4, lw=1.2, label=label)
    for status, marker in BAD_MARKERS.items():
        bad = [j for j in jobs if j.status == status]
        valued = [j for j in bad if j.value is not None]
        ax.scatter([xaxis.position(j.params.get(xkey)) for j in valued],
                   [j.value for j in valued], marker=marker, s=45, color=color, zorder=3)
        edge = [xaxis.position(j.params.get(xkey)) for j in bad if j.value is None]
        ax.scatter(edge, [0.03] * len(edge), marker=marker, s=45, color=color, zorder=3,
                   transform=ax.get_xaxis_transform(), clip_on=False)
        if edge:  # drawn in axes coordinates along y: the x range must still hold them
            ax.dataLim.update_from_data_x(np.asarray(edge, dtype=float), ignore=False)
            ax.autoscale_view()
    return notes


def finish_sweep(ax, args, study, xkey, metric, xaxis, groups, bykeys):
    logx = xaxis.auto_log() if args.logx is None else args.logx
    if logx:
        if not (xaxis.numeric and xaxis.values[0] > 0):
            raise PlotError(f"--logx: {xkey} has values that are not positive numbers")
        ax.set_xscale("log")
    if args.logy:
        ax.set_yscale("log")
    if args.xlim:
        if not xaxis.numeric:
            raise PlotError(f"--xlim {args.xlim}: {xkey} is not numeric (text or 'none' "
                            "values are categories); expected a numeric --x")
        ax.set_xlim(*draw.parse_limits(args.xlim, "--xlim", logx))
    if args.ylim:
        ax.set_ylim(*draw.parse_limits(args.ylim, "--ylim", args.logy))
    if not xaxis.numeric:
        ax.set_xticks(range(len(xaxis.values)), [value_text(v) for v in xaxis.values])
    ax.set_xlabel(parameter_label(xkey))
    ax.set_ylabel(metric_label(metric))
    ax.set_title(f"study {study.name}", fontsize=9)
    ax.grid(True, which="both", lw=0.3, alpha=0.5)
    handles, labels = ax.get_legend_handles_labels()
    statuses = {j.status for g in groups.values() for j in g}
    for status, marker in BAD_MARKERS.items():
        if status in statuses:
            handles.append(Line2D([], [], ls="", marker=marker, color="0.3", ms=7))
            labels.append(status + (" (undefined metric: at the bottom)" if any(
                j.status == status and j.value is None for g in groups.values() for j in g)
                else ""))
    if handles:
        title = None if args.labels else ", ".join(parameter_label(k) for k in bykeys) or None
        ax.legend(handles, labels, fontsize=8, title=title, title_fontsize=8)


# --- heatmap -----------------------------------------------------------------------------

def heatmap(args):
    study, (xkey, ykey), metric, jobs, notes = load_study(
        args, [("--x", args.x), ("--y", args.y)], "z")
    if xkey == ykey:
        raise PlotError("--x and --y must name two different parameters")
    xaxis = Axis([j.params.get(xkey) for j in jobs])
    yaxis = Axis([j.params.get(ykey) for j in jobs])
    grid, bad, counts = _cells(jobs, xkey, xaxis, ykey, yaxis)
    if counts.max() > 1:
        notes.append("cells average several jobs (other swept keys vary); --where KEY=VALUE "
                     "picks one")
    fig, axes = draw.new_figure(args, note_band=True)
    ax = axes[0][0]
    _draw_cells(fig, ax, grid, args.logz, metric_label(metric))
    for status, marker in BAD_MARKERS.items():
        iy, ix = np.nonzero(bad == status)
        ax.scatter(ix, iy, marker=marker, s=60, color="crimson", label=status)
    if (bad != "").any():
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(0, -0.12), ncol=2, frameon=False)
    _ticks(ax.set_xticks, xaxis)
    _ticks(ax.set_yticks, yaxis)
    ax.set_xlabel(parameter_label(xkey))
    ax.set_ylabel(parameter_label(ykey))
    ax.set_title(f"study {study.name}", fontsize=9)
    if np.isnan(grid).any():
        notes.append("grey: no value (undefined metric, or no done job)")
    if notes:
        draw.add_note(fig, "; ".join(notes))
    draw.save(fig, args)


def _cells(jobs, xkey, xaxis, ykey, yaxis):
    """Mean metric of the done jobs per cell; a cell's status mark when no job there is done."""
    shape = (len(yaxis.values), len(xaxis.values))
    total, counts = np.zeros(shape), np.zeros(shape, dtype=int)
    bad = np.full(shape, "", dtype=object)
    for j in jobs:
        iy = yaxis.values.index(j.params.get(ykey))
        ix = xaxis.values.index(j.params.get(xkey))
        if j.status == "done" and j.value is not None:
            total[iy, ix] += j.value
            counts[iy, ix] += 1
        elif j.status != "done":
            bad[iy, ix] = j.status
    bad[counts > 0] = ""
    with np.errstate(invalid="ignore"):
        return np.where(counts > 0, total / np.maximum(counts, 1), np.nan), bad, counts


def _draw_cells(fig, ax, grid, logz, label):
    values = grid[np.isfinite(grid)]
    norm = None
    if logz:
        if not (values > 0).all():
            raise PlotError("--logz: the metric has values that are not positive")
        norm = LogNorm()
    ny, nx = grid.shape
    mesh = ax.pcolormesh(np.arange(nx + 1) - 0.5, np.arange(ny + 1) - 0.5,
                         np.ma.masked_invalid(grid), cmap="viridis", norm=norm)
    ax.set_facecolor("0.85")
    fig.colorbar(mesh, ax=ax, label=label)
    if nx * ny <= 64 and values.size:
        for (iy, ix), v in np.ndenumerate(grid):
            if np.isfinite(v):
                light = mesh.norm(v) > 0.6  # viridis turns yellow at the top
                ax.text(ix, iy, f"{v:.3g}", ha="center", va="center",
                        fontsize=9 if nx * ny <= 16 else 7,
                        color="k" if light else "w")


def _ticks(set_ticks, axis):
    n = len(axis.values)
    step = max(1, n // 12)
    idx = list(range(0, n, step))
    set_ticks(idx, [draw.fmt_value(axis.values[i]) for i in idx])
