"""Replay figures: the trajectory in its world (like the paper's Fig. 14) and the input
activations with the wheel speeds over time (like Figs. 11 and 13).  Matplotlib, Agg backend.

Every figure is drawn into memory and written with ``machine.files.write_atomic`` (a crash
never leaves a torn image); the file name's extension picks the format (``.png``, ``.svg``,
``.pdf``, ...), which ``check_figure_path`` checks before any work is done.
"""

import io
import math
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt                     # noqa: E402
from matplotlib.patches import Circle, Polygon  # noqa: E402

from host.robot.world import ROBOT_RADIUS_MM  # noqa: E402
from machine.errors import ConfigError  # noqa: E402
from machine.files import check_output_file, write_atomic  # noqa: E402

__all__ = ["plot_trajectory", "plot_activations", "plot_fitness", "plot_module", "check_figure_path",
           "draw_world", "world_axes", "save_figure",
           "FIGURE_FORMATS"]

#: the image formats a figure can be written in (by file name extension)
FIGURE_FORMATS = ("png", "svg", "pdf", "jpg", "jpeg", "tif", "tiff", "webp", "eps", "ps")


def _format(path):
    ext = os.path.splitext(os.fspath(path))[1][1:].lower()
    return ext if ext in FIGURE_FORMATS else None


def check_figure_path(path, what="figure"):
    """Refuse a figure file name with no image extension or in a folder that cannot be
    written, before any work is done."""
    if _format(path) is None:
        raise ConfigError(f"{what} {path} is not an image file name: end it in "
                          f"{', '.join('.' + f for f in FIGURE_FORMATS[:3])} or another of "
                          f"{', '.join('.' + f for f in FIGURE_FORMATS[3:])}")
    return check_output_file(path, what, error=ConfigError)


def save_figure(fig, path, dpi):
    """Draw ``fig`` into memory and write it to ``path`` atomically; closes the figure."""
    buf = io.BytesIO()
    try:
        fig.savefig(buf, format=_format(path) or "png", dpi=dpi)
    finally:
        plt.close(fig)
    write_atomic(path, buf.getvalue())


def draw_world(ax, world):
    """The world's boundary, obstacles and centre (O) on ``ax``."""
    bx = [p[0] for p in world.boundary] + [world.boundary[0][0]]
    by = [p[1] for p in world.boundary] + [world.boundary[0][1]]
    ax.plot(bx, by, color="black", lw=2)
    for kind, pts in world.obstacles:
        if kind == "polygon":
            ax.add_patch(Polygon(pts, closed=True, facecolor="0.6", edgecolor="black", lw=1))
        else:
            (x1, y1), (x2, y2) = pts
            ax.plot([x1, x2], [y1, y2], color="black", lw=3)
    ax.plot(*world.centre, marker="+", color="black", ms=10)
    ax.annotate("O", world.centre, textcoords="offset points", xytext=(5, 5))


def world_axes(ax, world):
    """The world's extent (with a 2 % margin), equal scales, axes in millimetres."""
    W, H = world.size
    ax.set_xlim(-0.02 * W, 1.02 * W)
    ax.set_ylim(-0.02 * H, 1.02 * H)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")


def plot_trajectory(world, trace, path, lap=False, crashed=False, fitness=None):
    """Write the world, the robot's path, its start, and a crash or lap mark to ``path``."""
    fig, ax = plt.subplots(figsize=(6, 6))
    draw_world(ax, world)
    xs, ys = trace.poses[:, 0], trace.poses[:, 1]
    ax.plot(xs, ys, color="tab:blue", lw=1.2, label="path")
    sx, sy, sh = trace.poses[0]
    ax.add_patch(Circle((sx, sy), ROBOT_RADIUS_MM, fill=False, color="tab:green", lw=1.5))
    ax.annotate("", (sx + 45 * math.cos(sh), sy + 45 * math.sin(sh)), (sx, sy),
                arrowprops=dict(arrowstyle="->", color="tab:green"))
    ax.plot([sx], [sy], "o", color="tab:green", ms=4, label="start S")
    ex, ey, _ = trace.poses[-1]
    if crashed:
        ax.plot([ex], [ey], "x", color="red", ms=12, mew=3, label="crash")
    elif lap:
        ax.plot([ex], [ey], "*", color="gold", mec="black", ms=16, label="lap")
    else:
        ax.plot([ex], [ey], "s", color="tab:blue", ms=6, label="end")
    ax.add_patch(Circle((ex, ey), ROBOT_RADIUS_MM, fill=False, color="tab:blue", lw=1))
    world_axes(ax, world)
    n = trace.sensors.shape[0]
    title = f"{world.name}: {n} samples"
    if fitness is not None:
        title += f", fitness {fitness:.3f}"
    title += ", lap" if lap else ", crash" if crashed else ""
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)


def plot_activations(trace, path):
    """Write the scaled input activations (1..32) and the two wheel speeds over the samples."""
    n_in = trace.inputs.shape[1]
    fig, axes = plt.subplots(n_in + 2, 1, figsize=(8, 1.3 * (n_in + 2) + 0.6), sharex=True)
    t = range(trace.inputs.shape[0])
    for k in range(n_in):
        ax = axes[k]
        ax.step(t, trace.inputs[:, k], where="post", color="tab:blue", lw=1)
        ax.set_ylim(0, 33)
        ax.set_ylabel(f"input {trace.sensor_ids[k]}")
    for j, name in enumerate(("left wheel", "right wheel")):
        ax = axes[n_in + j]
        ax.step(t, trace.motors[:, j], where="post", color="tab:red", lw=1)
        lim = max(1, int(abs(trace.motors).max()) if trace.motors.size else 1)
        ax.set_ylim(-1.3 * lim, 1.3 * lim)
        ax.set_ylabel(name)
    axes[-1].set_xlabel("sensor sample")
    axes[0].set_title("input activations (scaled sensor values, 32 = far) and wheel speeds")
    fig.tight_layout()
    save_figure(fig, path, dpi=110)


def plot_fitness(rows, path, title=None):
    """Best and mean fitness per generation (like the paper's Fig. 9), and below it, where
    the rows have them, the sensing metric: the champion's lap rate over fresh trials with
    its sensors (its 95 % interval shaded) and blinded (in runs written before champions,
    the best's)."""
    gens = [r["generation"] for r in rows]
    key = "champion_laps" if any("champion_laps_sighted" in r for r in rows) else "best_laps"
    checked = [r for r in rows if f"{key}_sighted" in r]
    if checked:
        fig, (ax, ax2) = plt.subplots(2, 1, figsize=(7, 5.6), sharex=True,
                                      gridspec_kw={"height_ratios": [3, 2]})
        cg = [r["generation"] for r in checked]
        n = checked[-1].get("champion_sensing_trials")
        ax2.plot(cg, [r[f"{key}_sighted"] for r in checked], marker="o", color="tab:green",
                 label="sighted" if n is None else f"sighted ({n} trials, 95 % interval shaded)")
        if all(f"{key}_sighted_low" in r for r in checked):
            ax2.fill_between(cg, [r[f"{key}_sighted_low"] for r in checked],
                             [r[f"{key}_sighted_high"] for r in checked], color="tab:green",
                             alpha=0.15, lw=0)
        ax2.plot(cg, [r[f"{key}_blind"] for r in checked], marker="x", color="black", ls="--",
                 label="blind (every sensor far)")
        ax2.set_ylim(-0.05, 1.05)
        ax2.set_ylabel(f"{key.split('_')[0]}'s laps,\nfresh trials")
        ax2.set_xlabel("generation")
        ax2.legend(loc="upper left", fontsize=8)
    else:
        fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(gens, [r["best"] for r in rows], marker="o", ms=3, color="tab:red", label="best")
    ax.plot(gens, [r["mean"] for r in rows], marker="s", ms=3, color="tab:blue", label="mean")
    ax.axhline(1.0, color="0.7", lw=0.8, ls="--")
    if not checked:
        ax.set_xlabel("generation")
    ax.set_ylabel("fitness (clockwise laps)")
    ax.set_ylim(0, 1.05)
    if title:
        ax.set_title(title)
    ax.legend(loc="upper left")
    fig.tight_layout()
    save_figure(fig, path, dpi=100)


_TYPE_COLOURS = ("white", "tab:red", "tab:blue", "tab:green")     # blank, neuron, axon, dendrite


def plot_module(phenotype, size, path, title=None, b=0):
    """A grown module as z slices (bottom first), each cell coloured by type.

    Neurons are red, axons blue, dendrites green, blank cells white; a neuron's gate (its
    axon direction) is drawn as a short line when it lies in the slice's plane.
    """
    import numpy as np
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch
    X, Y, Z = size
    typ = np.asarray(phenotype.type[b]).reshape(Z, Y, X)
    gate = np.asarray(phenotype.gate[b]).reshape(Z, Y, X)
    cols = Z if Z <= 4 else 4 if Z <= 8 else 6
    rows = -(-Z // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(2.4 * cols, 2.5 * rows + 0.8), squeeze=False)
    cmap = ListedColormap(_TYPE_COLOURS)
    step = {0: (1, 0), 1: (-1, 0), 2: (0, 1), 3: (0, -1)}
    for z in range(rows * cols):
        ax = axes[z // cols][z % cols]
        ax.set_xticks([])
        ax.set_yticks([])
        if z >= Z:
            ax.axis("off")
            continue
        ax.imshow(typ[z], cmap=cmap, vmin=0, vmax=3, origin="lower", interpolation="nearest")
        for y, x in zip(*np.nonzero(typ[z] == 1)):
            g = int(gate[z, y, x])
            if g in step:
                dx, dy = step[g]
                ax.plot([x, x + 0.45 * dx], [y, y + 0.45 * dy], color="black", lw=1.2)
            else:
                ax.plot(x, y, marker="^" if g == 4 else "v", color="black", ms=3)
        ax.set_title(f"z = {z}", fontsize=8)
    counts = [int((typ == k).sum()) for k in range(4)]
    fig.legend(handles=[Patch(facecolor=c, edgecolor="0.5", label=f"{n} ({k})") for c, n, k in
                        zip(_TYPE_COLOURS[1:], ("neuron", "axon", "dendrite"), counts[1:])],
               loc="lower center", ncol=3, fontsize=8, frameon=False)
    fig.suptitle(title or f"{X}x{Y}x{Z} module (x right, y up; gate lines show axon direction)", fontsize=9)
    fig.tight_layout(rect=(0, 0.06, 1, 0.95))
    save_figure(fig, path, dpi=100)
