"""Figure helpers shared by the plot kinds: a figure of the requested size, notes, saving,
peak-preserving decimation of long series."""
import os
import tempfile

if not os.access(os.path.expanduser("~"), os.W_OK):  # matplotlib wants a writable cache
    os.environ.setdefault("MPLCONFIGDIR", os.path.join(tempfile.gettempdir(),
                                                       f"cyclo-mpl-{os.getuid()}"))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .labels import value_text  # noqa: E402
from .source import PlotError  # noqa: E402

FORMATS = (".png", ".svg")
DEFAULT_SIZE = (8.0, 4.5)  # inches, when --size is not given
RASTERIZE_ABOVE = 20000  # points in one axes beyond which SVG lines become a bitmap


def check_output(path):
    ext = os.path.splitext(path)[1].lower()
    if ext not in FORMATS:
        raise PlotError(f"{path}: the output must end in {' or '.join(FORMATS)}")
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        raise PlotError(f"{path}: no such directory {parent}")


def new_figure(args, nrows=1, ncols=1, note_band=False, default_size=DEFAULT_SIZE, **kwargs):
    """A constrained-layout figure of args.size inches (else default_size) at args.dpi; axes
    as a 2-D array. note_band leaves a strip at the bottom for add_note."""
    fig, axes = plt.subplots(nrows, ncols, figsize=args.size or default_size, dpi=args.dpi,
                             squeeze=False, layout="constrained", **kwargs)
    if note_band:
        fig.get_layout_engine().set(rect=(0, 0.045, 1, 0.955))
    return fig, axes


def add_note(fig, text):
    fig.text(0.01, 0.01, text, fontsize=7, color="0.3", ha="left", va="bottom")


def save(fig, args):
    if args.title:
        fig.suptitle(args.title)
    fig.savefig(args.output, dpi=args.dpi)
    plt.close(fig)
    print(f"plot: wrote {args.output}")


def colors(n):
    """n distinguishable colours: tab10 while it lasts, then samples of a colour map."""
    if n <= 10:
        return [plt.get_cmap("tab10")(i) for i in range(n)]
    return [plt.get_cmap("viridis")(x) for x in np.linspace(0, 0.92, n)]


def decimate(t, y, buckets=2000):
    """At most ~2 points per bucket: each bucket's minimum and maximum, in time order, so
    that peaks survive (plain striding would drop the paper's torque impulses)."""
    n = len(t)
    if n <= 2 * buckets:
        return t, y
    size = n // buckets
    m = size * buckets
    low = np.where(np.isnan(y[:m]), np.inf, y[:m]).reshape(buckets, size)
    high = np.where(np.isnan(y[:m]), -np.inf, y[:m]).reshape(buckets, size)
    start = np.arange(buckets) * size
    keep = np.concatenate([start + low.argmin(axis=1), start + high.argmax(axis=1),
                           np.arange(m, n), [0, n - 1]])
    keep = np.unique(keep)
    return t[keep], y[keep]


def window_slice(t, t0, t1):
    """Indices of t in [t0, t1], with one sample either side so lines reach the edges."""
    i0 = max(np.searchsorted(t, t0, side="left") - 1, 0)
    i1 = min(np.searchsorted(t, t1, side="right") + 1, len(t))
    return slice(i0, i1)


def parse_limits(text, option, log=False):
    """--ylim LO,HI -> (LO, HI): two finite numbers, LO < HI, LO > 0 on a log axis."""
    try:
        lo, hi = (float(v) for v in text.split(","))
    except ValueError:
        raise PlotError(f"{option} {text}: expected LO,HI (two numbers, e.g. {option} 0,2.5)") \
            from None
    if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
        raise PlotError(f"{option} {text}: expected LO,HI with LO < HI, both finite")
    if log and lo <= 0:
        raise PlotError(f"{option} {text}: the axis is logarithmic, expected LO > 0")
    return lo, hi


def parse_labels(text, expected, what):
    """--labels A,B,... -> the names, exactly one per run or line."""
    names = [n.strip() for n in text.split(",")]
    if len(names) != expected:
        raise PlotError(f"--labels {text}: {len(names)} names given, {expected} expected "
                        f"({what})")
    if not all(names):
        raise PlotError(f"--labels {text}: an empty name; expected NAME1,NAME2,...")
    return names


def fmt_value(v):
    return value_text(v)
