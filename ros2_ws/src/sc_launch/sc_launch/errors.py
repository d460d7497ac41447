"""The launcher's refusal of a value: one line, before anything starts."""


class BadArgumentError(Exception):
    """A value that cannot be used: one line, exit code 2, nothing started."""
