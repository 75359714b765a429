"""Plot kind boundary: the bracket a boundary study found for each design point (the view
b_<study>) against one of the design points' keys, a line per value of --by."""
import numpy as np
from matplotlib.lines import Line2D

from . import draw
from .labels import parameter_label, parameter_value
from .queries import quote_identifier, view_columns
from .source import Database, PlotError
from .study_plots import Axis, resolve_key

FIXED = ["point", "low", "high", "criterion_low", "criterion_high", "evaluations", "outcome",
         "note"]
OTHER = {"none_in_range": ("no boundary in range (dotted: the range)", "0.55"), "not_monotone": ("not monotone", None),
         "failed": ("failed", "crimson"), "searching": ("searching", "0.55")}


def load(args):
    """(study, searched key, design-point rows as dicts): the rows of b_<study>."""
    db = Database(args.db)
    study = db.study(args.study)
    view = "b_" + study.name
    columns = view_columns(db.con, view)
    if not columns:
        raise PlotError(f"{args.db}: study '{study.name}' is not a boundary study (no view "
                        f"{view}; its sweep has no boundary: block)")
    others = [c for c in columns if c not in FIXED]
    searched = [k for k in study.swept if k.replace(".", "_") not in others]
    rows = [dict(zip(columns, r)) for r in db.con.execute(
        f"SELECT * FROM {quote_identifier(view)} ORDER BY point")]
    if not rows:
        raise PlotError(f"{args.db}: study '{study.name}' has no design point searched yet "
                        "(`cyclo run` runs it)")
    keys = {k: k.replace(".", "_") for k in study.swept if k.replace(".", "_") in others}
    for r in rows:
        r["params"] = {k: r[c] for k, c in keys.items()}
    study.swept = list(keys)  # the design points' keys: --x and --by name one of them
    return study, searched[0] if searched else "the searched key", rows


def boundary(args):
    study, searched, rows = load(args)
    xkey = resolve_key(study, args.x, "--x")
    bykey = resolve_key(study, args.by, "--by") if args.by else None
    if bykey == xkey:
        raise PlotError("--by must name another parameter than --x")
    xaxis = Axis([r["params"][xkey] for r in rows])
    if not xaxis.numeric:
        raise PlotError(f"--x {args.x}: its values are not all numbers")
    groups = {}
    for r in rows:
        groups.setdefault(r["params"].get(bykey) if bykey else None, []).append(r)
    fig, axes = draw.new_figure(args, note_band=True)
    ax = axes[0][0]
    notes, seen, shades = [], set(), []
    for (value, group), color in zip(sorted(groups.items(), key=lambda g: str(g[0])),
                                     draw.colors(len(groups))):
        label = parameter_value(bykey, value) if bykey else None
        notes += _draw_group(ax, group, xkey, color, label, seen, shades)
    logy = args.logy if args.logy is not None else _auto_log(rows)
    if logy:
        ax.set_yscale("log")
    if xaxis.auto_log() if args.logx is None else args.logx:
        ax.set_xscale("log")
    if args.ylim:
        ax.set_ylim(*draw.parse_limits(args.ylim, "--ylim", logy))
    if args.xlim:
        ax.set_xlim(*draw.parse_limits(args.xlim, "--xlim", False))
    # The side where the criterion holds, shaded to the edge of the final y range.
    limits = ax.get_ylim()
    for x, mid, below, color in shades:
        ax.fill_between(x, mid, limits[0] if below else limits[1], color=color, alpha=0.08, lw=0)
    ax.set_ylim(limits)
    ax.set_xlabel(parameter_label(xkey))
    ax.set_ylabel(parameter_label(searched) + ", boundary")
    ax.set_title(f"study {study.name}: the bracket of each design point", fontsize=9)
    ax.grid(True, which="both", lw=0.3, alpha=0.5)
    handles, labels = ax.get_legend_handles_labels()
    for outcome in OTHER:
        if outcome in seen:
            text, c = OTHER[outcome]
            handles.append(Line2D([], [], ls=":" if outcome == "none_in_range" else "",
                                  marker="" if outcome == "none_in_range" else "x",
                                  color=c or "0.3"))
            labels.append(text)
    if handles:
        ax.legend(handles, labels, fontsize=8,
                  title=parameter_label(bykey) if bykey else None, title_fontsize=8)
    if notes:
        draw.add_note(fig, "; ".join(dict.fromkeys(notes)))
    draw.save(fig, args)


def _auto_log(rows):
    values = [v for r in rows for v in (r["low"], r["high"]) if v is not None]
    return bool(values) and min(values) > 0 and max(values) / min(values) > 10 ** 1.5


def _draw_group(ax, rows, xkey, color, label, seen, shades):
    """The found brackets as bars joined at their middles (the criterion's side shaded
    lightly); other outcomes as their own marks."""
    notes = []
    found = sorted((r for r in rows if r["outcome"] in ("found", "not_monotone")),
                   key=lambda r: r["params"][xkey])
    if found:
        x = np.array([r["params"][xkey] for r in found], dtype=float)
        low = np.array([r["low"] for r in found], dtype=float)
        high = np.array([r["high"] for r in found], dtype=float)
        mid = np.sqrt(low * high) if (low > 0).all() else (low + high) / 2
        ax.vlines(x, low, high, color=color, lw=3, alpha=0.8)
        ax.plot(x, mid, "-", color=color, lw=1.2, label=label)
        # The side where the criterion holds, when every point has it on the same side.
        sides = {r["criterion_low"] for r in found}
        if len(sides) == 1 and len(found) > 1:
            shades.append((x, mid, sides == {1}, color))
            notes.append("shaded: where the criterion holds")
        bad = [r for r in found if r["outcome"] == "not_monotone"]
        if bad:
            seen.add("not_monotone")
            ax.scatter([r["params"][xkey] for r in bad], [np.sqrt(r["low"] * r["high"])
                                                          for r in bad],
                       marker="x", s=50, color="0.3", zorder=3)
            notes.append(f"{len(bad)} not monotone (b_ view, column note)")
    for r in rows:
        if r["outcome"] in ("found", "not_monotone"):
            continue
        seen.add(r["outcome"])
        _, c = OTHER[r["outcome"]]
        if r["outcome"] == "none_in_range" and r["low"] is not None:
            ax.vlines(r["params"][xkey], r["low"], r["high"], color=color, lw=1, ls=":")
        elif r["low"] is not None:
            ax.scatter([r["params"][xkey]], [r["low"]], marker="x", s=50, color=c, zorder=3)
    counts = {o: sum(r["outcome"] == o for r in rows) for o in OTHER}
    notes += [f"{n} {OTHER[o][0]}" for o, n in counts.items() if n]
    return notes
