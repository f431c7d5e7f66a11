"""The error of a bad parameter or parameter file: one line a user can act on."""


class ConfigError(ValueError):
    """A parameter or parameter file is invalid; the message says which and why."""
