#!/usr/bin/env python3
"""Point the ROS wheels' exported CMake targets at this interpreter's headers.

The ros-jazzy-* message wheels (std_msgs, builtin_interfaces, ...) were built in
a manylinux container, and their ``share/<pkg>/cmake/*Export.cmake`` files name
that container's include directories::

    /opt/python/cp311-cp311/include/python3.11
    /opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include

CMake refuses imported targets with non-existent include paths, so any
``rosidl_generate_interfaces`` that depends on such a package fails with
``Imported target "std_msgs::std_msgs__rosidl_generator_py" includes
non-existent path``. This script rewrites both paths to the running
interpreter's Python include directory and numpy's include directory.

Run it with the venv's interpreter after every pip install that may add such
files. It is idempotent: already-fixed files are left untouched.
"""

import argparse
import re
import sys
import sysconfig
from pathlib import Path

# Match any manylinux CPython prefix, not just cp311, so that a wheel rebuild
# for another ABI does not silently slip past the fixer.
_PY_INCLUDE = re.compile(r'/opt/python/cp3\d+-cp3\d+t?/include/python3\.\d+t?')
_NUMPY_INCLUDE = re.compile(
    r'/opt/python/cp3\d+-cp3\d+t?/lib/python3\.\d+t?/site-packages/numpy/'
    r'(?:_core|core)/include')


def _targets():
    import numpy  # imported here so --help works without numpy
    py_include = sysconfig.get_paths()['include']
    np_include = numpy.get_include()
    for path in (py_include, np_include):
        if not Path(path, 'Python.h' if path == py_include else 'numpy').exists():
            sys.exit(f'error: {path} lacks headers; install the Python '
                     'development headers (Debian: python3-dev) and numpy')
    return py_include, np_include


def fix(prefix: Path, dry_run: bool = False) -> int:
    """Rewrite the export files under ``prefix``; return how many changed."""
    py_include, np_include = _targets()
    changed = 0
    for export in sorted(prefix.glob('share/*/cmake/*Export.cmake')):
        text = export.read_text()
        # Numpy first: its pattern is longer and does not overlap the other.
        # Lambdas keep backslashes in the replacement literal.
        new = _NUMPY_INCLUDE.sub(lambda _: np_include, text)
        new = _PY_INCLUDE.sub(lambda _: py_include, new)
        if new != text:
            changed += 1
            if not dry_run:
                export.write_text(new)
    return changed


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        '--prefix', type=Path, default=Path(sys.prefix),
        help='install prefix holding share/*/cmake (default: this venv, %(default)s)')
    parser.add_argument('--dry-run', action='store_true',
                        help='only report how many files would change')
    args = parser.parse_args(argv)
    if not args.prefix.is_dir():
        parser.error(f'{args.prefix} is not a directory')
    changed = fix(args.prefix, args.dry_run)
    verb = 'would fix' if args.dry_run else 'fixed'
    print(f'fix_ros_wheel_cmake_exports: {verb} {changed} export file(s) under {args.prefix}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
