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


#: why a run failed, as a cohort or a study counts it: a bad input (scenario, network, a
#: parameter out of its range), a numerical failure of the model (no convergence, an infeasible
#: state, NaN), a message that broke the contract, an internal error (a bug), a node or worker
#: that was lost (killed, timed out), an interruption
FAILURE_KINDS = ("input", "numerical", "contract", "internal", "lost", "interrupted")


def failure_kind(exc: BaseException) -> str:
    """The :data:`FAILURE_KINDS` entry of an exception."""
    if isinstance(exc, ConfigError):
        return "input"
    if isinstance(exc, NumericalError):
        return "numerical"
    if isinstance(exc, ContractError):
        return "contract"
    if isinstance(exc, KeyboardInterrupt):
        return "interrupted"
    return getattr(exc, "kind", None) or "internal"
