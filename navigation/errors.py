"""The error of bad input to a navigator (an argument or a file): one line saying what and why."""


class NavigatorError(ValueError):
    """A navigator's argument or file that cannot be used: one line naming it and what is allowed."""
