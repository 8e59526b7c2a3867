"""The plant's SimStatus in a bag: how the run ended, and the messages it lost.

Only a status with phase PHASE_FINISHED is final: the plant publishes it last, with the end
reason and the exact per-topic counts of what it published (END_INTERRUPTED when SIGINT or
SIGTERM stopped it). Without one (the plant was killed, or the bag was cut short) every earlier
status holds the counts of its own time, which the recorder has long passed: loss and end are
then unknown, not computed from them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from ..bag.reader import BagData
from .errors import MissingInputError

SIM = "/rail/sim/status"
PHASE_RUNNING = 1  # SimStatus.PHASE_RUNNING
PHASE_FINISHED = 2  # SimStatus.PHASE_FINISHED
END_INTERRUPTED = 5  # SimStatus.END_INTERRUPTED
NO_FINAL_STATUS = (
    "unknown: the run did not end with a final SimStatus (interrupted or a node was killed)"
)


@dataclass(frozen=True)
class FinalStatus:
    """The last SimStatus with phase PHASE_FINISHED."""

    step: int  # control step index (-)
    end_reason: int  # one of SimStatus.END_* (-)
    detail: str  # the plant's text on the end reason
    published: Mapping[str, int]  # messages published per topic, this status included (-)


def final_status(bag: BagData) -> FinalStatus:
    """The bag's final SimStatus; MissingInputError (NO_FINAL_STATUS) when it has none."""
    if SIM not in bag or len(bag[SIM]) == 0:
        raise MissingInputError(f"needs {SIM}, which the bag lacks or is empty")
    sim = bag[SIM]
    finished = np.flatnonzero(np.asarray(sim["phase"]) == PHASE_FINISHED)
    if finished.size == 0:
        raise MissingInputError(NO_FINAL_STATUS)
    k = int(finished[-1])
    topics = [str(name) for name in sim["topics"][k]]
    counts = [int(count) for count in np.asarray(sim["published"][k]).tolist()]
    if len(topics) != len(counts):
        raise MissingInputError(
            f"the final SimStatus lists {len(topics)} topics but {len(counts)} counts"
        )
    return FinalStatus(
        step=int(sim["step"][k]),
        end_reason=int(sim["end_reason"][k]),
        detail=str(sim["detail"][k]),
        published=MappingProxyType(dict(zip(topics, counts, strict=True))),
    )


def messages_lost(bag: BagData) -> Mapping[str, int]:
    """Per topic of the final SimStatus, published - messages in the bag (>= 0).

    MissingInputError without a final SimStatus, and where the bag holds more messages on a
    topic than the plant published: those are not the plant's (another publisher, a replay),
    and no loss can be told from them."""
    published = final_status(bag).published
    recorded = {name: len(bag[name]) if name in bag else 0 for name in published}
    excess = [
        f"bag holds {recorded[name] - count} more messages on {name} than the plant "
        f"published ({count}): another publisher?"
        for name, count in published.items()
        if recorded[name] > count
    ]
    if excess:
        raise MissingInputError("; ".join(excess))
    return {name: count - recorded[name] for name, count in published.items()}
