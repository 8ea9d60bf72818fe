"""Fig. 2: grain centre positions x_i(t) over the last periods, one panel per Gamma.

Each panel is labelled with the state the run is in at the end of the
analysis window (the periods shown), not with the window's classification:
near a mode boundary the window can span a switch, and its classification of
the mixed periods then says NRM over motion that is visibly locked.
"""

from __future__ import annotations

import numpy as np

from granpipe.figures import mode_label, new_figure


def state_label(summary, n_grains):
    """'mode III (PRM)' of the final state, on a second line 'since period p'
    when the window spans a switch (the transient as final state falls back to the window)."""
    n = int(summary["final_state_n_resonant"])
    if n < 0:
        return f"mode {mode_label(int(summary['n_resonant']), n_grains)} (window)"
    label = f"mode {mode_label(n, n_grains)}"
    if bool(summary["window_spans_switch"]):
        label += f"\nfinal state, since period {int(summary['final_state_start'])}"
    return label


def plot(runs, summaries, periods=(995, 1000)):
    """``runs`` and ``summaries``: sequences of run and summary Datasets, one
    per panel, in the same order; ``periods``: [first, last) periods shown."""
    order = np.argsort([float(r.attrs["Gamma"]) for r in runs])
    ncols = min(3, len(runs))
    nrows = -(-len(runs) // ncols)
    fig, axes = new_figure(3.0 * ncols, 2.3 * nrows, nrows=nrows, ncols=ncols,
                           sharex=True, sharey=True, squeeze=False)
    for ax, i in zip(axes.flat, order):
        run, summary = runs[i], summaries[i]
        period_s = 1.0 / float(run.attrs["f"])
        t = run["time"].values / period_s
        shown = (t >= periods[0]) & (t < periods[1])
        for grain in run["grain"].values:
            ax.plot(t[shown], 1e3 * run["x"].values[shown, grain], lw=0.9, label=f"grain {grain + 1}")
        for w in range(2):
            ax.plot(t[shown], 1e3 * run["wall_position"].values[shown, w], "k--", lw=0.8,
                    label="walls" if w == 0 else None)
        ax.set_title(f"$\\Gamma$ = {float(run.attrs['Gamma']):g}: {state_label(summary, int(run.attrs['N']))}",
                     fontsize="medium")
    for ax in axes.flat[len(runs):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("time t / T")
    for ax in axes[:, 0]:
        ax.set_ylabel("position x (mm)")
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=len(labels))
    run = runs[0]
    fig.suptitle(f"Grain centres, N = {int(run.attrs['N'])}, $\\phi$ = {float(run.attrs['phi']):g}, "
                 f"f = {float(run.attrs['f']):g} Hz (T = 1/f)")
    return fig
