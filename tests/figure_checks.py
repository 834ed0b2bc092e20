"""Checks of rendered figures the plot tests share."""

from __future__ import annotations

from matplotlib.figure import Figure


def texts_outside(fig: Figure) -> list[str]:
    """What of a figure does not fit inside it: clipped titles, labels, tick labels.

    Parameters
    ----------
    fig : Figure
        The figure; it is drawn (with its layout engine) to measure what it draws.

    Returns
    -------
    list of str
        Each title, axis label, text or legend entry whose extent leaves the figure by more
        than a pixel, and ``"(tick labels)"`` when only tick labels do.
    """
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    box = fig.bbox

    def outside(e) -> bool:
        return e.x0 < box.x0 - 1 or e.y0 < box.y0 - 1 or e.x1 > box.x1 + 1 or e.y1 > box.y1 + 1

    texts = list(fig.texts) + ([fig._suptitle] if fig._suptitle is not None else [])
    for ax in fig.axes:
        texts += [ax.title, ax._left_title, ax._right_title, *ax.texts]
        if ax.axison:
            texts += [ax.xaxis.label, ax.yaxis.label]
        if ax.get_legend() is not None:
            texts += ax.get_legend().get_texts()
    out = [t.get_text() for t in texts
           if t.get_visible() and t.get_text().strip() and outside(t.get_window_extent(renderer))]
    if not out and outside(fig.get_tightbbox(renderer).transformed(fig.dpi_scale_trans)):
        out.append("(tick labels)")
    return out
