"""
MCAP records, written and read here: chunked, with CRCs, readable after a crash.

The format is https://mcap.dev/spec (magic, records of opcode u8 + length u64 +
content, little endian). `McapWriter` writes every channel as a record of its own as
soon as it is added, and messages in chunks with the CRC-32 of their bytes; a chunk is
written (and the file flushed to the OS) when it is `chunk_bytes` big or `flush()` is
called (writer.BagWriter does at least every flush_s seconds), so a SIGKILL loses at
most the chunk being filled; `opened` tells when its first message came. `close()` adds the summary
(schemas, channels, chunk indexes, statistics) and the footer.

`scan` reads a file record by record without needing its summary: a file whose end
is missing (a killed writer) is read up to its last complete chunk, and what was lost
is reported in the `Scan`. A chunk whose bytes do not match its CRC is never read
silently: `scan` raises McapDamage naming the chunk and its topics, or (repair=True)
skips it and counts its messages as lost.
"""

from dataclasses import dataclass, field
import struct
import time
import zlib

MAGIC = b'\x89MCAP0\r\n'
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE = 0x01, 0x02, 0x03, 0x04, 0x05
OP_CHUNK, OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_STATISTICS = 0x06, 0x07, 0x08, 0x0B
OP_METADATA, OP_METADATA_INDEX, OP_SUMMARY_OFFSET, OP_DATA_END = 0x0C, 0x0D, 0x0E, 0x0F

_REC = struct.Struct('<BQ')
_U16, _U32, _U64 = struct.Struct('<H'), struct.Struct('<I'), struct.Struct('<Q')
_MSG = struct.Struct('<HIQQ')  # channel id, sequence, log time, publish time
_CHUNK_HEAD = struct.Struct('<QQQI')  # start, end, uncompressed size, uncompressed crc
_MAX_RECORD = 1 << 31  # [bytes] a longer record is a corrupted length


class McapDamage(Exception):
    """A part of the file is damaged in a way that must not be read past silently."""


def _string(s: str) -> bytes:
    b = s.encode('utf-8')
    return _U32.pack(len(b)) + b


def _map(d: dict) -> bytes:
    body = b''.join(_string(k) + _string(v) for k, v in d.items())
    return _U32.pack(len(body)) + body


def _record(op: int, content: bytes) -> bytes:
    return _REC.pack(op, len(content)) + content


class McapWriter:
    """Write an MCAP file: chunked, CRC-checked, flushed at least every flush_s seconds."""

    def __init__(self, path, profile: str = 'ros2', library: str = 'auv_docking',
                 chunk_bytes: int = 1 << 20):
        """Create path (it must not exist) and write the header."""
        self.f = open(path, 'xb')
        self.chunk_bytes = chunk_bytes
        self.pos = 0
        self.crc = 0
        self.schemas, self.channels = [], []  # record bytes, for the summary
        self.chunk_indexes = []
        self.counts = {}  # channel id -> messages
        self.t_min = self.t_max = None
        self._new_chunk()
        self._put(MAGIC + _record(OP_HEADER, _string(profile) + _string(library)))
        self.f.flush()
        self.closed = False

    def _put(self, b: bytes):
        self.f.write(b)
        self.crc = zlib.crc32(b, self.crc)
        self.pos += len(b)

    def _new_chunk(self):
        self.buf = bytearray()
        self.index = {}  # channel id -> [(log time, offset in chunk)]
        self.c_min = self.c_max = None
        self.opened = None  # monotonic time of the chunk's first message

    def add_schema(self, name: str, encoding: str, data: str) -> int:
        """Write a schema record now; return its id."""
        sid = len(self.schemas) + 1
        b = data.encode('utf-8')
        rec = _record(OP_SCHEMA, _U16.pack(sid) + _string(name) + _string(encoding)
                      + _U32.pack(len(b)) + b)
        self.schemas.append(rec)
        self._put(rec)
        self.f.flush()
        return sid

    def add_channel(self, topic: str, schema_id: int, encoding: str = 'cdr',
                    metadata=None) -> int:
        """Write a channel record now; return its id."""
        cid = len(self.channels) + 1
        rec = _record(OP_CHANNEL, _U16.pack(cid) + _U16.pack(schema_id) + _string(topic)
                      + _string(encoding) + _map(metadata or {}))
        self.channels.append(rec)
        self.counts[cid] = 0
        self._put(rec)
        self.f.flush()
        return cid

    def write(self, channel_id: int, log_time: int, data, publish_time=None):
        """Add one message to the open chunk (written out when full or old)."""
        buf = self.buf
        if self.opened is None:
            self.opened = time.monotonic()
            self.c_min = self.c_max = log_time
        elif log_time < self.c_min:
            self.c_min = log_time
        elif log_time > self.c_max:
            self.c_max = log_time
        self.index.setdefault(channel_id, []).append((log_time, len(buf)))
        seq = self.counts[channel_id]
        buf += _REC.pack(OP_MESSAGE, _MSG.size + len(data))
        buf += _MSG.pack(channel_id, seq & 0xFFFFFFFF, log_time,
                         log_time if publish_time is None else publish_time)
        buf += data
        self.counts[channel_id] = seq + 1
        if len(buf) >= self.chunk_bytes:
            self.flush()

    def flush(self):
        """Write the open chunk (if any) with its message indexes; flush the file."""
        if self.opened is None:
            return
        raw = bytes(self.buf)
        start = self.pos
        chunk = (_CHUNK_HEAD.pack(self.c_min, self.c_max, len(raw), zlib.crc32(raw))
                 + _string('') + _U64.pack(len(raw)) + raw)
        out = [_record(OP_CHUNK, chunk)]
        offsets, p = {}, start + len(out[0])
        for cid, rows in self.index.items():
            body = b''.join(_U64.pack(t) + _U64.pack(o) for t, o in rows)
            rec = _record(OP_MESSAGE_INDEX, _U16.pack(cid) + _U32.pack(len(body)) + body)
            offsets[cid] = p
            p += len(rec)
            out.append(rec)
        blob = b''.join(out)
        self._put(blob)
        self.f.flush()
        idx_body = b''.join(_U16.pack(c) + _U64.pack(o) for c, o in offsets.items())
        self.chunk_indexes.append(_record(OP_CHUNK_INDEX, _U64.pack(self.c_min)
                                          + _U64.pack(self.c_max) + _U64.pack(start)
                                          + _U64.pack(len(out[0])) + _U32.pack(len(idx_body))
                                          + idx_body + _U64.pack(p - start - len(out[0]))
                                          + _string('') + _U64.pack(len(raw))
                                          + _U64.pack(len(raw))))
        self.t_min = self.c_min if self.t_min is None else min(self.t_min, self.c_min)
        self.t_max = self.c_max if self.t_max is None else max(self.t_max, self.c_max)
        self._new_chunk()

    def close(self, metadata=None):
        """Write the last chunk, the data end, the summary and the footer; close the file."""
        if self.closed:
            return
        self.closed = True
        self.flush()
        for name, values in (metadata or {}).items():
            self._put(_record(OP_METADATA, _string(name) + _map(values)))
        self._put(_record(OP_DATA_END, _U32.pack(self.crc)))
        summary_start = self.pos
        summary = bytearray()
        groups = []
        for op, recs in ((OP_SCHEMA, self.schemas), (OP_CHANNEL, self.channels),
                         (OP_CHUNK_INDEX, self.chunk_indexes)):
            if recs:
                groups.append((op, summary_start + len(summary), sum(map(len, recs))))
                summary += b''.join(recs)
        counts = b''.join(_U16.pack(c) + _U64.pack(n) for c, n in sorted(self.counts.items()))
        stats = _record(OP_STATISTICS, _U64.pack(sum(self.counts.values()))
                        + _U16.pack(len(self.schemas)) + _U32.pack(len(self.channels))
                        + _U32.pack(0) + _U32.pack(len(metadata or {}))
                        + _U32.pack(len(self.chunk_indexes)) + _U64.pack(self.t_min or 0)
                        + _U64.pack(self.t_max or 0) + _U32.pack(len(counts)) + counts)
        groups.append((OP_STATISTICS, summary_start + len(summary), len(stats)))
        summary += stats
        offset_start = summary_start + len(summary)
        for op, start, length in groups:
            summary += _record(OP_SUMMARY_OFFSET, bytes([op]) + _U64.pack(start)
                               + _U64.pack(length))
        footer_head = _REC.pack(OP_FOOTER, 20) + _U64.pack(summary_start) \
            + _U64.pack(offset_start)
        crc = zlib.crc32(footer_head, zlib.crc32(summary))
        self._put(bytes(summary) + footer_head + _U32.pack(crc) + MAGIC)
        self.f.close()


@dataclass
class Channel:
    """One channel of a scanned file."""

    id: int  # noqa: A003 - the mcap spec's name
    topic: str
    schema: str  # the message type name
    encoding: str
    metadata: dict
    schema_id: int = 0


@dataclass
class Scan:
    """What scanning a file found besides its messages (filled in while iterating)."""

    size: int = 0
    channels: dict = field(default_factory=dict)  # id -> Channel
    schemas: dict = field(default_factory=dict)  # id -> (name, encoding, data)
    complete: bool = False  # footer and end magic found: the writer closed the file
    stats: dict = None  # channel id -> message count from the summary, if any
    metadata: dict = field(default_factory=dict)  # name -> {key: value}
    end: int = 0  # [bytes] end of the last complete record read
    problem: str = ''  # what stopped the scan before the end (truncation, garbage)
    lost: dict = field(default_factory=dict)  # channel id -> messages skipped (repair)
    bad_chunks: list = field(default_factory=list)  # one line per chunk skipped
    last_time: int = None  # [ns] log time of the last message read
    bad_records: list = field(default_factory=list)  # one line per damaged non-chunk record
    unverified: int = 0  # messages read that no chunk CRC covers


def _read_string(b, p):
    n = _U32.unpack_from(b, p)[0]
    return bytes(b[p + 4:p + 4 + n]).decode('utf-8'), p + 4 + n


def _read_map(b, p):
    n = _U32.unpack_from(b, p)[0]
    end, out, p = p + 4 + n, {}, p + 4
    while p < end:
        k, p = _read_string(b, p)
        v, p = _read_string(b, p)
        out[k] = v
    return out, end


def _decompress(compression: str, data, size: int):
    if compression == '':
        return data
    if compression == 'zstd':
        try:
            from compression import zstd
        except ImportError:
            from backports import zstd
        return zstd.decompress(bytes(data))
    if compression == 'lz4':
        import lz4.frame
        return lz4.frame.decompress(bytes(data))
    raise McapDamage(f'unsupported chunk compression {compression!r}')


def _chunk_messages(data, want=None):
    """
    Yield (channel id, log time, payload, offset) of the message records in chunk data.

    want: channel ids to yield (None: all); the others are stepped over.
    """
    p, n = 0, len(data)
    unpack_rec, unpack_msg, unpack_cid = _REC.unpack_from, _MSG.unpack_from, _U16.unpack_from
    while p < n:
        if n - p < 9:
            raise McapDamage(f'a record header is cut at byte {p} of the chunk')
        op, length = unpack_rec(data, p)
        q = p + 9 + length
        if q > n:
            raise McapDamage(f'a record runs past the end of the chunk at byte {p}')
        if op == OP_MESSAGE:
            if want is not None and unpack_cid(data, p + 9)[0] not in want:
                p = q
                continue
            cid, _, t, _ = unpack_msg(data, p + 9)
            yield cid, t, data[p + 31:q], p
        elif op in (OP_SCHEMA, OP_CHANNEL):
            yield op, None, data[p + 9:q], p
        p = q


class _Reader:
    """Sequential reads from a file: the offset and the CRC-32 of everything read."""

    def __init__(self, f):
        self.f, self.pos, self.crc = f, 0, 0

    def read(self, n: int) -> bytes:
        b = self.f.read(n)
        self.pos += len(b)
        self.crc = zlib.crc32(b, self.crc)
        return b


class Batch:
    """The messages of one channel in one chunk, all of one size (scan with batch=)."""

    __slots__ = ('times', 'payloads')

    def __init__(self, times, payloads):
        """Hold times: (n,) int64 log times [ns]; payloads: (n, size) uint8, the CDR bytes."""
        self.times, self.payloads = times, payloads

    def __len__(self):
        """Return the number of messages."""
        return len(self.times)


def _gather(buf, at, n: int):
    """Return the n bytes at each offset of at, as an (len(at), n) uint8 array."""
    import numpy as np
    return buf[at[:, None] + np.arange(n)]


def _indexed_chunk(data, index_bodies, want, batch):
    """
    Return the rows of a chunk from its message indexes, or None to walk it record by record.

    Only when the indexes tile the chunk exactly with message records (every byte, in
    offset order, each record's opcode, channel and log time as indexed): then nothing
    else is in the chunk, and this is what the walk would find. Channels in batch come
    as one row (cid, None, Batch, offset) when all their records have one size.
    """
    import numpy as np
    if not index_bodies:
        return None
    cids, times, offs = [], [], []
    for body in index_bodies:
        cid = _U16.unpack_from(body, 0)[0]
        n = _U32.unpack_from(body, 2)[0]
        if n % 16 or 6 + n > len(body):
            return None
        pairs = np.frombuffer(body, dtype='<u8', count=n // 8, offset=6).reshape(-1, 2)
        cids.append(np.full(len(pairs), cid, dtype=np.int64))
        times.append(pairs[:, 0].astype(np.int64))
        offs.append(pairs[:, 1].astype(np.int64))
    cid, t, o = (np.concatenate(x) for x in (cids, times, offs))
    buf = np.frombuffer(data, dtype=np.uint8)
    size = len(buf)
    if not len(o):
        return None
    order = np.argsort(o, kind='stable')
    cid, t, o = cid[order], t[order], o[order]
    if o[0] != 0 or o[-1] + 31 > size or (np.diff(o) < 31).any():
        return None
    length = _gather(buf, o + 1, 8).copy().view('<u8').ravel().astype(np.int64)
    end = o + 9 + length
    if end[-1] != size or (end[:-1] != o[1:]).any() or (buf[o] != OP_MESSAGE).any() \
            or (length < 22).any():
        return None
    if (_gather(buf, o + 9, 2).copy().view('<u2').ravel() != cid).any() or \
            (_gather(buf, o + 15, 8).copy().view('<u8').ravel().astype(np.int64) != t).any():
        return None
    rows = []
    singles = np.ones(len(o), dtype=bool)
    for c in np.unique(cid).tolist():
        if (want is not None and c not in want) or c not in batch:
            continue
        sel = np.flatnonzero(cid == c)
        n_bytes = length[sel]
        if (n_bytes != n_bytes[0]).any():
            continue  # of several sizes: one message at a time
        rows.append((c, None, Batch(t[sel], _gather(buf, o[sel] + 31, int(n_bytes[0]) - 22)),
                     int(o[sel[0]])))
        singles[sel] = False
    for i in np.flatnonzero(singles).tolist():
        c = int(cid[i])
        if want is None or c in want:
            rows.append((c, int(t[i]), data[int(o[i]) + 31:int(end[i])], int(o[i])))
    rows.sort(key=lambda row: row[3])
    return rows, int(t[-1])


def scan(f, scan_out: Scan, repair: bool = False, want=None, batch=None):
    """
    Yield (channel id, log time [ns], payload) of every message of an MCAP file, in order.

    f: a binary file at its start. Records are read one at a time (a chunk at most in
    memory). scan_out is filled in as the file is read: channels as they come, and at
    the end whether the file was complete, the summary's statistics and what was lost.
    Raises McapDamage for a chunk whose CRC does not match (naming it and its topics),
    unless repair, and for a file that is not MCAP. want: channel ids of the messages to
    yield (None: all); chunks with a CRC skip the others without slicing them.
    batch: channel ids whose messages may come as (cid, None, Batch): a chunk whose CRC
    matches and whose message indexes tile it is read with numpy, without a walk.
    """
    r = _Reader(f)
    head = r.read(8)
    if head != MAGIC:
        raise McapDamage('not an MCAP file (bad magic)' if len(head) == 8 else
                         'not an MCAP file (shorter than its magic)')
    n_chunk = 0
    here = f.tell()
    f.seek(0, 2)
    closed = f.tell() >= 16 and (f.seek(-8, 2) or True) and f.read(8) == MAGIC
    f.seek(here)
    pending = None
    while True:
        if pending is not None:
            rec, pending = pending, None
        else:
            rec = _next_record(r, scan_out)
        if rec is None:
            break
        op, body, start, crc_before = rec
        if op == OP_MESSAGE:
            cid, _, t, _ = _MSG.unpack_from(body, 0)
            scan_out.last_time = t
            scan_out.unverified += 1
            yield cid, t, body[22:]
        elif op == OP_CHUNK:
            n_chunk += 1
            bodies = None
            if batch:  # the message indexes that follow, for the numpy path
                bodies = []
                while True:
                    pending = _next_record(r, scan_out)
                    if pending is None or pending[0] != OP_MESSAGE_INDEX:
                        break
                    bodies.append(pending[1])
                    pending = None
                fast = _fast_chunk(body, bodies, want, batch)
                if fast is not None:
                    rows, scan_out.last_time = fast
                    for cid, t, payload, _ in rows:
                        yield cid, t, payload
                    continue
            rows, crc, what = _chunk(body, start, n_chunk, scan_out, repair, want)
            index = set()
            if bodies is not None:
                for b in bodies:
                    index |= _message_index(b)
            elif isinstance(rows, dict) or not crc:  # the message indexes that follow
                while True:
                    pending = _next_record(r, scan_out)
                    if pending is None or pending[0] != OP_MESSAGE_INDEX:
                        break
                    index |= _message_index(pending[1])
                    pending = None
            if isinstance(rows, dict):  # damaged: counted from its index if it has one
                counts = rows
                if index:
                    counts = {}
                    for c, _, _ in index:
                        counts[c] = counts.get(c, 0) + 1
                _bad_chunk(what, [(c, 0, None, 0) for c, k in counts.items()
                                  for _ in range(k)], scan_out, repair)
                continue
            if not crc:  # no CRC: its message indexes must agree with its records
                scan_out.unverified += len(rows)
                cut = pending is None and scan_out.problem  # killed while writing the index
                if index and not cut and index != {(c, t, o) for c, t, _, o in rows}:
                    bad = [row for row in rows if (row[0], row[1], row[3]) not in index]
                    _bad_chunk(what + ' does not match its message index', bad or rows,
                               scan_out, repair)
                    rows = [row for row in rows if (row[0], row[1], row[3]) in index]
            if rows:
                scan_out.last_time = rows[-1][1]
            for cid, t, payload, _ in rows:
                yield cid, t, payload
        elif op == OP_SCHEMA:
            _schema(body, scan_out)
        elif op == OP_CHANNEL:
            _channel(body, scan_out)
        elif op == OP_STATISTICS:
            _statistics(body, scan_out)
        elif op == OP_METADATA:
            _metadata(body, start, scan_out)
        elif op == OP_DATA_END:
            _data_end(body, crc_before, start, scan_out, repair)
        elif op == OP_FOOTER:
            tail = r.read(8)
            scan_out.complete = tail == MAGIC
            if not scan_out.complete:
                scan_out.problem = 'the footer is not followed by the end magic'
            break
        elif op == 0:
            scan_out.problem = f'garbage at byte {start} (opcode 0)'
            break
    scan_out.size = r.pos
    if scan_out.problem and closed and not repair:
        raise McapDamage(f'the file is complete but corrupted: {scan_out.problem}')


def _next_record(r, scan_out):
    """Return (opcode, content, start, CRC of the bytes before it), or None (problem noted)."""
    start, crc = r.pos, r.crc
    h = r.read(9)
    if len(h) == 0:
        scan_out.problem = scan_out.problem or 'the file ends without its footer'
        return None
    if len(h) < 9:
        scan_out.problem = f'the file ends inside a record at byte {start}'
        return None
    op, length = _REC.unpack(h)
    if length > _MAX_RECORD:
        scan_out.problem = f'a record at byte {start} has an impossible length'
        return None
    body = r.read(length)
    if len(body) < length:
        scan_out.problem = (f'the file ends inside a record at byte {start} '
                            f'({length - len(body)} bytes missing)')
        return None
    scan_out.end = r.pos
    return op, body, start, crc


def _message_index(body) -> set:
    cid = _U16.unpack_from(body, 0)[0]
    n = _U32.unpack_from(body, 2)[0]
    return {(cid, t, o) for t, o in struct.iter_unpack('<QQ', body[6:6 + n])}


def _bad_chunk(what, rows, scan_out, repair):
    counts = {}
    for cid, t, _, _ in rows:
        if t is not None:
            counts[cid] = counts.get(cid, 0) + 1
    topics = sorted({scan_out.channels[c].topic for c in counts if c in scan_out.channels})
    what = what.replace('TOPICS', ', '.join(topics) or 'unknown')
    if not repair:
        raise McapDamage(what)
    for c, k in counts.items():
        scan_out.lost[c] = scan_out.lost.get(c, 0) + k
    scan_out.bad_chunks.append(f'{what}: {sum(counts.values())} messages dropped')
    return []


def _chunk(body, start, n_chunk, scan_out, repair, want=None):
    """Return (rows, crc, description) of a chunk; a damaged chunk raises or is dropped."""
    t0, t1, size, crc = _CHUNK_HEAD.unpack_from(body, 0)
    compression, p = _read_string(body, _CHUNK_HEAD.size)
    clen = _U64.unpack_from(body, p)[0]
    data = memoryview(body)[p + 8:p + 8 + clen]
    try:
        data = _decompress(compression, data, size)
        bad = crc != 0 and zlib.crc32(data) != crc
    except Exception as e:  # noqa: B902 - a damaged compressed stream raises anything
        if isinstance(e, McapDamage) and 'unsupported' in str(e):
            raise
        bad = True
    if not bad:
        try:
            # without a CRC every record is needed, to check them against the index
            rows = list(_chunk_messages(data, want if crc else None))
        except McapDamage:
            if crc != 0:
                raise
            bad = True  # no CRC to tell, but its records do not parse
    what = (f'chunk {n_chunk} at byte {start} (log time {t0 * 1e-9:.3f}-{t1 * 1e-9:.3f} s, '
            'topics TOPICS)')
    if bad:
        return _lenient_counts(data), crc, f'{what} fails its CRC' if crc else \
            f'{what} is corrupted'
    for cid, t, payload, _ in rows:
        if t is None:  # a writer may put schemas and channels inside its chunks
            (_schema if cid == OP_SCHEMA else _channel)(payload, scan_out)
    return [row for row in rows if row[1] is not None], crc, what


def _fast_chunk(body, index_bodies, want, batch):
    """Return (rows, last log time) of an uncompressed chunk whose CRC matches, by its index."""
    t0, t1, size, crc = _CHUNK_HEAD.unpack_from(body, 0)
    compression, p = _read_string(body, _CHUNK_HEAD.size)
    clen = _U64.unpack_from(body, p)[0]
    if compression != '' or crc == 0 or clen != size:
        return None
    data = memoryview(body)[p + 8:p + 8 + clen]
    if len(data) != clen or zlib.crc32(data) != crc:
        return None  # the walk reports it
    return _indexed_chunk(data, index_bodies, want, batch)


def _lenient_counts(data) -> dict:
    """Return {channel id: messages} of chunk bytes as far as they parse (damaged chunks)."""
    out, p, n = {}, 0, len(data) if data is not None else 0
    try:
        while p + 9 <= n:
            op, length = _REC.unpack_from(data, p)
            if p + 9 + length > n:
                break
            if op == OP_MESSAGE:
                cid = _U16.unpack_from(data, p + 9)[0]
                out[cid] = out.get(cid, 0) + 1
            p += 9 + length
    except (struct.error, TypeError):
        pass
    return out


def _schema(body, scan_out):
    sid = _U16.unpack_from(body, 0)[0]
    name, p = _read_string(body, 2)
    enc, p = _read_string(body, p)
    n = _U32.unpack_from(body, p)[0]
    scan_out.schemas[sid] = (name, enc, bytes(body[p + 4:p + 4 + n]).decode('utf-8', 'replace'))


def _channel(body, scan_out):
    cid, sid = struct.unpack_from('<HH', body, 0)
    topic, p = _read_string(body, 4)
    enc, p = _read_string(body, p)
    meta = _read_map(body, p)[0]
    schema = scan_out.schemas.get(sid, ('', '', ''))[0]
    scan_out.channels.setdefault(cid, Channel(cid, topic, schema, enc, meta, sid))


def _metadata(body, start, scan_out):
    try:
        name, p = _read_string(body, 0)
        scan_out.metadata[name] = _read_map(body, p)[0]
    except (UnicodeDecodeError, struct.error, IndexError):
        scan_out.bad_records.append(f'the metadata record at byte {start} is corrupted '
                                    '(not UTF-8 strings): left out')


def _data_end(body, crc_before, start, scan_out, repair):
    """
    Check the data section's CRC (0: the writer computed none).

    A mismatch is an error when messages were read that no chunk CRC vouches for;
    otherwise the damage is outside the messages, and only noted.
    """
    if len(body) < 4:
        return
    want = _U32.unpack_from(body, 0)[0]
    if want and want != crc_before:
        what = (f'the data section fails its CRC (DataEnd at byte {start}): ' + (
            f'{scan_out.unverified} messages no chunk CRC covers may be damaged'
            if scan_out.unverified else 'a record outside the messages (schema, channel, '
            'index, metadata) is damaged, every message passed its chunk CRC'))
        if scan_out.unverified and not repair:
            raise McapDamage(what)
        scan_out.bad_records.append(what)


def _statistics(body, scan_out):
    p = 8 + 2 + 4 + 4 + 4 + 4 + 8 + 8
    n = _U32.unpack_from(body, p)[0]
    stats, p, end = {}, p + 4, p + 4 + n
    while p < end:
        cid, count = struct.unpack_from('<HQ', body, p)
        stats[cid] = count
        p += 10
    scan_out.stats = stats
