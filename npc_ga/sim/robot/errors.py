"""The error of a bad robot description: it names the file, the element and what is wrong.

A subclass of ConfigError, so that everything that reports a bad config (the CLI,
the nodes) reports a bad model the same way, and nothing starts after one.
"""

from __future__ import annotations

from npc_ga.errors import ConfigError


class ModelError(ConfigError):
    """A robot description cannot be used as it is.

    Attributes:
        file: the description file (or its URI), as the user named it.
        element: the element at fault, e.g. "link 'left_foot'" or "line 12".
        problem: what is wrong, in words.
    """

    def __init__(self, file: str, element: str, problem: str):
        self.file, self.element, self.problem = str(file), element, problem
        self.field, self.value, self.allowed = "model", str(file), problem
        ValueError.__init__(self, f"{file}: {element}: {problem}" if element else f"{file}: {problem}")
