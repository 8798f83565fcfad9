"""User-facing errors: one line, naming the file, key or value and what is allowed."""


class UserError(Exception):
    """A problem with the user's input. The CLI prints it on one line and exits with 2."""


class ConfigError(UserError):
    """A scenario, calibration or gains file that cannot be used as written."""

    def __init__(self, message: str, where: str | None = None):
        super().__init__(f"{where}: {message}" if where else message)
        self.message, self.where = message, where


class ModelError(UserError):
    """A robot description (URDF) that cannot be loaded or does not fit the framework."""


class DesignError(UserError):
    """A gain design or certificate that fails (not Hurwitz, uncontrollable, infeasible)."""
