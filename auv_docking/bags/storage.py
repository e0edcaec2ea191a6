"""
rosbag2 bags on disk (mcap or sqlite3): a streaming, damage-aware reader and a writer.

`Bag` opens a bag folder (with or without metadata.yaml) or a bare .mcap/.db3 file and
streams its messages one at a time; nothing is held in memory but the record being
read. Topics are matched to metadata.yaml entries by name and type (never by QoS), so
a bag written by any MCAP writer next to a rosbag2 metadata.yaml reads whole. What a
damaged bag lost is told in `Bag.damage` (one line) once its messages were read:
  - a recording that was not closed (a killed recorder): read up to its last
    complete chunk (mcap) or commit (sqlite3);
  - a chunk whose CRC does not match: BagError naming the chunk and its topics
    (repair=True: the chunk is skipped and its messages counted as lost);
  - fewer messages than the bag's index lists for a topic: BagError.

`BagWriter` writes what `ros2 bag` reads: a folder with metadata.yaml and one .mcap
(chunked, CRC per chunk) or .db3 file. Chunks are written, and sqlite3 transactions
committed, at least every `flush_s` seconds (call `flush_if_due()` from a timer too),
and metadata.yaml is written when the bag opens and whenever a topic is added, marked
as open (custom_data `auv_docking.recording: open`) until `close()` writes the final
one: a bag whose recorder was killed keeps its topics, QoS and custom data.
"""

from dataclasses import dataclass, field
import io
import os
from pathlib import Path
import sqlite3
import time

import yaml

OPEN_KEY = 'auv_docking.recording'  # custom_data key present while a recording is open


class BagError(Exception):
    """A bag cannot be read: missing, empty, truncated, corrupted or of unknown types."""


@dataclass
class Connection:
    """One topic of a bag (one mcap channel or sqlite3 topic row)."""

    id: int  # noqa: A003 - as rosbags' connections
    topic: str
    msgtype: str
    qos: list = field(default_factory=list)  # offered QoS (rosbags Qos records)
    msgcount: int | None = None  # what the bag's index says it holds (None: unknown)

    @property
    def ext(self):
        """Compatibility with rosbags connections: .ext.offered_qos_profiles."""
        return self

    @property
    def offered_qos_profiles(self):
        """Return the offered QoS profiles (rosbags Qos records)."""
        return self.qos


def _parse_qos(v):
    from rosbags.rosbag2.metadata import parse_qos
    try:
        return parse_qos(v) if v else []
    except Exception:  # noqa: B902 - a foreign writer's profile we cannot parse
        return []


def _storage_file(p: Path):
    files = sorted(x for x in p.iterdir() if x.suffix in ('.mcap', '.db3'))
    return files[0] if files else None


class Bag:
    """An opened bag; iterate `messages()`, then read `damage` and `counts`."""

    def __init__(self, path, repair: bool = False):
        """Open path (a bag folder or a bare .mcap/.db3); BagError with a one-line reason."""
        p = Path(path)
        self.path, self.repair = p, repair
        self.meta = {}
        if not p.exists():
            raise BagError(f'{p}: no such bag')
        if p.is_dir():
            f = None
            if (p / 'metadata.yaml').exists():
                try:
                    doc = yaml.safe_load((p / 'metadata.yaml').read_text()) or {}
                    self.meta = doc.get('rosbag2_bagfile_information') or {}
                except (yaml.YAMLError, UnicodeDecodeError, AttributeError) as e:
                    raise BagError(f'{p}: metadata.yaml is not valid YAML: '
                                   f'{str(e).splitlines()[0]}') from None
                files = self.meta.get('relative_file_paths') or []
                f = p / files[0] if files and (p / files[0]).exists() else None
            f = f or _storage_file(p)
            if f is None:
                raise BagError(f'{p}: no metadata.yaml and no .mcap/.db3 file, not a rosbag2 '
                               'bag folder' if not (p / 'metadata.yaml').exists() else
                               f'{p}: metadata.yaml names no storage file that exists')
            self.no_metadata = not (p / 'metadata.yaml').exists()
        else:
            f, self.no_metadata = p, False
        self.file = f
        self.custom = dict(self.meta.get('custom_data') or {})
        self.open_recording = self.custom.pop(OPEN_KEY, None) is not None or self.no_metadata
        self.storage = 'sqlite3' if f.suffix == '.db3' else 'mcap'
        self.counts = {}  # connection id -> messages read
        self.damage = ''
        self.lost = {}  # topic -> messages known lost (repair)
        entries = {}
        for e in self.meta.get('topics_with_message_count') or []:
            tm = e.get('topic_metadata') or {}
            entries[(tm.get('name'), tm.get('type'))] = (tm, e.get('message_count'))
        self._entries = entries
        try:
            self.connections = (self._open_sqlite() if self.storage == 'sqlite3'
                                else self._open_mcap())
        except BagError:
            raise
        except (sqlite3.Error, OSError, ValueError, UnicodeDecodeError) as e:
            raise BagError(f'{p}: cannot open bag (truncated, corrupted or not a bag): '
                           f'{str(e).splitlines()[0] if str(e) else type(e).__name__}') \
                from None

    # -- metadata.yaml entries, matched by topic and type -------------------------------
    def _entry(self, topic, msgtype):
        return self._entries.get((topic, msgtype), (None, None))

    def _from_entries(self, conns):
        """Add connections for metadata entries with no channel (topics with 0 messages)."""
        have = {(c.topic, c.msgtype) for c in conns}
        next_id = -1
        for (topic, msgtype), (tm, count) in self._entries.items():
            if (topic, msgtype) in have or not topic:
                continue
            if count and self.strict:
                raise BagError(f'{self.path}: bag is truncated or corrupted: metadata.yaml '
                               f'lists {count} messages on {topic} [{msgtype}], the file none')
            conns.append(Connection(next_id, topic, msgtype,
                                    _parse_qos(tm.get('offered_qos_profiles')), 0))
            next_id -= 1
        return conns

    # -- mcap ---------------------------------------------------------------------------
    def _open_mcap(self):
        from .mcapio import MAGIC, McapDamage, Scan
        with open(self.file, 'rb') as fh:
            if fh.read(8) != MAGIC:
                raise BagError(f'{self.path}: cannot open bag: {self.file.name} is not an MCAP '
                               'file (bad magic)')
        # channels and statistics from the summary of a complete file; a file without
        # its summary (a killed writer) is scanned once for its channels
        self._channels_scan = Scan()
        try:
            with open(self.file, 'rb') as fh:
                self._summary(fh)
        except McapDamage:
            pass
        return self._mcap_conns(self._channels_scan)

    def _summary(self, fh):
        """Read channels and the summary's statistics cheaply (footer -> summary section)."""
        import struct
        from .mcapio import _REC, MAGIC, OP_FOOTER, scan
        sc = self._channels_scan
        fh.seek(0, 2)
        size = fh.tell()
        if size >= 8 + 9 + 20 + 8:
            fh.seek(size - 8 - 29)
            tail = fh.read(29 + 8)
            op, length = _REC.unpack_from(tail, 0)
            if tail[-8:] == MAGIC and op == OP_FOOTER and length == 20:
                summary_start = struct.unpack_from('<Q', tail, 9)[0]
                if 0 < summary_start < size:
                    fh.seek(summary_start)
                    body = fh.read(size - 8 - 29 - summary_start)
                    sub = io.BytesIO(MAGIC + body + tail)
                    for _ in scan(sub, sc, repair=True):
                        pass
                    sc.complete = True
                    if sc.channels:
                        return
        fh.seek(0)
        sc.complete, sc.stats = False, None
        for _ in scan(fh, sc, repair=True):
            pass  # channels before their first messages; the whole file at worst
        sc.complete = False

    def _mcap_conns(self, sc):
        conns = []
        # a complete file states its counts (a shortfall is corruption); a cut one is read
        # as far as it goes, and metadata.yaml's counts tell what was lost
        self.strict = sc.complete and sc.stats is not None
        for cid, ch in sorted(sc.channels.items()):
            tm, count = self._entry(ch.topic, ch.schema)
            q = ch.metadata.get('offered_qos_profiles') or (tm or {}).get('offered_qos_profiles')
            expected = sc.stats.get(cid, 0) if self.strict else (
                count if count is not None and not self.open_recording else None)
            conns.append(Connection(cid, ch.topic, ch.schema, _parse_qos(q), expected))
        return self._from_entries(conns)

    def _mcap_messages(self, ids, batch=None):
        from .mcapio import Batch, McapDamage, Scan, scan
        sc = self._scan = Scan()
        sc.schemas.update(self._channels_scan.schemas)  # the summary's, for damaged chunks
        sc.channels.update(self._channels_scan.channels)
        by_id = {c.id: c for c in self.connections}
        counts = self.counts
        with open(self.file, 'rb') as fh:
            try:
                for cid, t, raw in scan(fh, sc, repair=self.repair, want=ids, batch=batch):
                    c = by_id.get(cid)
                    if c is None:
                        ch = sc.channels.get(cid)
                        if ch is None:
                            continue
                        c = Connection(cid, ch.topic, ch.schema, _parse_qos(
                            ch.metadata.get('offered_qos_profiles')), None)
                        self.connections.append(c)
                        by_id[cid] = c
                    k = len(raw) if type(raw) is Batch else 1
                    try:
                        counts[cid] += k
                    except KeyError:
                        counts[cid] = k
                    if ids is None or cid in ids:
                        yield c, t, raw
            except McapDamage as e:
                raise BagError(f'{self.path}: {e}' + ('' if self.repair else
                                                      ' (docking_bag_repair keeps the rest)'))\
                    from None
            except (ValueError, UnicodeDecodeError, IndexError) as e:
                raise BagError(f'{self.path}: bag is corrupted: {e}') from None
        self.lost = {sc.channels[c].topic: n for c, n in sc.lost.items() if c in sc.channels}
        parts = []
        if sc.problem and not sc.complete:
            parts.append(f'recording was not closed ({sc.problem}): read up to log time '
                         f'{(sc.last_time or 0) * 1e-9:.3f} s, {sc.size - sc.end} bytes after '
                         'the last complete record lost')
        if sc.bad_chunks:
            parts.append('; '.join(sc.bad_chunks))
        self.damage = '; '.join(parts)

    # -- sqlite3 ------------------------------------------------------------------------
    def _open_sqlite(self):
        with open(self.file, 'rb') as fh:
            if fh.read(16) != b'SQLite format 3\x00':
                raise BagError(f'{self.path}: cannot open bag: {self.file.name} is not an '
                               'SQLite database')
        # not read-only: a killed writer leaves a WAL or journal that opening recovers
        self.db = sqlite3.connect(f'file:{self.file}', uri=True)
        rows = self.db.execute('SELECT id, name, type, offered_qos_profiles FROM topics')\
            .fetchall()
        conns = []
        self.strict = not self.open_recording
        for cid, topic, msgtype, q in rows:
            tm, count = self._entry(topic, msgtype)
            expected = None if self.open_recording else count
            conns.append(Connection(cid, topic, msgtype, _parse_qos(
                q or (tm or {}).get('offered_qos_profiles')), expected))
        return self._from_entries(conns)

    def _sqlite_messages(self, ids):
        by_id = {c.id: c for c in self.connections}
        if ids is None:
            cur = self.db.execute('SELECT topic_id, timestamp, data FROM messages '
                                  'ORDER BY timestamp, id')
        else:
            marks = ','.join('?' * len(ids))
            cur = self.db.execute(f'SELECT topic_id, timestamp, data FROM messages WHERE '
                                  f'topic_id IN ({marks}) ORDER BY timestamp, id', list(ids))
        try:
            for cid, t, raw in cur:
                c = by_id.get(cid)
                if c is None:
                    continue
                self.counts[cid] = self.counts.get(cid, 0) + 1
                yield c, t, raw
        except sqlite3.DatabaseError as e:
            raise BagError(f'{self.path}: bag is corrupted: {e}') from None
        if self.open_recording:
            n = sum(self.counts.values())
            self.damage = ('recording was not closed (no final metadata.yaml): read the '
                           f'{n} messages committed' + ('' if n else
                                                        ' (none was committed before it stopped)'))

    # -- both ---------------------------------------------------------------------------
    def messages(self, connections=None, batch=None):
        """
        Yield (connection, log time [ns], raw CDR) in the bag's order; BagError on damage.

        The bag's order is the file order for mcap (a recorder's receive order) and log
        time order for sqlite3. After the last message, counts are checked against the
        bag's index (topics whose count the bag states). batch: connections whose
        messages may come many at a time, as (connection, None, mcapio.Batch) of one
        chunk (log times and an (n, size) array of CDR bytes; mcap chunks with a CRC and
        message indexes only), in order within the connection, not across connections.
        """
        ids = None if connections is None else {c.id for c in connections}
        self.counts = {}
        gen = self._sqlite_messages(ids) if self.storage == 'sqlite3' else \
            self._mcap_messages(ids, {c.id for c in batch} if batch else None)
        yield from gen
        short = []
        for c in self.connections if connections is None else connections:
            got = self.counts.get(c.id, 0)
            if c.msgcount is not None and got != c.msgcount:
                if self.strict and not self.repair:
                    raise BagError(f'{self.path}: bag is truncated or corrupted: read {got} '
                                   f'of {c.msgcount} messages on {c.topic}')
                short.append(f'{c.topic} {got} of {c.msgcount}')
                if got < c.msgcount:
                    self.lost[c.topic] = max(self.lost.get(c.topic, 0), c.msgcount - got)
        if short:
            self.damage = '; '.join(x for x in (self.damage, 'read ' + ', '.join(short)) if x)

    def close(self):
        """Release the file."""
        db = getattr(self, 'db', None)
        if db is not None:
            db.close()
            self.db = None

    def __enter__(self):
        """Return self."""
        return self

    def __exit__(self, *exc):
        """Close."""
        self.close()


# ---------------------------------------------------------------------------------------
class BagWriter:
    """Write a rosbag2 bag (metadata version 9) that survives a crash of its writer."""

    def __init__(self, path, storage: str = 'mcap', flush_s: float = 0.5,
                 chunk_bytes: int = 1 << 20):
        """Create the bag folder path (it must not exist) and its storage file."""
        if storage not in ('mcap', 'sqlite3'):
            raise ValueError(f'storage {storage!r}: expected mcap or sqlite3')
        p = Path(path)
        if p.exists():
            raise ValueError(f'{p}: already exists (a bag is never overwritten)')
        p.mkdir(parents=True)
        self.path, self.storage, self.flush_s = p, storage, flush_s
        self.conns = []  # (topic, type, qos list, msgdef, digest)
        self.counts = []
        self.custom = {}
        self.t_min = self.t_max = None
        self.closed = False
        if storage == 'mcap':
            from .mcapio import McapWriter
            self.file = p / f'{p.name}.mcap'
            self.mcap = McapWriter(self.file, chunk_bytes=chunk_bytes)
            self.schema_ids = {}
        else:
            from rosbags.rosbag2.storage_sqlite3 import Sqlite3Writer
            self.file = p / f'{p.name}.db3'
            # check_same_thread off: the harness writes tapped messages from reader threads
            # (ros/tap), one at a time under BagRecorder.lock
            self.db = sqlite3.connect(str(self.file), isolation_level=None,
                                      check_same_thread=False)
            self.db.execute('PRAGMA journal_mode=WAL')
            self.db.execute('PRAGMA synchronous=NORMAL')
            self.db.executescript(Sqlite3Writer.SQLITE_SCHEMA)
            self.db.execute('BEGIN')
            self.msgtypes = set()
            self.opened = time.monotonic()
        self._write_metadata(final=False)

    def set_custom_data(self, key: str, value: str):
        """Store a key/value string in the bag's metadata (custom_data)."""
        if not isinstance(value, str):
            raise ValueError(f'custom data {key!r}: value must be a string')
        self.custom[key] = value
        self._write_metadata(final=False)

    def add_connection(self, topic: str, msgtype: str, qos=()) -> int:
        """Add a topic of type 'pkg/msg/Name' offered with the rosbags Qos list; return its id."""
        from rosbags.rosbag2.metadata import dump_qos_v8
        from .msgtypes import typestore
        msgdef, digest = typestore().generate_msgdef(msgtype, ros_version=2)
        try:
            digest = typestore().hash_rihs01(msgtype)
        except Exception:  # noqa: B902 - older rosbags: keep the msgdef digest
            pass
        qos = list(qos)
        cid = len(self.conns) + 1
        if self.storage == 'mcap':
            sid = self.schema_ids.get(msgtype)
            if sid is None:
                sid = self.schema_ids[msgtype] = self.mcap.add_schema(msgtype, 'ros2msg',
                                                                      msgdef)
            got = self.mcap.add_channel(topic, sid, 'cdr',
                                        {'offered_qos_profiles': dump_qos_v8(qos)})
            assert got == cid
        else:
            if msgtype not in self.msgtypes:
                self.msgtypes.add(msgtype)
                self.db.execute('INSERT INTO message_definitions (topic_type, encoding, '
                                'encoded_message_definition, type_description_hash) '
                                'VALUES(?, ?, ?, ?)', (msgtype, 'ros2msg', msgdef, digest))
            self.db.execute('INSERT INTO topics VALUES(?, ?, ?, ?, ?, ?)',
                            (cid, topic, msgtype, 'cdr', dump_qos_v8(qos), digest))
            self._commit()
        self.conns.append((topic, msgtype, qos, digest))
        self.counts.append(0)
        self._write_metadata(final=False)
        return cid

    def write(self, cid: int, t_ns: int, raw):
        """Write one message of connection cid, recorded at t_ns."""
        if self.t_min is None or t_ns < self.t_min:
            self.t_min = t_ns
        if self.t_max is None or t_ns > self.t_max:
            self.t_max = t_ns
        self.counts[cid - 1] += 1
        if self.storage == 'mcap':
            self.mcap.write(cid, t_ns, raw)
            if self.mcap.opened is not None and \
                    time.monotonic() - self.mcap.opened >= self.flush_s:
                self.mcap.flush()
        else:
            self.db.execute('INSERT INTO messages (topic_id, timestamp, data) VALUES(?, ?, ?)',
                            (cid, t_ns, raw))
            if time.monotonic() - self.opened >= self.flush_s:
                self._commit()

    def _commit(self):
        self.db.execute('COMMIT')
        self.db.execute('BEGIN')
        self.opened = time.monotonic()

    def flush_if_due(self):
        """Write the open chunk / commit when it is older than flush_s (call from a timer)."""
        if self.closed:
            return
        opened = self.mcap.opened if self.storage == 'mcap' else self.opened
        if opened is not None and time.monotonic() - opened >= self.flush_s:
            self.flush()

    def flush(self):
        """Write the open chunk (mcap) or commit (sqlite3) now."""
        if self.storage == 'mcap':
            self.mcap.flush()
        else:
            self._commit()

    def metadata(self, final: bool) -> dict:
        """Return the metadata.yaml document of the bag as it stands."""
        from rosbags.rosbag2.metadata import dump_qos_v9
        start = self.t_min or 0
        duration = (self.t_max - self.t_min) if self.t_min is not None else 0
        custom = dict(self.custom)
        if not final:
            custom[OPEN_KEY] = 'open'
        n = sum(self.counts)
        return {'rosbag2_bagfile_information': {
            'version': 9, 'storage_identifier': self.storage,
            'relative_file_paths': [self.file.name],
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': n,
            'topics_with_message_count': [
                {'topic_metadata': {'name': t, 'type': ty, 'serialization_format': 'cdr',
                                    'offered_qos_profiles': dump_qos_v9(q),
                                    'type_description_hash': d},
                 'message_count': k}
                for (t, ty, q, d), k in zip(self.conns, self.counts)],
            'compression_format': '', 'compression_mode': '',
            'files': [{'path': self.file.name, 'starting_time': {'nanoseconds_since_epoch': start},
                       'duration': {'nanoseconds': duration}, 'message_count': n}],
            'custom_data': custom or None, 'ros_distro': 'jazzy'}}

    def _write_metadata(self, final: bool):
        text = yaml.safe_dump(self.metadata(final), sort_keys=False)
        tmp = self.path / '.metadata.yaml.tmp'
        tmp.write_text(text)
        os.replace(tmp, self.path / 'metadata.yaml')
        return text

    def close(self):
        """Write everything and the final metadata.yaml (idempotent)."""
        if self.closed:
            return
        self.closed = True
        text = yaml.safe_dump(self.metadata(True), sort_keys=False)
        if self.storage == 'mcap':
            self.mcap.close({'rosbag2': {'serialized_metadata': text}})
        else:
            self.db.execute('INSERT INTO metadata(metadata_version, metadata) VALUES(?, ?)',
                            (9, text))
            self.db.execute('COMMIT')
            self.db.execute('PRAGMA wal_checkpoint(TRUNCATE)')
            self.db.execute('PRAGMA journal_mode=DELETE')
            self.db.close()
        self._write_metadata(final=True)
