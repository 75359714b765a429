"""Sweep figures of tools/report: each chosen metric against each swept key, drawn as
tools/plot sweep draws them (study_plots), a line per value of the other key with the
fewest values. An ensemble study (a statistics view s_<study>: one row per design point,
<m>_mean and <m>_ci95 per metric) gets the mean with its 95% confidence band instead.
Figures of many points are PNG, the others SVG with text kept as text (small files)."""
import io
from types import SimpleNamespace

import numpy as np

from . import draw, study_plots
from .labels import metric_label, parameter_label, parameter_value, plain
from .source import StudyJob

plt = draw.plt
SIZE = (5.6, 3.4)  # inches at DPI: about the width of a column of the page
DPI = 110
VECTOR_POINTS = 1500  # above this many points a figure is a PNG
MAX_LINES = 6  # the other key that names the lines has at most this many values
PERTURBATION = "solver.perturbation"  # the member index of an ensemble


def options():
    """The settings study_plots.finish_sweep reads from tools/plot's command line."""
    return SimpleNamespace(size=SIZE, dpi=DPI, title=None, logx=None, logy=False, xlim=None,
                           ylim=None, labels=None)


def line_key(key, keys, jobs):
    """The other swept key with the fewest distinct values (2..MAX_LINES), else None."""
    counts = {k: len({j.params.get(k) for j in jobs}) for k in keys if k != key}
    fit = [k for k, n in counts.items() if 2 <= n <= MAX_LINES]
    return min(fit, key=lambda k: counts[k]) if fit else None


def sweep_plot(study, key, metric, jobs, keys):
    """(figure, notes, line key) of metric against key; jobs: StudyJob of the finished jobs,
    value = the metric."""
    by = line_key(key, keys, jobs)
    bykeys = [by] if by else []
    xaxis = study_plots.Axis([j.params.get(key) for j in jobs])
    groups, order = study_plots.group_by(jobs, bykeys)
    fig, axes = draw.new_figure(options(), default_size=SIZE)
    ax = axes[0][0]
    notes = []
    for value, color in zip(order, draw.colors(len(order))):
        label = ", ".join(parameter_value(k, v) for k, v in zip(bykeys, value)) or None
        notes += study_plots.draw_group(ax, groups[value], key, xaxis, color, label)
    study_plots.finish_sweep(ax, options(), study, key, metric, xaxis, groups, bykeys)
    ax.set_title("")
    # tools/plot's hint names its --where option, which the page does not have
    notes = [n.split(", --where")[0] for n in notes]
    return fig, list(dict.fromkeys(notes)), by


def ensemble_plot(study, key, metric, points, keys):
    """(figure, notes, line key) of the mean of metric over each design point's members
    against key, with the 95% confidence band of the mean (mean +- <m>_ci95); points:
    StudyJob per row of s_<study>, value = (mean, ci95, members, diverged)."""
    by = line_key(key, keys, points)
    bykeys = [by] if by else []
    xaxis = study_plots.Axis([p.params.get(key) for p in points])
    groups, order = study_plots.group_by(points, bykeys)
    fig, axes = draw.new_figure(options(), default_size=SIZE)
    ax = axes[0][0]
    notes = []
    for value, color in zip(order, draw.colors(len(order))):
        label = ", ".join(parameter_value(k, v) for k, v in zip(bykeys, value)) or None
        rows = sorted((p for p in groups[value] if p.value[0] is not None),
                      key=lambda p: xaxis.position(p.params.get(key)))
        x = np.array([xaxis.position(p.params.get(key)) for p in rows], dtype=float)
        mean = np.array([p.value[0] for p in rows], dtype=float)
        ci = np.array([np.nan if p.value[1] is None else p.value[1] for p in rows], dtype=float)
        if len(set(x)) < len(x):  # other keys vary: one mark per design point, no line
            notes.append("several design points per x (other swept keys vary): each point "
                         "with its 95% confidence interval, no band")
            ax.errorbar(x, mean, yerr=np.nan_to_num(ci), fmt="o", ms=3, color=color,
                        capsize=2, lw=0.8, label=label)
            continue
        ax.plot(x, mean, "o-", color=color, ms=4, lw=1.2, label=label)
        ax.fill_between(x, mean - ci, mean + ci, color=color, alpha=0.22, lw=0)
        if np.isnan(ci).any():
            notes.append("no band where a design point has fewer than two members done")
    lines = {k: [StudyJob(0, "", "done", p.params, p.value[0]) for p in g]
             for k, g in groups.items()}
    study_plots.finish_sweep(ax, options(), study, key, metric, xaxis, lines, bykeys)
    ax.set_title("")
    ax.set_ylabel(metric_label(metric) + ", mean")
    members = sum(p.value[2] or 0 for p in points)
    diverged = sum(p.value[3] or 0 for p in points)
    notes.append(f"band: 95% confidence interval of the mean over each point's members "
                 f"({members} members, {diverged} diverged)")
    return fig, list(dict.fromkeys(notes)), by


def render(fig, points):
    """(bytes, MIME type) of a figure: PNG above VECTOR_POINTS points, else SVG."""
    buf = io.BytesIO()
    if points > VECTOR_POINTS:
        fig.savefig(buf, format="png", dpi=DPI)
        mime = "image/png"
    else:
        with plt.rc_context({"svg.fonttype": "none"}):  # text as text: a fifth of the size
            fig.savefig(buf, format="svg", metadata={"Date": None})
        mime = "image/svg+xml"
    plt.close(fig)
    return buf.getvalue(), mime


def caption_of(key, metric, by, notes):
    text = f"{metric_label(metric)} against {parameter_label(key)}"
    if by:
        text += f"; a line per {parameter_label(by)}"
    return plain(text + "".join(f"; {n}" for n in notes))
