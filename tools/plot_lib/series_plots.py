"""Plot kinds of recorded runs: timeseries (channels against time, optionally with an
enlarged detail) and spectrum (amplitude spectrum of one channel)."""
import math

import numpy as np

from . import draw
from .labels import axis_label, channel_label, parameter_value, with_unit
from .source import Database, PlotError, open_dir


def load_runs(args, single=False):
    """The runs named by --db/--job and --dir, labelled for legends."""
    jobs, dirs = args.job or [], args.dir or []
    if jobs and not args.db:
        raise PlotError("--job needs --db DATABASE")
    if args.db and not jobs:
        raise PlotError("--db needs --job ID (a unique prefix of a job id will do)")
    if not jobs and not dirs:
        raise PlotError("name a run: --db DATABASE --job ID, or --dir DIR (of cyclo simulate)")
    if single and len(jobs) + len(dirs) > 1:
        raise PlotError("this kind takes one run: one --job or one --dir")
    runs = []
    if jobs:
        db = Database(args.db)
        runs += [db.series(j) for j in jobs]
    runs += [open_dir(d) for d in dirs]
    _label_by_parameters(runs)
    return runs


def _label_by_parameters(runs):
    """Legend labels: the swept values that tell the runs apart (as the paper's 'h = 1e-4'),
    else the job id prefix or directory name."""
    if len(runs) < 2:
        return
    keys = sorted({k for r in runs for k in r.params})
    differing = [k for k in keys if len({repr(r.params.get(k)) for r in runs}) > 1]
    for r in runs:
        if differing and all(k in r.params for k in differing):
            r.label = ", ".join(parameter_value(k, r.params[k]) for k in differing)


# --- timeseries --------------------------------------------------------------------------

def timeseries(args):
    runs = load_runs(args)
    if args.labels:
        for r, name in zip(runs, draw.parse_labels(args.labels, len(runs), "one per run")):
            r.label = name
    specs = [c.strip() for c in args.channels.split(",") if c.strip()]
    if not specs:
        raise PlotError("--channels: name at least one channel")
    names = runs[0].resolve(specs)
    for r in runs[1:]:
        r.resolve(names)
    groups = _by_unit(names)
    ylim = draw.parse_limits(args.ylim, "--ylim") if args.ylim else None
    if ylim and len(groups) > 1:
        raise PlotError(f"--ylim {args.ylim}: the channels have {len(groups)} units (one panel "
                        "each); expected channels of one unit")
    named = len(runs) > 1 or bool(args.labels)  # lines carry the run's label
    data = [(r, r.get(["t"] + names)) for r in runs]
    full, detail = _panels(args, data)
    spans = [p for p in (full, detail) if p]
    shade = detail if full and detail else None  # the detail's place in the full run
    fig, axes = draw.new_figure(args, len(groups), len(spans), sharex="col")
    for row, group in enumerate(groups):
        for col, span in enumerate(spans):
            _draw_panel(axes[row][col], data, group, span, shade if col == 0 else None, named)
            if ylim:
                axes[row][col].set_ylim(*ylim)
        axes[row][0].set_ylabel(axis_label(group))
    _legends(fig, axes, data, groups, named)
    for col in range(len(spans)):
        axes[-1][col].set_xlabel(with_unit("Time", "s"))
    if shade:
        axes[0][-1].set_title("enlarged detail", fontsize=9, loc="right")
    draw.save(fig, args)


def _by_unit(names):
    groups = {}
    for n in names:
        groups.setdefault(channel_label(n).unit, []).append(n)
    return list(groups.values())


def _panels(args, data):
    """(full span, detail span): the whole run and --window, or only the window."""
    t_lo = min(d["t"][0] for _, d in data)
    t_hi = max(d["t"][-1] for _, d in data)
    if not args.window:
        if args.window_only:
            raise PlotError("--window-only needs --window T0 T1")
        return (t_lo, t_hi), None
    t0, t1 = args.window
    if not t0 < t1:
        raise PlotError(f"--window {t0:g} {t1:g}: the start must be before the end")
    if t1 < t_lo or t0 > t_hi:
        raise PlotError(f"--window {t0:g} {t1:g}: outside the recorded time {t_lo:g}..{t_hi:g} s")
    return (None if args.window_only else (t_lo, t_hi)), (t0, t1)


def _draw_panel(ax, data, names, span, shade, named):
    t0, t1 = span
    lines = [(r, n) for r, _ in data for n in names]
    points = 0
    for (run, name), color in zip(lines, draw.colors(len(lines))):
        d = next(d for r, d in data if r is run)
        s = draw.window_slice(d["t"], t0, t1)
        t, y = draw.decimate(d["t"][s], d[name][s])
        points += len(t)
        ax.plot(t, y, lw=0.8, color=color, label=_line_label(run, name, names, named))
    if points > draw.RASTERIZE_ABOVE:
        for line in ax.get_lines():
            line.set_rasterized(True)
    ax.set_xlim(t0, t1)
    ax.grid(True, lw=0.3, alpha=0.5)
    if shade:
        ax.axvspan(*shade, color="0.85", zorder=0)


def _line_label(run, name, names, named):
    """The detail when the axis shows one quantity (its name is the y label), else the name;
    prefixed by the run when there are several or --labels names them."""
    label = channel_label(name)
    one_quantity = len({channel_label(n).quantity for n in names}) == 1
    channel = label.detail if one_quantity and label.detail else label.name()
    if not named:
        return channel
    return run.label if len(names) == 1 else f"{run.label}: {channel}"


def _legends(fig, axes, data, groups, named):
    """A legend per row, inside its first panel; a row of many lines (the 16 sleeves) gets
    a strip at the right of the figure instead, when it is the only such row."""
    counts = [len(data) * len(g) for g in groups]
    crowded = [row for row, n in enumerate(counts) if n > 8]
    for row, (group, n) in enumerate(zip(groups, counts)):
        ax = axes[row][0]
        if n == 1 and not channel_label(group[0]).detail and not named:
            continue  # the y label says it all
        if len(crowded) == 1 and row == crowded[0]:
            ncol = math.ceil(n / 24)
            fig.get_layout_engine().set(rect=(0, 0, 1 - 0.2 * ncol, 1))
            fig.legend(*ax.get_legend_handles_labels(), loc="upper left", ncol=ncol,
                       bbox_to_anchor=(1.005 - 0.2 * ncol, 0.99), fontsize=6 if n > 16 else 7,
                       frameon=False)
        else:
            ax.legend(fontsize=6 if n > 4 else 8, ncol=math.ceil(n / 8), loc="upper right",
                      framealpha=0.7)


# --- spectrum ----------------------------------------------------------------------------

def amplitude_spectrum(t, y):
    """Single-sided amplitude spectrum of y(t): resampled to a uniform grid (adaptive steps),
    mean removed, Hann window, scaled so that a sinusoid of amplitude A shows A."""
    ok = np.isfinite(y)
    t, y = t[ok], y[ok]
    if len(t) < 16:
        raise PlotError(f"only {len(t)} samples in the window: too few for a spectrum")
    dt = float(np.median(np.diff(t)))
    n = int(round((t[-1] - t[0]) / dt)) + 1
    grid = t[0] + dt * np.arange(n)
    v = np.interp(grid, t, y)
    v -= v.mean()
    w = np.hanning(n)
    amp = 2 * np.abs(np.fft.rfft(v * w)) / w.sum()
    return np.fft.rfftfreq(n, dt), amp


def spectrum(args):
    runs = load_runs(args)
    if args.labels:
        for r, name in zip(runs, draw.parse_labels(args.labels, len(runs), "one per run")):
            r.label = name
    several = len(runs) > 1
    # One spectrum per run: (run, f, amp, f_in, window).
    spectra = [_run_spectrum(args, run) for run in runs]
    f_top = max(f[-1] for _, f, _, _, _ in spectra)
    f_in = spectra[0][3]
    z_k = runs[0].case_value("gearbox.sleeves", 16)
    if args.xlim and args.fmax:
        raise PlotError(f"--xlim {args.xlim} and --fmax {args.fmax:g}: expected one of them")
    f_lo, f_max = draw.parse_limits(args.xlim, "--xlim") if args.xlim else (0, args.fmax or (
        min(f_top, 8.5 * z_k * f_in) if f_in > 0 else f_top))
    ylim = draw.parse_limits(args.ylim, "--ylim", args.logy) if args.ylim else None
    fig, axes = draw.new_figure(args)
    ax = axes[0][0]
    colors = draw.colors(len(runs)) if several else ["C0"]
    for (run, f, amp, _, _), color in zip(spectra, colors):
        keep = (f >= f_lo) & (f <= f_max)
        if args.xlim and keep.sum() < 2:
            raise PlotError(f"--xlim {args.xlim}: fewer than 2 frequencies of the spectrum "
                            f"(0..{f[-1]:.4g} Hz, step {f[1]:.3g} Hz) in the range")
        ax.plot(f[keep], amp[keep], lw=0.8, color=color, label=run.label if several else None)
    if f_in > 0:
        _mark_harmonics(ax, z_k * f_in, f_lo, f_max, z_k)
    for (run, _, _, run_f_in, _), color in zip(spectra, colors):
        if run_f_in > 0:
            _mark_point_passing(ax, run, run_f_in, z_k - 1, f_lo, f_max,
                                color if several else POINT_PASSING_COLOR, several)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8, loc="upper right", bbox_to_anchor=(1, 0.93))
    ax.set_xlim(f_lo, f_max)
    if args.logy:
        ax.set_yscale("log")
    if ylim:
        ax.set_ylim(*ylim)
    label = channel_label(spectra[0][0].resolve([args.channel])[0])
    ax.set_xlabel(with_unit("Frequency", "Hz"))
    ax.set_ylabel(with_unit(f"{label.name()} amplitude", label.unit))
    windows = {w for *_, w in spectra}
    t0, t1 = spectra[0][4]
    span = f"t = {t0:g}..{t1:g} s" if len(windows) == 1 else "each run's window"
    ax.set_title(f"{'' if several else runs[0].label + ': '}{span}, mean removed, Hann window",
                 fontsize=9)
    ax.grid(True, lw=0.3, alpha=0.5)
    draw.save(fig, args)


def _run_spectrum(args, run):
    """(run, frequencies, amplitudes, f_in, (t0, t1)) of the channel over the run's window."""
    channel = run.resolve([args.channel])[0]
    have_speed = "omega_in" in run.columns
    d = run.get(["t", channel] + (["omega_in"] if have_speed else []))
    t0, t1 = _steady_window(args, run, d["t"])
    sel = (d["t"] >= t0) & (d["t"] <= t1)
    f, amp = amplitude_spectrum(d["t"][sel], d[channel][sel])
    speed = run.case_value("drive.speed_rpm", 0)  # a number, or a profile (a map)
    f_in = (np.mean(d["omega_in"][sel]) / (2 * np.pi) if have_speed
            else (speed if isinstance(speed, (int, float)) else 0) / 60)
    return run, f, amp, f_in, (t0, t1)


def _steady_window(args, run, t):
    """--window, else the case's metrics.window, else the second half; within the data."""
    window = args.window or run.case_value("metrics.window") or [t[-1] / 2, t[-1]]
    t0, t1 = max(float(window[0]), t[0]), min(float(window[1]), t[-1])
    if not t0 < t1:
        raise PlotError(f"window {window[0]:g}..{window[1]:g} s: outside the recorded time "
                        f"{t[0]:g}..{t[-1]:g} s (set --window T0 T1)")
    return t0, t1


def _mark_harmonics(ax, f_mesh, f_lo, f_max, z_k):
    """The mesh frequency and its harmonics within f_lo..f_max, numbered at the top."""
    ks = [k for k in range(1, int(f_max / f_mesh) + 1) if k * f_mesh >= f_lo]
    for k in ks:
        ax.axvline(k * f_mesh, color="C3", lw=0.7, ls="--", alpha=0.7,
                   label=f"mesh frequency $z_k f_{{in}}$ = {z_k} x {f_mesh / z_k:.4g} Hz = "
                         f"{f_mesh:.4g} Hz, harmonics" if k == ks[0] else None)
        ax.text(k * f_mesh, 0.98, f" {k}", transform=ax.get_xaxis_transform(), color="C3",
                fontsize=7, va="top")


POINT_PASSING_COLOR = "C2"


def point_passing_frequency(run, f_in, z_s):
    """N f_in / z_s [Hz]: the rate at which the N profile points of a wheel pass one sleeve
    (z_s lobes; MODEL.md §1-2); None when the run's case does not give N, or when its contact
    search is exact (the continuous profile: no points pass)."""
    if run.case_value("contact.search") == "exact":
        return None
    n = run.case_value("profile.points")
    if not isinstance(n, (int, float)) or n <= 0 or z_s <= 0:
        return None
    return n * f_in / z_s


def _mark_point_passing(ax, run, f_in, z_s, f_lo, f_max, color, named):
    """A labelled line at the run's point-passing frequency, when it is in the plotted
    range; named: the label says which run."""
    f_p = point_passing_frequency(run, f_in, z_s)
    if f_p is None or not f_lo <= f_p <= f_max:
        return
    n = run.case_value("profile.points")
    ax.axvline(f_p, color=color, lw=1.0, ls="-.",
               label=f"{run.label + ': ' if named else ''}point passing $N f_{{in}} / z_s$ = "
                     f"{n:g} x {f_in:.4g} / {z_s} Hz = {f_p:.4g} Hz")
