"""`cow topic|node|status|bag|foxglove` sub-commands (found by `cow` through the cowsim.commands
entry point, cow_coordinator.cli.plugin_commands)."""
from __future__ import annotations

import sys

from cow_interfaces.cliargs import domain_id, port


def _domain_arg(p):
    p.add_argument("--domain", type=domain_id, default=None,
                   help="ROS domain of the run (default: the newest running cow run)")


def add_topic(p):
    sub = p.add_subparsers(dest="tcmd", metavar="ACTION")
    sub.required = True
    ls = sub.add_parser("list", help="topics with types, publishers and subscribers")
    _domain_arg(ls)
    e = sub.add_parser("echo", help="print messages, decoded with axis labels")
    e.add_argument("topic")
    _domain_arg(e)
    e.add_argument("--once", action="store_true")
    e.add_argument("--count", type=int)
    e.add_argument("--field", help="one field of a field axis (e.g. Q) or a JSON key")
    e.add_argument("--full", action="store_true", help="all values instead of a summary")
    e.add_argument("--timeout", type=float, help="give up after this many seconds")
    h = sub.add_parser("hz", help="message rate")
    h.add_argument("topic")
    _domain_arg(h)
    h.add_argument("--window", type=float, default=5.0)


def topic(args):
    from cow_bag import monitor
    if args.tcmd == "list":
        return monitor.topic_list(args.domain)
    if args.tcmd == "echo":
        return monitor.topic_echo(args.topic, args.domain, args.once, args.count, args.field,
                                  args.full, timeout=args.timeout)
    return monitor.topic_hz(args.topic, args.domain, args.window)


def add_node(p):
    sub = p.add_subparsers(dest="ncmd2", metavar="ACTION")
    sub.required = True
    ls = sub.add_parser("list", help="the run's nodes")
    _domain_arg(ls)
    r = sub.add_parser("run", help="run one node of a run on this host (several hosts)")
    from cow_interfaces.registry import MODEL_NODES
    r.add_argument("name", choices=MODEL_NODES)
    r.add_argument("--domain", type=domain_id, required=True)
    r.add_argument("--discovery", choices=("localhost", "subnet"), default="localhost")


def node(args):
    if args.ncmd2 == "list":
        from cow_bag import monitor
        return monitor.node_list(args.domain)
    import subprocess

    from cow_interfaces.dds import ros_env
    from cow_interfaces.registry import spec
    env = ros_env(args.domain, args.discovery)
    return subprocess.call([sys.executable, "-m", spec(args.name).module], env=env)


def add_status(p):
    _domain_arg(p)
    p.add_argument("--timeout", type=float, default=10.0,
                   help="wait this long for a status to arrive (s, default 10)")


def status(args):
    from cow_bag import monitor
    return monitor.status(args.domain, args.timeout)


def add_bag(p):
    sub = p.add_subparsers(dest="bcmd", metavar="ACTION")
    sub.required = True
    i = sub.add_parser("info", help="duration, topics, types, counts, sizes")
    i.add_argument("file")
    x = sub.add_parser("export", help="one topic to CSV")
    x.add_argument("file")
    x.add_argument("--topic", required=True)
    x.add_argument("--csv", required=True)
    r = sub.add_parser("record", help="record every /cow topic of a domain")
    r.add_argument("--out", required=True)
    _domain_arg(r)
    r.add_argument("--duration", type=float)
    pl = sub.add_parser("play", help="republish a recording with its original timing")
    pl.add_argument("file")
    _domain_arg(pl)
    pl.add_argument("--rate", type=float, default=1.0, help="speed factor, 0 = full speed")
    pl.add_argument("--topics", nargs="*")
    pl.add_argument("--remap", nargs="*", default=[], metavar="FROM:=TO")
    pl.add_argument("--loop", action="store_true")
    pl.add_argument("--foxglove", nargs="?", type=port, const=8765, metavar="PORT",
                    help="serve the recording to Foxglove (WebSocket, default port 8765) "
                         "instead of republishing it on ROS 2")
    pl.add_argument("--host", default="127.0.0.1",
                    help="with --foxglove: bind address (default loopback only)")
    pl.add_argument("--wait", type=float, metavar="S",
                    help="with --foxglove: start after S s even if no client has subscribed")
    t = sub.add_parser("retest", help="re-test one node against a recording")
    t.add_argument("file")
    t.add_argument("--node", required=True)
    t.add_argument("--rtol", type=float, default=1e-9)
    t.add_argument("--atol", type=float, default=1e-12)
    t.add_argument("--override", nargs="*", default=[], metavar="PATH=VALUE")


def bag(args):
    from cow_bag import bagtools
    if args.bcmd == "info":
        bagtools.info(args.file)
        return 0
    if args.bcmd == "export":
        n = bagtools.export_csv(args.file, args.topic, args.csv)
        print(f"{args.csv}: {n} rows")
        return 0
    if args.bcmd == "record":
        counts = bagtools.record(args.out, args.domain, args.duration)
        print(f"{args.out}: {sum(counts.values())} messages")
        return 0
    if args.bcmd == "play" and args.foxglove is not None:
        served, timing = bagtools.play_foxglove(args.file, args.host, args.foxglove, args.rate,
                                                args.topics, args.loop, args.wait)
        print(f"served {served} messages to Foxglove"
              + (f"; {timing.summary()}" if timing.size else ""))
        return 0
    if args.bcmd == "play":
        timing = bagtools.play(args.file, args.domain, args.rate, args.topics, args.remap,
                               args.loop)
        if timing.size:
            print(f"played {timing.size} messages; {timing.summary()}")
        return 0
    from cow_bag.retest import Mismatch, retest
    try:
        n, compared = retest(args.file, args.node, args.rtol, args.atol, args.override)
    except Mismatch as exc:
        sys.stderr.write(f"cow: {exc}\n")
        return 1
    print(f"retest {args.node}: {n} commands, {compared} output messages, all within "
          f"rtol {args.rtol:g}, atol {args.atol:g}")
    return 0


def add_foxglove(p):
    _domain_arg(p)
    p.add_argument("--host", default="127.0.0.1", help="bind address (default loopback only)")
    p.add_argument("--port", type=port, default=8765)
    p.add_argument("--duration", type=float)
    p.add_argument("--keep", action="store_true",
                   help="keep serving between runs: follow each next run (a sweep's)")
    p.add_argument("--write-layout", metavar="FILE",
                   help="write a Foxglove layout for SCENARIO's network to FILE and exit")
    p.add_argument("--scenario", default="baseline",
                   help="with --write-layout: the scenario whose network the layout shows")


def foxglove(args):
    from cow_bag import bagtools
    if args.write_layout:
        from cow_bag.foxglove_layout import write_layout
        doc = write_layout(args.write_layout, args.scenario)
        print(f"{args.write_layout}: Foxglove layout, {len(doc['configById'])} panels "
              f"(import it in Foxglove: Layouts → Import from file)")
        return 0
    n = bagtools.foxglove(args.domain, args.host, args.port, args.duration, args.keep)
    print(f"forwarded {n} messages")
    return 0


COMMANDS = {
    "topic": ("list, echo and measure topics of a running run", add_topic, topic),
    "node": ("list the nodes of a run; run one node here (several hosts)", add_node, node),
    "status": ("the coordinator's phase, iteration, residuals", add_status, status),
    "bag": ("MCAP recordings: info, export, record, play, retest", add_bag, bag),
    "foxglove": ("serve a run live to Foxglove Studio (WebSocket, 127.0.0.1)", add_foxglove,
                 foxglove),
}
