"""An animated replay of one robot run (``replay.gif``): the robot in its world, its eight
IR sensor rays coloured by what they read, the path so far and the two wheel commands.

Matplotlib's animation with its Pillow writer draws the frames into a temporary file beside
the target, which is then written with ``machine.files.write_atomic``: a crash never leaves
a torn GIF.  Long runs are shown at most ``max_frames`` frames (every k-th sample).
"""

import math
import os
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt                          # noqa: E402
from matplotlib.animation import FuncAnimation, PillowWriter  # noqa: E402
from matplotlib.patches import Circle                    # noqa: E402

from host.robot.sensors import CENTRE_DEPTHS, SENSOR_LAYOUT  # noqa: E402
from host.robot.world import ROBOT_RADIUS_MM  # noqa: E402
from machine.files import write_atomic  # noqa: E402

from .figures import _draw_world  # noqa: E402

__all__ = ["write_replay_gif"]


def _frame_samples(T, max_frames):
    step = max(1, math.ceil(T / max_frames))
    ks = list(range(0, T, step))
    if T and ks[-1] != T - 1:
        ks.append(T - 1)
    return ks


def write_replay_gif(world, trace, path, fps=12, max_frames=150, title=None):
    """Animate ``trace`` (a ``host.robot.episode.Trace``) in ``world`` into the GIF ``path``."""
    poses = trace.poses
    T = trace.motors.shape[0]
    ks = _frame_samples(T, max_frames) or [0]
    fig, (ax, axm) = plt.subplots(1, 2, figsize=(7.6, 5.2), gridspec_kw={"width_ratios": [5, 1]})
    _draw_world(ax, world)
    W, H = world.size
    ax.set_xlim(0, W)
    ax.set_ylim(0, H)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    path_line, = ax.plot([], [], color="tab:blue", lw=1)
    body = Circle((poses[0, 0], poses[0, 1]), ROBOT_RADIUS_MM, facecolor="white", edgecolor="black", lw=1.5)
    ax.add_patch(body)
    heading, = ax.plot([], [], color="black", lw=1.5)
    rays = [ax.plot([], [], lw=2)[0] for _ in SENSOR_LAYOUT]
    label = ax.set_title(title or "")
    axm.set_xlim(-0.5, 1.5)
    axm.set_ylim(-6, 6)
    axm.set_xticks([0, 1])
    axm.set_xticklabels(["left", "right"])
    axm.axhline(0, color="0.5", lw=0.8)
    axm.set_title("wheels")
    bars = axm.bar([0, 1], [0, 0], color=["tab:green", "tab:orange"])
    cmap = plt.get_cmap("Reds")
    reach = CENTRE_DEPTHS[-1]

    def draw(i):
        k = ks[i]
        x, y, h = poses[k]
        c, s = math.cos(h), math.sin(h)
        body.center = (x, y)
        heading.set_data([x, x + ROBOT_RADIUS_MM * c], [y, y + ROBOT_RADIUS_MM * s])
        path_line.set_data(poses[:k + 1, 0], poses[:k + 1, 1])
        for j, (sx, sy, deg) in enumerate(SENSOR_LAYOUT):
            ox, oy = x + sx * c - sy * s, y + sx * s + sy * c
            a = h + math.radians(deg)
            v = float(trace.sensors[k, j]) / 1023.0
            rays[j].set_data([ox, ox + reach * math.cos(a)], [oy, oy + reach * math.sin(a)])
            rays[j].set_color(cmap(0.25 + 0.75 * v))
        left, right = (int(v) for v in trace.motors[k])
        for bar, v in zip(bars, (left, right)):
            bar.set_height(v)
        label.set_text(f"{title + ': ' if title else ''}sample {k}, wheels {left:+d} {right:+d}, "
                       f"fitness {float(trace.fitness[k]):.2f}")
        return [path_line, body, heading, label, *rays, *bars]

    anim = FuncAnimation(fig, draw, frames=len(ks), blit=False)
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".replay-", suffix=".gif", dir=folder)
    os.close(fd)
    try:
        anim.save(tmp, writer=PillowWriter(fps=fps), dpi=80)
        with open(tmp, "rb") as f:
            data = f.read()
    finally:
        plt.close(fig)
        os.unlink(tmp)
    write_atomic(path, data)
