#!/usr/bin/python3
"""Generates the Python gRPC stubs of pmon's protos: pmon.v1.*_pb2 / *_pb2_grpc (every
proto/pmon/v1/*.proto) and health_pb2 / health_pb2_grpc (grpc.health.v1, generated as top-level
modules so that they do not shadow the grpc package). The one home of the stub list: the CMake
target pmon_python_stubs and `pip install ./clients/python` (setup.py) both call it.

The compiler is Debian's, offline: the grpc_tools module (python3-grpc-tools) when this
interpreter can import it, else protoc (protobuf-compiler) with grpc_python_plugin
(protobuf-compiler-grpc).

  /usr/bin/python3 clients/python/gen_stubs.py --out build/clients/python/gen
"""
import argparse
import glob
import os
import shutil
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", ".."))
PROTO_DIR = os.path.join(REPO, "proto")
# health.proto: beside pmon's protos when installed (share/pmon/proto/grpc/health/v1), else the
# source tree's copy.
HEALTH_DIR = os.path.join(PROTO_DIR, "grpc", "health", "v1")
if not os.path.exists(os.path.join(HEALTH_DIR, "health.proto")):
    HEALTH_DIR = os.path.join(REPO, "services", "monitor", "test", "protos", "grpc", "health", "v1")


def proto_files():
    """(include dir, proto file) pairs, in a stable order."""
    pmon = sorted(glob.glob(os.path.join(PROTO_DIR, "pmon", "v1", "*.proto")))
    if not pmon:
        raise RuntimeError("no protos under %s (run from a pmon checkout)" % PROTO_DIR)
    health = os.path.join(HEALTH_DIR, "health.proto")
    if not os.path.exists(health):
        raise RuntimeError("missing %s" % health)
    return [(PROTO_DIR, p) for p in pmon] + [(HEALTH_DIR, health)]


def _compile(args):
    """Runs protoc with `args`: grpc_tools' in this process, else Debian's binaries."""
    try:
        from grpc_tools import protoc
    except ImportError:
        protoc = None
    if protoc is not None:
        wkt = os.path.join(os.path.dirname(protoc.__file__), "_proto")
        if protoc.main(["protoc", "-I" + wkt] + args) != 0:
            raise RuntimeError("grpc_tools.protoc failed on %s" % " ".join(args))
        return
    binary, plugin = shutil.which("protoc"), shutil.which("grpc_python_plugin")
    if not binary or not plugin:
        raise RuntimeError("neither the grpc_tools module nor protoc + grpc_python_plugin found: "
                           "apt-get install python3-grpc-tools (or protobuf-compiler "
                           "protobuf-compiler-grpc)")
    args = [a.replace("--grpc_python_out=", "--grpc_out=") for a in args]
    subprocess.run([binary, "--plugin=protoc-gen-grpc=" + plugin] + args, check=True)


def generate(out):
    """Writes the stubs under `out` (with the __init__.py files of the pmon.v1 package)."""
    os.makedirs(out, exist_ok=True)
    files = proto_files()
    # The deepest include folder first: installed, health.proto's folder lies inside PROTO_DIR,
    # and protoc names a file after the first include that holds it (health_pb2, top level).
    includes = sorted({d for d, _ in files}, key=len, reverse=True)
    _compile(["-I" + d for d in includes] + ["--python_out=" + out, "--grpc_python_out=" + out] +
             [p for _, p in files])
    for pkg in ("pmon", os.path.join("pmon", "v1")):
        init = os.path.join(out, pkg, "__init__.py")
        if not os.path.exists(init):
            open(init, "w").close()
    return files


def copy_protos(out):
    """Copies the .proto files (health included) under `out`, keeping their import paths."""
    for inc, p in proto_files():
        rel = os.path.relpath(p, inc) if inc == PROTO_DIR else os.path.join(
            "grpc", "health", "v1", os.path.basename(p))
        dst = os.path.join(out, rel)
        os.makedirs(os.path.dirname(dst), exist_ok=True)
        shutil.copyfile(p, dst)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="folder for the generated modules")
    ap.add_argument("--stamp", help="file to touch when done (a build-system output)")
    a = ap.parse_args()
    generate(a.out)
    if a.stamp:
        with open(a.stamp, "w") as f:
            f.write("\n".join(p for _, p in proto_files()) + "\n")


if __name__ == "__main__":
    main()
