"""Error types of the bag analysis."""

from __future__ import annotations


class MissingInputError(Exception):
    """A metric cannot be computed; the message is the reason."""
