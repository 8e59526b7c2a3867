"""End reason and message loss come from the final SimStatus only (phase FINISHED), or are
unknown; a loss is never negative.

The bags are edited copies of a synthetic run: an interrupted run keeps only the step-0 status
(what the plant had published when it was killed); a run stopped by SIGINT ends with a FINISHED
status with END_INTERRUPTED and its exact counts; a foreign publisher adds messages."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from analysis_runs import SHORT, BagFactory
from rosbags.highlevel import AnyReader

from rail_abs_sim.analysis.assertions import assert_no_messages_lost
from rail_abs_sim.analysis.metrics import SIM, TRUTH, MissingInputError, compute_metrics
from rail_abs_sim.analysis.sim_status import (
    END_INTERRUPTED,
    NO_FINAL_STATUS,
    PHASE_FINISHED,
    final_status,
    messages_lost,
)
from rail_abs_sim.bag import BagWriter, read_bag, typestore
from rail_abs_sim.run_report import summary_table

RUN = dataclasses.replace(SHORT, topics=(TRUTH, "/clock", "/rail/sensors/axle_speed", SIM))
PLANT = (TRUTH, "/clock", "/rail/sensors/axle_speed", SIM)  # what its SimStatus counts
CUT = 300  # the step at which the edited runs end

Keep = Callable[[str, int], bool]  # (topic, index of the message on its topic) -> copy it
Edit = Callable[[str, int, Any], Any]  # (topic, index, message) -> the message to write


def _copy(source: Path, target: Path, keep: Keep, edit: Edit | None = None, extra: int = 0) -> Path:
    """Copy a bag message by message (bag times kept); extra: duplicate the first `extra` truth
    messages at the end, as a second publisher would add them."""
    store = typestore()
    index: dict[str, int] = {}
    duplicates: list[tuple[int, bytes]] = []
    with AnyReader([source], default_typestore=store) as reader, BagWriter(target) as bag:
        for connection in reader.connections:
            bag.add_topic(connection.topic, connection.msgtype)
        for connection, t_ns, raw in reader.messages():
            topic = connection.topic
            k = index[topic] = index.get(topic, -1) + 1
            if topic == TRUTH and k < extra:
                duplicates.append((t_ns, raw))
            if not keep(topic, k):
                continue
            data = raw
            if edit is not None:
                msg = edit(topic, k, store.deserialize_cdr(raw, connection.msgtype))
                data = store.serialize_cdr(msg, connection.msgtype)
            bag.write_raw(topic, t_ns, data)
        for t_ns, raw in duplicates:
            bag.write_raw(TRUTH, t_ns, raw)
    return target


def _killed(source: Path, target: Path) -> Path:
    """The plant was killed at step CUT: its SimStatus of step 0 is the only one recorded."""
    return _copy(source, target, lambda topic, k: k == 0 if topic == SIM else k <= CUT)


def _finished(topic: str, k: int, msg: Any) -> Any:
    """The status of step CUT becomes the final one of a run stopped by SIGINT."""
    if topic != SIM or k != CUT:
        return msg
    return dataclasses.replace(
        msg, phase=PHASE_FINISHED, end_reason=END_INTERRUPTED, detail="interrupted by SIGINT"
    )


def _interrupted(source: Path, target: Path, drop: int = -1, extra: int = 0) -> Path:
    """Stopped by SIGINT at step CUT (all topics up to it, the last status FINISHED), with the
    truth message `drop` lost and `extra` foreign truth messages."""

    def keep(topic: str, k: int) -> bool:
        return k <= CUT and not (topic == TRUTH and k == drop)

    return _copy(source, target, keep, _finished, extra)


@pytest.fixture(scope="module")
def source(synthetic_bag: BagFactory) -> Path:
    return synthetic_bag(RUN)


def test_a_killed_run_has_unknown_loss_and_end(source: Path, tmp_path: Path) -> None:
    """The last SimStatus is step 0's, phase RUNNING: published - recorded would be -300 per
    topic. Loss and end reason are unknown, and say why."""
    bag = read_bag(_killed(source, tmp_path / "killed"))
    assert len(bag[SIM]) == 1 and int(bag[SIM]["phase"][0]) == 1
    report = compute_metrics(bag)
    for name in ("messages_lost", "end_reason"):
        assert report.value(name) is None
        assert report[name].reason == NO_FINAL_STATUS
    assert NO_FINAL_STATUS.startswith("unknown: the run did not end with a final SimStatus")
    with pytest.raises(MissingInputError, match="unknown"):
        messages_lost(bag)
    with pytest.raises(AssertionError, match=r"cannot check: unknown: the run did not end"):
        assert_no_messages_lost(bag)
    table = summary_table(report, "killed")
    assert f"| messages_lost | n/a ({NO_FINAL_STATUS}) | count |" in table


def test_a_run_stopped_by_sigint_counts_from_its_final_status(source: Path, tmp_path: Path) -> None:
    bag = read_bag(_interrupted(source, tmp_path / "sigint"))
    status = final_status(bag)
    assert (status.step, status.end_reason) == (CUT, END_INTERRUPTED)
    assert dict(status.published) == dict.fromkeys(PLANT, CUT + 1)
    assert messages_lost(bag) == dict.fromkeys(PLANT, 0)
    report = compute_metrics(bag)
    assert report.value("messages_lost") == 0 and report.value("end_reason") == END_INTERRUPTED
    assert "| end_reason | interrupted |" in summary_table(report, "sigint")
    assert_no_messages_lost(bag)


def test_a_lost_message_after_sigint_is_counted(source: Path, tmp_path: Path) -> None:
    bag = read_bag(_interrupted(source, tmp_path / "lost", drop=17))
    assert messages_lost(bag)[TRUTH] == 1
    assert compute_metrics(bag).value("messages_lost") == 1


def test_more_messages_than_published_is_an_error_not_a_negative_loss(
    source: Path, tmp_path: Path
) -> None:
    bag = read_bag(_interrupted(source, tmp_path / "foreign", extra=2))
    assert len(bag[TRUTH]) == CUT + 3
    report = compute_metrics(bag)
    assert report.value("messages_lost") is None
    assert report["messages_lost"].reason == (
        f"bag holds 2 more messages on {TRUTH} than the plant published ({CUT + 1}): "
        "another publisher?"
    )
    assert report.value("end_reason") == END_INTERRUPTED  # the status itself is fine
    with pytest.raises(AssertionError, match="another publisher"):
        assert_no_messages_lost(bag)


def test_the_final_status_of_a_complete_run(source: Path) -> None:
    bag = read_bag(source)
    status = final_status(bag)
    assert (status.step, status.end_reason) == (RUN.steps - 1, 1)  # END_STOPPED
    assert messages_lost(bag) == dict.fromkeys(PLANT, 0)
    assert compute_metrics(bag).value("end_reason") == 1
