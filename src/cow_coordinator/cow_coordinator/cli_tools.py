"""Sub-commands beyond run/sweep/network are registered here as they are implemented."""
from __future__ import annotations

COMMANDS = {}


def _register():
    from cow_coordinator import autoregulation_curve as ac

    COMMANDS["autoregulation"] = ("territory flow vs mean aortic pressure, with/without CAM",
                                  ac._add_args, ac._cmd)
    from cow_coordinator import bench
    COMMANDS["bench"] = ("measure the models and the whole system (benchmarks/results)",
                         bench._add_args, bench._cmd)
    from cow_coordinator import reproduce
    COMMANDS["reproduce"] = ("run every condition of the paper and write report.html",
                             reproduce._add_args, reproduce._cmd)
    from cow_bag.cli import COMMANDS as BAG
    COMMANDS.update(BAG)


def add_subcommands(sub):
    if not COMMANDS:
        _register()
    for name, (help_text, add_args, _) in COMMANDS.items():
        add_args(sub.add_parser(name, help=help_text))


def dispatch(args):
    return COMMANDS[args.cmd][2](args)
