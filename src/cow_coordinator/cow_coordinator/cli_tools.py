"""Sub-commands beyond run/sweep/network are registered here as they are implemented."""
from __future__ import annotations

COMMANDS = {}


def add_subcommands(sub):
    for name, (help_text, add_args, _) in COMMANDS.items():
        add_args(sub.add_parser(name, help=help_text))


def dispatch(args):
    return COMMANDS[args.cmd][2](args)
