"""Names of object pairs on ``/contacts``: ``"a|b"``, the same contact as ``"b|a"``.

The contact monitor publishes one ``JointState`` entry per pair, named ``a|b``; the
supervisor looks the pairs up without caring for their order. Object names therefore never
contain the separator (nor ``/``: they are topic names too).
"""

from __future__ import annotations

PAIR_SEPARATOR = '|'


def pair_name(a: str, b: str) -> str:
    """``a|b``: the name of the pair on ``/contacts``."""
    return f'{a}{PAIR_SEPARATOR}{b}'


def pair_key(a: str, b: str) -> frozenset[str]:
    """Order-free key of an object pair: ``a|b`` and ``b|a`` are the same contact."""
    return frozenset((a, b))


def split_pair(name: str) -> tuple[str, str] | None:
    """``"finger1|bolt"`` -> ``("finger1", "bolt")``; None unless two different names."""
    parts = name.split(PAIR_SEPARATOR)
    if len(parts) != 2 or not parts[0] or not parts[1] or parts[0] == parts[1]:
        return None
    return parts[0], parts[1]


def valid_object_name(name: str) -> bool:
    """Whether ``name`` can name an object: non-empty, without ``/`` or the separator."""
    return bool(name) and '/' not in name and PAIR_SEPARATOR not in name
