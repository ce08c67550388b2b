"""Reading and writing pmon dataset files (.pmds), docs/dataset-format.md.

Layout: 8 bytes magic "PMONDS01", a varint-length-delimited pmon.v1.DatasetHeader (format
"pmon.dataset.v1", version 1), then varint-length-delimited pmon.v1.EventExample messages to the
end of the file. The reader checks what the C++ reader (framework/src/dataset.cc) checks and
raises DatasetError naming the example index and the field:

    ds = Dataset.read("train.pmds")
    ds.header.sample_rate_hz, ds.per_event()["e5"]
    for ex in iter_examples("train.pmds"): ...   # one example at a time
    cols = columns(ds.examples[0].samples)         # {"stamp_ns": [...], "fx": [...], ...}

Stamps are Python ints (int64 nanoseconds); a missing axis is an empty column or NaN throughout.
"""
import dataclasses
import math
import os
from typing import BinaryIO, Dict, Iterator, List, Sequence, Tuple

from pmon.v1 import dataset_pb2

MAGIC = b"PMONDS01"
FORMAT = "pmon.dataset.v1"
VERSION = 1
WRENCH = ("fx", "fy", "fz", "tx", "ty", "tz")
MOTION = ("x", "y", "theta", "vx", "vy", "wz")


class DatasetError(ValueError):
    """A file that is not a pmon dataset, is truncated, or holds an invalid example."""


def _read_varint(f: BinaryIO, where: str):
    """The next varint, or None at a clean end of file."""
    result, shift = 0, 0
    while True:
        b = f.read(1)
        if not b:
            if shift == 0:
                return None
            raise DatasetError("%s: truncated length prefix" % where)
        result |= (b[0] & 0x7F) << shift
        if not b[0] & 0x80:
            return result
        shift += 7
        if shift > 63:
            raise DatasetError("%s: length prefix longer than 10 bytes" % where)


def _write_varint(n: int) -> bytes:
    out = bytearray()
    while True:
        b = n & 0x7F
        n >>= 7
        if n:
            out.append(b | 0x80)
        else:
            out.append(b)
            return bytes(out)


def _read_message(f: BinaryIO, msg, where: str):
    n = _read_varint(f, where)
    if n is None:
        return None
    data = f.read(n)
    if len(data) != n:
        raise DatasetError("%s: truncated (%d of %d bytes)" % (where, len(data), n))
    msg.ParseFromString(data)
    return msg


def validate_batch(batch) -> None:
    """The rules of ValidateBatch: every present column has len(stamp_ns) values, stamps strictly
    increase, values are finite unless the whole column is NaN (a missing axis)."""
    n = len(batch.stamp_ns)
    for name in WRENCH + MOTION:
        m = len(getattr(batch, name))
        if (m or name in WRENCH) and m != n:
            raise DatasetError("batch.%s has %d values for %d stamps" % (name, m, n))
    for i in range(1, n):
        if batch.stamp_ns[i] <= batch.stamp_ns[i - 1]:
            raise DatasetError("sample %d: stamp_ns = %d. Violated constraint: stamps strictly "
                               "increase (previous %d)" % (i, batch.stamp_ns[i],
                                                           batch.stamp_ns[i - 1]))
    for name in WRENCH + MOTION:
        col = getattr(batch, name)
        if not col or all(math.isnan(v) for v in col):
            continue
        for i, v in enumerate(col):
            if not math.isfinite(v):
                raise DatasetError("sample %d: %s = %r. Violated constraint: finite (a missing axis "
                                   "is NaN for the whole batch)" % (i, name, v))


def validate_example(example, header) -> None:
    """The rules of ValidateExample: a label from the header, a valid batch, the onset inside it."""
    if example.event not in header.event_names:
        raise DatasetError("event = '%s'. Violated constraint: one of the header's event_names"
                           % example.event)
    validate_batch(example.samples)
    n = len(example.samples.stamp_ns)
    if not 0 <= example.onset_index < max(n, 1):
        raise DatasetError("onset_index = %d. Violated constraint: 0 <= onset_index < samples (%d)"
                           % (example.onset_index, n))
    if not 0 <= example.motion_start_index <= example.onset_index:
        raise DatasetError("motion_start_index = %d. Violated constraint: 0 <= motion_start_index "
                           "<= onset_index (%d)" % (example.motion_start_index,
                                                    example.onset_index))


def _open(path: str) -> Tuple[BinaryIO, "dataset_pb2.DatasetHeader"]:
    f = open(path, "rb")
    try:
        magic = f.read(8)
        if magic != MAGIC:
            raise DatasetError("%s is not a pmon dataset (magic %r)" % (path, magic))
        header = _read_message(f, dataset_pb2.DatasetHeader(), "%s: header" % path)
        if header is None:
            raise DatasetError("%s: truncated or corrupt header" % path)
        if header.format != FORMAT:
            raise DatasetError("%s: header.format = '%s', expected '%s'"
                               % (path, header.format, FORMAT))
        if header.version != VERSION:
            raise DatasetError("%s: dataset version %d not supported (this reader: %d)"
                               % (path, header.version, VERSION))
        return f, header
    except BaseException:
        f.close()
        raise


def read_header(path: str) -> "dataset_pb2.DatasetHeader":
    f, header = _open(path)
    f.close()
    return header


def iter_examples(path: str, validate: bool = True) -> Iterator["dataset_pb2.EventExample"]:
    """Yields the examples one at a time (memory: one example)."""
    f, header = _open(path)
    with f:
        i = 0
        while True:
            ex = _read_message(f, dataset_pb2.EventExample(), "%s: example %d" % (path, i))
            if ex is None:
                return
            if validate:
                try:
                    validate_example(ex, header)
                except DatasetError as e:
                    raise DatasetError("%s: example %d: %s" % (path, i, e)) from None
            yield ex
            i += 1


@dataclasses.dataclass
class Dataset:
    header: "dataset_pb2.DatasetHeader"
    examples: List["dataset_pb2.EventExample"]

    @classmethod
    def read(cls, path: str, validate: bool = True) -> "Dataset":
        return cls(read_header(path), list(iter_examples(path, validate)))

    def write(self, path: str) -> None:
        write_dataset(path, self.header, self.examples)

    def per_event(self) -> Dict[str, int]:
        """Examples per event, in the header's vocabulary order (as `pmon dataset info`)."""
        counts = {name: 0 for name in self.header.event_names}
        for ex in self.examples:
            counts[ex.event] += 1
        return counts


def columns(batch) -> Dict[str, list]:
    """The batch's present columns by name (stamp_ns first): lists of ints / floats."""
    out = {"stamp_ns": list(batch.stamp_ns)}
    for name in WRENCH + MOTION:
        col = getattr(batch, name)
        if len(col):
            out[name] = list(col)
    return out


def read_dataset(path: str):
    """Returns (DatasetHeader, [EventExample]). Raises DatasetError naming the bad part."""
    ds = Dataset.read(path)
    return ds.header, ds.examples


def write_dataset(path: str, header, examples: Sequence) -> None:
    """Writes through "<path>.tmp" and a rename, as the C++ writer does."""
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        f.write(MAGIC)
        for msg in [header] + list(examples):
            b = msg.SerializeToString()
            f.write(_write_varint(len(b)))
            f.write(b)
    os.replace(tmp, path)
