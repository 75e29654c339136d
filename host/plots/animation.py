"""An animated replay of one robot run (``replay.gif``): the robot in its world, its eight
IR sensor rays coloured by what they read, the path so far and the two wheel commands.

The world is drawn once with matplotlib (the figures' own ``draw_world``); every frame is
then drawn over that picture with Pillow, using the axes' data-to-pixel transform, which is
some hundred times faster than re-rendering a matplotlib figure per frame.  Long runs are
shown in at most ``max_frames`` frames (every k-th sample).  The GIF is built in memory and
written with ``machine.files.write_atomic``: a crash never leaves a torn file.
"""

import io
import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt                          # noqa: E402
from PIL import Image, ImageDraw                         # noqa: E402

from host.robot.sensors import CENTRE_DEPTHS, SENSOR_LAYOUT  # noqa: E402
from host.robot.world import ROBOT_RADIUS_MM  # noqa: E402
from machine.files import write_atomic  # noqa: E402

from .figures import draw_world  # noqa: E402

__all__ = ["write_replay_gif"]

_PANEL = 90          # px: the wheel-command panel right of the world


def _frame_samples(T, max_frames):
    step = max(1, math.ceil(T / max_frames))
    ks = list(range(0, T, step))
    if T and ks[-1] != T - 1:
        ks.append(T - 1)
    return ks


def _background(world, px=420):
    """The world as an RGB image and a function mapping world mm to its pixels."""
    fig = plt.figure(figsize=(px / 100, px / 100), dpi=100)
    ax = fig.add_axes([0.02, 0.02, 0.96, 0.96])
    draw_world(ax, world)
    W, H = world.size
    ax.set_xlim(0, W)
    ax.set_ylim(0, H)
    ax.set_aspect("equal")
    ax.set_axis_off()
    fig.canvas.draw()
    img = Image.frombuffer("RGBA", fig.canvas.get_width_height(), fig.canvas.buffer_rgba()).convert("RGB")
    trans = ax.transData
    height = img.size[1]
    plt.close(fig)

    def to_px(x, y):
        u, v = trans.transform((x, y))
        return float(u), float(height - v)
    scale = to_px(1.0, 0.0)[0] - to_px(0.0, 0.0)[0]
    return img, to_px, scale


def write_replay_gif(world, trace, path, fps=12, max_frames=150, title=None):
    """Animate ``trace`` (a ``host.robot.episode.Trace``) in ``world`` into the GIF ``path``."""
    poses = trace.poses
    T = trace.motors.shape[0]
    ks = _frame_samples(T, max_frames) or [0]
    bg, to_px, scale = _background(world)
    w, h = bg.size
    base = Image.new("RGB", (w + _PANEL, h + 22), "white")
    base.paste(bg, (0, 22))
    frames = []

    def px(x, y):
        u, v = to_px(x, y)
        return u, v + 22
    # the path's points in pixels, each once (not once per frame that shows it)
    trail = [px(x, y) for x, y in poses[:ks[-1] + 2, :2]]
    for k in ks:
        im = base.copy()
        d = ImageDraw.Draw(im)
        pts = trail[:k + 2]
        if len(pts) > 1:
            d.line(pts, fill=(31, 119, 180), width=2)
        x, y, th = poses[min(k + 1, len(poses) - 1)]
        c, s = math.cos(th), math.sin(th)
        for j, (sx, sy, deg) in enumerate(SENSOR_LAYOUT):
            ox, oy = x + sx * c - sy * s, y + sx * s + sy * c
            a = th + math.radians(deg)
            v = min(1.0, float(trace.sensors[k, j]) / 1023.0)
            colour = (255, int(200 * (1 - v)), int(200 * (1 - v)))
            d.line([px(ox, oy), px(ox + CENTRE_DEPTHS[-1] * math.cos(a), oy + CENTRE_DEPTHS[-1] * math.sin(a))],
                   fill=colour, width=2)
        cx, cy = px(x, y)
        r = ROBOT_RADIUS_MM * scale
        d.ellipse([cx - r, cy - r, cx + r, cy + r], outline="black", fill="white", width=2)
        d.line([(cx, cy), px(x + ROBOT_RADIUS_MM * c, y + ROBOT_RADIUS_MM * s)], fill="black", width=2)
        left, right = (int(v) for v in trace.motors[k])
        mid = 22 + h // 2
        for i, (name, v, col) in enumerate((("L", left, (44, 160, 44)), ("R", right, (255, 127, 14)))):
            x0 = w + 15 + i * 38
            top = mid - int(v * (h // 2 - 20) / 10)
            d.rectangle([x0, min(mid, top), x0 + 26, max(mid, top)], fill=col)
            d.text((x0 + 8, h + 6), name, fill="black")
        d.line([(w + 8, mid), (w + _PANEL - 8, mid)], fill=(128, 128, 128))
        head = f"{title + ': ' if title else ''}sample {k}, wheels {left:+d} {right:+d}, " \
               f"fitness {float(trace.fitness[k]):.2f}"
        d.text((6, 5), head, fill="black")
        frames.append(im.convert("P", palette=Image.Palette.ADAPTIVE, colors=64))
    buf = io.BytesIO()
    frames[0].save(buf, format="GIF", save_all=True, append_images=frames[1:],
                   duration=int(1000 / fps), loop=0, optimize=False)
    write_atomic(path, buf.getvalue())
