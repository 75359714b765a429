"""Plot kind profile (paper Fig. 1): the discretized wheel profile of `cyclo profile`, its
points coloured by the curvature radius, with the 16 external sleeves at the conjugate
position, all in the wheel's own frame."""
import numpy as np
from matplotlib.colors import SymLogNorm
from matplotlib.patches import Circle

from . import draw
from .source import read_profile_csv


def sleeve_centres(e, pitch_radius, sleeves):
    """Sleeve centres in the wheel frame at the conjugate position of input angle 0
    (MODEL.md §1): wheel centre at (e, 0), its frame rotated by theta = -pi/z_s, so a
    global point g is at Rot(pi/z_s) (g - (e, 0)) in the wheel frame."""
    a = 2 * np.pi * np.arange(sleeves) / sleeves
    gx, gy = pitch_radius * np.cos(a) - e, pitch_radius * np.sin(a)
    c, s = np.cos(np.pi / (sleeves - 1)), np.sin(np.pi / (sleeves - 1))
    return c * gx - s * gy, s * gx + c * gy


def profile(args):
    p = read_profile_csv(args.csv)
    radius = p["R_exact" if args.exact else "R"]
    cx, cy = sleeve_centres(args.eccentricity, args.pitch_radius, args.sleeves)
    fig, axes = draw.new_figure(args, 1, 2 if args.detail else 1)
    color, norm, cmap, label = _colouring(radius, args.color)
    for i, ax in enumerate(axes[0]):
        detail = i == 1
        points = ax.scatter(p["x"], p["y"], c=color, cmap=cmap, norm=norm, s=9 if detail else 1.5,
                            linewidths=0, zorder=2, rasterized=len(radius) > 5000)
        for x, y in zip(cx, cy):
            ax.add_patch(Circle((x, y), args.sleeve_radius, fill=False, lw=0.8, color="0.3"))
        ax.plot(0, 0, "+", color="0.3")
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.grid(True, lw=0.3, alpha=0.5)
        if detail:
            _zoom(ax, cx[0], cy[0], args.sleeve_radius)
            ax.set_title("detail: sleeve 01", fontsize=9)
        else:
            lim = args.pitch_radius + 1.5 * args.sleeve_radius
            ax.set_xlim(-lim, lim)
            ax.set_ylim(-lim, lim)
            ax.set_ylabel("y [m]")
            ax.set_title(f"{len(radius)} points, sleeves at the conjugate position (wheel frame)",
                         fontsize=9)
    fig.colorbar(points, ax=axes[0].tolist(), label=label, shrink=0.9)
    draw.save(fig, args)


def _colouring(radius, mode):
    """(values, norm, colour map, label). signed: R itself on a diverging map, symmetric-log
    scaled (red concave, blue convex; pale = small |R|, deep = flat, the colour flips at an
    inflection point). log: log10 |R| on a sequential map (the sign is not shown)."""
    finite = radius[np.isfinite(radius)]
    big = float(np.max(np.abs(finite))) if finite.size else 1.0
    r = np.clip(np.nan_to_num(radius, nan=big, posinf=big, neginf=-big), -big, big)
    if mode == "log":
        with np.errstate(divide="ignore"):
            return np.log10(np.maximum(np.abs(r), 1e-12)), None, "viridis", \
                "log$_{10}$ |R| [log m]"
    small = float(np.min(np.abs(finite[finite != 0]))) if np.any(finite != 0) else 1e-3
    norm = SymLogNorm(linthresh=small / 2, vmin=-big, vmax=big, base=10)
    return r, norm, "RdBu", "Curvature radius R [m] (negative = concave)"


def _zoom(ax, x, y, q):
    """A window of the pit around one sleeve: its points and their spacing show."""
    half = 2.2 * q
    ax.set_xlim(x - half, x + half)
    ax.set_ylim(y - half, y + half)
