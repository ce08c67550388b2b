#!/usr/bin/python3
"""ctest: the Python client against a real pmon-monitor with TLS and bearer tokens
(docs/security.md), with a CA, a server certificate and a token file made by the `openssl` CLI
exactly as the docs say: no token is UNAUTHENTICATED, an observe token may read but not train
(PERMISSION_DENIED), an operate token trains, and a client that trusts another CA cannot connect.
"""
import argparse
import hashlib
import os
import secrets
import subprocess
import sys
import tempfile
import unittest

import grpc

from pmon_client import MonitorClient, read_token, secure_channel
from test_client import ServerProcess

ARGS = None


def openssl(*args, cwd):
    subprocess.run(["openssl", *args], cwd=cwd, check=True, capture_output=True, timeout=60)


def make_ca(d, name):
    """ca.key, ca.pem (self-signed, EC P-256) in d."""
    openssl("req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:P-256", "-nodes",
            "-days", "2", "-keyout", "ca.key", "-out", "ca.pem", "-subj", "/CN=" + name, cwd=d)


def make_server_cert(d):
    """server.key, server.pem for localhost / 127.0.0.1, signed by d/ca.pem."""
    openssl("req", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:P-256", "-nodes",
            "-keyout", "server.key", "-out", "server.csr", "-subj", "/CN=pmon", cwd=d)
    with open(os.path.join(d, "server.ext"), "w") as f:
        f.write("subjectAltName=DNS:localhost,IP:127.0.0.1\n"
                "extendedKeyUsage=serverAuth,clientAuth\n")
    openssl("x509", "-req", "-in", "server.csr", "-CA", "ca.pem", "-CAkey", "ca.key",
            "-CAcreateserial", "-days", "2", "-out", "server.pem", "-extfile", "server.ext", cwd=d)


class SecurityTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="pmon_py_tls_")
        d = cls.tmp.name
        make_ca(d, "pmon test CA")
        make_server_cert(d)
        os.makedirs(os.path.join(d, "other"))
        make_ca(os.path.join(d, "other"), "another CA")
        cls.tokens = {role: secrets.token_hex(32) for role in ("observe", "operate")}
        with open(os.path.join(d, "tokens"), "w") as f:
            for role, token in cls.tokens.items():
                f.write("%s %s\n" % (role, hashlib.sha256(token.encode()).hexdigest()))
        with open(os.path.join(d, "operate.token"), "w") as f:
            f.write(cls.tokens["operate"] + "\n")
        cls.dir = d
        cls.server = ServerProcess([
            ARGS.server, "--listen", "127.0.0.1:0", "--plugin-dir", ARGS.plugin_dir,
            "--task", ARGS.task, "--plugin", "hmm", "--data-dir", ARGS.data_dir,
            "--tls-cert", os.path.join(d, "server.pem"), "--tls-key", os.path.join(d, "server.key"),
            "--auth-tokens", os.path.join(d, "tokens")])
        cls.ca = os.path.join(d, "ca.pem")

    @classmethod
    def tearDownClass(cls):
        rc = cls.server.stop()
        cls.tmp.cleanup()
        assert rc == 0, "pmon-monitor exited with %d" % rc

    def client(self, token):
        return MonitorClient(self.server.address, root_ca=self.ca, token=token)

    def test_roles(self):
        with self.assertRaises(grpc.RpcError) as e:
            MonitorClient(self.server.address, root_ca=self.ca).stats()
        self.assertEqual(e.exception.code(), grpc.StatusCode.UNAUTHENTICATED)
        observe = self.client(self.tokens["observe"])
        self.assertIn("hmm", [p.name for p in observe.list_plugins().loaded])
        with self.assertRaises(grpc.RpcError) as e:
            observe.train_from_file("hmm", ARGS.dataset)
        self.assertEqual(e.exception.code(), grpc.StatusCode.PERMISSION_DENIED)
        self.assertIn("needs the operate role", e.exception.details())
        operate = self.client(read_token(os.path.join(self.dir, "operate.token")))
        self.assertTrue(operate.train_from_file("hmm", ARGS.dataset)[-1].done)
        self.assertTrue(observe.serving())
        for c in (observe, operate):
            c.close()

    def test_a_client_that_trusts_another_ca_cannot_connect(self):
        ch = secure_channel(self.server.address, os.path.join(self.dir, "other", "ca.pem"),
                            self.tokens["operate"])
        with self.assertRaises(grpc.FutureTimeoutError):
            grpc.channel_ready_future(ch).result(timeout=3)
        ch.close()
        with self.assertRaises(ValueError):
            MonitorClient(self.server.address, token=self.tokens["operate"])


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--server", required=True)
    ap.add_argument("--plugin-dir", required=True)
    ap.add_argument("--task", required=True)
    ap.add_argument("--data-dir", required=True)
    ap.add_argument("--dataset", required=True, help="a dataset of --task inside --data-dir")
    ARGS, rest = ap.parse_known_args()
    unittest.main(argv=[sys.argv[0]] + rest, verbosity=2)
