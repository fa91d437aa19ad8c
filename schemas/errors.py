"""The one error type for bad input, so the CLI can turn it into a one-line message and exit status 2."""


class InputError(ValueError):
    """Bad input from the user or from a file: the message names the file and the field.

    Args:
        message: what is wrong, in one line.
        source: the file (or config key, or CLI argument) the bad input came from.
        field: the field, column, channel or key inside ``source`` that is bad.
    """

    def __init__(self, message: str, source: object | None = None, field: str | None = None):
        self.reason = message
        self.source = None if source is None else str(source)
        self.field = field
        where = ": ".join(part for part in (self.source, f"field '{field}'" if field else None) if part)
        super().__init__(f"{where}: {message}" if where else message)
