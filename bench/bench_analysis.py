"""Benchmark of the bag library: analysis throughput and BagWriter.write_raw throughput.

Run from the repository root:

    PYTHONPATH=ros2_ws/src/rail_abs_sim .venv/bin/python bench/bench_analysis.py [--minutes 10]

1. Writes a synthetic bag of --minutes of simulated time at 100 Hz on every topic.
2. Analysis: read_bag + compute_metrics, in messages/s, against a baseline measured in the same
   run: rosbags AnyReader reading and deserialising every message (no column building).
3. Writing: BagWriter.write_raw against rosbags Writer.write on the same raw CDR messages, both
   with zstd chunk compression (and the baseline also without compression).
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from figures import cpu_model
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

from rail_abs_sim.analysis.metrics import compute_metrics
from rail_abs_sim.analysis.synthetic import TOPICS, SyntheticRun, write_synthetic_bag
from rail_abs_sim.bag import BagWriter, message_definition, read_bag, typestore


def timed(action: Callable[[], object]) -> tuple[float, object]:
    start = time.perf_counter()
    result = action()
    return time.perf_counter() - start, result


def best_of(repeats: int, action: Callable[[], object]) -> tuple[float, object]:
    runs = [timed(action) for _ in range(repeats)]
    return min(runs, key=lambda run: run[0])


def baseline_read(path: Path) -> int:
    """rosbags AnyReader: read and deserialise every message; nothing else."""
    count = 0
    with AnyReader([path], default_typestore=typestore()) as reader:
        for connection, _, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)
            count += 1
    return count


def analysis(path: Path) -> int:
    bag = read_bag(path)
    compute_metrics(bag)
    return bag.message_count


def raw_messages(path: Path, limit: int) -> list[tuple[str, str, int, bytes]]:
    messages = []
    with AnyReader([path], default_typestore=typestore()) as reader:
        for connection, t_ns, raw in reader.messages():
            messages.append((connection.topic, connection.msgtype, t_ns, bytes(raw)))
            if len(messages) >= limit:
                break
    return messages


def write_bagwriter(folder: Path, messages: list[tuple[str, str, int, bytes]]) -> None:
    with BagWriter(folder) as bag:
        for topic, msgtype in TOPICS.items():
            bag.add_topic(topic, msgtype)
        write = bag.write_raw
        for topic, _, t_ns, raw in messages:
            write(topic, t_ns, raw)


def write_rosbags(
    folder: Path, messages: list[tuple[str, str, int, bytes]], compress: bool
) -> None:
    writer = Writer(folder, version=9, storage_plugin=StoragePlugin.MCAP)
    if compress:
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    store = typestore()
    with writer:
        connections = {
            topic: writer.add_connection(
                topic,
                msgtype,
                msgdef=message_definition(msgtype),
                rihs01=store.hash_rihs01(msgtype),
            )
            for topic, msgtype in TOPICS.items()
        }
        for topic, _, t_ns, raw in messages:
            writer.write(connections[topic], t_ns, raw)


def machine() -> str:
    return f"{os.cpu_count()} CPUs (nproc), {cpu_model()}, Python {platform.python_version()}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0, help="simulated minutes (>= 10)")
    parser.add_argument("--repeats", type=int, default=3, help="best of N timings")
    parser.add_argument("--write-messages", type=int, default=200_000)
    args = parser.parse_args()
    print(f"machine: {machine()}")
    seconds = args.minutes * 60
    run = SyntheticRun(duration=seconds, v0=40.0, decel=40.0 / (seconds - 30), onset=5.0)
    with tempfile.TemporaryDirectory() as scratch:
        bag = Path(scratch) / "bench_bag"
        elapsed, counts = timed(lambda: write_synthetic_bag(bag, run))
        total = sum(counts.values())  # type: ignore[attr-defined]
        size = sum(p.stat().st_size for p in bag.iterdir()) / 1e6
        print(
            f"bag: {seconds:.0f} s simulated at {run.rate:.0f} Hz, {len(TOPICS)} topics, "
            f"{total} messages, {size:.1f} MB (zstd); synthetic generation {elapsed:.1f} s"
        )

        base_s, _ = best_of(args.repeats, lambda: baseline_read(bag))
        ours_s, _ = best_of(args.repeats, lambda: analysis(bag))
        base_rate, ours_rate = total / base_s, total / ours_s
        print(f"baseline AnyReader read+deserialize: {base_rate:,.0f} msg/s ({base_s:.2f} s)")
        print(
            f"analysis read_bag+compute_metrics:   {ours_rate:,.0f} msg/s ({ours_s:.2f} s), "
            f"ratio to baseline {ours_rate / base_rate:.2f}"
        )

        messages = raw_messages(bag, args.write_messages)
        n = len(messages)
        counter = iter(range(10**6))

        def target() -> Path:
            return Path(scratch) / f"w{next(counter)}"

        ours_w, _ = best_of(args.repeats, lambda: write_bagwriter(target(), messages))
        raw_w, _ = best_of(args.repeats, lambda: write_rosbags(target(), messages, True))
        plain_w, _ = best_of(args.repeats, lambda: write_rosbags(target(), messages, False))
        print(f"write {n} raw messages, close included:")
        print(f"  rosbags Writer.write, zstd chunks:   {n / raw_w:,.0f} msg/s")
        print(f"  rosbags Writer.write, uncompressed:  {n / plain_w:,.0f} msg/s")
        print(
            f"  BagWriter.write_raw, zstd chunks:    {n / ours_w:,.0f} msg/s, "
            f"ratio to rosbags zstd {raw_w / ours_w:.2f}"
        )


if __name__ == "__main__":
    main()
