"""Fig. 3: mean collision phase at each wall versus Gamma, with the linear fits.

Where the analysis window spans a state switch the point is the final
state's phase, drawn hollow (and fitted, if locked), as the fit uses it.
"""

from __future__ import annotations

import numpy as np

from granpipe.analysis.phase import LOCK_MIN_RESULTANT, WALL_EXTREME_PHASE, unwrap_about
from granpipe.analysis.sweep import final_state_shown, final_state_view
from granpipe.figures import SWITCH_LABEL, new_figure

COLOURS = {"left": "tab:blue", "right": "tab:red"}


def plot(sweep, fit):
    """``sweep``: from granpipe.analysis.aggregate over Gamma at one (phi, N, f);
    ``fit``: granpipe.analysis.fit_phase_vs_gamma of it."""
    point = {dim: sweep[dim].values[0] for dim in ("phi", "N", "f")}
    fig, ax = new_figure(5.0, 3.6)
    gamma = sweep["Gamma"].values
    final = final_state_shown(sweep).sel(point).values
    for wall in ("left", "right"):
        at = dict(point, wall=wall)
        phase = final_state_view(sweep, "mean_impact_phase").sel(at).values
        locked = final_state_view(sweep, "impact_phase_resultant").sel(at).values >= fit.attrs.get(
            "phase_fit_min_resultant", LOCK_MIN_RESULTANT)
        y = unwrap_about(phase, WALL_EXTREME_PHASE[wall])
        c = COLOURS[wall]
        ax.plot(gamma[locked & ~final], y[locked & ~final], "o", ms=4, color=c, label=f"{wall} wall")
        ax.plot(gamma[locked & final], y[locked & final], "o", ms=4, mfc="none", color=c)
        ax.plot(gamma[~locked], y[~locked], "x", ms=4, color=c, alpha=0.5,
                label=f"{wall} wall, not locked (not fitted)")
        ax.axhline(WALL_EXTREME_PHASE[wall], color=c, ls=":", lw=1,
                   label=f"{wall} wall outermost ({WALL_EXTREME_PHASE[wall]:g})")
        f = fit.sel(at)
        a, b = float(f["phase_fit_intercept"]), float(f["phase_fit_slope"])
        if np.isfinite(a) and np.isfinite(b):
            g = np.array([float(f["phase_fit_Gamma_min"]), float(f["phase_fit_Gamma_max"])])
            errors = (float(f["phase_fit_intercept_stderr"]), float(f["phase_fit_slope_stderr"]))
            spread = f" ($\\pm${errors[0]:.1g}, $\\pm${errors[1]:.1g})" if np.all(np.isfinite(errors)) else ""
            ax.plot(g, a + b * g, "-", color=c, lw=1.2,
                    label=f"fit: $\\theta_c$ = {a:.4f} {b:+.5f} $\\Gamma${spread}")
    ax.plot([], [], "o", ms=4, mfc="none", color="0.3", label=SWITCH_LABEL)
    ax.set_xlabel(r"dimensionless acceleration $\Gamma = A(2\pi f)^2/g$")
    ax.set_ylabel(r"collision phase $\theta_c$ (periods)")
    ax.set_title(f"Phase of the largest wall-force peak, N = {int(point['N'])}, "
                 f"$\\phi$ = {float(point['phi']):g}, f = {float(point['f']):g} Hz")
    ax.legend(loc="best", fontsize=6.5)
    return fig
