"""Error types. Every cowsim error carries a one-line message that names the file, field or
topic and the problem; the CLI prints it as ``cow: error: <message>`` and exits non-zero."""


class CowError(Exception):
    """Base class of every expected (user-facing) cowsim error."""

    def __init__(self, message: str):
        # One line, always: newlines in wrapped library messages would break logs and the CLI.
        super().__init__(" ".join(str(message).split()))


class ContractError(CowError):
    """A message that violates the topic contract (version, request id, shape, units, values)."""


class ConfigError(CowError):
    """A bad input file or parameter (network, scenario, CLI argument)."""


class NumericalError(CowError):
    """A computation that failed or diverged (non-convergence, NaN, negative area, infeasible)."""
