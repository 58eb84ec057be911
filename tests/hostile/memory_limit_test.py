"""The memory limit of conftest.py is real: a process past it dies."""
import subprocess
import sys

from conftest import MemoryCgroup


def test_a_process_past_the_limit_is_stopped():
    limit = 64 << 20
    cgroup = MemoryCgroup(limit)
    import resource

    def limit_child():
        if cgroup.usable:
            cgroup.add_self()
        else:
            resource.setrlimit(resource.RLIMIT_AS, (limit * 4, limit * 4))

    grab = "b = bytearray(%d); b[::4096] = b'x' * len(b[::4096]); print('survived')" % (limit * 5)
    try:
        proc = subprocess.run([sys.executable, "-c", grab], preexec_fn=limit_child,
                              capture_output=True, text=True, timeout=60)
    finally:
        kills = cgroup.oom_kills() if cgroup.usable else None
        cgroup.remove()
    assert proc.returncode != 0 and "survived" not in proc.stdout, proc
    if cgroup.usable:
        assert kills >= 1, f"cgroup v{cgroup.version}: no oom_kill recorded"
