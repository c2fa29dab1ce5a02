"""The error type of npc_ga's core: a bad value, named with its allowed range; and a YAML error in one line."""


class ConfigError(ValueError):
    """A config value, genome or message field is invalid; the text names it."""

    def __init__(self, field: str, value, allowed: str):
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field}={value!r} is invalid: must be {allowed}")


class ConfigErrors(ConfigError):
    """Several invalid values found at once; `errors` holds each as a ConfigError, the first is this one's own."""

    def __init__(self, errors):
        self.errors = tuple(errors)
        first = self.errors[0]
        self.field, self.value, self.allowed = first.field, first.value, first.allowed
        ValueError.__init__(
            self, f"{len(self.errors)} values are invalid:\n" + "\n".join(f"  {e}" for e in self.errors)
        )


def raise_all(errors) -> None:
    """Raise the one ConfigError of `errors`, or a ConfigErrors of them all; nothing if it is empty."""
    if len(errors) == 1:
        raise errors[0]
    if errors:
        raise ConfigErrors(errors)


def yaml_problem(exc: Exception) -> str:
    """Return a YAML parser's error (PyYAML's or ruamel's) as one line: what is wrong and where."""
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    return f"{problem}{where}"
