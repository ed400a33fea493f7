#!/usr/bin/env python3
"""Make the colcon-built taem_msgs usable from the venv without sourcing.

``python tools/venv_workspace_hook.py install --workspace DIR`` (run with the
venv's interpreter; ``make build`` does it) copies this file into the venv's
site-packages as ``_taem_workspace_hook.py`` and writes a ``.pth`` file next
to it. At every interpreter start the ``.pth`` then

* adds ``DIR/install/taem_msgs/lib/python3.11/site-packages`` to sys.path,
  so ``from taem_msgs.msg import VehicleState`` imports, and
* calls ``activate()``, which puts ``DIR/install/taem_msgs/lib`` on
  LD_LIBRARY_PATH.

Why LD_LIBRARY_PATH and not only an RPATH: the Python extension finds its
direct libraries through the RPATH that ``make build`` gives taem_msgs, but
the rmw layer loads ``libtaem_msgs__rosidl_typesupport_fastrtps_c.so`` with a
bare-name dlopen() from inside librcutils, and glibc resolves that through
LD_LIBRARY_PATH (fixed at process start), never through our RPATH. The
wheels' own ``ros_wheels_bootstrapper.pth`` already re-executes the
interpreter once with LD_LIBRARY_PATH set for the wheels' libraries, keeping
what is already in the environment; our ``.pth`` sorts before it (``00-``)
and only has to add our directory to os.environ first.

A process can also inherit ``_ROS_WHEELS_BOOTSTRAP_COMPLETE=1`` from a parent
whose LD_LIBRARY_PATH lacks our directory or this venv's libraries (a parent
from another venv or clone, or one that ran before ``make build``). The
bootstrapper would then skip its re-exec and the libraries would not load, so
in that case we drop the inherited flag and let it re-execute, once.
"""

import argparse
import os
import shutil
import sys
import sysconfig
from pathlib import Path

PTH_NAME = '00-taem-workspace.pth'
HOOK_MODULE = '_taem_workspace_hook'
_BOOTSTRAP_DONE = '_ROS_WHEELS_BOOTSTRAP_COMPLETE'
_REEXEC_GUARD = '_TAEM_WORKSPACE_HOOK_REEXEC'


def activate(lib_dirs):
    """Ensure ``lib_dirs`` (those that exist) are on LD_LIBRARY_PATH.

    Called from the .pth at interpreter start; must be quick and silent.
    """
    current = [p for p in os.environ.get('LD_LIBRARY_PATH', '').split(os.pathsep) if p]
    missing = [d for d in lib_dirs if os.path.isdir(d) and d not in current]
    if missing:
        os.environ['LD_LIBRARY_PATH'] = os.pathsep.join(missing + current)
    venv_lib = os.path.join(sys.prefix, 'lib')  # what the bootstrapper adds
    stale = missing or venv_lib not in current
    # The guard holds the venv that already asked for a re-exec, so a broken
    # environment can never make us loop.
    if stale and os.environ.get(_BOOTSTRAP_DONE) and \
            os.environ.get(_REEXEC_GUARD) != sys.prefix:
        os.environ[_REEXEC_GUARD] = sys.prefix
        del os.environ[_BOOTSTRAP_DONE]  # ros_wheels_bootstrapper.pth runs next


def install(workspace: Path) -> Path:
    """Write the hook module and the .pth into this interpreter's site-packages."""
    if sys.prefix == sys.base_prefix:
        sys.exit('error: run this with the venv interpreter (.venv/bin/python)')
    site = Path(sysconfig.get_paths()['purelib'])
    pyver = f'python{sys.version_info.major}.{sys.version_info.minor}'
    prefix = workspace.resolve() / 'install' / 'taem_msgs'
    python_dir = prefix / 'lib' / pyver / 'site-packages'
    lib_dir = prefix / 'lib'

    shutil.copyfile(__file__, site / f'{HOOK_MODULE}.py')
    pth = site / PTH_NAME
    # A .pth runs lines starting with "import" and appends the others to
    # sys.path (only if the directory exists at that moment).
    pth.write_text(
        f'{python_dir}\n'
        f'import {HOOK_MODULE}; {HOOK_MODULE}.activate([{str(lib_dir)!r}])\n')
    return pth


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest='command', required=True)
    inst = sub.add_parser('install', help='install the hook into this venv')
    inst.add_argument('--workspace', type=Path, default=Path.cwd(),
                      help='colcon workspace holding install/ (default: cwd)')
    args = parser.parse_args(argv)
    pth = install(args.workspace)
    print(f'venv_workspace_hook: wrote {pth}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
