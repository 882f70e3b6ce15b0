"""A progress bar for the compiled planner, whose whole scenario loop runs inside one C call.

The C run() writes `*rows_written = k + 1` after every step. ctypes releases the GIL during the
call, so Planner.run_scenario runs in a worker thread while this thread reads that counter and
redraws the bar. The planner makes exactly the same single run() call as without a bar (the call
is only observed, not changed), so the log is the same; only step_us, a timing, differs.
"""

from __future__ import annotations

import sys
import threading


class ProgressBar:
    """`label [#####.....] k/n` on one line of `stream`; silent unless enabled (default: a TTY)."""

    def __init__(self, total: int, label: str = "", stream=None, enabled: bool | None = None, width: int = 30):
        self.stream = sys.stderr if stream is None else stream
        self.enabled = _isatty(self.stream) if enabled is None else bool(enabled)
        self.total, self.label, self.width, self.shown = max(int(total), 1), label, width, -1

    def update(self, done: int) -> None:
        if not self.enabled or done == self.shown:
            return
        self.shown = done
        fill = int(self.width * min(done, self.total) / self.total)
        self.stream.write(f"\r{self.label} [{'#' * fill}{'.' * (self.width - fill)}] {done}/{self.total}")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()


def _isatty(stream) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False


def run_scenario_with_progress(planner, sc, bar: ProgressBar | None = None, poll_s: float = 0.05, **kw):
    """planner.run_scenario(sc, **kw) with `bar` following the C loop; returns its result."""
    if bar is None or not bar.enabled:
        return planner.run_scenario(sc, **kw)
    c_run = planner._run
    seen = {}

    def observed_run(p, scen, log, n, rows_ref):
        seen["rows"] = rows_ref._obj  # the c_size_t that C updates after each step
        return c_run(p, scen, log, n, rows_ref)

    result, error = {}, {}

    def work():
        try:
            result["value"] = planner.run_scenario(sc, **kw)
        except BaseException as exc:  # re-raised in the caller's thread
            error["exc"] = exc

    planner._run = observed_run
    try:
        th = threading.Thread(target=work, daemon=True)
        th.start()
        while th.is_alive():
            if "rows" in seen:
                bar.update(int(seen["rows"].value))
            th.join(poll_s)
    finally:
        planner._run = c_run
    if "exc" in error:
        raise error["exc"]
    bar.update(int(seen["rows"].value) if "rows" in seen else 0)
    bar.close()
    return result["value"]
