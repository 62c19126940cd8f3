"""keep_freed_memory: glibc's mallopt with the two thresholds, unless the user chose."""

from __future__ import annotations

import subprocess
import sys

from grasp_runtime import allocator


class FakeLibc:
    def __init__(self, answer: int = 1) -> None:
        self.calls: list[tuple[int, int]] = []
        self.answer = answer

    def mallopt(self, option: int, value: int) -> int:
        self.calls.append((option, value))
        return self.answer


def test_both_thresholds_are_set(monkeypatch):
    for name in allocator.ENVIRONMENT:
        monkeypatch.delenv(name, raising=False)
    libc = FakeLibc()
    assert allocator.keep_freed_memory(libc)
    assert libc.calls == [(allocator.M_MMAP_THRESHOLD, 16 * 1024 * 1024),
                          (allocator.M_TRIM_THRESHOLD, 64 * 1024 * 1024)]


def test_the_users_own_settings_are_left_alone(monkeypatch):
    monkeypatch.setenv('MALLOC_TRIM_THRESHOLD_', '1000000')
    libc = FakeLibc()
    assert not allocator.keep_freed_memory(libc) and libc.calls == []


def test_a_refused_setting_is_reported(monkeypatch):
    for name in allocator.ENVIRONMENT:
        monkeypatch.delenv(name, raising=False)
    assert not allocator.keep_freed_memory(FakeLibc(answer=0))


def test_on_this_glibc_the_real_call_succeeds():
    # In a process of its own: the test process's allocator stays as it was.
    done = subprocess.run(
        [sys.executable, '-c', 'from grasp_runtime import allocator; '
         'print(allocator._glibc() is not None, allocator.keep_freed_memory())'],
        capture_output=True, text=True, timeout=60,
        env={k: v for k, v in __import__('os').environ.items()
             if k not in allocator.ENVIRONMENT})
    assert done.returncode == 0, done.stderr
    is_glibc, applied = done.stdout.split()
    assert applied == is_glibc  # glibc: applied; another C library: nothing done
