"""G-code line framing (Marlin/RepRap host protocol): line numbers, XOR checksums and
parsing of firmware replies. Pure functions, shared by the link and the emulator."""

from __future__ import annotations

import re
from dataclasses import dataclass


def checksum(text: str) -> int:
    """XOR of every byte of ``text`` (the part of a line before ``*``)."""
    cs = 0
    for b in text.encode("ascii", "replace"):
        cs ^= b
    return cs


def frame(n: int, command: str) -> str:
    """``N<n> <command>*<checksum>`` (no newline)."""
    body = f"N{n} {command}"
    return f"{body}*{checksum(body)}"


@dataclass(frozen=True)
class Framed:
    """A received host line: its number (None when unnumbered), the command, and whether
    the checksum matched (True when there was none)."""

    n: int | None
    command: str
    checksum_ok: bool
    has_checksum: bool


_FRAMED = re.compile(r"^N(-?\d+)\s*(.*)$")


def unframe(line: str) -> Framed:
    line = line.strip()
    has_cs = "*" in line
    body, cs_ok = line, True
    if has_cs:
        body, _, cs = line.rpartition("*")
        try:
            cs_ok = int(cs.strip()) == checksum(body)
        except ValueError:
            cs_ok = False
    m = _FRAMED.match(body)
    if not m:
        return Framed(None, body.strip(), cs_ok, has_cs)
    return Framed(int(m.group(1)), m.group(2).strip(), cs_ok, has_cs)


def words(command: str) -> tuple[str, dict[str, float]]:
    """``("G1", {"X": 1.0, ...})``; the command word is upper-cased. Comments (``;``) are
    dropped."""
    command = command.split(";", 1)[0].strip()
    parts = command.split()
    if not parts:
        return "", {}
    code = parts[0].upper()
    params: dict[str, float] = {}
    for w in parts[1:]:
        if len(w) >= 2:
            try:
                params[w[0].upper()] = float(w[1:])
            except ValueError:
                continue
    return code, params


_POS = re.compile(r"X:\s*(-?\d+(?:\.\d+)?)\s+Y:\s*(-?\d+(?:\.\d+)?)\s+Z:\s*(-?\d+(?:\.\d+)?)")


def parse_position(lines: list[str]) -> tuple[float, float, float] | None:
    """The ``X:.. Y:.. Z:..`` of an M114 reply."""
    for line in lines:
        m = _POS.search(line)
        if m:
            return (float(m.group(1)), float(m.group(2)), float(m.group(3)))
    return None


def is_ok(line: str) -> bool:
    return line == "ok" or line.startswith("ok ")


def is_busy(line: str) -> bool:
    return "busy:" in line


def resend_line(line: str) -> int | None:
    """The line number of ``Resend: n`` / ``rs n``."""
    m = re.match(r"^(?:Resend:|rs)\s*N?(\d+)", line, re.IGNORECASE)
    return int(m.group(1)) if m else None


def is_error(line: str) -> bool:
    return line.lower().startswith("error:") or line.startswith("!!")


def is_line_error(line: str) -> bool:
    """Checksum / line-number complaints: they precede a ``Resend:`` and are not fatal."""
    low = line.lower()
    return is_error(line) and (
        "checksum" in low or "line number" in low or "last line" in low or "no line number" in low
    )
