"""Errors of the recording layer."""


class BagError(ValueError):
    """A bag is missing, truncated, corrupt, foreign or incompatible; the text names the path."""

    def __init__(self, path, problem: str):
        self.path = str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")


class IncompatibleBag(BagError):
    """A bag of a format, version or storage this npc_ga does not know: read nothing, change nothing."""


class GenomeFileError(ValueError):
    """An exported genome file is unreadable or a field of it is invalid; the text names both."""

    def __init__(self, path, field: str, problem: str):
        self.path = str(path)
        self.field = field
        super().__init__(f"{self.path}: field {field!r} {problem}")
