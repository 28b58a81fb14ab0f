"""The correction command line: one short command per edit, for the keyboard.

```
class ID CLASS          set ID's class            set ID FIELD VALUE   x, y, w, h (metres)
move ID X Y             place ID at (X, Y)        add CLASS X Y        a new object
del ID                  delete ID                 on ID BASE           ID stands on BASE
off ID                  ID back on the table      pair ID TARGET_ID    re-pair (initial -> target)
unpair ID               leave ID unpaired
```
Commands act on the arrangement shown (initial or target); ``pair`` and
``unpair`` always name an initial object first.
"""

from __future__ import annotations

import shlex

from dbrp_console.draft import DraftError

HELP = (
    "class ID CLASS · set ID x|y|w|h V · move ID X Y · add CLS X Y\n"
    "            del ID · on ID BASE · off ID · pair ID TARGET · unpair ID"
)


def apply_command(session, which: str, line: str) -> tuple[str, list[str]]:
    """Apply one command to ``session``'s draft; return (change, problems now)."""
    # a leading ":" is the key that focuses the command line, typed once more (vi habit)
    line = line.strip().lstrip(":")
    try:
        words = shlex.split(line)
    except ValueError as exc:
        raise DraftError(f"cannot read the command: {exc}") from None
    if not words:
        raise DraftError("empty command; " + HELP)
    cmd, args = words[0].lower(), words[1:]

    def need(n: int, usage: str) -> None:
        if len(args) != n:
            raise DraftError(f"{cmd}: usage: {usage}")

    if cmd == "class":
        need(2, "class ID CLASS")
        return session.edit("set_field", which, args[0], "cls", args[1])
    if cmd == "set":
        need(3, "set ID x|y|w|h VALUE")
        return session.edit("set_field", which, args[0], args[1].lower(), args[2])
    if cmd == "move":
        need(3, "move ID X Y")
        session.edit("set_field", which, args[0], "x", args[1])
        return session.edit("set_field", which, args[0], "y", args[2])
    if cmd == "add":
        need(3, "add CLASS X Y")
        try:
            x, y = float(args[1]), float(args[2])
        except ValueError:
            raise DraftError(
                f"add: X and Y must be numbers in metres, got {args[1]!r} {args[2]!r}"
            ) from None
        return session.add_object(which, args[0], x, y)
    if cmd in ("del", "delete"):
        need(1, "del ID")
        return session.edit("delete", which, args[0])
    if cmd == "on":
        need(2, "on ID BASE")
        return session.edit("set_on", which, args[0], args[1])
    if cmd == "off":
        need(1, "off ID")
        return session.edit("set_on", which, args[0], None)
    if cmd == "pair":
        need(2, "pair INITIAL_ID TARGET_ID")
        return session.edit("pair", args[0], args[1])
    if cmd == "unpair":
        need(1, "unpair INITIAL_ID")
        return session.edit("pair", args[0], None)
    raise DraftError(f"unknown command {cmd!r}; " + HELP)
