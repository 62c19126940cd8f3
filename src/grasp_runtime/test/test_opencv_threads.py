"""limit_opencv_threads: OpenCV on one thread where a process imported it, unless the user chose."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from grasp_runtime import opencv_threads


class FakeCv2:
    def __init__(self) -> None:
        self.calls: list[int] = []

    def setNumThreads(self, count: int) -> None:  # noqa: N802 (OpenCV's name)
        self.calls.append(count)


def test_one_thread_when_opencv_is_there(monkeypatch):
    monkeypatch.delenv(opencv_threads.ENVIRONMENT, raising=False)
    cv2 = FakeCv2()
    assert opencv_threads.limit_opencv_threads(cv2)
    assert cv2.calls == [1]


def test_the_users_variable_decides(monkeypatch):
    monkeypatch.setenv(opencv_threads.ENVIRONMENT, '2')
    cv2 = FakeCv2()
    assert not opencv_threads.limit_opencv_threads(cv2)
    assert cv2.calls == []


def test_a_process_without_opencv_is_left_alone(monkeypatch):
    monkeypatch.delenv(opencv_threads.ENVIRONMENT, raising=False)
    monkeypatch.delitem(sys.modules, 'cv2', raising=False)
    assert not opencv_threads.limit_opencv_threads()
    assert 'cv2' not in sys.modules  # not imported for this


def _run(code: str, **env: str) -> str:
    environment = {k: v for k, v in os.environ.items() if k != opencv_threads.ENVIRONMENT}
    environment.update(env)
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=60, env=environment)
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()


@pytest.mark.skipif(os.cpu_count() == 1, reason='OpenCV has one thread on one core anyway')
def test_with_the_real_opencv_its_pool_is_gone():
    # In processes of their own: the test process's OpenCV stays as it was.
    code = ('import cv2; from grasp_runtime import opencv_threads; '
            'before = cv2.getNumThreads(); '
            'print(before, opencv_threads.limit_opencv_threads(), cv2.getNumThreads())')
    before, applied, after = _run(code).split()
    assert int(before) > 1 and applied == 'True' and after == '1'
    before, applied, after = _run(code, OPENCV_FOR_THREADS_NUM='2').split()
    assert applied == 'False' and before == after == '2'
