"""The contract every robot driver implements (delta over serial, emulator, PyBullet stand-in).

Modelled on python-can's ``BusABC``: :class:`Driver` is an abstract base class whose
core operations (``connect``, ``home``, ``execute``, ``stop``, ``close``, ``position``)
every driver must implement, and whose capabilities (workspace check, gripper state,
release, goal check, layout, camera, true scene, profile) have documented defaults that a
driver overrides where it can do better. The console calls only what this class declares
(``docs/architecture.md``, Interfaces). Drivers are chosen by name through the
registry in :mod:`drivers.registry`.
"""

from __future__ import annotations

import threading
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from enum import Enum
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    from drivers.profile import RobotProfile
    from planning.camera import PinholeCamera
    from planning.scene import Scene


class StepStatus(str, Enum):  # noqa: UP042 (str() stays "StepStatus.DONE" as before)
    """Where a step stands. A driver's report ends in DONE, INTERRUPTED or FAILED;
    PENDING and RUNNING are the session's, SKIPPED is the operator's."""

    PENDING = "pending"
    RUNNING = "running"
    DONE = "done"
    INTERRUPTED = "interrupted"
    FAILED = "failed"
    SKIPPED = "skipped"

    @property
    def final(self) -> bool:
        """True for a step the session will not run again (done or skipped)."""
        return self in (StepStatus.DONE, StepStatus.SKIPPED)

    @property
    def stuck(self) -> bool:
        """True for a step that must be retried, skipped or replanned before going on."""
        return self in (StepStatus.FAILED, StepStatus.INTERRUPTED)


class GripperState(Enum):
    """What a driver knows about its gripper."""

    OPEN = "open"  # empty
    CLOSED = "closed"  # holding ``Gripper.holding`` (an object id, or None if it cannot say)
    UNKNOWN = "unknown"  # a grip or release was cut short: it may hold something
    UNTRACKED = "untracked"  # this driver does not track its gripper (the default)


@dataclass(frozen=True)
class Gripper:
    """The gripper's state and, when closed, the object it holds."""

    state: GripperState
    holding: str | None = None


@dataclass
class GoalCheck:
    """A driver's own check of the table against a scene's goal (the stand-in reads its
    physics back). Drivers may subclass it with detail; ``message`` says what is wrong."""

    ok: bool

    @property
    def message(self) -> str:
        return "matches the target" if self.ok else "does not match the target"


@dataclass(frozen=True)
class Step:
    """One pick-and-place, in table coordinates (metres, ``z`` up from the table top).

    ``pick`` / ``place`` are the XY points; ``pick_z`` is the grasp height of the
    picked object (its stack rides along), ``place_z`` the height of the surface it
    is put on (0 for the table, the base's support height for a stack action);
    ``travel_z`` clears the tallest thing on the table.
    """

    index: int
    object: str
    kind: str  # "move" | "stack"
    pick: tuple[float, float]
    place: tuple[float, float]
    pick_z: float
    place_z: float
    travel_z: float
    carried: tuple[str, ...] = ()  # objects riding on the picked one
    on: str | None = None
    speed: float = 0.2  # m/s
    description: str = ""
    pick_base_z: float = 0.0  # height of the picked object's bottom (0 on the table)
    grip_width: float = 0.0  # m, the picked object's width across the fingers
    approach_speed: float = 0.05  # m/s for the last centimetres down and the first up

    @property
    def grasp_offset(self) -> float:
        """How far above its own bottom the gripper holds the picked object."""
        return self.pick_z - self.pick_base_z


@dataclass
class StepReport:
    step: int
    status: StepStatus
    message: str = ""
    seconds: float = 0.0
    position: tuple[float, float, float] | None = None  # table frame, where the arm ended
    exchanges: list[tuple[str, str]] = field(default_factory=list)  # (sent, reply) pairs


class DriverCamera(Protocol):
    """A camera a driver brings with it (the stand-in's rendered overhead view)."""

    def grab(self) -> Any:
        """One BGR image (an ``np.ndarray``)."""
        ...

    def detections(self) -> list[Any]:
        """Ground-truth detections, each with ``id``, ``cls``, ``table_xy``, ``on``,
        ``box_px`` and ``confidence`` (the stand-in knows the truth; a camera may not)."""
        ...

    def pinhole(self) -> PinholeCamera:
        """The camera model of the images :meth:`grab` returns (intrinsics and pose)."""
        ...


class DriverError(RuntimeError):
    """A driver could not do what was asked; the message says what and why."""


class NotSupportedError(DriverError):
    """This driver does not have the capability asked for (e.g. ``release`` on request)."""


class Driver(ABC):
    """A robot the console can connect to, home, and send pick-and-place steps.

    Subclasses set ``name`` (the registry's name) and implement the abstract methods.
    ``stop`` must be safe from any thread; everything else is called from one thread
    at a time. Use as a context manager to close on exit.
    """

    name: str = "?"
    profile: RobotProfile | None = None  # the robot profile it moves by; None: it has none

    # ------------------------------------------------------------ core operations
    @abstractmethod
    def connect(self) -> None:
        """Open the link to the robot; raise :class:`DriverError` if it does not answer."""

    @abstractmethod
    def home(self) -> None:
        """Home the arm and open the gripper."""

    @abstractmethod
    def execute(self, step: Step, cancel: threading.Event | None = None) -> StepReport:
        """Carry out one step (blocking) and report how it ended; ``cancel`` set means stop."""

    @abstractmethod
    def stop(self) -> None:
        """Stop at once; safe from any thread."""

    @abstractmethod
    def close(self) -> None:
        """Release the link (and anything the driver started); safe to call twice."""

    @abstractmethod
    def position(self) -> tuple[float, float, float] | None:
        """The arm's position in the table frame (metres), None when it cannot say."""

    # ------------------------------------------------------------ capabilities
    def check_steps(self, steps: list[Step]) -> None:
        """Refuse (with :class:`DriverError`) a plan that leaves the robot's workspace,
        before anything is sent. Default: no workspace is known, nothing is refused."""
        return None

    def gripper(self) -> Gripper:
        """What the gripper holds. Default: ``UNTRACKED`` (the driver cannot say)."""
        return Gripper(GripperState.UNTRACKED)

    def release(self) -> None:
        """Open the gripper where the arm stands (after a stop with something held).
        Default: not supported."""
        raise NotSupportedError(f"driver {self.name} cannot open its gripper on request")

    def check_goal(self, scene: Scene) -> GoalCheck | None:
        """The driver's own check of the table against ``scene``'s goal. Default: None
        (the driver cannot see the table; the session checks the believed arrangement)."""
        return None

    def layout(self, which: str = "start") -> None:
        """Put the scene's ``"start"`` or ``"goal"`` arrangement on the table (a stand-in
        can; a real robot cannot). Default: not supported."""
        raise NotSupportedError(f"driver {self.name} cannot lay out a scene")

    def true_scene(self) -> Scene | None:
        """The scene a stand-in laid out: its ground truth, which only the explicitly
        named oracle perception reads. Default: None (a real robot has no ground truth)."""
        return None

    @property
    def camera(self) -> DriverCamera | None:
        """The driver's own camera, or None (the default: it has none)."""
        return None

    # ------------------------------------------------------------ context manager
    def __enter__(self) -> Driver:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
