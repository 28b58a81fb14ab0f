"""Camera images in the terminal, marked with the objects (docs/architecture.md, "Images
in the terminal"). One :class:`ImagePanel` per image, :class:`ImagePair` for initial and
target side by side. A click on an object posts :class:`ImagePanel.Picked`; the screens
answer by selecting that object's row.

Rendering: ``textual-image`` draws with the Kitty graphics protocol or Sixel where the
terminal answers its query (:func:`prepare_terminal`, before the app starts); everywhere
else (tmux included) the image is upper half-blocks, two pixels a cell. The image is
drawn (:func:`dbrp_console.imagemarks.draw_view`) at the pixel size it is shown at, so a
box line is one half-cell thick and never scaled away. In half-cells the labels are
terminal characters over the image (legible at any size); with a graphics protocol
they are drawn in pixels. ``DBRP_IMAGES=halfcell`` (or :func:`set_renderer`) forces
half-cells: the tests and snapshots do, so their output is the same on any terminal.
"""

from __future__ import annotations

import os
import sys

from PIL import Image as PILImage
from rich.color import Color
from rich.segment import Segment
from rich.style import Style
from textual import events
from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.message import Message
from textual.strip import Strip
from textual.widget import Widget
from textual.widgets import Static

from dbrp_console.imagemarks import Mark, View, draw_view, fit

RENDERERS = ("auto", "halfcell")
_forced: str | None = None


def set_renderer(name: str | None) -> None:
    """Force a renderer (``halfcell``) or go back to the environment's choice (None)."""
    if name is not None and name not in RENDERERS:
        raise ValueError(f"image renderer {name!r}: expected one of {', '.join(RENDERERS)}")
    global _forced
    _forced = name


def _wanted() -> str:
    want = _forced or os.environ.get("DBRP_IMAGES", "auto").strip().lower() or "auto"
    if want not in RENDERERS:
        raise ValueError(f"DBRP_IMAGES={want!r}: expected one of {', '.join(RENDERERS)}")
    return want


def prepare_terminal() -> str:
    """Ask the terminal what it can draw, before the app takes it over (textual-image
    queries Sixel and the Kitty protocol, and the cell size, when it is imported;
    Textual reads stdin once it runs). Returns :func:`renderer`'s answer."""
    if _wanted() == "auto":
        import textual_image.widget  # noqa: F401 - the import is the query

    return renderer()


def renderer() -> str:
    """``halfcell``, ``sixel`` or ``tgp``: what this terminal gets. ``$DBRP_IMAGES``
    (auto, halfcell) or :func:`set_renderer` choose; auto takes textual-image's answer
    where :func:`prepare_terminal` asked, half-cells otherwise (never a late query)."""
    if _wanted() != "auto" or "textual_image.widget" not in sys.modules:
        return "halfcell"
    from textual_image import renderable as ti

    return {ti.SixelImage: "sixel", ti.TGPImage: "tgp"}.get(ti.Image, "halfcell")


def _rgb(bgr) -> Color:
    return Color.from_rgb(int(bgr[2]), int(bgr[1]), int(bgr[0]))


def halfcell_strips(
    view: View, cols: int, rows: int, highlight: frozenset[str]
) -> tuple[list[Strip], tuple[int, int]]:
    """The image in at most ``cols`` x ``rows`` cells of upper half-blocks (upper pixel
    the foreground, lower the background) with the labels written over it as
    characters; also the image's own size in cells (for clicks)."""
    ih, iw = view.image.shape[:2]
    w, h = fit((iw, ih), (cols, rows * 2))
    h = max(2, h - h % 2)
    canvas = draw_view(view, (w, h), highlight, labels=False)
    cells: dict[tuple[int, int, int, int, int, int], Style] = {}
    lines: list[list[Segment]] = []
    for r in range(h // 2):
        up, lo = canvas[2 * r], canvas[2 * r + 1]
        line = []
        for c in range(w):
            key = (*up[c].tolist(), *lo[c].tolist())
            style = cells.get(key)
            if style is None:
                style = cells[key] = Style(color=_rgb(up[c]), bgcolor=_rgb(lo[c]))
            line.append(Segment("\u2580", style))
        lines.append(line)
    ink = Color.from_rgb(0, 0, 0)
    for r, c, text, m in place_labels(view, (w, h), highlight):
        bg = Color.from_rgb(255, 255, 255) if m.id in highlight else _rgb(m.colour)
        style = Style(color=ink, bgcolor=bg, bold=True)
        for k, ch in enumerate(text):
            lines[r][c + k] = Segment(ch, style)
    return [Strip(ln, w) for ln in lines], (w, len(lines))


def place_labels(
    view: View, size: tuple[int, int], highlight: frozenset[str]
) -> list[tuple[int, int, str, Mark]]:
    """Where each label goes in a ``size`` (pixels) half-block image: (row, column,
    text, mark). Above the box, else on its top row, else under it; shortened (down to
    the letter) rather than written over another label. Highlighted objects first."""
    iw, ih = view.image.shape[1], view.image.shape[0]
    w, h = size
    rows = h // 2
    sx, sy = w / iw, h / ih
    taken: set[tuple[int, int]] = set()
    out = []
    order = sorted(view.marks, key=lambda m: (m.id not in highlight, m.confidence or 1.0))
    for m in order:
        c = min(w - 1, max(0, int(m.box[0] * sx)))
        top = min(rows - 1, int(m.box[1] * sy) // 2)
        bottom = min(rows - 1, int(m.box[3] * sy) // 2 + 1)
        room = min(w, max(int((m.box[2] - m.box[0]) * sx), 10))
        texts = dict.fromkeys([m.label(room), m.label(len(m.key) + 6), m.label(len(m.key) + 2)])
        spot = None
        for text in texts:
            at = max(0, min(c, w - len(text)))  # moved left where the image ends
            for r in dict.fromkeys([max(0, top - 1), top, bottom]):
                cells = {(r, at + k) for k in range(-1, len(text) + 1)}
                if not cells & taken:
                    spot = (r, at, text)
                    break
            if spot:
                break
        r, at, text = spot or (top, c, m.key)
        taken |= {(r, at + k) for k in range(len(text))}
        out.append((r, at, text[: w - at], m))
    return out


class HalfBlocks(Widget):
    """An image as half-blocks with labels (a line per row, built once per size)."""

    DEFAULT_CSS = "HalfBlocks { width: 1fr; height: 1fr; }"

    def __init__(self, **kw) -> None:
        super().__init__(**kw)
        self.view: View | None = None
        self.highlight: frozenset[str] = frozenset()
        self._strips: list[Strip] = []
        self._key: tuple | None = None
        self.cells = (0, 0)

    def show(self, view: View | None, highlight: frozenset[str]) -> None:
        self.view, self.highlight = view, highlight
        self._key = None
        self.refresh()

    def _build(self) -> None:
        size = (self.size.width, self.size.height)
        key = (size, id(self.view), self.highlight)
        if key == self._key:
            return
        self._key = key
        if self.view is None or size[0] < 2 or size[1] < 1:
            self._strips, self.cells = [], (0, 0)
            return
        self._strips, self.cells = halfcell_strips(self.view, size[0], size[1], self.highlight)

    def render_line(self, y: int) -> Strip:
        self._build()
        return self._strips[y] if y < len(self._strips) else Strip.blank(self.size.width)


class ImagePanel(Vertical):
    """One marked image under its caption; a click on an object posts :class:`Picked`."""

    DEFAULT_CSS = """
    ImagePanel { width: 1fr; height: 1fr; }
    ImagePanel > .caption { height: 1; width: 1fr; text-style: bold; }
    ImagePanel > .graphic { width: auto; height: auto; }
    """

    class Picked(Message):
        """The operator clicked object ``oid`` on the image ``view`` (initial, target...)."""

        def __init__(self, view: str, oid: str) -> None:
            super().__init__()
            self.view, self.oid = view, oid

    def __init__(self, placeholder: str = "no image", **kw) -> None:
        super().__init__(**kw)
        self.placeholder = placeholder
        self.view: View | None = None
        self.highlight: frozenset[str] = frozenset()
        self.mode = renderer()

    def compose(self) -> ComposeResult:
        yield Static(self.placeholder, classes="caption")
        if self.mode == "halfcell":
            yield HalfBlocks(classes="body")
        else:
            from textual_image.widget import Image as Graphic

            yield Graphic(classes="body graphic")

    def show(self, view: View | None, highlight: frozenset[str] = frozenset()) -> None:
        """Show ``view`` (None: the placeholder) with ``highlight``'s objects picked out."""
        changed = view is not self.view or highlight != self.highlight
        self.view, self.highlight = view, highlight
        self.query_one(".caption", Static).update(view.caption if view else self.placeholder)
        if not changed:
            return
        if self.mode == "halfcell":
            self.query_one(HalfBlocks).show(view, highlight)
        else:
            self._draw_graphic()

    def on_resize(self, event: events.Resize) -> None:
        if self.mode != "halfcell":
            self._draw_graphic()

    def _graphic_cells(self) -> tuple[int, int]:
        """The room below the caption, in cells."""
        return max(1, self.size.width), max(1, self.size.height - 1)

    def _draw_graphic(self) -> None:
        from textual_image._terminal import get_cell_size

        body = self.query_one(".body")
        if self.view is None:
            body.image = None
            return
        cw, ch = get_cell_size()
        cols, rows = self._graphic_cells()
        ih, iw = self.view.image.shape[:2]
        w, h = fit((iw, ih), (cols * cw, rows * ch))
        canvas = draw_view(self.view, (w, h), self.highlight, labels=True)
        body.styles.width = max(1, w // cw)
        body.styles.height = max(1, h // ch)
        body.image = PILImage.fromarray(canvas[:, :, ::-1].copy())

    def image_cells(self) -> tuple[int, int]:
        """How many cells the image itself covers (width, height)."""
        body = self.query_one(".body")
        if isinstance(body, HalfBlocks):
            return body.cells
        return body.size.width, body.size.height

    def on_click(self, event: events.Click) -> None:
        if self.view is None:
            return
        offset = event.get_content_offset(self.query_one(".body"))
        if offset is None:
            return
        cols, rows = self.image_cells()
        if not (0 <= offset.x < cols and 0 <= offset.y < rows):
            return
        ih, iw = self.view.image.shape[:2]
        u, v = (offset.x + 0.5) / cols * iw, (offset.y + 0.5) / rows * ih
        oid = self.view.hit(u, v)
        if oid is not None:
            self.post_message(self.Picked(self.view.name, oid))


class ImagePair(Horizontal):
    """The initial and target images side by side (a panel per image)."""

    DEFAULT_CSS = "ImagePair { height: 1fr; } ImagePair > ImagePanel { margin: 0 1 0 0; }"

    def compose(self) -> ComposeResult:
        yield ImagePanel("INITIAL · no image yet", id="image-initial")
        yield ImagePanel("TARGET · no image yet", id="image-target")

    def show(self, views: list[View], highlight: dict[str, frozenset[str]]) -> None:
        """Each view in its panel (by name); a panel without a view shows its placeholder."""
        by_name = {v.name: v for v in views}
        for name in ("initial", "target"):
            self.query_one(f"#image-{name}", ImagePanel).show(
                by_name.get(name), highlight.get(name, frozenset())
            )

    def view(self, name: str) -> View | None:
        return self.query_one(f"#image-{name}", ImagePanel).view
