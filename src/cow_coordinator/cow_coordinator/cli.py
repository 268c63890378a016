"""The ``cow`` command line (docs/cli.md). Every expected failure prints one line
``cow: error: <what>`` and exits non-zero (2: bad input, 1: run failed, 3: not converged,
130: interrupted); never a traceback."""
from __future__ import annotations

import argparse
import contextlib
import faulthandler
import json
import os
import sys

# one BLAS thread unless the user asks for more, set before numpy loads: the matrices here are
# small (BLAS threads only cost), and a process without extra threads may fork its node
# processes (cow_coordinator.launcher)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from cow_interfaces.cliargs import domain_id, port  # noqa: E402
from cow_interfaces.errors import ConfigError, CowError  # noqa: E402

EXIT_BAD_INPUT = 2


class OneLineParser(argparse.ArgumentParser):
    def error(self, message):
        sys.stderr.write(f"cow: error: {self.prog}: {message}\n")
        raise SystemExit(EXIT_BAD_INPUT)


def command_word(argv) -> str | None:
    """The sub-command an argument list names (its first word that is not an option), or
    None."""
    return next((a for a in argv if not a.startswith("-")), None)


def parser(command=None):
    """The `cow` argument parser. With ``command``, the arguments of the other packages'
    sub-commands (plugin_commands) are added for that one only: adding a study's imports its
    module (cow_studies.collaterals imports the network model, a third of a second), and every
    `cow` process would pay for all of them. Every sub-command is listed either way."""
    p = OneLineParser(prog="cow", description="cowsim: multiscale Circle of Willis simulator "
                                              "on ROS 2 (see README.md)")
    sub = p.add_subparsers(dest="cmd", parser_class=OneLineParser, metavar="COMMAND")
    sub.required = True

    r = sub.add_parser("run", help="run a scenario, every node in its own process")
    r.add_argument("scenario", nargs="?",
                   help="scenario name (ros2_ws/config/scenarios) or YAML path")
    r.add_argument("--out", help="output directory")
    r.add_argument("--resume", metavar="DIR",
                   help="continue the interrupted run in DIR from its last checkpoint")
    r.add_argument("--single-process", action="store_true",
                   help="all nodes in one process (same numbers bit for bit)")
    r.add_argument("--domain", type=domain_id, help="ROS_DOMAIN_ID (default: a free one)")
    r.add_argument("--discovery", choices=("localhost", "subnet"), default="localhost",
                   help="DDS discovery range (default localhost: nothing leaves the machine)")
    r.add_argument("--foxglove", nargs="?", const=8765, type=port, metavar="PORT",
                   help="serve the run live to Foxglove on 127.0.0.1:PORT (default 8765)")
    r.add_argument("--quiet", action="store_true", help="no progress line")
    r.add_argument("--no-figures", action="store_true",
                   help="write no figures/ (the numbers and the recording are the same)")
    r.add_argument("--remote", nargs="*", default=[], metavar="NODE",
                   help="nodes started on other hosts (`cow node run NODE --domain N`)")

    n = sub.add_parser("network", help="validate, describe or generate network files")
    nsub = n.add_subparsers(dest="ncmd", parser_class=OneLineParser, metavar="ACTION")
    nsub.required = True
    v = nsub.add_parser("validate", help="check a network file")
    v.add_argument("file")
    i = nsub.add_parser("info", help="describe a network file")
    i.add_argument("file")
    i.add_argument("--json", action="store_true")
    g = nsub.add_parser("generate", help="write a synthetic network of a given size")
    g.add_argument("--outlets", type=int, required=True)
    g.add_argument("--seed", type=int, default=1)
    g.add_argument("--min-length-mm", type=float, default=0.0,
                   help="minimum tree segment length (default: pure Murray lengths)")
    g.add_argument("--out", required=True)
    m = nsub.add_parser("import", help="segmented anatomy (VTK centerlines or a CSV pair) to a "
                                       "network file (docs/own-anatomy.md)")
    m.add_argument("file", nargs="+", help="centerlines .vtp/.vtk, or nodes.csv segments.csv")
    m.add_argument("--out", required=True, help="network file to write (.json)")
    m.add_argument("--units", default="mm", help="length unit of the input (default mm)")
    m.add_argument("--radius-array", default="MaximumInscribedSphereRadius",
                   help="point-data radius array of the centerlines")
    m.add_argument("--label-array", help="cell-data array of canonical vessel labels")
    m.add_argument("--sources", help="CSV x_mm,y_mm,z_mm,label of the inflow ends")
    m.add_argument("--sinks", help="CSV x_mm,y_mm,z_mm,territory of the outlets")
    m.add_argument("--tolerance-mm", type=float,
                   help="how far a --sources/--sinks point may be from its end point")
    m.add_argument("--weld-mm", type=float,
                   help="centerlines: join a line end that no other line shares to the nearest "
                        "point of another line within this distance (tracts whose ends are "
                        "close but not shared; default: only coincident points are one)")
    m.add_argument("--name", help="network name (default: the file's)")
    m.add_argument("--inflow", action="append", default=[], metavar="LABEL=FILE[:R_P]",
                   help="a source's prescribed inflow instead of the heart: a flow waveform "
                        "CSV (t_s,q_ml_s|q_ml_min), or a pressure waveform (t_s,p_mmhg|p_kpa) "
                        "behind R_P mmHg*s/mL; repeat per source")

    for name, (help_text, add_args, _) in plugin_commands().items():
        sp = sub.add_parser(name, help=help_text)
        if command is None or command == name:
            add_args(sp)
    return p


#: the entry-point group through which packages add sub-commands to `cow`: each entry is a
#: mapping name → (help, add_arguments(parser), run(args) → exit code)
COMMAND_GROUP = "cowsim.commands"


def plugin_commands() -> dict:
    """Sub-commands of the installed packages (cow_bag: topic, node, status, bag, foxglove;
    cow_studies: sweep, autoregulation, reproduce, bench, …), found by entry point so that
    this package imports none of them."""
    from importlib.metadata import entry_points

    out = {}
    for ep in sorted(entry_points(group=COMMAND_GROUP), key=lambda e: e.name):
        out.update(ep.load())
    return out


def main(argv=None):
    # a crash in native code (DDS, BLAS) prints where each Python thread was instead of ending
    # the process without a word (the forked node processes inherit it, into their logs); not
    # where stderr is no file (main called from a notebook)
    with contextlib.suppress(AttributeError, ValueError, OSError):
        faulthandler.enable()
    args = parser(command_word(sys.argv[1:] if argv is None else argv)).parse_args(argv)
    try:
        return _dispatch(args)
    except CowError as exc:
        sys.stderr.write(f"cow: error: {exc}\n")
        from cow_interfaces.errors import ContractError
        return EXIT_BAD_INPUT if isinstance(exc, (ConfigError, ContractError)) else 1
    except KeyboardInterrupt:
        sys.stderr.write("cow: interrupted\n")
        return 130
    except BrokenPipeError:
        return 0
    except Exception as exc:  # noqa: BLE001 — a bug: still one line (COWSIM_DEBUG=1 re-raises)
        if os.environ.get("COWSIM_DEBUG"):
            raise
        sys.stderr.write(f"cow: internal error ({type(exc).__name__}: {exc}); run again with "
                         f"COWSIM_DEBUG=1 for the traceback and please report it\n")
        return 70


def _dispatch(args):
    if args.cmd == "run":
        return cmd_run(args)
    if args.cmd == "network":
        return cmd_network(args)
    return plugin_commands()[args.cmd][2](args)


def cmd_run(args):
    from cow_coordinator.report_text import print_run
    from cow_coordinator.run import run

    if args.resume:
        if args.scenario or (args.out and os.path.abspath(args.out) !=
                             os.path.abspath(args.resume)):
            raise ConfigError("--resume DIR: the scenario and the output directory are the "
                              "interrupted run's (give neither, or --out DIR)")
        args.out = args.resume
    elif not args.scenario or not args.out:
        missing = [n for n, v in (("SCENARIO", args.scenario), ("--out DIR", args.out)) if not v]
        raise ConfigError(f"cow run: missing {' and '.join(missing)} (cow run SCENARIO --out "
                          f"DIR, or cow run --resume DIR)")
    announced = []

    def announce(message):
        """The run failed: one line, at once (while the other nodes are being stopped), with
        where the recording up to the fault is and how to continue."""
        hint = []
        mcap = os.path.join(args.out, "run.mcap")
        if os.path.exists(mcap):
            hint.append(f"the recording up to the fault is in {mcap}")
        if os.path.exists(os.path.join(args.out, "checkpoint", "manifest.json")):
            hint.append(f"continue with: cow run --resume {args.out}")
        sys.stderr.write(f"cow: error: {message}" + "".join(f"; {h}" for h in hint) + "\n")
        sys.stderr.flush()
        announced.append(message)

    def started(prepared):          # every input checked: the run starts
        for note in prepared.notes:
            sys.stderr.write(f"cow: note: {note}\n")
        if not args.quiet:
            scen = prepared.scenario
            sys.stderr.write(f"cowsim run '{scen.name}': "
                             f"{scen.model_description(prepared.inflow)}\n")

    code, summ, error = run(args.scenario, args.out, single_process=args.single_process,
                            domain=args.domain, discovery=args.discovery, quiet=args.quiet,
                            foxglove=args.foxglove, remote=args.remote, on_error=announce,
                            resume=bool(args.resume), on_start=started,
                            figures=not args.no_figures)
    if summ is not None:
        print_run(summ, args.out)
    if error and error not in announced:
        if code == 1:
            announce(error)
        else:
            sys.stderr.write(f"cow: error: {error}\n")
    return code


def cmd_network(args):
    from cow_network.loader import load_network

    if args.ncmd == "validate":
        net = load_network(args.file)
        print(f"{args.file}: valid network '{net.name}': {len(net.nodes)} nodes, "
              f"{len(net.segments)} segments, {len(net.sources)} sources, {len(net.sinks)} sinks")
        return 0
    if args.ncmd == "info":
        from cow_network.describe import describe
        info = describe(load_network(args.file))
        if args.json:
            print(json.dumps(info, indent=2))
        else:
            from cow_network.describe import format_info
            print(format_info(info))
        return 0
    if args.ncmd == "import":
        return cmd_import(args)
    if args.ncmd == "generate":
        from cow_network.generate import write_generated
        path, net = write_generated(args.outlets, args.seed, args.out, args.min_length_mm)
        print(f"{path}: {len(net.segments)} segments, {len(net.sinks)} outlets, "
              f"{sum(1 for s in net.segments if s.model == '1d')} 1D segments")
        return 0
    return EXIT_BAD_INPUT


if __name__ == "__main__":
    raise SystemExit(main())


def cmd_import(args):
    from cow_network import importer
    from cow_network.loader import parse_network

    files = args.file
    inflow = dict(importer.inflow_option(t) for t in args.inflow)
    if any(f.endswith((".vtp", ".vtk")) for f in files):
        if len(files) != 1:
            raise ConfigError("network import: one centerline file at a time")
        doc = importer.import_centerlines(files[0], args.units, args.radius_array,
                                          args.label_array, args.sources, args.sinks,
                                          args.tolerance_mm, args.name, inflow,
                                          args.weld_mm)
    elif len(files) == 2 and all(f.endswith(".csv") for f in files):
        doc = importer.import_csv(files, args.units, args.sources, args.sinks,
                                  args.tolerance_mm, args.name, inflow)
    else:
        raise ConfigError("network import: give a .vtp/.vtk centerline file or a nodes.csv "
                          "and a segments.csv")
    out = os.path.abspath(args.out)
    tmp = f"{out}.tmp-{os.getpid()}"          # never a partial output file
    try:
        with open(tmp, "w") as f:
            json.dump(doc, f, indent=1)
            f.write("\n")
        os.replace(tmp, out)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    for w in doc.get("provenance", {}).get("import_warnings", []):
        sys.stderr.write(f"cow: warning: {w}\n")
    net = parse_network(doc, out)
    n1d = sum(1 for s in net.segments if s.model == "1d")
    tapered = sum(1 for s in net.segments if s.radii)
    sources = ", ".join(f"{k} ({v})" for k, v in net.inflow_kinds().items())
    print(f"{out}: network '{net.name}': {len(net.nodes)} nodes, {len(net.segments)} segments "
          f"({n1d} 1D, {tapered} tapered), sources {sources}, {len(net.sinks)} outlets in "
          f"{', '.join(sorted({k.territory for k in net.sinks}))}")
    return 0


def coordinator_main(argv=None):
    """`ros2 run cow_coordinator coordinator SCENARIO --out DIR`: the coordinator (and the
    recorder) of a run whose model nodes were started elsewhere — by `ros2 launch` with
    ros2_ws/launch/cowsim.launch.py, or by `ros2 run cow_<pkg> <node>_node` — on the domain of
    $ROS_DOMAIN_ID. The same as `cow run SCENARIO --out DIR --domain N --remote heart network
    cam inversion`."""
    from cow_interfaces.registry import MODEL_NODES

    p = OneLineParser(prog="coordinator", description=coordinator_main.__doc__)
    p.add_argument("scenario")
    p.add_argument("--out", required=True)
    p.add_argument("--domain", type=domain_id, default=os.environ.get("ROS_DOMAIN_ID"))
    p.add_argument("--nodes", nargs="*", default=list(MODEL_NODES),
                   help="the model nodes started elsewhere (default: all)")
    ns, _ = p.parse_known_args(argv)      # ros2 run / launch add --ros-args …
    if ns.domain is None:
        sys.stderr.write("cow: error: coordinator: set ROS_DOMAIN_ID or give --domain\n")
        return EXIT_BAD_INPUT
    return main(["run", ns.scenario, "--out", ns.out, "--domain", str(ns.domain),
                 "--remote", *ns.nodes])
