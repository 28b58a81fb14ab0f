"""``dbrp emulator``: the delta robot's firmware emulator on a pseudo-terminal or a
loopback TCP port, for running the serial driver without hardware.

The first line printed is the port to give the driver (``/dev/pts/N`` or
``socket://127.0.0.1:PORT``); the process runs until interrupted.
"""

from __future__ import annotations

import signal
import sys
import threading
import time


def register(sub) -> None:
    p = sub.add_parser(
        "emulator", help="run the delta robot's firmware emulator on a pty or a TCP port"
    )
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--pty", action="store_true", help="serve on a new pseudo-terminal (default)"
    )
    where.add_argument(
        "--tcp", type=int, metavar="PORT", help="serve on 127.0.0.1:PORT (0: any free port)"
    )
    p.add_argument(
        "--profile", metavar="FILE", help="robot profile (default: the bundled delta.toml)"
    )
    p.add_argument(
        "--drop-ack",
        type=float,
        default=0.0,
        metavar="P",
        help="probability of never sending a command's ok",
    )
    p.add_argument(
        "--garble",
        type=float,
        default=0.0,
        metavar="P",
        help="probability of a bit flip in a line or its ok",
    )
    p.add_argument(
        "--resend",
        type=float,
        default=0.0,
        metavar="P",
        help="probability of asking for an intact line again",
    )
    p.add_argument(
        "--delay", type=float, default=0.0, metavar="SECONDS", help="latency before every reply"
    )
    p.add_argument(
        "--error-on",
        action="append",
        default=[],
        metavar="CMD",
        help="answer this command word (e.g. M280) with an Error: line; repeatable",
    )
    p.add_argument(
        "--disconnect-after", type=int, metavar="N", help="drop the port after N more lines"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the fault draws")
    p.add_argument(
        "--time-scale",
        type=float,
        default=1.0,
        help="multiply every move's duration (0.05: 20x faster)",
    )
    p.add_argument(
        "--busy-interval", type=float, default=2.0, help="seconds between busy keep-alives"
    )
    p.add_argument(
        "--quiet", action="store_true", help="do not log the emulator's actions to stderr"
    )
    p.set_defaults(handler=run)


def run(args) -> int:
    from drivers.emulator import Faults
    from drivers.emulator_io import start_emulator
    from drivers.profile import ProfileError, load_profile

    blank = [c for c in args.error_on if not c.strip()]
    if blank:
        print(
            "dbrp emulator: --error-on: give a command word (e.g. M280), not an empty one",
            file=sys.stderr,
        )
        return 2
    try:
        profile = load_profile(args.profile)
        faults = Faults(
            drop_ack=args.drop_ack,
            garble=args.garble,
            resend=args.resend,
            delay=args.delay,
            error_on=tuple(c.upper() for c in args.error_on),
            disconnect_after=args.disconnect_after,
            seed=args.seed,
        )
        if args.time_scale <= 0:
            raise ValueError(f"--time-scale: must be positive, got {args.time_scale}")
        if args.busy_interval <= 0:
            raise ValueError(f"--busy-interval: must be positive, got {args.busy_interval}")
        if args.tcp is not None and not 0 <= args.tcp <= 65535:
            raise ValueError(f"--tcp: not a port number: {args.tcp}")
        em = start_emulator(
            profile,
            faults,
            time_scale=args.time_scale,
            busy_interval=args.busy_interval,
            tcp_port=args.tcp,
        )
    except (ProfileError, ValueError) as exc:
        print(f"dbrp emulator: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"dbrp emulator: cannot open the port: {exc}", file=sys.stderr)
        return 2
    print(em.url, flush=True)
    print(
        f"emulating {profile.name} ({profile.source}); Ctrl-C to stop", file=sys.stderr, flush=True
    )
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    seen = 0
    try:
        while not done.is_set() and not em.emulator.disconnected:
            time.sleep(0.05)
            events = em.emulator.events
            if not args.quiet:
                for e in events[seen:]:
                    print(f"{e.t:9.3f}  {e.kind:<10} {e.detail}", file=sys.stderr, flush=True)
            seen = len(events)
    except KeyboardInterrupt:
        pass
    finally:
        em.stop()
    if em.emulator.disconnected:
        print("port dropped (--disconnect-after)", file=sys.stderr)
    return 0
