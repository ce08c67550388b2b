"""PEP 517 build backend of pmon-client: setuptools' (Debian's python3-setuptools and
python3-wheel), usable offline.

A plain `pip install ./clients/python` builds in an isolated environment and would first download
setuptools and wheel from an index; on a machine without one that fails before anything is built.
So pyproject.toml requires nothing, and this wrapper imports setuptools and wheel from the
interpreter's own system site-packages when the isolated environment hides them. With
--no-build-isolation they are found directly. setup.py then generates the gRPC stubs.
"""
import os
import sys
import sysconfig


def _system_site_dirs():
    base = {"base": sys.base_prefix, "platbase": sys.base_prefix}
    dirs = [sysconfig.get_paths(vars=base)[k] for k in ("purelib", "platlib")]
    # Debian's packages (python3-setuptools, python3-wheel, python3-grpc-tools) live here.
    dirs.append(os.path.join(sys.base_prefix, "lib", "python3", "dist-packages"))
    return [d for d in dict.fromkeys(dirs) if os.path.isdir(d)]


try:
    import setuptools  # noqa: F401
    import wheel  # noqa: F401
except ImportError:
    for d in _system_site_dirs():
        if d not in sys.path:
            sys.path.append(d)

from setuptools import build_meta as _meta  # noqa: E402

build_wheel = _meta.build_wheel
build_sdist = _meta.build_sdist
prepare_metadata_for_build_wheel = _meta.prepare_metadata_for_build_wheel


def get_requires_for_build_wheel(config_settings=None):
    # setuptools < 70.1 asks for "wheel" here, which pip would fetch from an index; it is imported
    # above instead.
    return []


def get_requires_for_build_sdist(config_settings=None):
    return []
