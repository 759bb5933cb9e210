"""Exceptions raised by the barrel_ros core.

All subclass :class:`ValueError` (bad input) so callers can catch them generically, and each
message names the offending item and how to fix it.
"""


class BarrelError(ValueError):
    """Base class of every error raised for bad input to the core."""


class ParameterError(BarrelError):
    """A parameter is missing, of the wrong type, non-finite, out of range or inconsistent.

    Attributes:
        key: Dotted name of the parameter (for example ``valve.rated_flow``).
        file: The parameter file it came from, once :meth:`in_file` named it.
    """

    def __init__(self, key: str, message: str) -> None:
        self._set(key, f'{key}: {message}')

    def _set(self, key: str, text: str) -> None:
        BarrelError.__init__(self, text)
        self.key = key
        self.file: str | None = None

    def in_file(self, path: object) -> None:
        """Prefix the message with the file the parameter came from (once).

        Args:
            path: The parameter file.
        """
        if self.file is None:
            self.file = str(path)
            self.args = (f'{path}: {self.args[0]}', *self.args[1:])


class UnknownKeyError(ParameterError):
    """A parameter file names keys its section does not have (usually a typo).

    Attributes:
        key: Dotted name of the first unknown key.
        unknown: Dotted names of every unknown key of the section, in file order.
        suggestions: For each unknown key, the closest known key (``None`` if none is close).
        known: The keys the section does have.
    """

    def __init__(self, section: str, unknown: list[str], suggestions: list[str | None],
                 known: list[str]) -> None:
        def full(name: str) -> str:
            return f'{section}.{name}' if section else name

        where = f'the keys of {section}' if section else 'the known keys'
        listing = f'{where} are: {", ".join(sorted(known))}'
        if len(unknown) == 1:
            close = suggestions[0]
            hint = f'did you mean {full(close)}?' if close else 'no known key is close to it'
            text = f'{full(unknown[0])}: unknown key ({hint}); {listing}'
        else:
            parts = ', '.join(
                f'{name} (did you mean {close}?)' if close else f'{name} (nothing close)'
                for name, close in zip(unknown, suggestions, strict=True))
            text = f'{section}: unknown keys {parts}; {listing}' if section else (
                f'unknown keys {parts}; {listing}')
        self._set(full(unknown[0]), text)
        self.unknown = tuple(full(name) for name in unknown)
        self.suggestions = tuple(full(close) if close else None for close in suggestions)
        self.known = tuple(known)


class MissingKeyError(ParameterError):
    """A parameter file that must be complete leaves keys out.

    Attributes:
        key: Dotted name of the first missing key.
        missing: Dotted names of every missing key, in declaration order.
    """

    def __init__(self, missing: list[str], shown: str, fix: str) -> None:
        noun = 'key' if len(missing) == 1 else 'keys'
        self._set(missing[0], f'missing {len(missing)} {noun}: {shown}. {fix}')
        self.missing = tuple(missing)


class ConfigFileError(BarrelError):
    """A configuration file cannot be read or parsed."""


class TrajectoryError(BarrelError):
    """A trajectory request the rig cannot follow (target outside range, bad timing)."""


class SignalError(BarrelError):
    """A measurement or command is NaN, infinite or outside its physical range."""


class IdentificationError(BarrelError):
    """A bag from which the chosen rig parameters cannot be identified.

    No commands or pressures, or too little excitation; the message names what is missing and
    which parameters it concerns.
    """
