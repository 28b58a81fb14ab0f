"""3. Correct: the object table of each arrangement, pairing, stack relations and the
map; every change validated at once, with the reasons shown. Perceived objects show
their confidence; those with a low class score, match or relation confidence come first,
flagged with why (``Draft.flagged``)."""

from __future__ import annotations

from rich.text import Text
from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.widgets import DataTable, Input, Static

from dbrp_console.draft import DraftError
from dbrp_console.editcmd import HELP, apply_command
from dbrp_console.mapview import MapItem, keys_for, render_map
from dbrp_console.screens.base import StageScreen
from dbrp_console.screens.dialogs import AskValue
from dbrp_console.session import SessionError

# the key letter is the object's letter on the map; "on" shows the base's letter
COLUMNS = [
    ("id", "id"),
    ("class", "cls"),
    ("x", "x"),
    ("y", "y"),
    ("size cm", "size"),
    ("on", "on"),
    ("conf", "conf"),
    ("pair", "pair"),
    ("check first", "check"),
]


class CorrectScreen(StageScreen):
    stage = "correct"
    BINDINGS = [
        ("t", "toggle", "initial/target"),
        ("colon", "command", "command"),
        ("x", "delete", "delete"),
        ("c", "confirm", "confirm scene"),
        ("escape", "leave_command", "table"),
    ]

    def __init__(self) -> None:
        super().__init__()
        self.which = "initial"
        self.order: list[str] = []  # object ids in the order the table shows them

    def body(self) -> ComposeResult:
        with Horizontal(id="correct-top"):
            with Vertical(id="correct-left"):
                yield Static("", id="which")
                yield DataTable(id="objects", cursor_type="cell", zebra_stripes=True)
            yield Static("", id="map")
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
        keys = keys_for([o.id for o in d.arrangement(self.which)])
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
                pair,
                Text("! " + "; ".join(flags), style="bold red") if low else "",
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
        sel = objs[min(table.cursor_row, len(objs) - 1)].id if objs else None
        items = [MapItem(o.id, o.cls, o.x, o.y, o.w, o.h, o.on) for o in objs]
        m = render_map(items, d.table, 18, 12, keys, frozenset([sel]) if sel else frozenset())
        self.query_one("#map", Static).update(m)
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

    def _redraw_map_only(self) -> None:
        d = self.session.draft
        if d is None:
            return
        objs = d.arrangement(self.which)
        if not objs:
            return
        table = self.query_one(DataTable)
        keys = keys_for([o.id for o in objs])
        sel = self._row_id(table.cursor_row)
        items = [MapItem(o.id, o.cls, o.x, o.y, o.w, o.h, o.on) for o in objs]
        self.query_one("#map", Static).update(
            render_map(items, d.table, 18, 12, keys, frozenset([sel]))
        )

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
            f"{change}" + (f"  ({len(problems)} problems)" if problems else "  (valid)"),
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
