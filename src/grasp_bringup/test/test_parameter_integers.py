"""Every float parameter of every node takes an integer, as a user types it (issue 15).

``ros2 param set /driver max_pressure_pa 200000`` sends a ``SetParameters`` request whose
value is a PARAMETER_INTEGER; ``ros2 param load`` sends ``SetParametersAtomically``; ``-p
name:=2`` and a YAML ``name: 2`` give integer overrides at start-up. Each node is started as
``ros2 run`` starts it (the installed executable) and every float parameter of its
ParameterSpec table is checked through the parameter services exactly so; a parameter
whose range holds no integer (``heartbeat_period``: 0.01 to 0.4 s) cannot be typed as one
and is left out. A node without float parameters is skipped (the contact monitor today).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
import math
import time
from typing import Any

import pytest
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters, SetParametersAtomically
import yaml

from fma_gripper_driver.driver_node import PARAMETERS as DRIVER
from fma_sim_camera.camera_node import PARAMETERS as CAMERA
from grasp_runtime.parameter_spec import ParameterSpec
from grasp_supervisor.parameters import PARAMETERS as SUPERVISOR
from grasp_vision_snakes.contact_monitor_node import PARAMETERS as CONTACT_MONITOR
from grasp_vision_snakes.parameters import NODE_SPECS, SPECS, object_parameter_specs

pytestmark = pytest.mark.integration

BOX = [100, 100, 160, 100, 160, 160, 100, 160]  # the tracker's polygon, typed as integers


@dataclass(frozen=True)
class NodeCase:
    package: str
    executable: str
    specs: tuple[ParameterSpec, ...]
    needs: dict[str, Any] = field(default_factory=dict)  # what it needs to start at all
    polygons: tuple[str, ...] = ()  # dynamically typed float arrays (flat pixel lists)


NODES = {
    'camera': NodeCase('fma_sim_camera', 'camera', CAMERA),
    'driver': NodeCase('fma_gripper_driver', 'driver', DRIVER, {'backend': 'sim'}),
    'snake_tracker': NodeCase('grasp_vision_snakes', 'snake_tracker',
                              (*NODE_SPECS, *SPECS, *object_parameter_specs('box')),
                              {'objects': ['box']}, polygons=('box.polygon',)),
    'contact_monitor': NodeCase('grasp_vision_snakes', 'contact_monitor', CONTACT_MONITOR,
                                {'objects': ['a', 'b']}),
    'supervisor': NodeCase('grasp_supervisor', 'supervisor', SUPERVISOR),
}


def _integers(spec: ParameterSpec, value: float) -> list[int]:
    """Up to two integers a user could type for ``spec``, in range, nearest ``value`` first
    (near the default, so that the other parameters stay consistent with them)."""
    low = -math.inf if spec.low is None else spec.low
    high = math.inf if spec.high is None else spec.high
    near = round(value)
    found: list[int] = []
    for offset in range(100):
        for candidate in (near + offset, near - offset):
            if low <= candidate <= high and candidate not in found:
                found.append(candidate)
    return found[:2]


def _float_cases(specs: Sequence[ParameterSpec]) -> dict[str, tuple[Any, Any]]:
    """Per float parameter: (start-up value, a value for run time, another when the range
    holds one), as integers."""
    cases: dict[str, tuple[Any, Any]] = {}
    for spec in specs:
        if spec.kind == 'float':
            values = _integers(spec, spec.default)
            if values:
                cases[spec.name] = (values[0], values[-1])
        elif spec.kind == 'float_list' and spec.default:
            per_item = [_integers(spec, v) for v in spec.default]
            if all(per_item):
                cases[spec.name] = ([v[0] for v in per_item], [v[-1] for v in per_item])
    return cases


def _integer_value(value: Any) -> ParameterValue:
    if isinstance(value, list):
        return ParameterValue(type=ParameterType.PARAMETER_INTEGER_ARRAY,
                              integer_array_value=value)
    return ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value)


def _as_python(value: ParameterValue) -> tuple[int, Any]:
    by_type = {
        ParameterType.PARAMETER_DOUBLE: value.double_value,
        ParameterType.PARAMETER_INTEGER: value.integer_value,
        ParameterType.PARAMETER_DOUBLE_ARRAY: list(value.double_array_value),
        ParameterType.PARAMETER_INTEGER_ARRAY: list(value.integer_array_value),
    }
    return value.type, by_type.get(value.type)


class ParameterClient:
    """What ``ros2 param get/set/load`` do, with one client per service."""

    def __init__(self, ros_graph, node: str) -> None:
        helper = ros_graph.helper
        self.clients = {
            'get': helper.create_client(GetParameters, f'/{node}/get_parameters'),
            'set': helper.create_client(SetParameters, f'/{node}/set_parameters'),
            'load': helper.create_client(SetParametersAtomically,
                                         f'/{node}/set_parameters_atomically'),
        }
        for name, client in self.clients.items():
            if not client.wait_for_service(timeout_sec=20.0):
                raise TimeoutError(f'/{node}: no {name} parameter service after 20 s')

    def _call(self, kind: str, request: Any) -> Any:
        """The response, the request sent again every 2 s without one, for up to 10 s.

        ``wait_for_service`` is true once this client has matched the service; the node
        may not have matched this client's response reader yet, and Fast DDS then drops
        the response ("failed to send response (timeout)", seen once in CI). Every
        request here is idempotent (a get, or a set of the same value), so resending it
        is safe, as ``ros2 param`` run again would be.
        """
        client = self.clients[kind]
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:
            future = client.call_async(request)
            resend_at = min(deadline, time.monotonic() + 2.0)
            while not future.done() and time.monotonic() < resend_at:
                time.sleep(0.005)
            if future.done():
                return future.result()
            client.remove_pending_request(future)
        raise TimeoutError(f'parameter service {kind} did not answer within 10 s')

    def get(self, names: list[str]) -> dict[str, tuple[int, Any]]:
        response = self._call('get', GetParameters.Request(names=names))
        return {name: _as_python(v) for name, v in zip(names, response.values, strict=True)}

    def set(self, name: str, value: Any) -> str | None:
        """``ros2 param set``: None when accepted, else the reason."""
        request = SetParameters.Request(
            parameters=[ParameterMsg(name=name, value=_integer_value(value))])
        [result] = self._call('set', request).results
        return None if result.successful else result.reason or 'refused'

    def load(self, values: dict[str, Any]) -> str | None:
        """``ros2 param load``: every value in one atomic request."""
        request = SetParametersAtomically.Request(parameters=[
            ParameterMsg(name=n, value=_integer_value(v)) for n, v in values.items()])
        result = self._call('load', request).result
        return None if result.successful else result.reason or 'refused'


def _double(value: Any) -> tuple[int, Any]:
    if isinstance(value, list):
        return ParameterType.PARAMETER_DOUBLE_ARRAY, [float(v) for v in value]
    return ParameterType.PARAMETER_DOUBLE, float(value)


@pytest.mark.parametrize('start_with', ['-p', 'params-file'])
@pytest.mark.parametrize('name', list(NODES))
def test_every_float_parameter_takes_integers(name, start_with, node_processes, ros_graph,
                                              tmp_path):
    case = NODES[name]
    floats = _float_cases(case.specs)
    if not floats and not case.polygons:
        pytest.skip(f'{name} has no float parameters')
    writable = {n: v for n, v in floats.items()
                if not next(s for s in case.specs if s.name == n).read_only}
    start = {**case.needs, **{n: v[0] for n, v in floats.items()},
             **{n: BOX for n in case.polygons}}
    if start_with == '-p':
        process = node_processes.start(case.package, case.executable, parameters=start)
    else:
        params_file = tmp_path / f'{name}.yaml'
        params_file.write_text(yaml.safe_dump({name: {'ros__parameters': start}}))
        process = node_processes.start(case.package, case.executable,
                                       params_files=[params_file])
    client = ParameterClient(ros_graph, name)

    # start-up: every integer override was taken, as a double
    got = client.get([*floats, *case.polygons])
    wrong = {n: got[n] for n, (v, _) in floats.items() if got[n] != _double(v)}
    assert not wrong, f'start-up integers not taken as doubles: {wrong}'
    assert all(got[n][1] == BOX for n in case.polygons), got
    output = process.output()
    assert 'using the default' not in output and 'cannot start' not in output, output

    # run time: each parameter on its own as ros2 param set does, then back as ros2 param
    # load does (one at a time: two fractions that must stay ordered are each changed
    # against the start-up values), then all of them in one atomic request
    problems = {}
    for n, (first, second) in writable.items():
        reason = client.set(n, second)
        if reason is not None or client.get([n])[n] != _double(second):
            problems[n] = reason or f'ros2 param set {second}: {client.get([n])[n]}'
            continue
        reason = client.load({n: first})
        if reason is not None or client.get([n])[n] != _double(first):
            problems[n] = reason or f'ros2 param load {first}: {client.get([n])[n]}'
    assert not problems, f'integers refused or not stored as doubles at run time: {problems}'
    if writable:  # (the contact monitor's one float is read-only)
        reason = client.load({n: v for n, (v, _) in writable.items()})
        assert reason is None, f'ros2 param load of every float as an integer refused: {reason}'
        got = client.get(list(writable))
        assert all(got[n] == _double(v) for n, (v, _) in writable.items()), got

    for polygon in case.polygons:  # a flat pixel list typed as integers, re-initialises
        moved = [v + 10 for v in BOX]
        assert client.set(polygon, moved) is None
        assert client.get([polygon])[polygon][1] == moved
    assert process.running(), process.output()
