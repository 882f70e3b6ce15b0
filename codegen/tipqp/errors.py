"""User-facing errors: every message names the file, the field, what was expected and what was found."""

from __future__ import annotations


class TipqpError(Exception):
    """A mistake in the user's input or environment; the CLI prints it without a traceback."""

    def __init__(
        self, file, field: str | None = None, expected: str | None = None, found=None, *, hint: str | None = None
    ):
        self.file = str(file) if file is not None else None
        self.field = field
        self.expected = expected
        self.found = found
        self.hint = hint
        super().__init__(self.format())

    def format(self) -> str:
        parts = []
        if self.file:
            parts.append(self.file if self.file.isprintable() else repr(self.file))
        if self.field:
            parts.append(f"field '{self.field}'")
        head = ": ".join(parts) if parts else "tipqp"
        msg = head
        if self.expected is not None:
            msg += f": expected {self.expected}"
            if self.found is not None:
                # A found string with a newline or other control character (a name read from a
                # file) is quoted, so the message stays one line.
                shown = self.found if isinstance(self.found, str) and self.found.isprintable() else repr(self.found)
                msg += f", found {shown}"
        elif self.found is not None:
            msg += f": {self.found}" if str(self.found).isprintable() else f": {self.found!r}"
        if self.hint:
            msg += f"\n  hint: {self.hint}"
        return msg
