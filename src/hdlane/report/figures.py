"""Figures: matplotlib without a display, and a PNG written whole or not at all.

matplotlib is imported on first use, not with the package: most jobs draw nothing, and importing
it costs about half a second of every job's start-up."""

from __future__ import annotations

from pathlib import Path

from ..core.io import atomic_path


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (jobs run without a display)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, out: str | Path, dpi: int = 100, pad: float | None = None, tight: bool = True) -> None:
    """Lay ``fig`` out (``tight_layout``, with ``pad`` if given), write it as a PNG through a temporary
    sibling (a killed job leaves no half-written figure) and close it."""
    import matplotlib.pyplot as plt

    if tight:
        if pad is None:
            fig.tight_layout()
        else:
            fig.tight_layout(pad=pad)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)
    plt.close(fig)
