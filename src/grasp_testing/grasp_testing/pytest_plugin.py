"""pytest plugin of the workspace (a ``pytest11`` entry point: loaded automatically).

* At start-up: DDS stays on loopback (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` unless
  set), the Fast DDS shared-memory profile is used unless the user set one, and the session
  reserves its own ``ROS_DOMAIN_ID`` (``GRASP_TEST_DOMAIN_ID`` forces one).
* Fixtures: ``ros_domain_id``, ``ros_graph`` (:class:`RosTestGraph`), ``node_processes``
  (:class:`NodeProcesses`), ``sim_clock`` (:class:`SimClock` on ``ros_graph``). They tear
  down even when the test fails; a failing test that started processes shows their output.
"""

from __future__ import annotations

from collections.abc import Iterator
import contextlib
import os

import pytest

from grasp_common.dds import apply_dds_defaults, reserve_domain_id
from grasp_testing.processes import NodeProcesses

_session_stack = contextlib.ExitStack()
_all_process_sets: list[NodeProcesses] = []
_domain_key = pytest.StashKey[int]()
_failed_key = pytest.StashKey[bool]()


def pytest_configure(config: pytest.Config) -> None:
    apply_dds_defaults(os.environ)
    forced = os.environ.get('GRASP_TEST_DOMAIN_ID')
    if forced:
        domain = int(forced)
    else:
        try:
            domain = _session_stack.enter_context(reserve_domain_id())
        except ImportError:  # domain_coordinator missing: fall back to the pid
            domain = os.getpid() % 100 + 1
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    config.stash[_domain_key] = domain


def pytest_unconfigure(config: pytest.Config) -> None:
    for processes in _all_process_sets:
        processes.stop_all()
    _session_stack.close()


def pytest_report_header(config: pytest.Config) -> str:
    return (
        f'ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID")} '
        f'ROS_AUTOMATIC_DISCOVERY_RANGE={os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE")} '
        f'FASTRTPS_DEFAULT_PROFILES_FILE={os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE")}'
    )


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo):
    report = yield
    if report.failed:
        item.stash[_failed_key] = True
    return report


@pytest.fixture(scope='session')
def ros_domain_id(pytestconfig: pytest.Config) -> int:
    """The ROS domain id reserved for this test session."""
    return pytestconfig.stash[_domain_key]


@pytest.fixture
def ros_graph(ros_domain_id: int):
    """An in-process graph: ``ros_graph.add_node(MyNode, ...)``, ``ros_graph.record(...)``."""
    from grasp_testing.graph import RosTestGraph

    graph = RosTestGraph(domain_id=ros_domain_id)
    try:
        yield graph
    finally:
        graph.close()


@pytest.fixture
def sim_clock(ros_graph):
    """A ``/clock`` for nodes started with ``use_sim_time:=true``: paused at 100 s until the
    test sets its rate; publishing once ``sim_clock.start()`` is called."""
    from grasp_testing.sim_clock import SimClock

    clock = SimClock(ros_graph, start_s=100.0, rate=0.0)
    try:
        yield clock
    finally:
        clock.close()


@pytest.fixture
def node_processes(request: pytest.FixtureRequest, tmp_path) -> Iterator[NodeProcesses]:
    """Start installed executables: ``node_processes.start('pkg', 'exe', parameters={...})``."""
    processes = NodeProcesses(tmp_path)
    _all_process_sets.append(processes)
    try:
        yield processes
    finally:
        processes.stop_all()
        _all_process_sets.remove(processes)
        if request.node.stash.get(_failed_key, False):
            for process in processes.started:
                print(f'--- output of {" ".join(process.command)} ---')
                print(process.output()[-6000:])
