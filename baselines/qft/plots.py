"""Figures: Nichols chart with bounds, templates and loop; ``η̄(ω)`` against 1 (PNG, matplotlib Agg).

matplotlib is imported lazily inside each function.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import control
import numpy as np

from .analysis import WorstCase
from .bounds import Bound
from .plant import freqresp
from .templates import Template, nichols_coords

__all__ = ["plot_nichols", "plot_eta"]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_nichols(
    path: str | Path,
    bounds: Sequence[Bound] = (),
    templates: Sequence[Template] = (),
    loops: dict[str, control.TransferFunction] | None = None,
    omega: np.ndarray | None = None,
    title: str = "Nichols chart",
) -> Path:
    """Nichols chart (phase in degrees on [−360°, 0°], magnitude in dB): bound end points per frequency,
    templates (scatter) and loops ``L_m0(iω)`` (curves, with markers at the bound frequencies)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 6))
    cmap = plt.get_cmap("viridis")
    n = max(len(bounds), 1)
    for i, b in enumerate(bounds):
        pts = b.boundary_db()
        for k in range(pts.shape[1]):
            ax.plot(b.phases_deg, pts[:, k], ".-", ms=2, lw=0.8, color=cmap(i / n), label=f"bound ω={b.omega:.3g}" if k == 0 else None)
    for i, t in enumerate(templates):
        ax.scatter(t.phase_deg, t.mag_db, s=4, color=cmap(i / max(len(templates), 1)), alpha=0.6)
    omega = np.logspace(-3, 3, 600) if omega is None else omega
    for name, L in (loops or {}).items():
        ph, mag = nichols_coords(freqresp(L, omega))
        ph = np.degrees(np.unwrap(np.radians(ph)))
        ph = ph - 360.0 * np.ceil(ph.max() / 360.0) if ph.max() > 0 else ph
        ax.plot(ph, mag, lw=1.6, label=name)
        for b in bounds:
            p, m = nichols_coords(freqresp(L, b.omega))
            ax.plot(p, m, "kx", ms=4)
    ax.set_xlim(-360, 0)
    ax.set_ylim(-60, 100)
    ax.set_xlabel("phase of L_m0 (deg)")
    ax.set_ylabel("|L_m0| (dB)")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=6, ncol=2, loc="lower left")
    return _save(fig, path)


def _save(fig, path: str | Path) -> Path:
    """Write ``fig`` as PNG at ``path`` (folders created) and close it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    _plt().close(fig)
    return path


def plot_eta(path: str | Path, cases: dict[str, WorstCase], title: str = "worst case η̄(ω) over the family") -> Path:
    """``η̄(ω)`` (chapter eq. (4)) of each controller against the specification level 1."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4))
    for name, wc in cases.items():
        ax.semilogx(wc.omega, wc.eta_bar, label=f"{name} (max {wc.eta_max:.3g} at {wc.omega_at_max:.3g} rad/s)")
    ax.axhline(1.0, color="k", ls="--", lw=1, label="η̄ = 1")
    ax.set_xlabel("ω (rad/s)")
    ax.set_ylabel("η̄ = max_λ W1|S| + W2|T|")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    return _save(fig, path)
