"""Error types shared by the core: bad configuration and untrusted gains."""

from __future__ import annotations


class ConfigError(ValueError):
    """
    A scenario, parameter or gain file that cannot be used.

    Parameters
    ----------
    key : str
        Dotted path of the offending key, e.g. ``graphs.modes[2].edges``.
    message : str
        What is wrong, in one line.
    file : str, optional
        The file the key was read from.

    """

    def __init__(self, key: str, message: str, file: str | None = None):
        self.key = key
        self.message = message
        self.file = file
        super().__init__(str(self))

    def __str__(self) -> str:
        """Return ``FILE: KEY: MESSAGE`` on one line."""
        head = f'{self.file}: ' if self.file else ''
        text = ' '.join(str(self.message).split())
        return f'{head}{self.key}: {text}'

    def with_file(self, file: str) -> 'ConfigError':
        """Return the same error attributed to ``file``."""
        return ConfigError(self.key, self.message, file)


class GainError(ValueError):
    """A gain or observer that fails its stability check and must not be used."""
