"""The one error type of npc_ga's core: a bad value, named with its allowed range."""


class ConfigError(ValueError):
    """A config value, genome or message field is invalid; the text names it."""

    def __init__(self, field: str, value, allowed: str):
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field}={value!r} is invalid: must be {allowed}")
