"""Error types of the bag library. Each subclasses a built-in so callers can catch either."""

from __future__ import annotations

from pathlib import Path


class BagError(Exception):
    """Base class of every error raised by rail_abs_sim.bag."""


class BagExistsError(BagError, FileExistsError):
    """The target bag folder exists already; bags are never overwritten."""

    def __init__(self, path: Path | str) -> None:
        message = f"bag {path} exists already; refusing to overwrite it"
        super().__init__(message)
        self.path = Path(path)


class BagReadError(BagError, OSError):
    """A bag cannot be read: missing, corrupt or truncated. Names the file and the problem."""

    def __init__(self, path: Path | str, problem: str) -> None:
        message = f"cannot read bag {path}: {problem}"
        super().__init__(message)
        self.path = Path(path)
        self.problem = problem

    def __str__(self) -> str:
        return str(self.args[0])


class BagCorruptError(BagReadError):
    """A record of a bag is there but wrong: a chunk fails its CRC or does not decompress."""

    def __init__(self, path: Path | str, problem: str, *, offset: int) -> None:
        super().__init__(path, problem)
        self.offset = offset  # of the bad record in its .mcap file (bytes from the start)


class BagTopicError(BagReadError):
    """A topic the caller needs is missing from the bag or has no messages."""

    def __init__(self, path: Path | str, topic: str, problem: str) -> None:
        super().__init__(path, problem)
        self.topic = topic


class BagWriteError(BagError, OSError):
    """A bag cannot be written: unknown topic, closed writer, bad message."""

    def __str__(self) -> str:
        return str(self.args[0])


class TopicMissingError(BagError, KeyError):
    """A topic asked for is not in the bag."""

    def __init__(self, topic: str, available: tuple[str, ...] = ()) -> None:
        listed = ", ".join(available) if available else "none"
        message = f"topic {topic} is not in the bag (topics present: {listed})"
        super().__init__(message)
        self.topic = topic

    def __str__(self) -> str:
        # KeyError would repr() the message; show it plainly.
        return str(self.args[0])
