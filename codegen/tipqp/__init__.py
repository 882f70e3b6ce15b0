"""tipqp: tip-over-aware QP planning for mobile manipulators, generated as standalone C."""

__version__ = "0.1.0"


def __getattr__(name: str):
    # Lazy, so that `import tipqp` stays light for the generator (no numpy/ctypes binding loaded).
    if name == "Planner":
        from tipqp.runtime.binding import Planner

        return Planner
    raise AttributeError(f"module 'tipqp' has no attribute {name!r}")
