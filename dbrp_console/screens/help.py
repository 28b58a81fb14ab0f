"""F1: every key, by screen."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.containers import VerticalScroll
from textual.screen import ModalScreen
from textual.widgets import Static

from dbrp_console.editcmd import HELP as EDIT_HELP

HELP_TEXT = f"""[b]DBRP operator console[/b]  (Esc closes this help)

[b]Everywhere[/b]  F1 help · F2-F8 screens · ctrl+p palette · ctrl+q quit
[b]Connect[/b]     c connect and home the robot · r find ports, cameras
[b]Calibrate[/b]   g grab · o image file · c calibrate (points or board)
[b]Capture[/b]     g grab from the stand-in · l load scene file · i image files
            f input fields · a click on an image: what the object is
[b]Correct[/b]     t initial/target · enter edit the cell · : command line
            x delete object · c confirm the scene
            [ ] or a click on an image: select that object's row
            {EDIT_HELP}
[b]Plan[/b]        p plan · s stop (keeps the best) · o next planner · x execute
            up/down: an action, and the maps before and after it
[b]Execute[/b]     s step · r run · space pause · a or esc ABORT (stops now)
            t retry · k skip · o release · l replan (believed arrangement)
            up/down: a step, and the maps before and after it
[b]Finish[/b]      summary, goal check, where the recording is

Every confirmed change is saved in the session folder.
Continue a session:  dbrp-console --resume DIR   (done steps never re-run)
Review it:           dbrp review DIR
Rerun viewer:        rerun DIR/recording.rrd [DIR/recording.partN.rrd ...]
Live view:           dbrp-console --viewer  (or --connect URL)
"""


class HelpScreen(ModalScreen):
    BINDINGS = [("escape", "app.pop_screen", "close"), ("f1", "app.pop_screen", "close")]

    def compose(self) -> ComposeResult:
        with VerticalScroll(id="help"):
            yield Static(HELP_TEXT)
