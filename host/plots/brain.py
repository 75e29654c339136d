"""A brain run's figure: each external output's value per brain step, with its 1-bit train.

One row per output: the channel value (its sum over the brain step's signaling steps) as a
step line, and below the axis a tick for every brain step where the value is above 0 (the
1-bit train a connection in ``spike`` mode passes on).  Written with ``save_figure``.
"""

import numpy as np

from host.plots.figures import save_figure      # first: it selects the Agg backend
import matplotlib.pyplot as plt                    # noqa: E402

__all__ = ["plot_brain_trains", "plot_brain_graph"]


def plot_brain_trains(names, values, path, title=None):
    """Write the figure of ``values`` ``(T, len(names))`` (brain steps × outputs) to ``path``."""
    values = np.asarray(values)
    T, K = values.shape
    rows = max(K, 1)
    fig, axes = plt.subplots(rows, 1, figsize=(8, 1.4 * rows + 0.8), sharex=True, squeeze=False)
    t = np.arange(T)
    for k in range(K):
        ax = axes[k, 0]
        v = values[:, k]
        ax.step(t, v, where="post", color="tab:blue", lw=1)
        lo, hi = min(0, int(v.min()) if T else 0), max(1, int(v.max()) if T else 1)
        span = hi - lo
        on = t[v > 0]
        ax.vlines(on + 0.5, lo - 0.25 * span, lo - 0.05 * span, color="tab:red", lw=1)
        ax.set_ylim(lo - 0.3 * span, hi + 0.1 * span)
        ax.set_ylabel(names[k])
    if K == 0:
        axes[0, 0].text(0.5, 0.5, "the brain has no external outputs", ha="center", va="center",
                        transform=axes[0, 0].transAxes)
    axes[-1, 0].set_xlabel("brain step")
    axes[0, 0].set_title(title or "external outputs: value per brain step (red: the 1-bit train)")
    fig.tight_layout()
    save_figure(fig, path, dpi=100)


def plot_brain_graph(brain, neurons, path, title=None):
    """Write the module graph of ``brain`` to ``path``: each module a box (its name, box,
    preset and ``neurons[m]``, its grown neuron count, or None), each pair of modules that
    a connection joins an arrow labelled with the connections' count, the external inputs
    on the left and the outputs on the right.  Modules sit on a circle in file order."""
    from matplotlib.patches import FancyBboxPatch

    mods = brain.modules
    M = len(mods)
    angle = np.pi / 2 - 2 * np.pi * np.arange(M) / max(M, 1)
    radius = 0.0 if M == 1 else 1.0
    pos = np.stack([radius * np.cos(angle), radius * np.sin(angle)], 1)
    size = min(1.0, 4.5 / max(M, 1) ** 0.5)                   # smaller boxes for big brains
    fig, ax = plt.subplots(figsize=(9, 7))
    fs = max(5, 9 * size)
    w, h = 0.68 * size, 0.34 * size

    def box_edge(a, b):
        """The point where the segment from box centre ``a`` toward ``b`` leaves the box."""
        d = b - a
        if not d.any():
            return a
        k = min(w / 2 / abs(d[0]) if d[0] else np.inf, h / 2 / abs(d[1]) if d[1] else np.inf)
        return a + d * k

    def arrow(a, b, label, color, rad=0.15):
        ax.annotate("", xy=b, xytext=a, arrowprops=dict(arrowstyle="-|>", color=color, lw=1,
                                                        connectionstyle=f"arc3,rad={rad}"))
        if label:
            mid = (a + b) / 2 + rad * np.array([b[1] - a[1], a[0] - b[0]]) / 2
            ax.text(*mid, label, fontsize=fs * 0.85, color=color, ha="center", va="center",
                    bbox=dict(boxstyle="round,pad=0.1", fc="white", ec="none", alpha=0.8))

    pairs = {}
    for c in brain.connections:
        pairs.setdefault((c.source, c.target), []).append(c)
    for (s, t), conns in sorted(pairs.items()):
        label = str(len(conns)) if M > 12 else ", ".join(
            f"{mods[s].config.channel_names[c.channel]}→{c.input}" for c in conns)
        if s == t:                                            # a module feeding itself
            p = pos[s] + np.array([0, h / 2])
            arrow(p + np.array([-w / 4, 0]), p + np.array([w / 4, 0]), label, "tab:purple", rad=-1.6)
        else:
            arrow(box_edge(pos[s], pos[t]), box_edge(pos[t], pos[s]), label, "tab:blue")
    for m, mod in enumerate(mods):
        X, Y, Z = mod.config.size
        text = f"{mod.name}\n{X}×{Y}×{Z} {mod.config.preset.name}"
        if neurons is not None:
            text += f"\n{neurons[m]} neurons"
        ax.add_patch(FancyBboxPatch(pos[m] - [w / 2, h / 2], w, h, boxstyle="round,pad=0.02",
                                    fc="#eef3fb", ec="tab:blue", lw=1.2))
        ax.text(*pos[m], text, ha="center", va="center", fontsize=fs)
    for side, items, x, color in (("in", brain.inputs, -1.9, "tab:green"),
                                  ("out", brain.outputs, 1.9, "tab:red")):
        n = len(items)
        for k, it in enumerate(items):
            p = np.array([x, (n - 1) / 2 - k]) * [1, min(0.5, 2.0 / max(n, 1))]
            ax.text(*p, it.name, ha="center", va="center", fontsize=fs, color=color,
                    bbox=dict(boxstyle="round,pad=0.2", fc="white", ec=color))
            if side == "in":
                for m, i in it.targets:
                    arrow(p + [0.15, 0], box_edge(pos[m], p), str(i) if M <= 12 else "", color, rad=0.0)
            else:
                ch = mods[it.module].config.channel_names[it.channel]
                arrow(box_edge(pos[it.module], p), p - [0.15, 0], ch if M <= 12 else "", color, rad=0.0)
    ax.set_xlim(-2.3, 2.3)
    ax.set_ylim(-1.5, 1.5)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title(title or f"{M} modules, {len(brain.connections)} connections "
                          f"(channel→input cell), {brain.steps} signaling steps a brain step")
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
