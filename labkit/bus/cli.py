"""``labkit bus``: look at the processes' message bus (:mod:`labkit.bus`).

``labkit bus echo KEY --port PORT`` prints the messages on a key expression of a run started
with ``labkit pick --processes --bus-port PORT`` (one JSON line each, like ``ros2 topic
echo``); ``labkit bus timeline TRACE --out PNG`` draws a trace written by ``--trace``
(:func:`labkit.bus.trace.plot_timeline`). Options are checked before anything starts.
"""

from __future__ import annotations

from labkit._cli import count, input_file, integer, output_file, tcp_port, timeout

#: Ports of a run, from its --bus-port on (the sim, mobile, arm, coordinator, launcher).
RUN_PORTS = 5
#: Most messages one echo prints.
MAX_MESSAGES = 10**7


def register(sub) -> None:
    p = sub.add_parser("bus", help="watch the processes' message bus: echo a key, draw a trace")
    bus = p.add_subparsers(dest="bus_command", metavar="SUBCOMMAND")
    e = bus.add_parser("echo", help="print the messages on a key expression (like ros2 topic echo)")
    e.add_argument("key", help="a key expression: labkit/sim/tick/**, labkit/arm/*, labkit/**")
    e.add_argument(
        "--port",
        type=tcp_port(RUN_PORTS),
        required=True,
        help="the --bus-port of the run to listen to",
    )
    e.add_argument(
        "--count",
        type=count(1, MAX_MESSAGES, what="messages", bound_name="labkit.bus.cli.MAX_MESSAGES"),
        help="stop after this many messages",
    )
    e.add_argument(
        "--timeout", type=timeout, default=10.0, help="stop after this many seconds (default 10)"
    )
    e.set_defaults(func=_cmd_echo)
    t = bus.add_parser("timeline", help="draw a trace's messages by process and tick (PNG/SVG/PDF)")
    t.add_argument("trace", type=input_file("a trace from --trace"), help="the trace (.jsonl)")
    t.add_argument(
        "--out", type=output_file(".png", ".svg", ".pdf"), required=True, help="the figure"
    )
    t.add_argument("--from", dest="k0", type=integer, default=None, help="first tick shown")
    t.add_argument("--to", dest="k1", type=integer, default=None, help="last tick shown")
    t.set_defaults(func=_cmd_timeline)
    p.set_defaults(func=lambda args: p.print_help() or 0)


def _cmd_echo(args) -> int:
    from labkit.bus.echo import RUN_PORTS, echo

    echo(args.key, range(args.port, args.port + RUN_PORTS), args.count, args.timeout)
    return 0


def _cmd_timeline(args) -> int:
    import matplotlib

    matplotlib.use("Agg")
    from labkit.bus.trace import plot_timeline, read_trace

    rows = read_trace(args.trace)
    ticks = None
    if args.k0 is not None or args.k1 is not None:
        ticks = (args.k0 if args.k0 is not None else -1, args.k1 if args.k1 is not None else 2**62)
    ax = plot_timeline(rows, ticks=ticks)
    ax.figure.savefig(args.out, bbox_inches="tight")
    print(f"{len(rows)} messages drawn to {args.out}")
    return 0
