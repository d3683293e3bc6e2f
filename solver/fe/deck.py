"""Reading a Nastran deck as SOL 103 reads it: INCLUDEs, ignored cards, case control, PARAMs.

The deck is flattened first (INCLUDE statements replaced by the files they name, resolved
relative to the including file, then to the main file's folder, then to the working
directory; nested to any depth), then parsed by pyNastran with the cards that cannot change
a normal-modes solution switched off, so that a load, a thermal material or an optimisation
card never blocks reading, whatever it refers to. Those cards are counted and reported once
(:attr:`Deck.ignored`). Any other card that the assembly does not support is an error naming
it: it might change K, M or B.

References are checked before pyNastran's cross-referencing so that a property pointing at a
missing material, an element on a missing grid or a grid in an undefined coordinate system
is a one-line :class:`DeckError` naming the card and id.

Case control as Nastran reads it: the first subcase (lowest id, inheriting the global
level) selects SPC, MPC, METHOD and the DMIG matrices K2GG/M2GG/B2GG; EIGRL (V1, V2, ND)
or EIGR (F1, F2, ND) of that METHOD gives the default band. An SPC or MPC set the case
control does not select is not applied (listed as ignored); a bulk-only file, which has no
case control to select with, gets its only set. PARAMs honoured: WTMASS, COUPMASS (mass
lumped unless COUPMASS > 0, as Nastran), AUTOSPC (SOL 103 default YES), GRDPNT, CK2/CM2/CB2;
the others are listed as ignored.

CWELD and PWELD (:data:`TEXT_CARDS`), which pyNastran 1.3.4 does not parse, are taken out
of the text before pyNastran reads it (:func:`solver.fe.cardtext.take_cards`: small, large
and free field with continuations) and kept in :attr:`Deck.welds` for
:mod:`solver.fe.weld`.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from .cardtext import take_cards
from .nsm import nsm_set_ids

__all__ = [
    "IGNORED_CARDS", "HONOURED_PARAMS", "TEXT_CARDS", "DeckError", "Deck", "CaseControl", "EigenRequest",
    "DeckParams", "deck_from_model", "expand_includes", "read_deck", "ignored_summary",
]


class DeckError(ValueError):
    """A deck that cannot be read as a normal-modes model; the message is one line naming
    the card, entity id or file. The original exception, if any, is kept as ``__cause__``."""


# Cards that cannot change K, M or B of a real-eigenvalue (SOL 103) solution, by kind.
_IGNORED_BY_KIND = {
    "loads": """FORCE FORCE1 FORCE2 MOMENT MOMENT1 MOMENT2 LOAD PLOAD PLOAD1 PLOAD2 PLOAD4
        PLOADX1 GRAV ACCEL ACCEL1 RFORCE RFORCE1 SLOAD SPCD DEFORM LSEQ DLOAD RLOAD1 RLOAD2
        TLOAD1 TLOAD2 DAREA DELAY DPHASE ACSRCE RANDPS FREQ FREQ1 FREQ2 FREQ3 FREQ4 FREQ5
        TSTEP TSTEPNL NLPARM NLPCI EIGC EIGB TABDMP1 TABRND1""",
    "temperatures": "TEMP TEMPD TEMPP1 TEMPRB TEMPAX",
    "thermal": """MAT4 MAT5 MATT4 MATT5 CONV CONVM PCONV PCONVM CHBDYE CHBDYG CHBDYP PHBDY
        QBDY1 QBDY2 QBDY3 QHBDY QVOL QVECT RADBC RADM RADCAV VIEW VIEW3D""",
    "material tables": "MATT1 MATT2 MATT8 MATT9 MATS1 TABLES1 TABLEST",
    "output": "PLOTEL MONPNT1 MONPNT2 MONPNT3",
    "optimisation": """DESVAR DVPREL1 DVPREL2 DVMREL1 DVMREL2 DVCREL1 DVCREL2 DVGRID DRESP1
        DRESP2 DRESP3 DCONSTR DCONADD DOPTPRM DLINK DEQATN DTABLE DSCREEN""",
    "tables": "TABLED1 TABLED2 TABLED3 TABLED4 TABLEM1 TABLEM2 TABLEM3 TABLEM4",
    "sets": "USET USET1 SET1 SET2 SET3 SESET SEQSET SEQSET1 SEQGP",
    "rigid-body checks": "SUPORT SUPORT1",
}
IGNORED_CARDS = frozenset(c for v in _IGNORED_BY_KIND.values() for c in v.split())
# read for the default band, then counted as used
_EIGEN_CARDS = frozenset(["EIGRL", "EIGR"])
HONOURED_PARAMS = frozenset(["WTMASS", "COUPMASS", "AUTOSPC", "GRDPNT", "CK2", "CM2", "CB2"])
#: cards read from the deck's text, not by pyNastran (1.3.4 does not parse them)
TEXT_CARDS = ("CWELD", "PWELD")

_INCLUDE = re.compile(r"^\s*INCLUDE\s+(?!=)(.*)$", re.IGNORECASE)
_DECKLIKE = re.compile(r"^\s*(BEGIN\s+BULK|GRID\*?[\s,]+\d)", re.IGNORECASE | re.MULTILINE)


@dataclass
class EigenRequest:
    """The METHOD of the first subcase: band ``v1_hz``..``v2_hz`` (None = open) and the
    number of roots ``nd`` (None = all in the band)."""

    sid: int
    card: str
    v1_hz: float | None = None
    v2_hz: float | None = None
    nd: int | None = None


@dataclass
class CaseControl:
    """Selections of the first subcase (global level inherited). ``present``: the deck has
    an executive/case control section (a bulk-only file has not): then an SPC or MPC set
    that the case control does not select is not applied, as in Nastran."""

    subcase: int = 0
    present: bool = False
    spc: int | None = None
    mpc: int | None = None
    method: int | None = None
    nsm: int | None = None
    k2gg: list = field(default_factory=list)    # [(scale, DMIG name), ...]
    m2gg: list = field(default_factory=list)
    b2gg: list = field(default_factory=list)


@dataclass
class DeckParams:
    """PARAMs that change what is computed or reported."""

    wtmass: float = 1.0
    coupmass: int | None = None
    autospc: bool = True
    grdpnt: int = -1          # -1 no weight summary, 0 basic origin, > 0 grid id
    ck2: float = 1.0          # scale of the K2GG, M2GG, B2GG matrices
    cm2: float = 1.0
    cb2: float = 1.0


@dataclass
class Deck:
    """A read deck: the cross-referenced pyNastran ``BDF`` and what SOL 103 takes from it."""

    model: object
    path: Path
    files: list
    cards: dict
    ignored: dict
    params: DeckParams
    case: CaseControl
    eigen: EigenRequest | None
    welds: list = field(default_factory=list)   # CWELD/PWELD read from the text (cardtext)


# ---------------------------------------------------------------------------- INCLUDE
def _read_text(path: Path) -> str:
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise DeckError(f"cannot read {str(path)!r}: {exc.strerror}") from exc
    if b"\x00" in data[:65536]:
        raise DeckError(f"{str(path)!r} is not a Nastran deck (binary content; an OP2 goes to "
                        "`fe import-op2`)")
    return data.decode("latin-1")


def _include_name(first: str, lines, i):
    """File name of an INCLUDE whose text after the keyword is ``first`` (quoted names may
    continue over the next lines). Returns (name, index of the last line used)."""
    rest = first.strip()
    if not rest.startswith("'"):
        return rest.split()[0] if rest else "", i
    buf = rest[1:]
    while "'" not in buf:
        i += 1
        if i >= len(lines):
            break
        buf += lines[i].strip()
    return buf.split("'", 1)[0].strip(), i


def _resolve(name: str, here: Path, root: Path) -> Path | None:
    p = Path(os.path.expandvars(os.path.expanduser(name)))
    if p.is_absolute():
        return p if p.is_file() else None
    for base in (here, root, Path.cwd()):
        if (base / p).is_file():
            return base / p
    return None


def expand_includes(path: str | os.PathLike) -> tuple[str, list[Path]]:
    """Text of the deck with every INCLUDE replaced by its file (nested), and the files read.

    Raises
    ------
    DeckError
        A missing or unreadable file (naming the INCLUDE, its file and line), a cycle.
    """
    path = Path(path)
    if not path.is_file():
        raise DeckError(f"BDF file {str(path)!r} not found")
    root = path.resolve().parent
    files: list[Path] = []

    def expand(p: Path, stack: tuple) -> list[str]:
        files.append(p)
        lines = _read_text(p).splitlines()
        out, i = [], 0
        while i < len(lines):
            m = _INCLUDE.match(lines[i])
            if m is None:
                out.append(lines[i])
                i += 1
                continue
            line_no = i + 1
            name, i = _include_name(m.group(1), lines, i)
            i += 1
            target = _resolve(name, p.resolve().parent, root) if name else None
            if target is None:
                raise DeckError(f"INCLUDE {name!r} ({p.name} line {line_no}): file not found")
            key = target.resolve()
            if key in stack:
                raise DeckError(f"INCLUDE {name!r} ({p.name} line {line_no}) includes itself")
            out += expand(target, stack + (key,))
        return out

    text = "\n".join(expand(path, (path.resolve(),))) + "\n"
    return text, files


# ---------------------------------------------------------------------------- reading
def _quiet_log():
    from cpylog import SimpleLogger

    return SimpleLogger(level="critical", log_func=lambda *a, **k: None)


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip() or type(exc).__name__
    return text.splitlines()[0][:200]


def _parse(text: str, path: Path):
    from pyNastran.bdf.bdf import BDF

    bulk = re.search(r"^\s*BEGIN\s+BULK.*$", text, re.IGNORECASE | re.MULTILINE)
    punch = bulk is None
    if bulk is not None and re.search(r"^\s*CEND\b", text[:bulk.start()],
                                      re.IGNORECASE | re.MULTILINE) is None:
        text, punch = text[bulk.end():], True   # BEGIN BULK without executive/case control
    model = BDF(debug=None, log=_quiet_log())
    model.disable_cards(sorted(IGNORED_CARDS))
    crash = Path.cwd() / "pyNastran_crash.bdf"   # pyNastran writes it on some errors
    had_crash = crash.exists()
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # pyNastran prints some problems
            model.read_bdf(io.StringIO(text), validate=False, xref=False, punch=punch,
                           read_includes=False)
    except Exception as exc:  # pyNastran raises many kinds, with multi-line messages
        raise DeckError(f"{path.name}: {_first_line(exc)}") from exc
    finally:
        if not had_crash and crash.exists():
            crash.unlink()
    return model


def read_deck(path: str | os.PathLike, supported=None) -> Deck:
    """Read and cross-reference a deck; classify its cards.

    Parameters
    ----------
    path : the main deck file (executive + case control + bulk, or bulk data only).
    supported : card names the assembly handles (default
        :data:`solver.fe.assemble.SUPPORTED_CARDS`). Cards neither supported nor in
        :data:`IGNORED_CARDS` raise a DeckError listing each with its count.
    """
    path = Path(path)
    text, files = expand_includes(path)
    if _DECKLIKE.search(text) is None:
        raise DeckError(f"{str(path)!r} is not a Nastran deck: no BEGIN BULK and no GRID card")
    text, welds = take_cards(text, TEXT_CARDS)   # cards pyNastran 1.3.4 cannot parse
    model = _parse(text, path)
    return deck_from_model(model, supported, path=path, files=files, xref=True, text_cards=welds)


def deck_from_model(model, supported=None, path=None, files=(), xref: bool = False,
                    text_cards=()) -> Deck:
    """Classify the cards of a pyNastran ``BDF`` already read (see :func:`read_deck`);
    ``xref`` cross-references it after the reference checks; ``text_cards`` the
    :data:`TEXT_CARDS` read from the deck's text (:func:`solver.fe.cardtext.take_cards`)."""
    if supported is None:
        # lazy: solver.fe.assemble imports this module (an import cycle at module level)
        from .assemble import SUPPORTED_CARDS as supported
    path = Path(path) if path is not None else Path("<model>")
    counts = Counter({k: int(v) for k, v in model.card_count.items() if v})
    counts.pop("ENDDATA", None)
    bad_text = sorted(set(counts) & set(TEXT_CARDS))
    if bad_text:
        raise DeckError(f"{bad_text[0]}: pyNastran does not read this card; give the deck's "
                        "file (its text is read directly)")
    counts.update(c.name for c in text_cards)
    if not counts:
        raise DeckError(f"{str(path)!r} is not a Nastran deck: no bulk data cards")
    ignored = {k: v for k, v in counts.items() if k in IGNORED_CARDS}
    bad = {k: v for k, v in counts.items()
           if k not in IGNORED_CARDS and k not in supported and k not in _EIGEN_CARDS}
    if bad:
        listing = ", ".join(f"{k} ({v})" for k, v in sorted(bad.items()))
        raise DeckError(f"unsupported bulk data cards (they may change K, M or B): {listing}")
    params = _params(model, ignored)
    if xref:
        _check_references(model)
        try:
            model.cross_reference()
        except Exception as exc:
            raise DeckError(f"cross-reference failed: {_first_line(exc)}") from exc
    case = _case_control(model)
    eigen = _eigen_request(model, case)
    if case.present:   # sets the case control does not select are not applied (Nastran)
        for what, sel, sets in (("SPC", case.spc, set(model.spcs) | set(model.spcadds)),
                                ("MPC", case.mpc, set(model.mpcs) | set(model.mpcadds))):
            if sel is None:
                for sid in sorted(sets):
                    ignored[f"{what} set {sid} (not selected by {what} = in the case "
                            "control)"] = what.lower()
    selected = {n for _, n in case.k2gg + case.m2gg + case.b2gg}
    missing = sorted(selected - set(model.dmig))
    if missing:
        raise DeckError(f"case control selects DMIG {missing[0]}, which the deck does not "
                        "define")
    for name in sorted(set(model.dmig) - selected):
        ignored[f"DMIG {name} (not selected by K2GG/M2GG/B2GG)"] = "dmig"
    used_nsm = set()
    if case.nsm is not None:
        try:
            used_nsm = set(nsm_set_ids(model, case.nsm)) | {case.nsm}
        except ValueError as exc:
            raise DeckError(str(exc)) from exc
    for sid in sorted((set(model.nsms) | set(model.nsmadds)) - used_nsm):
        ignored[f"NSM set {sid} (not selected by NSM = in the case control)"] = "nsm"
    return Deck(model=model, path=path, files=list(files), cards=dict(sorted(counts.items())),
                ignored=dict(sorted(ignored.items())), params=params, case=case, eigen=eigen,
                welds=list(text_cards))


def ignored_summary(deck: Deck) -> str | None:
    """One line "ignored (no effect on normal modes): FORCE (12), MAT4 (3), PARAM POST"
    or None when nothing was ignored."""
    if not deck.ignored:
        return None
    items = [f"{k} ({v})" if isinstance(v, int) else k for k, v in deck.ignored.items()]
    return "ignored (no effect on normal modes): " + ", ".join(items)


# ---------------------------------------------------------------------------- PARAM
def _yes(value) -> bool:
    return str(value).strip().upper() not in ("NO", "0", "N", "FALSE")


def _params(model, ignored: dict) -> DeckParams:
    out = DeckParams()
    for name, p in model.params.items():
        vals = list(p.values)
        v = vals[0] if vals else None
        if name == "WTMASS":
            out.wtmass = float(v)
            if not out.wtmass > 0:
                raise DeckError(f"PARAM WTMASS {v}: must be > 0")
        elif name == "COUPMASS":
            out.coupmass = int(v)
        elif name == "AUTOSPC":
            out.autospc = _yes(v)
        elif name == "GRDPNT":
            out.grdpnt = int(v)
        elif name in ("CK2", "CM2", "CB2"):
            setattr(out, name.lower(), float(v))
        else:
            ignored[f"PARAM {name}"] = "param"
    return out


# ---------------------------------------------------------------------------- references
def _ids(obj, *names):
    out = []
    for n in names:
        v = getattr(obj, n, None)
        if isinstance(v, (list, tuple)):
            out += [x for x in v if isinstance(x, int) and x > 0]
        elif isinstance(v, int) and v > 0:
            out.append(v)
    return out


_NO_PROPERTY = frozenset(["CONROD", "CELAS2", "CELAS4", "CDAMP2", "CDAMP4", "CMASS2", "CMASS4",
                          "CONM1", "CONM2"])


def _check_references(model) -> None:
    """One-line errors for dangling references, before pyNastran's cross-referencing."""
    coords, nodes, spoints = model.coords, model.nodes, set(model.spoints)
    points = set(nodes) | spoints | set(getattr(model, "epoints", {}))
    for nid, g in nodes.items():
        for what in ("cp", "cd"):
            cid = getattr(g, what) or 0
            if cid > 0 and cid not in coords:
                raise DeckError(f"GRID {nid}: {what.upper()} {cid} is not a defined coordinate "
                                "system")
    for cid, c in coords.items():
        rid = getattr(c, "rid", 0) or 0
        if rid > 0 and rid not in coords:
            raise DeckError(f"{c.type} {cid}: RID {rid} is not a defined coordinate system")
        for gname in ("g1", "g2", "g3"):
            g = getattr(c, gname, None)
            if isinstance(g, int) and g > 0 and g not in nodes:
                raise DeckError(f"{c.type} {cid}: grid {g} is not defined")
    mats = set(model.materials) | set(getattr(model, "creep_materials", {}))
    for pid, p in model.properties.items():
        names = ("mid", "mid1", "mid2", "mid3", "mid4", "mids")
        for mid in _ids(p, *names):
            if mid not in mats:
                tm = " (only a thermal material has this id)" if mid in model.thermal_materials \
                    else ""
                raise DeckError(f"{p.type} {pid}: material {mid} is not defined{tm}")
    for group in (model.elements, model.masses):
        for eid, e in group.items():
            pid = getattr(e, "pid", None)
            pmass = getattr(model, "properties_mass", {})
            if isinstance(pid, int) and pid > 0 and e.type not in _NO_PROPERTY and \
                    pid not in model.properties and pid not in pmass:
                raise DeckError(f"{e.type} {eid}: property {pid} is not defined")
            if e.type == "CONROD":
                for mid in _ids(e, "mid"):
                    if mid not in mats:
                        raise DeckError(f"CONROD {eid}: material {mid} is not defined")
            for g in _node_ids(e):
                if g not in points:
                    raise DeckError(f"{e.type} {eid}: grid {g} is not defined")
            cid = getattr(e, "cid", None)
            if isinstance(cid, int) and cid > 0 and cid not in coords:
                raise DeckError(f"{e.type} {eid}: CID {cid} is not a defined coordinate system")
    for eid, e in model.rigid_elements.items():
        for g in _node_ids(e):
            if g not in points:
                raise DeckError(f"{e.type} {eid}: grid {g} is not defined")
    for sid, cards in model.spcs.items():
        for c in cards:
            for g in getattr(c, "node_ids", None) or getattr(c, "nodes", []) or []:
                if isinstance(g, int) and g not in points:
                    raise DeckError(f"{c.type} {sid}: grid {g} is not defined")


def _node_ids(e) -> list[int]:
    try:
        ids = e.node_ids
    except Exception:  # some cards only know their ids after cross-referencing
        ids = getattr(e, "nodes", [])
    out = []
    for g in ids or []:
        if isinstance(g, (list, tuple)):
            out += [x for x in g if isinstance(x, int) and x > 0]
        elif isinstance(g, int) and g > 0:
            out.append(g)
    return out


# ---------------------------------------------------------------------------- case control
def _case_control(model) -> CaseControl:
    cc = getattr(model, "case_control_deck", None)
    out = CaseControl()
    exe = [str(x).strip().upper() for x in getattr(model, "executive_control_lines", [])]
    out.present = any(x.startswith("SOL") and x != "SOL NONE" for x in exe) or \
        bool(getattr(cc, "lines", None))
    if cc is None:
        return out
    ids = sorted(k for k in cc.subcases if k > 0)
    sid = ids[0] if ids else 0
    sc = cc.subcases[sid]
    out.subcase = sid

    def get(name):
        if name not in sc.params:
            return None
        return sc.get_parameter(name)[0]

    for name in ("SPC", "MPC", "METHOD", "NSM"):
        v = get(name)
        if v is not None:
            try:
                setattr(out, name.lower(), int(v))
            except (TypeError, ValueError) as exc:
                raise DeckError(f"case control {name} = {v!r}: an integer set id is "
                                "needed") from exc
    for name in ("K2GG", "M2GG", "B2GG"):
        v = get(name)
        if v is not None:
            setattr(out, name.lower(), [_scaled_name(s, name) for s in str(v).split(",")
                                        if s.strip()])
    return out


def _scaled_name(text: str, what: str) -> tuple[float, str]:
    """``"1.264*MAAX"`` -> (1.264, "MAAX"); ``"KAAX"`` -> (1.0, "KAAX")."""
    text = text.strip()
    if "*" not in text:
        return 1.0, text.upper()
    a, b = (t.strip() for t in text.split("*", 1))
    try:
        return float(a), b.upper()
    except ValueError as exc:
        raise DeckError(f"case control {what}: cannot read the scale factor in {text!r}") \
            from exc


def _eigen_request(model, case: CaseControl) -> EigenRequest | None:
    methods = model.methods
    if case.method is None:
        if len(methods) == 1:  # a bulk-only deck with one EIGRL: use it as Nastran users do
            case.method = next(iter(methods))
        else:
            return None
    if case.method not in methods:
        raise DeckError(f"case control METHOD = {case.method}: no EIGRL or EIGR {case.method}")
    m = methods[case.method]
    if m.type == "EIGRL":
        return EigenRequest(case.method, "EIGRL", _opt(m.v1), _opt(m.v2),
                            None if m.nd in (None, 0) else int(m.nd))
    # EIGR: F1, F2 in Hz; ND the number of roots
    return EigenRequest(case.method, "EIGR", _opt(m.f1), _opt(m.f2),
                        None if m.nd in (None, 0) else int(m.nd))


def _opt(x):
    return None if x is None else float(x)
