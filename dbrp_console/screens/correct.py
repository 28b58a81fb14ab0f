"""3. Correct: the object table of each arrangement, pairing, stack relations and the
map; every change validated at once, with the reasons shown. Perceived objects show
their confidence; those with a low class score, match or relation confidence come first,
flagged with why (``Draft.flagged``). Below, the two camera images with each object's
box, letter and confidence (:mod:`dbrp_console.widgets.imagepair`): the selected row is
picked out on both images and the map, a click on an image (or ``[`` / ``]``) selects
that object's row; a matched pair has one letter on both images."""

from __future__ import annotations

from rich.text import Text
from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.widgets import DataTable, Input, Static

from dbrp_console.draft import DraftError
from dbrp_console.editcmd import HELP, apply_command
from dbrp_console.imagemarks import View, capture_views, pair_keys
from dbrp_console.mapview import MapItem, render_map
from dbrp_console.screens.base import StageScreen
from dbrp_console.screens.dialogs import AskValue
from dbrp_console.session import SessionError
from dbrp_console.widgets.imagepair import ImagePair, ImagePanel
from dbrp_console.wording import count

# the key letter is the object's letter on the map; "on" shows the base's letter
COLUMNS = [
    ("id", "id"),
    ("class", "cls"),
    ("x", "x"),
    ("y", "y"),
    ("size cm", "size"),
    ("on", "on"),
    ("conf", "conf"),
    ("check first", "check"),  # before pair: it is what a narrow terminal must still show
    ("pair", "pair"),
]


class CorrectScreen(StageScreen):
    stage = "correct"
    BINDINGS = [
        ("t", "toggle", "initial/target"),
        ("colon", "command", "command"),
        ("x", "delete", "delete"),
        ("c", "confirm", "confirm scene"),
        ("escape", "leave_command", "table"),
        ("left_square_bracket", "step_image(-1)", "prev on image"),
        ("right_square_bracket", "step_image(1)", "next on image"),
    ]

    def __init__(self) -> None:
        super().__init__()
        self.which = "initial"
        self.order: list[str] = []  # object ids in the order the table shows them
        self.views: list[View] = []  # the camera images with their marks

    def body(self) -> ComposeResult:
        with Horizontal(id="correct-top"):
            with Vertical(id="correct-left"):
                yield Static("", id="which")
                yield DataTable(id="objects", cursor_type="cell", zebra_stripes=True)
            yield Static("", id="map")
        yield ImagePair(id="correct-images")
        yield Static("", id="problems")
        yield Input(
            placeholder="command, e.g. class bowl-1 mug | on spoon-1 bowl-1  (: to focus)",
            id="command",
        )

    def on_mount(self) -> None:
        table = self.query_one(DataTable)
        for label, key in COLUMNS:
            table.add_column(label, key=key)
        super().on_mount()

    def refresh_view(self) -> None:
        d = self.session.draft
        table = self.query_one(DataTable)
        if d is None:
            self.query_one("#which", Static).update("no objects yet: capture first (F3)")
            return
        rows = d.flagged(self.which)  # low-confidence objects, matches, relations first
        objs = [o for o, _ in rows]
        self.order = [o.id for o in objs]
        keys = self._keys()
        back = {t: i for i, t in d.pairs.items()}
        row, col = table.cursor_coordinate
        table.clear()
        for o, flags in rows:
            pair = d.pairs.get(o.id, "-") if self.which == "initial" else back.get(o.id, "-")
            low = bool(flags)
            conf = Text(
                "-" if o.confidence is None else f"{o.confidence:.2f}",
                style="bold red" if low else "",
            )
            table.add_row(
                Text(f"{keys[o.id]} {o.id}", style="bold yellow" if low else ""),
                o.cls,
                f"{o.x:.2f}",
                f"{o.y:.2f}",
                f"{o.w * 100:.0f}x{o.h * 100:.0f}",
                keys.get(o.on, o.on or ""),
                conf,
                Text("! " + "; ".join(flags), style="bold red") if low else "",
                pair,
                key=o.id,
            )
        if objs:
            table.move_cursor(row=min(row, len(objs) - 1), column=col)
        other = "target" if self.which == "initial" else "initial"
        flagged = sum(1 for _, f in rows if f)
        sources = sorted({o.source for o in objs})
        oracle = any(src.startswith("ORACLE") for src in sources)
        self.query_one("#which", Static).update(
            Text.assemble(
                (f" {self.which.upper()} ", "bold reverse"),
                f"  {len(objs)} objects  ",
                (f"{flagged} to check first  ", "bold red") if flagged else "",
                ("ORACLE ground truth  ", "bold yellow") if oracle else "",
                f"(t: show {other})",
            )
        )
        s = self.session
        self.views = capture_views(s.store.root, s.images, s.state.cameras, s.state.perception, d)
        self.set_class(bool(self.views), "has-images")
        self._redraw_map_only()
        self.call_after_refresh(self._redraw_map_only)  # the map's size after the layout
        problems = d.problems()
        box = self.query_one("#problems", Static)
        if problems:
            box.update(Text("✗ " + "\n✗ ".join(problems), style="bold red"))
        else:
            box.update(
                Text(
                    "✓ valid: both arrangements check out; c confirms the scene", style="bold green"
                )
            )
        box.set_class(bool(problems), "invalid")

    def on_data_table_cell_highlighted(self) -> None:
        self._redraw_map_only()

    def _keys(self) -> dict[str, str]:
        """Map letters of the shown arrangement (a match has one letter in both)."""
        ki, kt = pair_keys(self.session.draft)
        return ki if self.which == "initial" else kt

    def _redraw_map_only(self) -> None:
        """The map and the images with the selected row's object (and its pair) picked out."""
        d = self.session.draft
        if d is None:
            return
        objs = d.arrangement(self.which)
        sel = self._row_id(self.query_one(DataTable).cursor_row) if objs else None
        items = [MapItem(o.id, o.cls, o.x, o.y, o.w, o.h, o.on) for o in objs]
        box = self.query_one("#map", Static)
        room = self.query_one("#correct-top").size.height  # the map's own height is its text's
        cols = max(12, min(40, box.size.width - 2)) if box.size.width else 18
        rows = max(4, min(12, room - 2)) if room else 12
        hi = frozenset([sel]) if sel else frozenset()
        box.update(render_map(items, d.table, cols, rows, self._keys(), hi))
        other = "target" if self.which == "initial" else "initial"
        mate = None
        if sel is not None:
            back = {t: i for i, t in d.pairs.items()}
            mate = d.pairs.get(sel) if self.which == "initial" else back.get(sel)
        self.query_one(ImagePair).show(
            self.views, {self.which: hi, other: frozenset([mate]) if mate else frozenset()}
        )

    def on_resize(self) -> None:
        self.call_after_refresh(self._redraw_map_only)

    def on_image_panel_picked(self, event: ImagePanel.Picked) -> None:
        """A click on an object in an image selects its row (in that image's arrangement)."""
        self.select_object(event.view, event.oid)

    def select_object(self, which: str, oid: str) -> None:
        if which != self.which:
            self.which = which
            self.refresh_view()
        if oid in self.order:
            self.query_one(DataTable).move_cursor(row=self.order.index(oid))
            self._redraw_map_only()

    def action_step_image(self, step: int) -> None:
        """Select the next (or previous) object on the shown arrangement's image, left to
        right, then top to bottom."""
        view = next((v for v in self.views if v.name == self.which), None)
        if view is None or not view.marks:
            self.say("no image with objects for this arrangement", True)
            return
        ids = view.order()
        sel = self.selected()
        k = ids.index(sel[0]) + step if sel and sel[0] in ids else (0 if step > 0 else -1)
        self.select_object(self.which, ids[k % len(ids)])

    # ------------------------------------------------------------------ actions

    def action_toggle(self) -> None:
        self.which = "target" if self.which == "initial" else "initial"
        self.refresh_view()

    def action_leave_command(self) -> None:
        self.query_one(DataTable).focus()

    def action_command(self) -> None:
        self.query_one("#command", Input).focus()

    def run_command(self, line: str) -> None:
        """Apply one edit command and say what changed (or why it was refused)."""
        try:
            change, problems = apply_command(self.session, self.which, line)
        except DraftError as exc:
            self.say(str(exc), True)
            return
        self.refresh_view()
        self.say(
            f"{change}" + (f"  ({count(len(problems), 'problem')})" if problems else "  (valid)"),
            bool(problems),
        )

    def on_input_submitted(self, event: Input.Submitted) -> None:
        if event.input.id == "command" and event.value.strip():
            self.run_command(event.value)
            event.input.value = ""

    def selected(self) -> tuple[str, str] | None:
        d = self.session.draft
        if d is None or not d.arrangement(self.which):
            return None
        table = self.query_one(DataTable)
        return self._row_id(table.cursor_row), COLUMNS[table.cursor_column][1]

    def _row_id(self, row: int) -> str:
        """The object shown in a table row (rows are sorted: flagged objects first)."""
        d = self.session.draft
        ids = [o.id for o, _ in d.flagged(self.which)]
        return ids[min(row, len(ids) - 1)]

    def on_data_table_cell_selected(self, event: DataTable.CellSelected) -> None:
        sel = self.selected()
        if sel is None:
            return
        oid, field = sel
        if field in ("id", "conf", "check"):
            self.say(f"{field} cannot be edited; use the command line (:) for add and delete", True)
            return
        o = self.session.draft.find(self.which, oid)
        current = {
            "cls": o.cls,
            "x": f"{o.x}",
            "y": f"{o.y}",
            "size": f"{o.w} {o.h}",
            "on": o.on or "",
            "pair": self.session.draft.pairs.get(oid, ""),
        }[field]
        label = {
            "on": "stands on (object id; empty: on the table)",
            "pair": "paired target id (empty: unpaired)",
            "cls": "class",
            "size": "footprint W H (metres)",
        }.get(field, f"{field} (metres)")

        def done(value: str | None) -> None:
            if value is None:
                return
            value = value.strip()
            if field == "on":
                line = f"on {oid} {value}" if value else f"off {oid}"
            elif field == "pair":
                if self.which != "initial":
                    self.say("pair from the initial arrangement (t)", True)
                    return
                line = f"pair {oid} {value}" if value else f"unpair {oid}"
            elif field == "cls":
                line = f"class {oid} {value}"
            elif field == "size":
                parts = value.split()
                if len(parts) != 2:
                    self.say(f"size: give W and H in metres, got {value!r}", True)
                    return
                self.run_command(f"set {oid} w {parts[0]}")
                line = f"set {oid} h {parts[1]}"
            else:
                line = f"set {oid} {field} {value}"
            self.run_command(line)

        self.app.push_screen(AskValue(f"{self.which} {oid}: {label}", current), done)

    def action_delete(self) -> None:
        sel = self.selected()
        if sel is not None:
            self.run_command(f"del {sel[0]}")

    def action_confirm(self) -> None:
        try:
            scene = self.session.confirm_scene()
        except SessionError as exc:
            self.say(str(exc), True)
            return
        self.say(f"scene confirmed ({len(scene.objects)} objects); plan it (F5)")
        self.app.goto("plan")


__all__ = ["CorrectScreen", "HELP"]
