#!/usr/bin/python3
"""ctest python_client_package_test, run by the venv's python after `pip install ./clients/python`:
the installed package's stubs and shipped protos, the .pmds reader on a file written by
`pmon simulate` checked against the C++ reader (`pmon dataset info --json`, `pmon dataset
export-csv`), its errors on damaged files, the records' CRC-32 (a flipped bit is an error naming
the record in both readers, PMONDS01 files still read), and the config helpers on the
repository's files.
"""
import argparse
import csv
import json
import math
import os
import struct
import subprocess
import sys
import tempfile
import unittest
import zlib

import pmon_client
from pmon_client import (ConfigError, Dataset, DatasetError, columns, features_json,
                         fusion_options, iter_examples, parse_message, plugin_config,
                         plugin_options,
                         read_json_config, read_task, write_dataset)
from google.protobuf import json_format
from pmon.v1 import dataset_pb2

ARGS = None


class PackageTest(unittest.TestCase):
    def test_installed_not_read_from_the_checkout(self):
        src = os.path.realpath(os.path.join(ARGS.source_dir, "clients", "python"))
        self.assertFalse(os.path.realpath(pmon_client.__file__).startswith(src + os.sep))
        self.assertIn("site-packages", pmon_client.__file__)
        protos = os.path.join(os.path.dirname(pmon_client.__file__), "protos")
        for rel in ("pmon/v1/monitor.proto", "pmon/v1/dataset.proto", "pmon/v1/signal.proto",
                    "grpc/health/v1/health.proto"):
            self.assertTrue(os.path.isfile(os.path.join(protos, rel)), rel)


class DatasetReaderTest(unittest.TestCase):
    def test_matches_the_cpp_reader(self):
        ds = Dataset.read(ARGS.dataset)
        info = json.loads(subprocess.run([ARGS.pmon, "dataset", "info", ARGS.dataset, "--json"],
                                         check=True, capture_output=True, text=True).stdout)
        self.assertEqual(ds.header.format, "pmon.dataset.v1")
        self.assertEqual(ds.header.version, 1)
        self.assertEqual(len(ds.examples), info["examples"])
        self.assertEqual(ds.header.sample_rate_hz, info["sample_rate_hz"])
        self.assertEqual(ds.header.task, info["task"])
        self.assertEqual(ds.header.source, info["source"])
        self.assertEqual(ds.per_event(), info["per_event"])
        self.assertEqual(list(ds.per_event()), list(ds.header.event_names))  # vocabulary order
        self.assertEqual(ds.per_event()["e4"], 2)
        self.assertEqual(ds.per_event()["e5"], 2)
        mean = sum(len(e.samples.stamp_ns) for e in ds.examples) / len(ds.examples)
        self.assertAlmostEqual(mean, info["mean_samples_per_example"], places=9)
        # Every sample of one example against the C++ export (17 significant digits: exact).
        with tempfile.TemporaryDirectory() as d:
            out = os.path.join(d, "ex.csv")
            subprocess.run([ARGS.pmon, "dataset", "export-csv", ARGS.dataset, "--example", "1",
                            "--out", out], check=True, capture_output=True)
            with open(out) as f:
                rows = list(csv.DictReader(f))
        cols = columns(ds.examples[1].samples)
        self.assertEqual(len(rows), len(cols["stamp_ns"]))
        for i, r in enumerate(rows):
            self.assertEqual(int(r["stamp_ns"]), cols["stamp_ns"][i])
            for axis in ("fx", "fy", "fz", "tx", "ty", "tz"):
                self.assertEqual(float(r[axis]), cols[axis][i], (i, axis))
        self.assertIsInstance(cols["stamp_ns"][0], int)

    def test_streams_and_rejects_damaged_files(self):
        self.assertEqual(sum(1 for _ in iter_examples(ARGS.dataset)), 4)
        with open(ARGS.dataset, "rb") as f:
            data = f.read()
        with tempfile.TemporaryDirectory() as d:
            bad = os.path.join(d, "bad.pmds")
            with open(bad, "wb") as f:
                f.write(data[:-10])
            with self.assertRaisesRegex(DatasetError, "example 3: truncated"):
                Dataset.read(bad)
            with open(bad, "wb") as f:
                f.write(b"PMONDS99" + data[8:])
            with self.assertRaisesRegex(DatasetError, "not a pmon dataset"):
                Dataset.read(bad)
            ds = Dataset.read(ARGS.dataset)
            onset = ds.examples[2].onset_index
            ds.examples[2].onset_index = 10 ** 6
            write_dataset(bad, ds.header, ds.examples)
            with self.assertRaisesRegex(DatasetError, "example 2: onset_index = 1000000"):
                Dataset.read(bad)
            ds.examples[2].onset_index = onset
            ds.examples[2].samples.fy[3] = math.inf
            ds.write(bad)
            with self.assertRaisesRegex(DatasetError, "example 2: sample 3: fy = inf"):
                Dataset.read(bad)
            # A missing axis (NaN throughout) is allowed, as in the C++ reader.
            for i in range(len(ds.examples[2].samples.fy)):
                ds.examples[2].samples.fy[i] = math.nan
            ds.write(bad)
            self.assertEqual(len(Dataset.read(bad).examples), 4)


def record_spans(data):
    """(offset, varint bytes, message bytes) of each record of a PMONDS02 file, from the layout in
    docs/dataset-format.md, apart from the reader under test."""
    spans, at = [], 8
    while at < len(data):
        n, k = 0, 0
        while True:
            b = data[at + k]
            n |= (b & 0x7F) << (7 * k)
            k += 1
            if not b & 0x80:
                break
        spans.append((at, k, n))
        at += k + n + 4
    assert at == len(data), (at, len(data))
    return spans


class DatasetChecksumTest(unittest.TestCase):
    def pmon_info(self, path):
        return subprocess.run([ARGS.pmon, "dataset", "info", path, "--json"],
                              capture_output=True, text=True)

    def test_every_record_is_checked_in_both_readers(self):
        with open(ARGS.dataset, "rb") as f:
            data = f.read()
        self.assertEqual(data[:8], b"PMONDS02")  # as pmon simulate wrote it
        spans = record_spans(data)
        examples = Dataset.read(ARGS.dataset).examples
        self.assertEqual(len(spans), 1 + len(examples))
        for at, k, n in spans:
            self.assertEqual(struct.unpack("<I", data[at + k + n:at + k + n + 4])[0],
                             zlib.crc32(data[at:at + k + n]))
        with tempfile.TemporaryDirectory() as d:
            bad = os.path.join(d, "flipped.pmds")
            for record, what in ((3, "example 2"), (0, "header")):
                at, k, n = spans[record]
                flipped = bytearray(data)
                flipped[at + k + n // 2] ^= 0x08
                with open(bad, "wb") as f:
                    f.write(flipped)
                where = r"\(record %d at byte %d\)" % (record, at)
                with self.assertRaisesRegex(DatasetError, r"%s: checksum mismatch \(stored "
                                            r"0x[0-9a-f]{8}, computed 0x[0-9a-f]{8}\) %s"
                                            % (what, where)):
                    Dataset.read(bad)
                r = self.pmon_info(bad)
                self.assertEqual(r.returncode, 2, r.stderr)
                self.assertRegex(r.stderr, r"pmon dataset info: .*flipped.pmds: %s: checksum "
                                 r"mismatch .* %s" % (what, where))

    def test_the_first_framing_reads_and_the_writer_writes_the_second(self):
        with open(ARGS.dataset, "rb") as f:
            data = f.read()
        ds = Dataset.read(ARGS.dataset)
        with tempfile.TemporaryDirectory() as d:
            v1 = os.path.join(d, "v1.pmds")
            with open(v1, "wb") as f:
                f.write(b"PMONDS01")
                for at, k, n in record_spans(data):
                    f.write(data[at:at + k + n])
            old = Dataset.read(v1)
            self.assertEqual([e.SerializeToString() for e in old.examples],
                             [e.SerializeToString() for e in ds.examples])
            self.assertEqual(json.loads(self.pmon_info(v1).stdout)["examples"], len(ds.examples))
            with open(v1, "r+b") as f:  # cut inside the last example: still an error
                f.truncate(os.path.getsize(v1) - 3)
            last = len(ds.examples) - 1
            with self.assertRaisesRegex(DatasetError, r"example %d: truncated" % last):
                Dataset.read(v1)
            # Python's writer writes PMONDS02, with checksums the C++ reader accepts.
            v2 = os.path.join(d, "v2.pmds")
            old.write(v2)
            with open(v2, "rb") as f:
                self.assertEqual(f.read(8), b"PMONDS02")
            self.assertEqual(json.loads(self.pmon_info(v2).stdout)["examples"], len(ds.examples))
            self.assertEqual([e.SerializeToString() for e in Dataset.read(v2).examples],
                             [e.SerializeToString() for e in ds.examples])


class ConfigTest(unittest.TestCase):
    def test_task_and_json_configs(self):
        task = read_task(os.path.join(ARGS.source_dir, "tasks", "l_shape_planar.textproto"))
        self.assertEqual(len(task.events), 25)
        self.assertEqual(task.events[0].name, "e1")
        cfg = read_json_config(os.path.join(ARGS.source_dir, "eval", "configs",
                                            "sim_default.json"))
        self.assertEqual(json_format.MessageToDict(plugin_config(cfg, "hmm")),
                         {"covariance": "floor", "covariance_floor": 0.1})
        self.assertEqual(len(plugin_config(cfg, "nope").fields), 0)
        self.assertEqual(fusion_options(cfg).lambda_us, 20000)
        self.assertIsNone(fusion_options({}))
        with self.assertRaisesRegex(ConfigError, "lamda_us"):
            fusion_options({"fusion": {"lamda_us": 3}})
        self.assertEqual(plugin_options('{"k": 1}').fields["k"].number_value, 1)
        with self.assertRaisesRegex(ConfigError, "a JSON object"):
            plugin_options("[1]")
        self.assertEqual(json.loads(features_json(cfg))["window_s"], 0.064)
        # The spectral configuration that was the default before #16, by name.
        spectral = read_json_config(os.path.join(ARGS.source_dir, "eval", "configs",
                                                 "sim_spectral.json"))
        self.assertEqual(json.loads(features_json(spectral))["window"], 64)
        h = parse_message('{"sampleRateHz": 500, "eventNames": ["e1"]}', dataset_pb2.DatasetHeader)
        self.assertEqual(h.sample_rate_hz, 500)
        with self.assertRaisesRegex(ConfigError, "sample_rate"):
            parse_message({"sample_rate": 1}, dataset_pb2.DatasetHeader, "hdr")


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--pmon", required=True)
    ap.add_argument("--dataset", required=True)
    ap.add_argument("--source-dir", required=True)
    ARGS, rest = ap.parse_known_args()
    unittest.main(argv=[sys.argv[0]] + rest, verbosity=2)
