"""Run `python -m MODULE ARGS...` and SIGKILL it inside its N-th atomic rename, after the
temporary file or folder exists and before it is renamed into place: a crash placed inside a
write deterministically, not by timing.

    python tests/kill_inside_write.py N MOD1,MOD2 -m MODULE ARGS...

MOD1,MOD2: the modules whose `os.replace` is counted (e.g. rom.artifacts,training.registry)."""
import importlib
import os
import runpy
import signal
import sys

n, modules = int(sys.argv[1]), sys.argv[2].split(",")
assert sys.argv[3] == "-m"
target, args = sys.argv[4], sys.argv[5:]
calls = [0]


class _OsCountingReplace:
    def __getattr__(self, name):
        return getattr(os, name)

    def replace(self, src, dst):
        calls[0] += 1
        if calls[0] == n:
            os.kill(os.getpid(), signal.SIGKILL)
        return os.replace(src, dst)


for m in modules:
    importlib.import_module(m).os = _OsCountingReplace()
sys.argv = [target, *args]
runpy.run_module(target, run_name="__main__", alter_sys=True)
