"""Which inputs of the frames went quiet: what the failure of a stalled vision names.

A frame needs every required snake (``/snakes/<object>``) and, when pairs are measured, the
``/contacts`` of its stamp. When no frame completes for ``vision_timeout_s``, the camera is
rarely the culprit: a tracker that died silences every snake, a contact monitor that died the
contacts, a lost object one snake. So the node tells an :class:`InputWatch` when each input
delivered a usable message, or one it had to refuse (malformed, oversize, a stamp that does
not advance), and the failure reason says which inputs delivered nothing usable since the
last complete frame. Plain data: times are the supervisor's clock, given by the caller.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass


@dataclass
class _Heard:
    usable: float | None = None  # when the input last delivered a message a frame can use
    refused: float | None = None  # when it last delivered one that was refused
    why: str = ''  # why that one was refused


class InputWatch:
    """When each expected input was last heard, usable or refused."""

    def __init__(self) -> None:
        self._inputs: dict[str, _Heard] = {}

    @property
    def expected(self) -> tuple[str, ...]:
        return tuple(self._inputs)

    def expect(self, names: Iterable[str]) -> None:
        """The inputs a frame needs (topic names), in the order a reason lists them; what was
        heard of inputs still expected is kept."""
        self._inputs = {name: self._inputs.get(name, _Heard()) for name in names}

    def heard(self, name: str, now: float) -> None:
        """``name`` delivered a usable message at ``now`` (a late one counts: it arrives)."""
        if name in self._inputs:
            self._inputs[name].usable = now

    def refused(self, name: str, now: float, why: str) -> None:
        """``name`` delivered a message at ``now`` that could not be used, because ``why``."""
        if name in self._inputs:
            self._inputs[name].refused, self._inputs[name].why = now, why

    def quiet(self, since: float, now: float) -> list[str]:
        """What each input failed to deliver after ``since`` (the last complete frame, or the
        start), one phrase per quiet input; empty when every input is arriving."""
        phrases = []
        for name, heard in self._inputs.items():
            if heard.usable is not None and heard.usable > since:
                continue
            last = heard.usable
            silent = f'for {now - last:.2f} s' if last is not None else \
                'since the supervisor started'
            if heard.refused is not None and heard.refused > since:
                phrases.append(f'no usable {name} {silent} (refused: {heard.why})')
            else:
                phrases.append(f'no {name} {silent}')
        return phrases
