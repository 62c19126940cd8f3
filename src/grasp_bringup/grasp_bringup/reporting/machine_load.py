"""The load of the machine a run was measured under (no ROS here).

Frame rate, dropped frames and latency depend on what else the machine does: on the same
2-core machine the latency median was 13 to 20 ms in some demo runs and 21 to 34 ms in four
others while other jobs ran. The demo therefore writes the load average at the start and at
the end of each scenario, and the CPU count, into ``run.json`` beside the bag; the report puts
them beside every figure (``report.md``, ``figures.json``: ``load``).
"""

from __future__ import annotations

from collections.abc import Sequence
import json
import os
from pathlib import Path
from typing import Any

RUN_FILE = 'run.json'  # written by the demo beside the bag


def load_average() -> list[float]:
    """The 1, 5 and 15 minute load averages now (runnable and waiting processes)."""
    return [round(value, 2) for value in os.getloadavg()]


def cpu_count() -> int:
    """The CPUs this process may run on (what the load is to be compared with)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def load_record(start: Sequence[float], end: Sequence[float], cpus: int,
                background: int = 0) -> dict[str, Any]:
    """What run.json and figures.json hold: ``{"start": [1, 5, 15 min], "end": [...],
    "cpus": n, "background_load": k}``, k the busy-loop processes the demo ran beside the
    graph (``--background-load``)."""
    return {'start': [float(v) for v in start], 'end': [float(v) for v in end],
            'cpus': int(cpus), 'background_load': int(background)}


def _valid(load: Any) -> bool:
    return (isinstance(load, dict) and isinstance(load.get('cpus'), int)
            and all(isinstance(load.get(k), list) and len(load[k]) == 3
                    and all(isinstance(v, (int, float)) for v in load[k])
                    for k in ('start', 'end')))


def read_load(bag: Path) -> dict[str, Any] | None:
    """The load of the run whose bag is ``bag`` (the demo's ``run.json`` beside it); None
    for a bag without one (recorded some other way) or with a damaged one."""
    try:
        load = json.loads((Path(bag).parent / RUN_FILE).read_text()).get('load')
    except (OSError, ValueError, AttributeError):
        return None
    if not _valid(load):
        return None
    background = load.get('background_load', 0)
    return load_record(load['start'], load['end'], load['cpus'],
                       background if isinstance(background, int) else 0)


def combine_loads(loads: Sequence[dict[str, Any] | None]) -> dict[str, Any] | None:
    """Several scenarios run one after the other: the first one's start, the last one's
    end, and the peak 1-minute load of any start or end; None if none was recorded."""
    known = [load for load in loads if load is not None]
    if not known:
        return None
    combined = load_record(known[0]['start'], known[-1]['end'],
                           max(load['cpus'] for load in known),
                           max(load.get('background_load', 0) for load in known))
    combined['peak_1min'] = max(v for load in known for v in (load['start'][0],
                                                                load['end'][0]))
    return combined


def describe(load: dict[str, Any] | None) -> str:
    """One sentence for report.md."""
    if load is None:
        return ('machine load: not recorded (no run.json of the demo beside the bag); the '
                'rates and latencies depend on it')
    start, end = ('/'.join(f'{v:.2f}' for v in load[k]) for k in ('start', 'end'))
    busy = load.get('background_load', 0)
    beside = f', with {busy} busy-loop process{"es" if busy > 1 else ""} of the demo\'s ' \
        'beside the graph (--background-load)' if busy else ''
    return (f'machine load (load average over 1/5/15 min): {start} at the start, {end} at the '
            f'end, on {load["cpus"]} CPUs{beside}')


def short(load: dict[str, Any] | None) -> str:
    """The 1-minute load at the start → at the end, for tables and summary lines."""
    if load is None:
        return 'n/a'
    busy = load.get('background_load', 0)
    return f'{load["start"][0]:.2f} → {load["end"][0]:.2f} ({load["cpus"]} CPUs' + \
        (f', {busy} busy)' if busy else ')')
