"""The error every layer shares (docs/design.md#layers): a bad run parameter.

A leaf: it imports nothing of sphcore, so the record (`sphcore.params`), the models
(`sphcore.schemes`), the driver and the front ends all raise the same exception.
"""


class ParameterError(ValueError):
    """A bad run parameter; the message names it and fits on one line ('name: reason')."""
