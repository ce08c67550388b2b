"""Reading and writing pmon dataset files (.pmds), docs/dataset-format.md.

Layout: 8 bytes magic "PMONDS02", then records to the end of the file: record 0 a
pmon.v1.DatasetHeader (format "pmon.dataset.v1", version 1), every later one a
pmon.v1.EventExample. A record is a varint length n, n bytes of the message and 4 bytes
(little-endian) of the CRC-32 (zlib.crc32) of the varint and the n bytes. Files of the first
framing (magic "PMONDS01", the same records without checksums) are still read; they carry no
checksum. The writer writes PMONDS02 only. The reader checks what the C++ reader
(framework/engine/src/dataset.cc) checks and raises DatasetError naming the entry, the record and
its byte offset for a damaged file ("example 2: checksum mismatch (stored 0x…, computed 0x…)
(record 3 at byte 1187)"), and the example index and the field for an invalid example:

    ds = Dataset.read("train.pmds")
    ds.header.sample_rate_hz, ds.per_event()["e5"]
    for ex in iter_examples("train.pmds"): ...   # one example at a time
    cols = columns(ds.examples[0].samples)         # {"stamp_ns": [...], "fx": [...], ...}

Stamps are Python ints (int64 nanoseconds); a missing axis is an empty column or NaN throughout.
"""
import dataclasses
import math
import os
import struct
import zlib
from typing import BinaryIO, Dict, Iterator, List, Sequence, Tuple

from pmon.v1 import dataset_pb2

MAGIC = b"PMONDS02"     # written: every record checksummed
MAGIC_V1 = b"PMONDS01"  # read only: no checksums
FORMAT = "pmon.dataset.v1"
VERSION = 1
WRENCH = ("fx", "fy", "fz", "tx", "ty", "tz")
MOTION = ("x", "y", "theta", "vx", "vy", "wz")


class DatasetError(ValueError):
    """A file that is not a pmon dataset, is truncated, or holds an invalid example."""


class _Records:
    """The records after the magic, with their index (the header is record 0) and byte offset."""

    def __init__(self, f: BinaryIO, path: str, checksummed: bool):
        self.f, self.path, self.checksummed = f, path, checksummed
        self.index, self.offset = 0, len(MAGIC)
        self.last = (0, len(MAGIC))

    def _loss(self, what: str, problem: str) -> DatasetError:
        return DatasetError("%s: %s: %s (record %d at byte %d)"
                            % (self.path, what, problem, self.index, self.offset))

    def next(self, what: str, may_end: bool = True):
        """The next record's message bytes, or None when the file ends exactly before it."""
        prefix = bytearray()
        n, shift = 0, 0
        while True:
            b = self.f.read(1)
            if not b:
                if prefix:
                    raise self._loss(what, "truncated (in its length prefix)")
                if may_end:
                    return None
                raise self._loss(what, "truncated (the file ends before it)")
            prefix += b
            if shift > 63:
                raise self._loss(what, "corrupt (a length prefix longer than 10 bytes)")
            n |= (b[0] & 0x7F) << shift
            if not b[0] & 0x80:
                break
            shift += 7
        if n > 0x7FFFFFFF:
            raise self._loss(what, "corrupt (length %d bytes, beyond protobuf's 2 GiB)" % n)
        data = self.f.read(n)
        if len(data) != n:
            raise self._loss(what, "truncated (%d of %d message bytes)" % (len(data), n))
        if self.checksummed:
            stored = self.f.read(4)
            if len(stored) != 4:
                raise self._loss(what, "truncated (%d of the 4 bytes of its checksum)"
                                 % len(stored))
            stored = struct.unpack("<I", stored)[0]
            computed = zlib.crc32(data, zlib.crc32(prefix))
            if stored != computed:
                raise self._loss(what, "checksum mismatch (stored 0x%08x, computed 0x%08x)"
                                 % (stored, computed))
        self.last = (self.index, self.offset)
        self.index += 1
        self.offset += len(prefix) + n + (4 if self.checksummed else 0)
        return data

    def parse(self, msg, data: bytes, what: str):
        """`msg` parsed from `data`, the bytes `next` returned last."""
        try:
            msg.ParseFromString(data)
        except Exception:  # protobuf's DecodeError, or an error of its C++ backend
            index, offset = self.last
            raise DatasetError("%s: %s: corrupt (not a %s) (record %d at byte %d)"
                               % (self.path, what, msg.DESCRIPTOR.full_name, index, offset)
                               ) from None
        return msg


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


def _open(path: str) -> Tuple[_Records, "dataset_pb2.DatasetHeader"]:
    f = open(path, "rb")
    try:
        magic = f.read(8)
        if magic not in (MAGIC, MAGIC_V1):
            raise DatasetError("%s is not a pmon dataset (magic %r)" % (path, magic))
        records = _Records(f, path, checksummed=magic == MAGIC)
        header = records.parse(dataset_pb2.DatasetHeader(), records.next("header", False),
                               "header")
        if header.format != FORMAT:
            raise DatasetError("%s: header.format = '%s', expected '%s'"
                               % (path, header.format, FORMAT))
        if header.version != VERSION:
            raise DatasetError("%s: dataset version %d not supported (this reader: %d)"
                               % (path, header.version, VERSION))
        return records, header
    except BaseException:
        f.close()
        raise


def read_header(path: str) -> "dataset_pb2.DatasetHeader":
    records, header = _open(path)
    records.f.close()
    return header


def iter_examples(path: str, validate: bool = True) -> Iterator["dataset_pb2.EventExample"]:
    """Yields the examples one at a time (memory: one example)."""
    records, header = _open(path)
    with records.f:
        i = 0
        while True:
            what = "example %d" % i
            data = records.next(what)
            if data is None:
                return
            ex = records.parse(dataset_pb2.EventExample(), data, what)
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
    """Writes PMONDS02 through "<path>.tmp" and a rename, as the C++ writer does."""
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        f.write(MAGIC)
        for msg in [header] + list(examples):
            b = msg.SerializeToString()
            record = _write_varint(len(b)) + b
            f.write(record)
            f.write(struct.pack("<I", zlib.crc32(record)))
    os.replace(tmp, path)
