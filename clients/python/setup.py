"""Build hook of the pmon-client package (metadata in pyproject.toml): the gRPC stubs are generated
from the checkout's protos into the build tree (gen_stubs.py), and the .proto files are shipped as
package data (pmon_client/protos, grpc/health/v1/health.proto included)."""
import os
import sys

from setuptools import setup
from setuptools.command.build_py import build_py

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import gen_stubs  # noqa: E402


class BuildPyWithStubs(build_py):
    def run(self):
        super().run()
        gen_stubs.generate(self.build_lib)
        gen_stubs.copy_protos(os.path.join(self.build_lib, "pmon_client", "protos"))


setup(cmdclass={"build_py": BuildPyWithStubs})
