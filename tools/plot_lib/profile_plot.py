"""Plot kind profile (paper Fig. 1): the discretized wheel profile of `cyclo profile`, its
points coloured by the curvature radius, with the 16 external sleeves at the conjugate
position, all in the wheel's own frame."""
import numpy as np
from matplotlib.colors import Normalize
from matplotlib.patches import Circle

from . import draw
from .source import PlotError, read_profile_csv

CONVEX, CONCAVE = "tab:blue", "tab:red"  # as the signed map: blue convex, red concave
RADIUS_SIZE = (8.0, 7.5)  # default inches with the --radius panel


def sleeve_centres(e, pitch_radius, sleeves):
    """Sleeve centres in the wheel frame at the conjugate position of input angle 0
    (MODEL.md §1): wheel centre at (e, 0), its frame rotated by theta = -pi/z_s, so a
    global point g is at Rot(pi/z_s) (g - (e, 0)) in the wheel frame."""
    a = 2 * np.pi * np.arange(sleeves) / sleeves
    gx, gy = pitch_radius * np.cos(a) - e, pitch_radius * np.sin(a)
    c, s = np.cos(np.pi / (sleeves - 1)), np.sin(np.pi / (sleeves - 1))
    return c * gx - s * gy, s * gx + c * gy


MM = 1e3  # drawn in millimetres: the ticks of a 0.13 m wheel read better


def profile(args):
    p = read_profile_csv(args.csv)
    radius = p["R_exact" if args.exact else "R"]
    x, y = p["x"] * MM, p["y"] * MM
    cx, cy = sleeve_centres(args.eccentricity, args.pitch_radius, args.sleeves)
    q = args.sleeve_radius * MM
    ncols = 2 if args.detail else 1
    if args.radius:
        if "s" not in p:
            raise PlotError(f"{args.csv}: --radius needs the arc length column s (of cyclo "
                            "profile: i,t,x,y,s,R,R_exact)")
        if args.r_max is not None and not args.r_max > 0:
            raise PlotError(f"--r-max {args.r_max:g}: expected a positive radius [m]")
        fig, axes = draw.new_figure(args, 2, ncols, default_size=RADIUS_SIZE,
                                    height_ratios=[2.2, 1])
        grid = axes[1][0].get_subplotspec().get_gridspec()
        for ax in axes[1]:
            ax.remove()
        _radius_panel(fig.add_subplot(grid[1, :]), p, args.r_max)
    else:
        fig, axes = draw.new_figure(args, 1, ncols)
    color, norm, cmap, label, ticks = _colouring(radius, args.color)
    dot = float(np.clip(6000 / len(x), 1.5, 8))  # point area: visible for few points
    for i, ax in enumerate(axes[0]):
        detail = i == 1
        points = ax.scatter(x, y, c=color, cmap=cmap, norm=norm, s=4 * dot if detail else dot,
                            linewidths=0, zorder=2, rasterized=len(x) > 5000)
        for a, b in zip(cx * MM, cy * MM):
            ax.add_patch(Circle((a, b), q, fill=False, lw=0.8, color="0.3"))
        ax.plot(0, 0, "+", color="0.3")
        ax.set_aspect("equal")
        ax.set_xlabel("x [mm]")
        ax.grid(True, lw=0.3, alpha=0.5)
        if detail:
            _zoom(ax, cx[0] * MM, cy[0] * MM, q)
            ax.set_title("detail: sleeve 01", fontsize=9)
        else:
            lim = (args.pitch_radius + 1.5 * args.sleeve_radius) * MM
            ax.set_xlim(-lim, lim)
            ax.set_ylim(-lim, lim)
            ax.set_ylabel("y [mm]")
            ax.set_title(f"{len(radius)} points, sleeves at the conjugate position (wheel frame)",
                         fontsize=9)
    bar = fig.colorbar(points, ax=axes[0].tolist(), label=label, shrink=0.75)
    if ticks:
        bar.set_ticks(list(ticks), labels=list(ticks.values()))
    draw.save(fig, args)


def _colouring(radius, mode):
    """(values, norm, colour map, label, ticks). signed: R on a diverging map, log scaled so
    that the colour deepens as |R| shrinks (red concave, blue convex, white where the
    profile is flat: at the inflection points). log: log10 |R| on a sequential map (the
    sign is not shown)."""
    finite = np.abs(radius[np.isfinite(radius) & (radius != 0)])
    big = float(finite.max()) if finite.size else 1.0
    small = float(finite.min()) if finite.size else 1.0
    r = np.nan_to_num(radius, nan=big, posinf=big, neginf=-big)
    magnitude = np.clip(np.abs(r), small, big)
    if mode == "log":
        return np.log10(magnitude), Normalize(), "viridis", "log$_{10}$ |R| [log m]", None
    decades = max(np.log10(big / small), 1e-9)

    def depth(m):  # 1 at the smallest |R|, 0 at the largest
        return np.log10(big / np.asarray(m)) / decades

    # ticks: the smallest |R| and the powers of ten above it, both signs; +-largest at 0
    mags = [small] + [10.0 ** k for k in range(int(np.ceil(np.log10(small))),
                                                int(np.floor(np.log10(big))) + 1)]
    mags = [m for m in mags if depth(m) > 0.08]
    ticks = {float(sign * depth(m)): f"{sign * m:.2g}" for m in mags for sign in (-1, 1)}
    ticks[0.0] = f"$\\pm${big:.2g}"
    return (np.sign(r) * depth(magnitude), Normalize(-1, 1), "RdBu",
            "Curvature radius R [m] (negative = concave)", ticks)


def bound_of(radius):
    """R_max as the CSV shows it: the largest |R| when several points have exactly it (R
    was cut off there; computed radii hardly ever repeat to the last bit), else None."""
    mag = np.abs(radius[np.isfinite(radius)])
    top = float(mag.max()) if mag.size else 0.0
    return top if top > 0 and (mag == top).sum() >= 2 else None


def _radius_panel(ax, p, r_max):
    """|R| (dots) and |R_exact| (thin line) against arc length, log scaled, coloured by the
    sign (blue convex, red concave); the bound R_max dashed."""
    s = p["s"] * MM
    for values, exact in ((p["R_exact"], True), (p["R"], False)):
        name = "R$_{exact}$" if exact else "R"
        for sign, color, side in ((1, CONVEX, "convex"), (-1, CONCAVE, "concave")):
            part = np.sign(values) == sign
            if exact:  # a line broken where the sign changes
                ax.plot(s, np.where(part, np.abs(values), np.nan), lw=0.8, color=color,
                        alpha=0.45, label=f"|{name}|, {side}")
            else:
                ax.scatter(s[part], np.abs(values[part]), s=5, color=color, linewidths=0,
                           label=f"|{name}|, {side}", zorder=2, rasterized=len(s) > 5000)
    bound = r_max if r_max is not None else bound_of(p["R"])
    if bound:
        ax.axhline(bound, color="0.3", lw=0.9, ls="--", label=f"bound R$_{{max}}$ = {bound:g} m")
    ax.set_yscale("log")
    ax.set_xlim(s.min(), s.max())
    ax.set_xlabel("Arc length s [mm]")
    ax.set_ylabel("|R| [m]")
    ax.grid(True, which="both", lw=0.3, alpha=0.5)
    ax.legend(fontsize=7, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=5, frameon=False)


def _zoom(ax, x, y, q):
    """A window of the pit around one sleeve: its points and their spacing show."""
    half = 2.2 * q
    ax.set_xlim(x - half, x + half)
    ax.set_ylim(y - half, y + half)
