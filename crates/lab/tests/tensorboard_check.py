#!/usr/bin/env python3
"""Load a safeswim TensorBoard run with TensorBoard's own reader and check it.

Not run by `cargo test` (it needs the `tensorboard` package). Usage:

    python3 -m venv /tmp/tbvenv && /tmp/tbvenv/bin/pip install tensorboard
    SAFESWIM_TB_OUT=/tmp/tb-fixture CARGO_TARGET_DIR=/work/target-tb \
        cargo test --release -p safeswim-lab --test tensorboard_format tensorboard_check_fixture
    /tmp/tbvenv/bin/python crates/lab/tests/tensorboard_check.py /tmp/tb-fixture

Checks, for run directory DIR:
  1. `EventAccumulator(DIR, size_guidance={"scalars": 0})` (all scalars kept) loads it; the
     scalar tags are printed with their row counts and first/last rows.
  2. With DIR/expected.json (written by the Rust fixture; or --expected FILE), every tag's
     rows match exactly: step, float32 value bits (NaN compared as NaN) and wall_time. The
     expectation already accounts for TensorBoard purging orphaned rows at a SessionLog START.
  3. Every record of every event file passes TensorBoard's own TFRecord reader (length and
     CRC checks) up to the very end of the file, and re-serializing each parsed Event with
     TensorBoard's protobuf classes gives back the exact bytes (canonical encoding).
Exits 1 if any check fails.
"""

import argparse
import json
import math
import os
import struct
import sys

from tensorboard.backend.event_processing import event_accumulator
from tensorboard.backend.event_processing import event_file_loader
from tensorboard.backend.event_processing import io_wrapper
from tensorboard.compat.proto import event_pb2


def f32_bits(value):
    return struct.unpack("<I", struct.pack("<f", value))[0]


def same_f32(got, want_bits):
    want = struct.unpack("<f", struct.pack("<I", want_bits))[0]
    if math.isnan(want):
        return math.isnan(got)
    return f32_bits(got) == want_bits


def check_raw(path, failures):
    """Reads `path` with TensorBoard's record reader and checks it is consumed to the end."""
    size = os.path.getsize(path)
    consumed = 0
    records = 0
    canonical = 0
    versions = []
    # RawEventFileLoader stops silently at a short or CRC-failing record, so count bytes.
    for data in event_file_loader.RawEventFileLoader(path).Load():
        records += 1
        consumed += 16 + len(data)
        event = event_pb2.Event.FromString(data)
        if event.SerializeToString() == data:
            canonical += 1
        if event.HasField("file_version"):
            versions.append((records, event.file_version))
    name = os.path.basename(path)
    print(f"  {name}: {records} records, {consumed}/{size} bytes read, "
          f"{canonical} byte-identical after re-serialization, file_version {versions}")
    if consumed != size:
        failures.append(f"{name}: reader stopped at byte {consumed} of {size} (bad record)")
    if canonical != records:
        failures.append(f"{name}: {records - canonical} records are not canonical protobuf")
    if versions != [(1, "brain.Event:2")]:
        failures.append(f"{name}: file_version events {versions}, want one, first")
    return records


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("dir", help="run directory holding events.out.tfevents.* files")
    parser.add_argument("--expected", help="expected.json (default: DIR/expected.json if any)")
    args = parser.parse_args()

    failures = []
    files = sorted(
        os.path.join(args.dir, f)
        for f in os.listdir(args.dir)
        if io_wrapper.IsTensorFlowEventsFile(f)
    )
    print(f"event files in {args.dir}: {len(files)}")
    total_records = sum(check_raw(path, failures) for path in files)

    acc = event_accumulator.EventAccumulator(args.dir, size_guidance={"scalars": 0})
    acc.Reload()
    tags = sorted(acc.Tags()["scalars"])
    print(f"EventAccumulator: file_version {acc.file_version}, {len(tags)} scalar tags")
    for tag in tags:
        rows = acc.Scalars(tag)
        first, last = rows[0], rows[-1]
        print(f"  {tag}: {len(rows)} rows, steps {first.step}..{last.step}, "
              f"first {first.value!r} last {last.value!r}")

    expected_path = args.expected or os.path.join(args.dir, "expected.json")
    if os.path.exists(expected_path):
        with open(expected_path) as f:
            expected = json.load(f)
        if expected.get("event_files") not in (None, len(files)):
            failures.append(f"{len(files)} event files, expected {expected['event_files']}")
        if expected.get("records") not in (None, total_records):
            failures.append(f"{total_records} records, expected {expected['records']}")
        want_scalars = expected["scalars"]
        if sorted(want_scalars) != tags:
            failures.append(f"tags {tags}, expected {sorted(want_scalars)}")
        checked = 0
        for tag, want_rows in sorted(want_scalars.items()):
            got_rows = acc.Scalars(tag) if tag in tags else []
            if len(got_rows) != len(want_rows):
                failures.append(f"{tag}: {len(got_rows)} rows, expected {len(want_rows)}")
            for got, (step, bits, wall_time) in zip(got_rows, want_rows):
                checked += 1
                if got.step != step or not same_f32(got.value, bits) or got.wall_time != wall_time:
                    failures.append(
                        f"{tag}: got (step {got.step}, value {got.value!r}, wall {got.wall_time!r}),"
                        f" expected (step {step}, bits {bits:#010x}, wall {wall_time!r})"
                    )
        print(f"compared {checked} rows against {expected_path}")
    else:
        print(f"no {expected_path}: values not compared")

    for failure in failures[:20]:
        print("FAIL:", failure)
    if failures:
        print(f"FAILED: {len(failures)} problems")
        return 1
    print("OK")
    return 0


if __name__ == "__main__":
    sys.exit(main())
