"""Line framing and reply parsing."""

from drivers import gcode


def test_checksum_is_xor_of_the_line_before_the_star():
    assert gcode.frame(0, "M110 N0") == "N0 M110 N0*125"  # the value every Marlin host sends
    line = gcode.frame(17, "G1 X10.00 Y-3.50 Z-900.00 F3000")
    body, cs = line.rsplit("*", 1)
    x = 0
    for ch in body:
        x ^= ord(ch)
    assert int(cs) == x


def test_unframe_detects_corruption_and_reads_numbers():
    f = gcode.unframe(gcode.frame(5, "M400"))
    assert (f.n, f.command, f.checksum_ok) == (5, "M400", True)
    bad = gcode.frame(5, "M400").replace("M400", "M401")
    assert not gcode.unframe(bad).checksum_ok
    plain = gcode.unframe("M410")
    assert plain.n is None and plain.command == "M410" and not plain.has_checksum


def test_words_and_position_and_reply_kinds():
    assert gcode.words("G1 X1.5 Y-2 Z-900 F3000 ; comment") == (
        "G1",
        {"X": 1.5, "Y": -2.0, "Z": -900.0, "F": 3000.0},
    )
    assert gcode.parse_position(
        ["echo:x", "X:1.00 Y:-2.50 Z:-900.00 E:0.00 Count A:1 B:2 C:3"]
    ) == (1.0, -2.5, -900.0)
    assert gcode.resend_line("Resend: 12") == 12 and gcode.resend_line("rs N7") == 7
    assert gcode.is_ok("ok") and gcode.is_ok("ok T:20") and not gcode.is_ok("okay")
    assert gcode.is_busy("echo:busy: processing")
    assert gcode.is_line_error("Error:checksum mismatch, Last Line: 3")
    assert gcode.is_error("Error:M280 failed") and not gcode.is_line_error("Error:M280 failed")
