"""Every trial of one individual in one picture (``trajectory.png``, like the paper's Fig. 14
for each start pose): the paths, the starts and where each trial ended (a crash, a lap, or
the sample limit)."""

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt                     # noqa: E402
from matplotlib.patches import Circle              # noqa: E402

from host.robot.world import ROBOT_RADIUS_MM  # noqa: E402

from .figures import draw_world, save_figure, world_axes  # noqa: E402

__all__ = ["plot_trials"]


def plot_trials(world, trials, path, fitness=None):
    """``trials``: ``(trace, lap, crashed, fitness)`` per trial; writes ``path``."""
    fig, ax = plt.subplots(figsize=(6, 6))
    draw_world(ax, world)
    colours = plt.get_cmap("tab10")
    for k, (trace, lap, crashed, fit) in enumerate(trials):
        c = colours(k % 10)
        xs, ys = trace.poses[:, 0], trace.poses[:, 1]
        end = "lap" if lap else "crash" if crashed else "limit"
        ax.plot(xs, ys, color=c, lw=1.1, label=f"trial {k}: {fit:.2f} ({end})")
        sx, sy, sh = trace.poses[0]
        ax.add_patch(Circle((sx, sy), ROBOT_RADIUS_MM, fill=False, color=c, lw=1, ls=":"))
        ax.annotate("", (sx + 40 * math.cos(sh), sy + 40 * math.sin(sh)), (sx, sy),
                    arrowprops=dict(arrowstyle="->", color=c))
        ex, ey, _ = trace.poses[-1]
        if crashed:
            ax.plot([ex], [ey], "x", color="red", ms=11, mew=3)
        elif lap:
            ax.plot([ex], [ey], "*", color="gold", mec="black", ms=14)
        else:
            ax.plot([ex], [ey], "s", color=c, ms=5)
    world_axes(ax, world)
    laps = sum(1 for _, lap, _, _ in trials if lap)
    title = f"{world.name}: {len(trials)} trials, {laps} laps"
    if fitness is not None:
        title += f", mean fitness {fitness:.3f}"
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
