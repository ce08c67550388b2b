#!/usr/bin/python3
"""ctest: starts a real pmon-monitor process on 127.0.0.1:0, reads its "listening on" line and
runs the Python client against it: health, plugins, training from a dataset file, Recognize,
a Monitor stream (one verdict per event, each equal to Recognize on the same window), the
example script, and a clean shutdown.

Data: UCI "Robot Execution Failures" lp1 (CC BY 4.0, Seabra Lopes & Camarinha-Matos), 88 recorded
windows of 15 F/T samples at 47.6 Hz, as a small task whose events are the four outcomes.
"""
import argparse
import os
import signal
import subprocess
import sys
import tempfile
import threading
import unittest

import grpc

from pmon_client import (ConfigError, MonitorClient, read_dataset, samples_to_batch,
                         write_dataset)
from pmon.v1 import dataset_pb2, signal_pb2

PERIOD_NS = 21_000_000  # 315 ms / 15 samples
RATE_HZ = 1e9 / PERIOD_NS
WINDOW = 15
HOLDOFF = 30
BATCH = 10
EVENTS = ["normal", "collision", "fr_collision", "obstruction"]
# The lp1 task (the same file the C++ tests read).
with open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "tasks",
                       "uci_lp1.textproto")) as _f:
    TASK = _f.read()
ARGS = None


def read_uci(path):
    windows, label, rows = [], None, []
    with open(path) as f:
        for line in f:
            if not line.strip():
                continue
            if line[0].isalpha():
                if label is not None:
                    windows.append((label, rows))
                label, rows = line.strip(), []
            else:
                rows.append([float(x) for x in line.split()])
    windows.append((label, rows))
    return windows


class ServerProcess:
    def __init__(self, argv):
        self.proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True)
        line = []
        reader = threading.Thread(target=lambda: line.append(self.proc.stdout.readline()))
        reader.start()
        reader.join(timeout=30)
        if not line or not line[0].startswith("listening on "):
            self.proc.kill()
            raise RuntimeError("pmon-monitor did not start: %r %s" % (
                line, self.proc.stderr.read()))
        self.address = line[0].split()[-1]

    def stop(self):
        self.proc.send_signal(signal.SIGTERM)
        return self.proc.wait(timeout=30)


class ClientTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="pmon_py_")
        d = cls.tmp.name
        with open(os.path.join(d, "task.textproto"), "w") as f:
            f.write(TASK)
        header = dataset_pb2.DatasetHeader(format="pmon.dataset.v1", version=1,
                                           sample_rate_hz=RATE_HZ, task="uci_lp1",
                                           source="uci:lp1", event_names=EVENTS)
        examples, t = [], 0
        for i, (label, rows) in enumerate(read_uci(ARGS.data)):
            b = signal_pb2.SensorBatch()
            for r in rows:
                t += PERIOD_NS
                b.stamp_ns.append(t)
                for name, v in zip(("fx", "fy", "fz", "tx", "ty", "tz"), r):
                    getattr(b, name).append(v)
            examples.append(dataset_pb2.EventExample(event=label, from_state="approach",
                                                     to_state=label, onset_index=0, samples=b,
                                                     id="lp1-%d" % i))
        cls.dataset = os.path.join(d, "lp1.pmds")
        write_dataset(cls.dataset, header, examples)
        cls.examples = examples
        cls.server = ServerProcess([
            ARGS.server, "--config", "paper", "--listen", "127.0.0.1:0",
            "--plugin-dir", ARGS.plugin_dir,
            "--model-dir", os.path.join(d, "models"), "--task", os.path.join(d, "task.textproto"),
            "--features", '{"type":"raw","mode":"samples","frames":15}',
            "--detector", '{"delta_t_s":%r,"delta_f":%r,"holdoff_samples":%d}' % (
                1.0 / RATE_HZ, 20 * RATE_HZ, HOLDOFF),
            "--sample-rate", repr(RATE_HZ), "--data-dir", d])
        cls.client = MonitorClient(cls.server.address)
        cls.client.wait_ready()

    @classmethod
    def tearDownClass(cls):
        cls.client.close()
        rc = cls.server.stop()
        cls.tmp.cleanup()
        assert rc == 0, "pmon-monitor exited with %d" % rc

    def test_1_dataset_round_trip(self):
        header, examples = read_dataset(self.dataset)
        self.assertEqual(len(examples), 88)
        self.assertEqual(list(header.event_names), EVENTS)
        self.assertEqual(examples[5], self.examples[5])

    def test_2_train_recognize_and_stream(self):
        c = self.client
        self.assertFalse(c.serving())
        self.assertIn("centroid", c.list_plugins().available)
        with self.assertRaises(grpc.RpcError) as e:
            c.load_plugin("nope")
        self.assertEqual(e.exception.code(), grpc.StatusCode.NOT_FOUND)
        # Typed options: the plugin checks the Struct against its own options message.
        with self.assertRaises(grpc.RpcError) as e:
            c.load_plugin("centroid", {"throw_in_recognise": True})
        self.assertEqual(e.exception.code(), grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("centroid.throw_in_recognise", e.exception.details())
        with self.assertRaises(grpc.RpcError) as e:
            c.load_plugin("centroid", {"throw_in_recognize": "yes"})
        self.assertEqual(e.exception.code(), grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("centroid.throw_in_recognize = \"yes\"", e.exception.details())
        st = c.load_plugin("centroid", {"throw_in_recognize": False})
        self.assertFalse(st.trained)
        self.assertEqual(dict(st.config), {"throw_in_recognize": False})
        with self.assertRaises(grpc.RpcError) as e:
            c.recognize("approach", self.examples[0].samples)
        self.assertEqual(e.exception.code(), grpc.StatusCode.FAILED_PRECONDITION)
        progress = c.train_from_file("centroid", self.dataset, save_model=True)
        self.assertTrue(progress[-1].done)
        self.assertTrue(os.path.exists(progress[-1].model_path))
        self.assertTrue(c.serving())
        self.assertTrue(c.serving("pmon.v1.MonitorService"))

        bad = signal_pb2.SensorBatch()
        bad.CopyFrom(self.examples[0].samples)
        bad.fx[2] = float("nan")
        with self.assertRaises(grpc.RpcError) as e:
            c.recognize("approach", bad)
        self.assertEqual(e.exception.code(), grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("sample 2: fx", e.exception.details())

        # The stream: all examples back to back, the state reset to "approach" before each batch.
        stream = signal_pb2.SensorBatch()
        for ex in self.examples:
            stream.stamp_ns.extend(ex.samples.stamp_ns)
            for name in ("fx", "fy", "fz", "tx", "ty", "tz"):
                getattr(stream, name).extend(getattr(ex.samples, name))
        n = len(stream.stamp_ns)

        def requests():
            yield c.motion_request("approach")  # counted by the server; no blank configured
            for i in range(0, n, BATCH):
                yield c.state_request("approach")
                yield c.batch_request(samples_to_batch(stream, i, min(n, i + BATCH)))

        events, verdicts = [], []
        for r in c.monitor(requests()):
            (events if r.HasField("event") else verdicts).append(
                r.event if r.HasField("event") else r.verdict)
        self.assertGreater(len(events), 10)
        complete = [e for e in events if e.sample_index + WINDOW <= n]
        self.assertEqual(len(verdicts), len(complete))
        for e, v in zip(events, verdicts):
            self.assertEqual(e.event_id, v.event_id)
            window = samples_to_batch(stream, e.sample_index, e.sample_index + WINDOW)
            single = c.recognize("approach", window)
            self.assertEqual(v.event, single.event)
            self.assertAlmostEqual(v.confidence, single.confidence, places=12)
            self.assertEqual(v.window_end_stamp_ns, stream.stamp_ns[e.sample_index + WINDOW - 1])
        stats = c.stats()
        self.assertEqual(stats.plugins[0].name, "centroid")
        self.assertGreaterEqual(stats.verdicts_total, len(verdicts))
        self.assertEqual(stats.fusion.policy, "product")
        self.assertFalse(stats.fusion.calibrated)

        # Calibrated fusion through the Calibrate RPC (the plumbing only: this test has one
        # recorded set, so it calibrates on the training windows; docs/eval.md does it on another
        # seed).
        with self.assertRaises(grpc.RpcError) as e:
            c.calibrate("bogus_policy", dataset_path=self.dataset)
        self.assertEqual(e.exception.code(), grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("'bogus_policy'", e.exception.details())
        with self.assertRaises(grpc.RpcError) as e:
            c.calibrate("calibrated_product", dataset_path=self.dataset, options={"tau": 1.5})
        self.assertEqual(e.exception.code(), grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("options.tau = 1.5. Violated constraint: tau <= 1", e.exception.details())
        with self.assertRaises(ConfigError):
            c.calibrate("calibrated_product", dataset_path=self.dataset, options={"taux": 1})
        done = c.calibrate("calibrated_product", dataset_path=self.dataset)
        self.assertGreater(done.windows, 0)
        self.assertTrue(done.fusion.startswith("calibrated_product: calibrated on"))
        self.assertEqual(c.stats().fusion.policy, "calibrated_product")
        self.assertEqual(list(c.stats().fusion.monitors), ["centroid"])
        self.assertEqual(c.recognize("approach", self.examples[0].samples).fused.rule,
                         "calibrated_product")
        self.assertTrue(c.calibrate("product").fusion.startswith("product"))
        self.assertEqual(c.recognize("approach", self.examples[0].samples).fused.rule, "product")

        # The example script streams the dataset file and prints one line per verdict.
        env = dict(os.environ)
        out = subprocess.run([sys.executable, os.path.join(os.path.dirname(__file__), "..",
                                                           "examples", "stream_dataset.py"),
                              "--server", self.server.address, "--dataset", self.dataset,
                              "--batch", "10", "--continuous"], capture_output=True, text=True,
                             env=env,
                             timeout=60)
        self.assertEqual(out.returncode, 0, out.stderr)
        lines = [l for l in out.stdout.splitlines() if l.startswith("verdict")]
        self.assertGreater(len(lines), 10)
        self.assertIn("verdicts", out.stderr)


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--server", required=True)
    ap.add_argument("--plugin-dir", required=True)
    ap.add_argument("--data", required=True)
    ARGS, rest = ap.parse_known_args()
    unittest.main(argv=[sys.argv[0]] + rest, verbosity=2)
