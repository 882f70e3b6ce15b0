"""tipqp: tip-over-aware QP planning for mobile manipulators, generated as standalone C."""

__version__ = "0.1.0"
