"""The errors a run reports to its user: the CLI prints the message, no traceback, exit code 2."""


class RunError(ValueError):
    """A run cannot go on; the message says why and what to do."""


class ConfigError(RunError):
    """A configuration value is invalid; the message names the key and the value."""
