"""F1: every key, by screen."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.containers import VerticalScroll
from textual.screen import ModalScreen
from textual.widgets import Static

from dbrp_console.editcmd import HELP as EDIT_HELP

INDENT = " " * 12
WIDTH = 70  # the help box's text width at 80 columns (border, padding, scrollbar aside)


def wrap_items(items: list[str], first: str = "") -> str:
    """``items`` joined by `` · `` into lines of at most :data:`WIDTH` characters, the
    first after ``first`` (a heading padded to the indent), the others indented, so a
    command never breaks in the middle (``add CLS X`` / ``Y``)."""
    lines, cur = [], ""
    for item in items:
        if cur and len(INDENT) + len(cur) + 3 + len(item) > WIDTH:
            lines.append(cur)
            cur = item
        else:
            cur = f"{cur} · {item}" if cur else item
    lines.append(cur)
    head = first.ljust(len(INDENT)) if first else INDENT
    return head + f"\n{INDENT}".join(lines)


EDIT_ITEMS = [i.strip() for i in EDIT_HELP.replace("\n", " · ").split(" · ") if i.strip()]

HELP_TEXT = f"""[b]DBRP operator console[/b]  (Esc closes this help)

[b]Everywhere[/b]  F1 help · F2-F8 screens · ctrl+p palette · ctrl+q quit
[b]Connect[/b]     c connect and home the robot · r find ports, cameras
[b]Calibrate[/b]   g grab · o image file · c calibrate (points or board)
[b]Capture[/b]     g grab from the stand-in · l load scene file · i image files
            f input fields · a click on an image: what the object is
[b]Correct[/b]     t initial/target · enter edit the cell · : command line
            x delete object · c confirm the scene
            [ ] or a click on an image: select that object's row
{wrap_items(EDIT_ITEMS)}
[b]Plan[/b]        p plan · s stop (keeps the best) · o next planner
            x execute · v compare plans · i duplicates interchangeable
            up/down: an action, and the maps before and after it
[b]Execute[/b]     s step · r run · space pause · a or esc ABORT (stops now)
            t retry · o release (open the gripper) · l replan
            k skip: the step is not done; the belief stays as it was
            v look after every step (on/off) · w look now
            g accept the belief after the camera saw a difference
            (l replans from the look)
            e settle, once every step is done (vision, live camera):
            align the table with the target image, set down again
            what lies off (not what you corrected); moves: S rows
            s, r, t, k, o, g, e show when they apply
            up/down: a step, and the maps before and after it
[b]Finish[/b]      summary, goal check, where the recording is

Every confirmed change is saved in the session folder.
Continue a session:  dbrp-console --resume DIR  (done steps never re-run)
Review it:           dbrp review DIR
Rerun viewer:        rerun DIR/recording.rrd [DIR/recording.partN.rrd]
Live view:           dbrp-console --viewer  (or --connect URL)
"""


class HelpScreen(ModalScreen):
    BINDINGS = [("escape", "app.pop_screen", "close"), ("f1", "app.pop_screen", "close")]

    def compose(self) -> ComposeResult:
        with VerticalScroll(id="help"):
            yield Static(HELP_TEXT)
