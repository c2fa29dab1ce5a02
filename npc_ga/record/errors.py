"""Errors of the recording layer."""


class BagError(ValueError):
    """A bag is missing, truncated, corrupt, foreign or incompatible; the text names the path."""

    def __init__(self, path, problem: str):
        self.path = str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")
