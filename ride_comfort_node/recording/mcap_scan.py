"""Tolerant scan of an MCAP file: every readable record, with an account of what was lost.

The scan walks the data section record by record (opcode u8, length u64, body) instead of
trusting the summary, so it reads a file cut by a crash (no summary, last chunk incomplete) and a
damaged one:

- a chunk whose uncompressed CRC does not match is dropped and its messages counted as lost
  (its bytes are unreliable: a flipped byte would give a wrong value or time silently);
- a truncated chunk (the file ends inside it) is decompressed as far as its stream goes and the
  complete records in it are kept (there is no CRC to check them against: said in the report);
- after a record that cannot be parsed (damaged opcode or length), the scan resynchronises on the
  next byte offset where a complete chunk with a valid CRC starts, and reports the skipped bytes.

`scan` returns the schemas, channels, messages and metadata as ``mcap.records`` objects in file
order, and a `ScanReport`. `ride_comfort_node.recording.recover` writes them to a new indexed file.
"""

from __future__ import annotations

import io
import mmap
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from mcap.data_stream import ReadDataStream
from mcap.records import Channel, Message, Metadata, Schema

__all__ = ["MAGIC", "ScanReport", "scan"]

MAGIC = b"\x89MCAP0\r\n"
_OP_CHUNK = 0x06
_OP_DATA_END = 0x0F
_OP_FOOTER = 0x02
# Records the data section may hold besides chunks (header, schema, channel, message,
# attachment, metadata); the rest (indexes, statistics, summary offsets) is summary data that a
# rebuilt file regenerates.
_OP_KEEP = {0x03, 0x04, 0x05, 0x0C}
_KNOWN_OPS = set(range(0x01, 0x10))
_COMPRESSIONS = {"", "zstd", "lz4"}
_PARSERS = {0x03: Schema, 0x04: Channel, 0x05: Message, 0x0C: Metadata}
#: a Message record's fixed fields: channel id, sequence, log time, publish time
_MESSAGE_HEAD = struct.Struct("<HIQQ")


@dataclass
class ScanReport:
    """What a scan read and what it lost.

    Attributes
    ----------
    chunks : complete chunks whose CRC matched (or that carry none).
    chunks_bad_crc : chunks dropped because their CRC did not match.
    messages_lost : messages inside dropped chunks (counted by parsing them anyway).
    truncated_chunk_messages : messages recovered from a chunk cut by the end of the file.
    bytes_skipped : bytes of damaged records jumped over while resynchronising.
    truncated : the file ends before its summary (e.g. a recorder that was killed).
    problems : one line per problem, naming the byte offset.
    """

    chunks: int = 0
    chunks_bad_crc: int = 0
    messages_lost: int = 0
    truncated_chunk_messages: int = 0
    bytes_skipped: int = 0
    truncated: bool = False
    problems: list[str] = field(default_factory=list)


Record = Schema | Channel | Message | Metadata


def _inner_records(data: bytes) -> tuple[list[Record], bool]:
    """The schema, channel, message and metadata records of a (possibly cut) records stream, up
    to the first bad one, and whether the whole stream parsed."""
    out: list[Record] = []
    pos, end = 0, len(data)
    while pos < end:
        if pos + 9 > end:
            return out, False
        op = data[pos]
        (length,) = struct.unpack_from("<Q", data, pos + 1)
        if pos + 9 + length > end:
            return out, False
        cls = _PARSERS.get(op)
        if cls is Message:  # the bulk of a log: its fixed fields unpacked directly
            if length < _MESSAGE_HEAD.size:
                return out, False
            channel, seq, log_time, publish_time = _MESSAGE_HEAD.unpack_from(data, pos + 9)
            out.append(Message(channel_id=channel, log_time=log_time,
                               data=data[pos + 9 + _MESSAGE_HEAD.size:pos + 9 + length],
                               publish_time=publish_time, sequence=seq))
        elif cls is not None:
            stream = ReadDataStream(io.BytesIO(data[pos + 9:pos + 9 + length]))
            try:
                rec = cls.read(stream, length) if cls is Message else cls.read(stream)
            except Exception:  # noqa: BLE001 - a damaged record ends the stream
                return out, False
            if stream.count > length:
                return out, False
            out.append(rec)
        pos += 9 + length
    return out, True


def _decompress(compression: str, data: bytes, partial: bool) -> bytes:
    """Decompress a chunk's records; with ``partial`` return what a cut stream yields."""
    if compression == "":
        return bytes(data)
    if compression == "zstd":
        import zstandard

        # A decompressobj yields what a cut frame holds instead of failing on its end.
        return zstandard.ZstdDecompressor().decompressobj().decompress(bytes(data))
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.LZ4FrameDecompressor().decompress(bytes(data))
    raise ValueError(f"unknown chunk compression {compression!r}")


def _parse_chunk_header(buf, pos: int, end: int):
    """(compression, records_start, records_len, uncompressed_size, crc) of the chunk at `pos`,
    or None when its fixed fields are implausible. ``records_len`` may run past `end`."""
    h = pos + 9
    if h + 32 > end:
        return None
    _start, _end, usize, crc, clen = struct.unpack_from("<QQQII", buf, h)
    if clen > 8:
        return None
    c0 = h + 32
    if c0 + clen + 8 > end:
        return None
    try:
        comp = bytes(buf[c0:c0 + clen]).decode()
    except UnicodeDecodeError:
        return None
    if comp not in _COMPRESSIONS:
        return None
    (rlen,) = struct.unpack_from("<Q", buf, c0 + clen)
    return comp, c0 + clen + 8, rlen, usize, crc


def _chunk_ok(buf, pos: int, end: int, any_opcode: bool = False) -> bool:
    """A complete chunk with a matching CRC starts at `pos` (used to resynchronise); with
    `any_opcode`, whatever the record's opcode byte says (a flipped opcode)."""
    if pos + 9 > end or not (any_opcode or buf[pos] == _OP_CHUNK):
        return False
    (length,) = struct.unpack_from("<Q", buf, pos + 1)
    if pos + 9 + length > end:
        return False
    hdr = _parse_chunk_header(buf, pos, pos + 9 + length)
    if hdr is None or hdr[4] == 0:
        return False
    comp, r0, rlen, usize, crc = hdr
    if r0 + rlen != pos + 9 + length or usize > 1 << 31:
        return False
    try:
        data = _decompress(comp, buf[r0:r0 + rlen], partial=False)
    except Exception:  # noqa: BLE001
        return False
    return len(data) == usize and zlib.crc32(data) == crc


def _resync(buf, pos: int, end: int) -> int:
    """The next offset after `pos` where a valid chunk starts, else `end`."""
    start = pos + 1
    while True:
        k = buf.find(bytes([_OP_CHUNK]), start, end)
        if k < 0:
            return end
        if _chunk_ok(buf, k, end):
            return k
        start = k + 1


def _scan_chunk(buf, pos: int, end: int, report: ScanReport) -> tuple[list[Record], int] | None:
    """Records of the chunk at `pos` and the offset after it; None if its header is unusable."""
    (length,) = struct.unpack_from("<Q", buf, pos + 1)
    cut = pos + 9 + length > end
    stop = end if cut else pos + 9 + length
    hdr = _parse_chunk_header(buf, pos, stop)
    if hdr is None:
        return None
    comp, r0, rlen, usize, crc = hdr
    if not cut and r0 + rlen != stop:
        return None
    cut = cut or r0 + rlen > end
    try:
        data = _decompress(comp, buf[r0:min(r0 + rlen, end)], partial=cut)
    except Exception as exc:  # noqa: BLE001 - damaged compressed stream
        if cut:
            report.problems.append(f"byte {pos}: truncated {comp or 'uncompressed'} chunk not "
                                   f"decodable ({type(exc).__name__}); its messages are lost")
            return [], end
        report.chunks_bad_crc += 1
        report.problems.append(f"byte {pos}: chunk does not decompress "
                               f"({type(exc).__name__}: {exc}); dropped")
        return [], stop
    recs, ok = _inner_records(data)
    if cut:
        n = sum(isinstance(r, Message) for r in recs)
        report.truncated_chunk_messages += n
        report.problems.append(
            f"byte {pos}: file ends inside a chunk; {n} message(s) decoded from its partial "
            f"stream ({len(data)} of {usize} bytes; no CRC to check them against)")
        return recs, end
    if crc != 0 and (len(data) != usize or zlib.crc32(data) != crc):
        n = sum(isinstance(r, Message) for r in recs)
        report.chunks_bad_crc += 1
        report.messages_lost += n
        report.problems.append(f"byte {pos}: chunk CRC mismatch; {n} message(s) dropped")
        return [], stop
    report.chunks += 1
    if not ok:  # only possible without a CRC
        report.problems.append(f"byte {pos}: chunk records do not parse after "
                               f"{sum(isinstance(r, Message) for r in recs)} message(s); rest lost")
    return recs, stop


def scan(path: str | Path, report: ScanReport | None = None) -> Iterator[Record]:
    """Yield the schemas, channels, messages and metadata of an MCAP file in file order.

    Parameters
    ----------
    path : the ``.mcap`` file.
    report : filled with what was read and lost (see `ScanReport`).

    Raises
    ------
    ValueError : the file does not start with the MCAP magic.
    """
    report = report if report is not None else ScanReport()
    with open(path, "rb") as fh:
        size = fh.seek(0, 2)
        if size < len(MAGIC):
            raise ValueError(f"{path}: {size} bytes, not an MCAP file")
        with mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as buf:
            if buf[:len(MAGIC)] != MAGIC:
                raise ValueError(f"{path}: does not start with the MCAP magic")
            yield from _scan(buf, size, report)


def _scan(buf, end: int, report: ScanReport) -> Iterator[Record]:
    pos = len(MAGIC)
    while True:
        if pos + 9 > end:
            report.truncated = True
            if pos < end:
                report.problems.append(f"byte {pos}: file ends inside a record header")
            return
        op = buf[pos]
        (length,) = struct.unpack_from("<Q", buf, pos + 1)
        if op not in _KNOWN_OPS:
            nxt = _resync(buf, pos, end)
            report.bytes_skipped += nxt - pos
            report.problems.append(f"byte {pos}: unknown record opcode 0x{op:02x}; "
                                   f"{nxt - pos} byte(s) skipped to the next valid chunk")
            pos = nxt
            continue
        flipped = op != _OP_CHUNK and _chunk_ok(buf, pos, end, any_opcode=True)
        if not flipped and (op, length) in ((_OP_DATA_END, 4), (_OP_FOOTER, 20)):
            return  # end of the data section
        if flipped:
            report.problems.append(f"byte {pos}: record with opcode 0x{op:02x} is a valid chunk "
                                   "(damaged opcode); read as a chunk")
        if op == _OP_CHUNK or flipped:
            got = _scan_chunk(buf, pos, end, report)
            if got is None:
                nxt = _resync(buf, pos, end)
                report.bytes_skipped += nxt - pos
                report.problems.append(f"byte {pos}: damaged chunk header; {nxt - pos} byte(s) "
                                       "skipped to the next valid chunk")
                pos = nxt
                continue
            yield from got[0]
            if got[1] >= end and pos + 9 + length > end:
                report.truncated = True
                return
            pos = got[1]
            continue
        if pos + 9 + length > end:
            # A record cut by the end of the file, or a damaged length: look for a later chunk.
            nxt = _resync(buf, pos, end)
            if nxt >= end:
                report.truncated = True
                report.problems.append(f"byte {pos}: file ends inside a record")
                return
            report.bytes_skipped += nxt - pos
            report.problems.append(f"byte {pos}: record length past the end of the file; "
                                   f"{nxt - pos} byte(s) skipped to the next valid chunk")
            pos = nxt
            continue
        if op in _OP_KEEP:
            recs, ok = _inner_records(bytes(buf[pos:pos + 9 + length]))
            if not ok:
                report.problems.append(f"byte {pos}: record with opcode 0x{op:02x} does not "
                                       "parse; skipped")
            yield from recs
        pos += 9 + length
