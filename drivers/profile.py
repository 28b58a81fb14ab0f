"""Robot profiles: a TOML file per robot (port, geometry, limits, calibration, motion,
gripper, link timing and the command dialect), read with ``tomllib``.

Every fault names the file and the field (``delta.toml: geometry.forearm: ...``) so
that a lab editing a profile gets told exactly what to fix.
"""

from __future__ import annotations

import math
import os
import string
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from drivers.kinematics import DeltaGeometry
from planning.resources import bundled_file


class ProfileError(ValueError):
    """A robot profile is malformed; the message names the file and the field."""


@dataclass(frozen=True)
class Calibration:
    """Planar table-to-robot transform plus the robot Z of the table top."""

    origin: tuple[float, float]  # robot XY (mm) of table (0, 0)
    rotation_deg: float
    table_z: float  # robot Z (mm) of the table top

    def to_robot(self, x: float, y: float, z: float) -> tuple[float, float, float]:
        """Table metres to robot millimetres."""
        c, s = math.cos(math.radians(self.rotation_deg)), math.sin(math.radians(self.rotation_deg))
        xm, ym = x * 1000.0, y * 1000.0
        return (
            self.origin[0] + c * xm - s * ym,
            self.origin[1] + s * xm + c * ym,
            self.table_z + z * 1000.0,
        )

    def to_table(self, x: float, y: float, z: float) -> tuple[float, float, float]:
        """Robot millimetres to table metres."""
        c, s = math.cos(math.radians(self.rotation_deg)), math.sin(math.radians(self.rotation_deg))
        dx, dy = x - self.origin[0], y - self.origin[1]
        return (
            (c * dx + s * dy) / 1000.0,
            (-s * dx + c * dy) / 1000.0,
            (z - self.table_z) / 1000.0,
        )


@dataclass(frozen=True)
class Motion:
    home: tuple[float, float, float]  # robot mm
    travel_z_min: float  # m above the table
    approach_height: float  # m
    travel_speed: float  # m/s
    approach_speed: float  # m/s
    acceleration: float  # m/s^2
    segment_step: float  # m


@dataclass(frozen=True)
class Gripper:
    open_angle: float
    close_angle: float
    dwell_ms: float


@dataclass(frozen=True)
class LinkSettings:
    ack_timeout: float = 3.0
    retries: int = 3
    error_grace: float = 0.3
    home_timeout: float = 30.0  # s without a reply while homing (a firmware may not send busy then)


DIALECT_FIELDS = {
    "home": set(),
    "move": {"x", "y", "z", "feed"},
    "wait": set(),
    "grip": {"angle"},
    "release": {"angle"},
    "dwell": {"ms"},
    "position": set(),
    "quick_stop": set(),
    "emergency_stop": set(),
    "reset_line": {"n"},
}


@dataclass(frozen=True)
class Dialect:
    """Command templates (Python format strings); defaults are Marlin-style G-code."""

    home: str = "G28"
    move: str = "G1 X{x:.2f} Y{y:.2f} Z{z:.2f} F{feed:.0f}"
    wait: str = "M400"
    grip: str = "M280 P0 S{angle:.0f}"
    release: str = "M280 P0 S{angle:.0f}"
    dwell: str = "G4 P{ms:.0f}"
    position: str = "M114"
    quick_stop: str = "M410"
    emergency_stop: str = "M112"
    reset_line: str = "M110 N{n}"

    def render(self, which: str, **values: float) -> str:
        return getattr(self, which).format(**values)

    def code(self, which: str) -> str:
        """The command word of a template (``G1`` for the move), used by the emulator."""
        return getattr(self, which).split()[0].upper()


TABLE_MODES = ("stationary", "mobile")


@dataclass(frozen=True)
class TableSettings:
    """The table the robot works on, for a session with no task scene (docs/architecture.md,
    "A session from the robot alone"): size (m), planner resolution (m), the cost model's
    mode, the arm's home on the table (m; None: the mode's default) and the cost of one
    pick-and-place."""

    size: tuple[float, float] = (1.0, 1.0)
    resolution: float = 0.01
    mode: str = "stationary"
    home: tuple[float, float] | None = None
    pick_place_cost: float = 0.2


def _table(sec: dict, src: str) -> TableSettings:
    if not sec:
        return TableSettings()
    known = ("size", "resolution", "mode", "home", "pick_place_cost")
    for key in sec:
        if key not in known:
            raise ProfileError(f"{src}: table.{key}: unknown field (known: {', '.join(known)})")
    size = _vec(sec, "table", "size", 2, src) if "size" in sec else (1.0, 1.0)
    if min(size) <= 0:
        raise ProfileError(f"{src}: table.size: must be positive, got {list(size)}")
    res = _num(sec, "table", "resolution", src, default=0.01, positive=True)
    if res > min(size):
        raise ProfileError(f"{src}: table.resolution: {res} m is larger than the table {size}")
    mode = sec.get("mode", "stationary")
    if mode not in TABLE_MODES:
        raise ProfileError(f"{src}: table.mode: expected one of {TABLE_MODES}, got {mode!r}")
    home = None
    if "home" in sec:
        home = _vec(sec, "table", "home", 2, src)
        if not (0 <= home[0] <= size[0] and 0 <= home[1] <= size[1]):
            raise ProfileError(f"{src}: table.home: {list(home)} is off the table {list(size)} m")
    cost = sec.get("pick_place_cost", 0.2)
    if isinstance(cost, bool) or not isinstance(cost, int | float) or not cost >= 0:
        raise ProfileError(f"{src}: table.pick_place_cost: expected a number >= 0, got {cost!r}")
    return TableSettings(
        (size[0], size[1]), res, mode, None if home is None else (home[0], home[1]), float(cost)
    )


@dataclass(frozen=True)
class RobotProfile:
    name: str
    port_url: str
    baud: int
    geometry: DeltaGeometry
    joint_min: float
    joint_max: float
    calibration: Calibration
    motion: Motion
    gripper: Gripper
    link: LinkSettings = field(default_factory=LinkSettings)
    dialect: Dialect = field(default_factory=Dialect)
    source: str = "<memory>"
    table: TableSettings = field(default_factory=TableSettings)


def _section(data: dict, name: str, src: str, required: bool = True) -> dict:
    sec = data.get(name)
    if sec is None and not required:
        return {}
    if not isinstance(sec, dict):
        raise ProfileError(f"{src}: missing section [{name}]")
    return sec


def _num(
    sec: dict, sect: str, key: str, src: str, default: float | None = None, positive: bool = False
) -> float:
    if key not in sec:
        if default is not None:
            return default
        raise ProfileError(f"{src}: {sect}.{key}: missing")
    v = sec[key]
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ProfileError(f"{src}: {sect}.{key}: expected a number, got {v!r}")
    if positive and v <= 0:
        raise ProfileError(f"{src}: {sect}.{key}: must be positive, got {v!r}")
    return float(v)


def _vec(sec: dict, sect: str, key: str, n: int, src: str) -> tuple[float, ...]:
    v = sec.get(key)
    if (
        not isinstance(v, list)
        or len(v) != n
        or not all(isinstance(a, int | float) and not isinstance(a, bool) for a in v)
    ):
        raise ProfileError(f"{src}: {sect}.{key}: expected a list of {n} numbers, got {v!r}")
    return tuple(float(a) for a in v)


def _dialect(sec: dict, src: str) -> Dialect:
    values = {}
    for key, raw in sec.items():
        if key not in DIALECT_FIELDS:
            raise ProfileError(
                f"{src}: dialect.{key}: unknown command (known: {', '.join(DIALECT_FIELDS)})"
            )
        if not isinstance(raw, str) or not raw.strip():
            raise ProfileError(f"{src}: dialect.{key}: expected a non-empty string")
        try:
            names = {f[1] for f in string.Formatter().parse(raw) if f[1] is not None}
        except ValueError as exc:
            raise ProfileError(f"{src}: dialect.{key}: bad template ({exc})") from None
        unknown = names - DIALECT_FIELDS[key]
        if unknown:
            raise ProfileError(
                f"{src}: dialect.{key}: unknown field(s) {sorted(unknown)} "
                f"(allowed: {sorted(DIALECT_FIELDS[key]) or 'none'})"
            )
        values[key] = raw.strip()
    return Dialect(**values)


def profile_from_dict(data: dict, src: str = "<profile>") -> RobotProfile:
    port = _section(data, "port", src)
    geo = _section(data, "geometry", src)
    lim = _section(data, "limits", src)
    cal = _section(data, "calibration", src)
    mot = _section(data, "motion", src)
    grip = _section(data, "gripper", src)
    link = _section(data, "link", src, required=False)
    dia = _section(data, "dialect", src, required=False)
    table = _table(_section(data, "table", src, required=False), src)
    url = port.get("url")
    if not isinstance(url, str) or not url:
        raise ProfileError(f"{src}: port.url: expected a pyserial URL string")
    baud = _num(port, "port", "baud", src, positive=True)
    try:
        geometry = DeltaGeometry(
            base_side=_num(geo, "geometry", "base_side", src),
            effector_side=_num(geo, "geometry", "effector_side", src),
            upper_arm=_num(geo, "geometry", "upper_arm", src),
            forearm=_num(geo, "geometry", "forearm", src),
            tool_offset=_num(geo, "geometry", "tool_offset", src, default=0.0),
        )
    except ValueError as exc:
        if isinstance(exc, ProfileError):
            raise
        raise ProfileError(f"{src}: {exc}") from None
    jmin = _num(lim, "limits", "joint_min_deg", src)
    jmax = _num(lim, "limits", "joint_max_deg", src)
    if jmin >= jmax:
        raise ProfileError(
            f"{src}: limits: joint_min_deg ({jmin}) must be below joint_max_deg ({jmax})"
        )
    calibration = Calibration(
        origin=_vec(cal, "calibration", "origin", 2, src),  # type: ignore[arg-type]
        rotation_deg=_num(cal, "calibration", "rotation_deg", src, default=0.0),
        table_z=_num(cal, "calibration", "table_z", src),
    )
    motion = Motion(
        home=_vec(mot, "motion", "home", 3, src),  # type: ignore[arg-type]
        travel_z_min=_num(mot, "motion", "travel_z_min", src),
        approach_height=_num(mot, "motion", "approach_height", src),
        travel_speed=_num(mot, "motion", "travel_speed", src, positive=True),
        approach_speed=_num(mot, "motion", "approach_speed", src, positive=True),
        acceleration=_num(mot, "motion", "acceleration", src, positive=True),
        segment_step=_num(mot, "motion", "segment_step", src, default=0.005, positive=True),
    )
    gripper = Gripper(
        open_angle=_num(grip, "gripper", "open_angle", src),
        close_angle=_num(grip, "gripper", "close_angle", src),
        dwell_ms=_num(grip, "gripper", "dwell_ms", src, default=300.0),
    )
    for key in ("open_angle", "close_angle"):  # a hobby servo's range (M280 S0..S180)
        angle = getattr(gripper, key)
        if not 0.0 <= angle <= 180.0:
            raise ProfileError(
                f"{src}: gripper.{key}: expected servo degrees 0..180, got {angle!r}"
            )
    if gripper.dwell_ms < 0:
        raise ProfileError(
            f"{src}: gripper.dwell_ms: must not be negative, got {gripper.dwell_ms!r}"
        )
    retries = _num(link, "link", "retries", src, default=3.0)
    if retries < 0 or retries != int(retries):
        raise ProfileError(f"{src}: link.retries: expected a whole number >= 0, got {retries!r}")
    links = LinkSettings(
        ack_timeout=_num(link, "link", "ack_timeout", src, default=3.0, positive=True),
        retries=int(retries),
        error_grace=_num(link, "link", "error_grace", src, default=0.3),
        home_timeout=_num(link, "link", "home_timeout", src, default=30.0, positive=True),
    )
    return RobotProfile(
        name=str(data.get("name", Path(src).stem)),
        port_url=url,
        baud=int(baud),
        geometry=geometry,
        joint_min=jmin,
        joint_max=jmax,
        calibration=calibration,
        motion=motion,
        gripper=gripper,
        link=links,
        dialect=_dialect(dia, src),
        source=src,
        table=table,
    )


def default_profile_path() -> Path:
    """The bundled ``robots/delta.toml`` (see :mod:`planning.resources`)."""
    try:
        return bundled_file("robots", "delta.toml")
    except FileNotFoundError as exc:
        raise ProfileError(str(exc)) from None


def load_profile(path: str | os.PathLike | None = None) -> RobotProfile:
    """Read a profile file (default: the bundled ``scenes/robots/delta.toml``)."""
    p = Path(path) if path is not None else default_profile_path()
    try:
        text = p.read_text()
    except OSError as exc:
        raise ProfileError(f"cannot read robot profile {p}: {exc.strerror}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ProfileError(f"{p}: not valid TOML ({exc})") from None
    return profile_from_dict(data, str(p))


def default_profile() -> RobotProfile:
    return load_profile()
