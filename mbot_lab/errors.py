"""Errors a user can cause. The command line prints their message as one sentence and exits non-zero."""


class MbotLabError(Exception):
    """A problem with the user's input (a file, a port, a stub): the message is shown as it is."""


class LogFormatError(MbotLabError):
    """A file that is not an LCM event log."""


class MapFormatError(MbotLabError):
    """A malformed `.map` occupancy grid."""


class ConfigError(MbotLabError):
    """A bad robot description or `mbot-lab.toml`."""


class StubNotImplemented(MbotLabError):
    """A student component that is still the stub, reached at run time; `component` names it."""

    def __init__(self, message: str, component: str | None = None):
        super().__init__(message)
        self.component = component


class ComponentError(MbotLabError):
    """A student component that raised, hung or could not be imported."""
