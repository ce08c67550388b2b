#!/usr/bin/python3
"""ctest fixture python_client_install: `pip install ./clients/python` as a user would, offline.

Makes a fresh venv with Debian's Python (--system-site-packages, so python3-grpcio,
python3-protobuf and python3-grpc-tools are seen), installs the package with
--no-build-isolation --no-index (no network), and checks from outside the checkout that
`import pmon_client` and the generated stubs come from the venv's site-packages.
"""
import argparse
import os
import subprocess
import sys
import tempfile


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--venv", required=True)
    ap.add_argument("--package", required=True, help="clients/python")
    a = ap.parse_args()
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", "--clear", a.venv],
                   check=True)
    py = os.path.join(a.venv, "bin", "python")
    subprocess.run([py, "-m", "pip", "install", "--no-build-isolation", "--no-index",
                    "--disable-pip-version-check", "--quiet", a.package], check=True)
    with tempfile.TemporaryDirectory() as cwd:
        out = subprocess.run(
            [py, "-c", "import pmon_client, health_pb2; from pmon.v1 import monitor_pb2_grpc; "
             "print(pmon_client.__file__); print(monitor_pb2_grpc.__file__); "
             "print(health_pb2.__file__)"],
            cwd=cwd, check=True, capture_output=True, text=True).stdout.split()
    site = os.path.realpath(a.venv)
    for f in out:
        if not os.path.realpath(f).startswith(site + os.sep):
            sys.exit("%s is not inside the venv %s" % (f, site))
    print("installed pmon_client into %s:\n  %s" % (a.venv, "\n  ".join(out)))


if __name__ == "__main__":
    main()
