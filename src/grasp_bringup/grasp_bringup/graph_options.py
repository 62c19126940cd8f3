"""The choices of a graph, one table for both ways of starting it (no ROS here).

``demo`` turns each choice into an option (``--record-raw``, ``--compression lz4`` ...) and
``launch/demo.launch.py`` into a launch argument (``record_raw:=true``, ``compression:=lz4``
...), with the same default. The table exists because the two drifted apart: the launch file
started the recorder without ``--compression`` (zstd, bag_record's default then) while the
demo passed lz4, and the launched graph dropped 6 to 52 frames a run where the demo's
dropped none.
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping
from dataclasses import dataclass

from grasp_bags.writer import COMPRESSIONS, RECORDING_COMPRESSION

TRUE_WORDS = ('1', 'true', 'yes', 'on')
FALSE_WORDS = ('0', 'false', 'no', 'off', '')


class OptionError(ValueError):
    """A choice with a value the graph cannot take (one clear message)."""


@dataclass(frozen=True)
class Choice:
    """One choice: the launch argument ``name``, the demo option ``--name`` (``_`` → ``-``)."""

    name: str
    default: str  # as text, the way a launch argument carries it
    description: str
    values: tuple[str, ...] = ()  # the allowed values; () = a number or a flag
    flag: bool = False  # yes/no: ``--name`` for the demo, ``name:=true`` for launch

    @property
    def option(self) -> str:
        return '--' + self.name.replace('_', '-')


CHOICES: tuple[Choice, ...] = (
    Choice('compression', RECORDING_COMPRESSION,
           "the bag's MCAP chunk compression: lz4 takes less of the recorder's CPU than zstd "
           '(18-19 against 22-25 per cent of a core with the JPEG camera, 32 against 42 '
           'with raw frames) for a somewhat larger bag',
           COMPRESSIONS),
    Choice('recorder_nice', '0',
           'run bag_record this much nicer (lower CPU priority, 0-19) than the loop'),
    Choice('recorder_priority', '0',
           "bag_record's SCHED_FIFO priority (1-99; 0: normal scheduling, recorder_nice "
           'applies): for a graph whose loop runs real-time (realtime_priority), give the '
           'recorder one below it: a normal-priority recorder starved by other work made the '
           'real-time camera wait on it (20 of 30 frames a second)'),
    Choice('realtime', 'false',
           "run every process of the graph under SCHED_FIFO: camera 15, vision and control "
           '20, driver 30, the recorder 5 (unless recorder_priority is set); fastest under '
           'load, but give it to all or none: a real-time process waiting on a starved '
           'normal one stalls', flag=True),
    Choice('record_raw', 'false',
           "record the camera's raw frames (/camera/image_raw, 900 KB each) instead of its "
           'JPEG stream (/camera/image_raw/compressed, about 25 KB)', flag=True),
    Choice('look', 'flat',
           "how the simulated camera draws the world: flat colours (the paper's idealised "
           'scene, the tracker given colour ranges) or realistic (textures, light, shadows, '
           'clutter, a real sensor; the tracker given outlines and its histogram model)',
           ('flat', 'realistic')),
    Choice('vision', 'one_process',
           'one_process: the tracker measures the contacts and hands each frame to the '
           'supervisor by a call, both in one process (vision_control, the fewest hops); '
           "separate: snake_tracker, contact_monitor and supervisor, the paper's node graph, "
           'each its own process',
           ('one_process', 'separate')),
    Choice('record_debug_image', 'false',
           'also publish and record /snakes/debug_image live (costs the loop frames on a '
           'small machine; the report draws the same picture from the bag)', flag=True),
)


@dataclass(frozen=True)
class GraphOptions:
    """The choices, parsed: what :func:`grasp_bringup.plan.build_plan` takes."""

    compression: str
    recorder_nice: int
    recorder_priority: int
    realtime: bool
    record_raw: bool
    look: str
    vision: str
    record_debug_image: bool


def _flag(choice: Choice, text: str) -> bool:
    word = text.strip().lower()
    if word in TRUE_WORDS:
        return True
    if word in FALSE_WORDS:
        return False
    raise OptionError(f'{choice.name}: {text!r} is not true or false')


def _whole_number(choice: Choice, text: str, low: int, high: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise OptionError(f'{choice.name}: {text!r} is not a whole number') from None
    if not low <= value <= high:
        raise OptionError(f'{choice.name}: {value} is outside {low}-{high}')
    return value


def parse_options(values: Mapping[str, str] | None = None) -> GraphOptions:
    """The options of ``values`` (text by choice name; a missing one takes its default)."""
    values = values or {}
    unknown = set(values) - {c.name for c in CHOICES}
    if unknown:
        raise OptionError(f'unknown choice {", ".join(sorted(unknown))}: the choices are '
                          f'{", ".join(c.name for c in CHOICES)}')
    parsed: dict[str, object] = {}
    for choice in CHOICES:
        text = str(values.get(choice.name, choice.default))
        if choice.flag:
            parsed[choice.name] = _flag(choice, text)
        elif choice.values:
            if text not in choice.values:
                raise OptionError(f'{choice.name}: {text!r} is not one of '
                                  f'{", ".join(choice.values)}')
            parsed[choice.name] = text
        elif choice.name == 'recorder_priority':
            parsed[choice.name] = _whole_number(choice, text, 0, 99)
        else:
            parsed[choice.name] = _whole_number(choice, text, 0, 19)
    return GraphOptions(**parsed)  # type: ignore[arg-type]


DEFAULTS = parse_options()


def add_arguments(parser: argparse.ArgumentParser,
                  extra_values: Mapping[str, tuple[str, ...]] | None = None) -> None:
    """The choices as the demo's options, with the defaults of the table; ``extra_values``
    are values the demo takes beyond the table's (``--look both``: each look in turn)."""
    extra_values = extra_values or {}
    for choice in CHOICES:
        if choice.flag:
            if _flag(choice, choice.default):
                raise OptionError(f'{choice.name}: a flag that is on by default cannot be an '
                                  'option that turns it on')
            parser.add_argument(choice.option, dest=choice.name, action='store_true',
                                help=choice.description)
        else:
            values = (*choice.values, *extra_values.get(choice.name, ())) or None
            parser.add_argument(choice.option, dest=choice.name, default=choice.default,
                                choices=values,
                                help=f'{choice.description} (default {choice.default})')


def from_arguments(args: argparse.Namespace,
                   overrides: Mapping[str, str] | None = None) -> GraphOptions:
    """The options the demo's command line chose (``overrides`` replace some of them)."""
    values = {c.name: str(getattr(args, c.name)) for c in CHOICES}
    values.update(overrides or {})
    return parse_options(values)
