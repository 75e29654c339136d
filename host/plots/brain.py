"""A brain run's figure: each external output's value per brain step, with its 1-bit train.

One row per output: the channel value (its sum over the brain step's signaling steps) as a
step line, and below the axis a tick for every brain step where the value is above 0 (the
1-bit train a connection in ``spike`` mode passes on).  Written with ``save_figure``.
"""

import numpy as np

from host.plots.figures import save_figure      # first: it selects the Agg backend
import matplotlib.pyplot as plt                    # noqa: E402

__all__ = ["plot_brain_trains"]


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
