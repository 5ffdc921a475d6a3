"""The error of bad input to perception or the SOFM: one line saying what and why."""


class PerceptionError(ValueError):
    """An image, a vector, a setting or a map file that cannot be used: one line naming it."""
