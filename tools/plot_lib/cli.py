"""The command line of tools/plot: one subcommand per plot kind."""
import argparse
import sqlite3
import sys

from .source import PlotError

DESCRIPTION = """\
The paper's figures from a cyclo results database (cyclo run) or a `cyclo simulate`
output directory. Writes a PNG, or an SVG when the -o name ends in .svg. Exit 0 when the
figure was written, 2 on bad input (a one-line message on stderr)."""

EXAMPLES = {
    "timeseries": """\
examples:
  tools/plot timeseries --dir out/paper --channels torque_out -o torque.png
  tools/plot timeseries --db results.db --job 3fa2 9c01 --channels torque_out --window 0.30 0.32 -o fig13.png
  tools/plot timeseries --dir out/paper --channels 'elastic_w1_[01]?' -o fig14.png   (globs)

Channels of one unit share an axis; each further unit gets a panel below. Lines of several
runs are labelled by the swept values that tell them apart; --labels A,B names the runs
instead, in the order given. --ylim LO,HI fixes the value range (channels of one unit
only); the time range is --window. With --window T0 T1 the figure has the full run on the
left (the window shaded) and the enlarged detail on the right, as the paper's figure pairs;
--window-only draws just the detail. Long series are decimated to each pixel column's
minimum and maximum, so peaks are kept.""",
    "sweep": """\
examples:
  tools/plot sweep --db results.db --study h_sensitivity --x profile.fd_step --y torque_out_p2p -o h.png
  tools/plot sweep --db results.db --study grid --x profile.points --y convergence_time --by contact.damping -o n.png
  tools/plot sweep --db results.db --study damping --x contact.damping --y efficiency --by contact.damping_depth,contact.friction.mu --labels A,B,C,D -o e.png

A line per value of --by (or per combination of two keys, --by KEY1,KEY2) joins the mean
of the done jobs at each x; --labels names the lines, in legend order. An optional key left
unset (stiffness.k_max: null, SQL NULL) is the value 'none': a legend entry, or a category
on x (--where KEY=none picks it). Diverged jobs are crosses (x), failed ones plus signs
(+), at their metric value, or at the bottom edge when it is undefined; --omit-failed
leaves them out with a note. The x axis is logarithmic when the values are positive and
span more than 1.5 decades (--logx / --no-logx to force); --xlim and --ylim LO,HI fix the
ranges (--ylim -1,2 works: a negative LO is not taken for an option). In a study with
members (ensemble: {members: M}) each point is a design point's mean over its members, with
the band of its 95% confidence interval (the view s_STUDY); --whiskers adds the members'
min and max.""",
    "heatmap": """\
example:
  tools/plot heatmap --db results.db --study grid --x profile.points --y contact.damping --z torque_out_p2p -o grid.png

One cell per pair of values (evenly spaced, labelled with the values; an optional key left
unset is the value 'none', after the others), the mean of the done jobs there; grey = no
value, a red cross = diverged (x) or failed (+) with no done job.""",
    "profile": """\
example:
  tools/cyclo profile studies/cases/paper.yaml --set profile.points=600 -o profile.csv
  tools/plot profile --csv profile.csv -o fig1.png

The wheel in its own frame (millimetres), points coloured by the curvature radius R
(column R, the case's method, bounded; --exact: R_exact). --color signed (default): R on
a diverging map, log scaled so that the colour deepens as |R| shrinks: red concave, blue
convex, white where the profile is flat (the inflection points); --color log: log10 |R|
on a sequential map, sign not shown. The 16 sleeves (radius q) are drawn at the conjugate
position of input angle 0 (wheel centre at (e, 0), wheel frame rotated by -pi/15),
transformed into the wheel frame. A right-hand panel enlarges the pit at sleeve 01
(--no-detail for the whole profile only). --radius adds a panel below: |R| (dots) and
|R_exact| (line) against the arc length s, log scaled, blue convex, red concave, and the
bound R_max as a dashed line (--r-max, else the largest |R| when several points share it
exactly: the bounded ones; `cyclo profile` reports their number on stderr).""",
    "boundary": """\
examples:
  tools/plot boundary --db results.db --study dt_boundary --x contact.damping -o b.png
  tools/plot boundary --db results.db --study dt_boundary --x contact.damping --by stiffness.model -o b.png

A boundary study (a sweep with a boundary: block) has one row per design point in its view
b_<study>: the bracket [low, high] its bisection ended with. Each found bracket is a bar
from low to high at the design point's --x, the bars of one value of --by joined at their
middles (geometric when positive), the side where the criterion holds (the same for every
point of the line) lightly shaded. A bracket whose metric was not monotone is marked x; a
design point with no boundary in range is its whole range, dotted grey; failed and
unfinished searches are grey or red crosses, counted in the note. The y axis (the searched
key) is logarithmic when the brackets span more than 1.5 decades (--logy / --no-logy).""",
    "spectrum": """\
examples:
  tools/plot spectrum --db results.db --job 3fa2 -o spectrum.png
  tools/plot spectrum --dir out/paper --window 0.25 0.5 --logy -o spectrum.png
  tools/plot spectrum --dir out/exact out/n1000 --labels exact,N=1000 --logy --fmax 3000 -o s.png

Amplitude spectrum (numpy rfft, single-sided, a sinusoid of amplitude A shows A) of the
channel over the steady-state window (--window, else the case's metrics.window), resampled
to a uniform grid, mean removed, Hann window; several runs are drawn over each other, one
colour each. Dashed lines: the mesh frequency z_k f_in (z_k sleeves, f_in = mean omega_in /
2 pi over the window, of the first run) and its harmonics; dash-dotted: the point-passing
frequency N f_in / z_s (N = profile.points of the run's case, z_s = z_k - 1 lobes; 2222 Hz
for the paper's gearbox; none for contact.search: exact), when it is within the plotted
range (--fmax or --xlim LO,HI to reach it).""",
}


def _common(p):
    p.add_argument("-o", "--output", required=True, metavar="FILE",
                   help="the figure: FILE.png or FILE.svg")
    p.add_argument("--size", nargs=2, type=float, metavar=("W", "H"),
                   help="figure size in inches (default 8 4.5; profile --radius: 8 7.5)")
    p.add_argument("--dpi", type=int, default=100, help="pixels per inch (default 100)")
    p.add_argument("--title", help="a title over the figure")


def _run_options(p):
    p.add_argument("--db", metavar="DATABASE", help="a cyclo results database")
    p.add_argument("--job", nargs="+", metavar="ID",
                   help="job ids (any unique prefix) in --db; they need a stored time series")
    p.add_argument("--dir", nargs="+", metavar="DIR", help="output directories of cyclo simulate")


def _study_options(p):
    p.add_argument("--db", required=True, metavar="DATABASE", help="a cyclo results database")
    p.add_argument("--study", required=True, metavar="NAME", help="the study's name")
    p.add_argument("--where", action="append", metavar="KEY=VALUE",
                   help="keep only the jobs with this swept value (repeatable)")


def _limits(p, x=True):
    if x:
        p.add_argument("--xlim", metavar="LO,HI", help="the x axis range")
    p.add_argument("--ylim", metavar="LO,HI", help="the y axis range")


def _labels(p, what):
    p.add_argument("--labels", metavar="A,B,...", help=f"legend names, one per {what}, "
                   "instead of the automatic labels")


def _window(p, text):
    p.add_argument("--window", nargs=2, type=float, metavar=("T0", "T1"), help=text)


def _subparser(sub, name, help_text):
    return sub.add_parser(name, help=help_text, description=help_text, epilog=EXAMPLES[name],
                          formatter_class=argparse.RawDescriptionHelpFormatter)


def build_parser():
    parser = argparse.ArgumentParser(prog="tools/plot", description=DESCRIPTION,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="kind", required=True, metavar="KIND")

    p = _subparser(sub, "timeseries", "channels of one or several runs against time")
    _run_options(p)
    p.add_argument("--channels", required=True, metavar="LIST",
                   help="comma-separated channel names or glob patterns, e.g. torque_out,torque_in")
    _window(p, "also draw the enlarged detail T0..T1 [s]")
    p.add_argument("--window-only", action="store_true", help="draw only the --window detail")
    _labels(p, "run")
    _limits(p, x=False)
    p.set_defaults(func=lambda a: _kind("series_plots").timeseries(a))

    p = _subparser(sub, "sweep", "a metric against a swept parameter, a line per value of --by")
    _study_options(p)
    p.add_argument("--x", required=True, metavar="KEY", help="swept parameter, e.g. profile.points")
    p.add_argument("--y", required=True, metavar="METRIC", help="metric, e.g. torque_out_p2p")
    p.add_argument("--by", metavar="KEY[,KEY2]",
                   help="one or two more swept parameters: one line per value (combination)")
    _labels(p, "line")
    _limits(p)
    p.add_argument("--logx", action=argparse.BooleanOptionalAction, default=None,
                   help="logarithmic x axis (default: when positive values span > 1.5 decades)")
    p.add_argument("--logy", action="store_true", help="logarithmic y axis")
    p.add_argument("--omit-failed", action="store_true",
                   help="leave out diverged and failed jobs (a note counts them)")
    p.add_argument("--whiskers", action="store_true",
                   help="a study with members (ensemble:): also the members' min and max")
    p.set_defaults(func=lambda a: _kind("study_plots").sweep(a))

    p = _subparser(sub, "heatmap", "a metric over two swept parameters")
    _study_options(p)
    p.add_argument("--x", required=True, metavar="KEY", help="swept parameter along x")
    p.add_argument("--y", required=True, metavar="KEY", help="swept parameter along y")
    p.add_argument("--z", required=True, metavar="METRIC", help="metric, the colour")
    p.add_argument("--logz", action="store_true", help="logarithmic colour scale")
    p.set_defaults(func=lambda a: _kind("study_plots").heatmap(a))

    p = _subparser(sub, "boundary", "where a boundary study's criterion changes, against a key")
    p.add_argument("--db", required=True, metavar="DATABASE", help="a cyclo results database")
    p.add_argument("--study", required=True, metavar="NAME", help="a boundary study's name")
    p.add_argument("--x", required=True, metavar="KEY",
                   help="a key of the design points, e.g. contact.damping")
    p.add_argument("--by", metavar="KEY", help="another key of the design points: a line each")
    _limits(p)
    p.add_argument("--logx", action=argparse.BooleanOptionalAction, default=None,
                   help="logarithmic x axis (default: when positive values span > 1.5 decades)")
    p.add_argument("--logy", action=argparse.BooleanOptionalAction, default=None,
                   help="logarithmic y axis (default: when the brackets span > 1.5 decades)")
    p.set_defaults(func=lambda a: _kind("boundary_plot").boundary(a))

    p = _subparser(sub, "profile", "the discretized wheel profile and the sleeves (Fig. 1)")
    p.add_argument("--csv", required=True, metavar="FILE", help="output of cyclo profile -o FILE")
    p.add_argument("--color", choices=("signed", "log"), default="signed",
                   help="signed R on a diverging map (default), or log10 |R|")
    p.add_argument("--exact", action="store_true", help="colour by R_exact instead of R")
    p.add_argument("--detail", action=argparse.BooleanOptionalAction, default=True,
                   help="a panel enlarging the pit at sleeve 01 (default on)")
    p.add_argument("--eccentricity", type=float, default=0.0028, metavar="E", help="e [m]")
    p.add_argument("--pitch-radius", type=float, default=0.064, metavar="R", help="R_p [m]")
    p.add_argument("--sleeve-radius", type=float, default=0.006, metavar="Q", help="q [m]")
    p.add_argument("--sleeves", type=int, default=16, metavar="Z", help="z_k")
    p.add_argument("--radius", action="store_true",
                   help="a panel below: |R| and |R_exact| against arc length s, log scaled")
    p.add_argument("--r-max", type=float, metavar="R",
                   help="the bound R_max [m] to draw (default: found in the R column)")
    p.set_defaults(func=lambda a: _kind("profile_plot").profile(a))

    p = _subparser(sub, "spectrum",
                   "amplitude spectrum of the output torque of one run, or of several")
    _run_options(p)
    _labels(p, "run")
    p.add_argument("--channel", default="torque_out", help="the channel (default torque_out)")
    _window(p, "the steady-state window [s] (default: the case's metrics.window)")
    p.add_argument("--fmax", type=float, metavar="HZ",
                   help="upper frequency (default: 8.5 mesh frequencies, at most Nyquist)")
    p.add_argument("--logy", action="store_true", help="logarithmic amplitude axis")
    _limits(p)
    p.set_defaults(func=lambda a: _kind("series_plots").spectrum(a))

    for p in sub.choices.values():
        _common(p)
    return parser


def _kind(module):
    """Imports a kind's module (and matplotlib) only when it runs: --help stays fast."""
    import importlib
    return importlib.import_module(f"{__package__}.{module}")


LIMIT_OPTIONS = ("--xlim", "--ylim")


def _join_limits(argv):
    """--ylim -1,2 -> --ylim=-1,2: argparse would take a negative LO for an option."""
    out = []
    for a in argv:
        if out and out[-1] in LIMIT_OPTIONS and a[:1] == "-" and a[1:2] in "0123456789.":
            out[-1] += "=" + a
        else:
            out.append(a)
    return out


def main(argv=None):
    args = build_parser().parse_args(_join_limits(sys.argv[1:] if argv is None else argv))
    try:
        from .draw import check_output
        check_output(args.output)
        args.func(args)
    except (PlotError, sqlite3.Error, OSError) as e:  # bad input or environment, not a bug
        print(f"plot: error: {e}", file=sys.stderr)
        return 2
    return 0
