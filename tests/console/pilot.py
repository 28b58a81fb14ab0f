"""Waiting on a running console from a Textual pilot without blocking its loop (the
console tests' shared helpers): each polls a condition and fails the test, naming what
never happened, when it does not come within the timeout."""

from __future__ import annotations


def message(app) -> str:
    return str(app.screen.query_one("#message").render())


async def started(pilot, robot, timeout: float = 5.0) -> None:
    """Wait, without blocking the app's loop, until the robot is inside a step."""
    for _ in range(int(timeout / 0.01)):
        if robot.started.is_set():
            return
        await pilot.pause(0.01)
    raise AssertionError("the step never started")


async def until(pilot, cond, what: str, timeout: float = 10.0) -> None:
    for _ in range(int(timeout / 0.01)):
        if cond():
            return
        await pilot.pause(0.01)
    raise AssertionError(f"{what} never happened: {message(pilot.app)}")


async def settle(pilot) -> None:
    await pilot.app.workers.wait_for_complete()
    await pilot.pause()
