"""Layout checks for matplotlib figures: nothing outside the figure, no two text boxes overlapping.

Used by the figure tests. :func:`layout_problems` draws the figure with its
own renderer, takes the window extent of every visible, non-empty text
(titles, axis labels, tick labels, annotations, legend entries, figure texts)
and of every legend box, and returns a list of readable problems: an empty
list means the layout is clean.

Two boxes overlap when their intersection is larger than ``tol`` pixels in
both directions (a shared edge is not an overlap). Text inside a legend is
checked against other texts of that legend only, and the legend box against
texts outside it. Tick labels of one axis that collide are reported as well.
"""

from __future__ import annotations

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.legend import Legend
from matplotlib.text import Text
from matplotlib.transforms import Bbox


def _drawn_tick_labels(fig: Figure) -> list[Text]:
    """Tick labels that are drawn: ticks inside the view, labels switched on."""
    out = []
    for ax in fig.axes:
        if not ax.get_visible() or not ax.axison:  # ax.axis("off") draws no ticks
            continue
        for axis in (ax.xaxis, ax.yaxis):
            if not axis.get_visible():
                continue
            for tick in axis._update_ticks():  # the ticks matplotlib will draw
                for lab in (tick.label1, tick.label2):
                    if lab.get_visible() and lab.get_text().strip():
                        out.append(lab)
    return out


def _texts(fig: Figure) -> list[tuple[str, Text, object]]:
    """(name, text, owner) for every visible non-empty text; owner is a Legend or None."""
    legends = {id(t): leg for leg in _legends(fig) for t in leg.get_texts() + [leg.get_title()]}
    ticks = {
        id(t) for ax in fig.axes for axis in (ax.xaxis, ax.yaxis) for t in _all_tick_labels(axis)
    }
    out = [(repr(t.get_text())[:40], t, None) for t in _drawn_tick_labels(fig)]
    for t in fig.findobj(Text):
        if id(t) in ticks or not t.get_visible() or not t.get_text().strip():
            continue
        if t.axes is not None and not t.axes.get_visible():
            continue
        owner = legends.get(id(t))
        if owner is not None and not owner.get_visible():
            continue
        out.append((repr(t.get_text())[:40], t, owner))
    return out


def _all_tick_labels(axis) -> list[Text]:
    ticks = axis.get_major_ticks() + axis.get_minor_ticks()
    return [lab for tick in ticks for lab in (tick.label1, tick.label2)]


def _legends(fig: Figure) -> list[Legend]:
    return [leg for leg in fig.findobj(Legend) if leg.get_visible()]


def _overlap(a: Bbox, b: Bbox, tol: float) -> bool:
    w = min(a.x1, b.x1) - max(a.x0, b.x0)
    h = min(a.y1, b.y1) - max(a.y0, b.y0)
    return w > tol and h > tol


def layout_problems(fig: Figure, tol: float = 1.0, ignore: tuple[str, ...] = ()) -> list[str]:
    """Texts or legends outside the figure, and pairs of overlapping texts (empty: clean).

    ``ignore``: substrings of texts to leave out (for texts drawn on purpose
    over others, such as a watermark).
    """
    if not hasattr(fig.canvas, "get_renderer"):
        FigureCanvasAgg(fig)  # a Figure made without pyplot has no renderer of its own
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    page = fig.bbox
    items = []
    for name, t, owner in _texts(fig):
        if any(s in t.get_text() for s in ignore):
            continue
        bb = t.get_window_extent(r)
        if bb.width <= 0 or bb.height <= 0:
            continue
        items.append((name, bb, owner))
    for leg in _legends(fig):
        items.append((f"legend {id(leg) % 997}", leg.get_window_extent(r), "box", leg))
    problems = []
    for it in items:
        name, bb = it[0], it[1]
        if (
            bb.x0 < page.x0 - tol
            or bb.y0 < page.y0 - tol
            or bb.x1 > page.x1 + tol
            or bb.y1 > page.y1 + tol
        ):
            problems.append(f"{name} is outside the figure ({_fmt(bb)} not in {_fmt(page)})")
    for i, a in enumerate(items):
        for b in items[i + 1 :]:
            if _related(a, b):
                continue
            if _overlap(a[1], b[1], tol):
                problems.append(f"{a[0]} overlaps {b[0]} ({_fmt(a[1])} and {_fmt(b[1])})")
    return problems


def _related(a, b) -> bool:
    """Pairs that are not compared: a legend box and any legend's text, texts of different legends.

    A legend box is compared with free texts and with other legend boxes (the
    texts of a legend are inside its box, so the boxes stand for them).
    """
    box_a, box_b = len(a) == 4, len(b) == 4
    if box_a and box_b:
        return False
    if box_a or box_b:
        text = b if box_a else a
        return text[2] is not None  # a legend's text: its own box, or compared box to box
    oa, ob = a[2], b[2]
    if oa is not None and ob is not None and oa is not ob:
        return True  # texts of two legends: the legend boxes are compared instead
    if (oa is None) != (ob is None):
        return True  # a legend's text against a free text: the legend box is compared instead
    return False


def _fmt(bb: Bbox) -> str:
    return f"[{bb.x0:.0f},{bb.y0:.0f} .. {bb.x1:.0f},{bb.y1:.0f}]"


def assert_clean_layout(fig: Figure, **kw) -> None:
    """Fail with every layout problem of ``fig`` listed."""
    problems = layout_problems(fig, **kw)
    assert not problems, "layout problems:\n  " + "\n  ".join(problems)
