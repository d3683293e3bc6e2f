"""Bulk data cards read from their text, for cards pyNastran 1.3.4 does not parse.

:func:`take_cards` removes the named cards (with their continuations) from a deck's text
and returns their fields, so that pyNastran reads the rest. Small field (8 columns), large
field (``NAME*``, 16 columns, ``*`` continuations) and free field (commas, ``NAME*,`` for
large) are read; continuation lines begin with ``+``, ``*``, ``,`` or a blank first field;
``$`` comment lines inside a card are skipped; tabs count as 8 columns. Fields come as
stripped strings, the eight data fields of each logical line in turn (a large-field card
gives four per physical line).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

__all__ = ["TextCard", "integer", "real", "take_cards"]


@dataclass
class TextCard:
    """One card read from text: its name, data fields (2-9 of each logical line, in order)
    and the 1-based line number of its first line in the flattened deck."""

    name: str
    fields: list
    line: int

    def get(self, k: int) -> str:
        """Data field k (0 = field 2 of the first line), '' when absent."""
        return self.fields[k] if k < len(self.fields) else ""


def _first_field(line: str) -> str:
    return (line.split(",", 1)[0] if "," in line else line[:8]).strip()


def _data(line: str) -> list[str]:
    line = line.expandtabs(8)
    first = _first_field(line)
    large = first.endswith("*") or first.startswith("*")
    if "," in line:
        items = [s.strip() for s in line.split(",")[1:]]
        width = 4 if large else 8
        items = (items + [""] * width)[:width]
        return items
    if large:
        return [line[8 + 16 * k:24 + 16 * k].strip() for k in range(4)]
    return [line[8 + 8 * k:16 + 8 * k].strip() for k in range(8)]


def _is_continuation(line: str) -> bool:
    if not line.strip() or line.lstrip().startswith("$"):
        return False
    if line[0] in "+*,":
        return True
    return line.expandtabs(8)[:8].strip() == ""


def take_cards(text: str, names) -> tuple[str, list[TextCard]]:
    """(text without the cards ``names``, the cards read). Card names are matched without
    case and without a large-field ``*``."""
    names = {n.upper() for n in names}
    lines = text.splitlines()
    keep, cards = [], []
    i = 0
    while i < len(lines):
        line = lines[i]
        name = "" if line.lstrip().startswith("$") else _first_field(line).rstrip("*").upper()
        if name not in names:
            keep.append(line)
            i += 1
            continue
        card = TextCard(name, _data(line), i + 1)
        i += 1
        while i < len(lines):
            nxt = lines[i]
            if nxt.lstrip().startswith("$"):
                i += 1
                continue
            if not _is_continuation(nxt):
                break
            card.fields += _data(nxt)
            i += 1
        cards.append(card)
    return "\n".join(keep) + "\n", cards


_EXP = re.compile(r"^([+-]?[0-9.]+)([+-][0-9]+)$")


def real(text: str, what: str, default=None):
    """A Nastran real field ('1.5', '1.5e-3', '1.5-3', '.5D+2'); ``default`` when blank."""
    s = text.strip().upper().replace("D", "E")
    if not s:
        return default
    m = _EXP.match(s)
    if m:
        s = f"{m.group(1)}E{m.group(2)}"
    try:
        return float(s)
    except ValueError:
        raise ValueError(f"{what}: {text!r} is not a real number") from None


def integer(text: str, what: str, default=None):
    """An integer field; ``default`` when blank."""
    s = text.strip()
    if not s:
        return default
    try:
        return int(s)
    except ValueError:
        raise ValueError(f"{what}: {text!r} is not an integer") from None
