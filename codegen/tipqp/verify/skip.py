"""The row groups `tipqp verify --skip NAME` can leave out (kept light: the CLI lists them in --help)."""

from __future__ import annotations

from ..errors import TipqpError

# The names `tipqp verify --skip NAME` takes, one per group of rows, in the order they run.
# Freshness and file integrity are not among them: every other row reads the generated code.
SKIPPABLE = (
    "c-functions",
    "kinematics",
    "support-wrench",
    "adam",
    "finite-difference",
    "convergence",
    "static-zmp",
    "support-plane",
    "static-tpc",
    "tilted-zmp",
    "closed-loop",
    "left-invariance",
    "physical",
)


def check_skip_names(skip) -> list[str]:
    """--skip values as given, each one of SKIPPABLE (else the user's mistake, one line)."""
    names = list(skip or ())
    for name in names:
        if name not in SKIPPABLE:
            raise TipqpError(None, "--skip", "one of " + ", ".join(SKIPPABLE), name)
    return names
