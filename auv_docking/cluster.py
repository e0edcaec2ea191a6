"""
Campaigns on a Dask cluster: the tasks of `core.sim.campaign` run on distributed's workers.

A campaign (or a sweep of them) is a list of `campaign.Task`, each a chunk of runs
whose starts and seeds were drawn for the whole campaign; any worker may run any
chunk, in any order, more than once, and the campaign is the same run by run.
`dask_executor()` connects (a scheduler address, or a LocalCluster of N worker
processes started here) and yields an executor for `campaign.run_campaigns`.

- Dask is the optional extra `auv_docking[cluster]`: it is imported only here and
  only when asked for; without it the tool says so in one line.
- A task whose worker dies is run again elsewhere by the scheduler (up to its
  `distributed.scheduler.allowed-failures`, 3 by default); one that raises is retried
  `retries` times. A campaign whose tasks cannot all be run is an error, never a
  shorter campaign.
- Each worker process compiles the numba kernel once, on its first task, under a
  file lock next to the kernel cache: on a machine with many workers the first
  compiles and writes the cache, the others wait and load it (the cache folder is
  keyed by a hash of the core sources, `core.sim.batch._cache_dir`).
- Every result carries that hash: a worker with other core sources is an error.
"""

from contextlib import contextmanager
from dataclasses import dataclass, replace
import logging
import math
from pathlib import Path
import uuid

TASK_SECONDS = 3.0  # [s] target work per task: overhead small, the last tasks short
PER_RUN_S = {'kernel': 0.03, 'zoh': 0.8}  # [s] one run on one core (for the chunk size)
# Dask's periodic machinery made lazier (docs/cluster.md): workers started by a
# LocalCluster inherit these; `dask worker` takes them from its environment.
QUIET = {'distributed.worker.profile.enabled': False, 'distributed.admin.tick.interval': '1s',
         'distributed.admin.system-monitor.interval': '2s',
         'distributed.worker.memory.monitor-interval': '1s'}
MISSING = ('the cluster backend needs Dask distributed, an optional extra: '
           'pip install "auv_docking[cluster]" (or: pip install distributed)')


class ClusterError(RuntimeError):
    """A cluster that cannot be used or a campaign that cannot finish on it (one line)."""


def _distributed():
    """Return the distributed module, or raise ClusterError when the extra is missing."""
    try:
        import distributed
    except ImportError:
        raise ClusterError(MISSING) from None
    return distributed


def sources_hash() -> str:
    """Return the hash of the core sources the kernel is built from (its cache key)."""
    from .core.sim import batch
    return Path(batch._cache_dir()).name.removeprefix('numba-')


def _cache_lock_path() -> Path:
    """Return the lock file beside the numba cache folder this process uses."""
    from numba.core import config as numba_config

    from .core.sim import batch
    folder = Path(numba_config.CACHE_DIR or batch._cache_dir())
    folder.parent.mkdir(parents=True, exist_ok=True)
    return folder.parent / f'{folder.name}.lock'


_warm = False  # this worker process has run the kernel once


def _warm_up(task):
    """Run one run of the task under the cache lock: compile (or load) the kernel once."""
    global _warm
    from .core.sim.campaign import run_task
    try:
        import fcntl
    except ImportError:  # pragma: no cover (not POSIX: no lock, numba's cache is atomic)
        fcntl = None
    one = replace(task, x0=task.x0[:1], seeds=task.seeds[:1])
    with open(_cache_lock_path(), 'a') as lock:
        if fcntl is not None:
            fcntl.flock(lock, fcntl.LOCK_EX)
        run_task(one, 1)
    _warm = True


def run_on_worker(task) -> dict:
    """Run one task on a Dask worker (one thread); tag the result with the sources hash."""
    from .core.sim.campaign import run_task
    if not _warm:
        _warm_up(task)
    r = run_task(task, 1)
    r['sources'] = sources_hash()
    try:
        from distributed import get_worker
        r['worker'] = get_worker().address
    except (ImportError, ValueError):  # not on a worker (called directly)
        r['worker'] = None
    return r


def default_chunk(s, runs: int, slots: int) -> int:
    """
    Return the runs per task: about TASK_SECONDS of work, and >= 4 tasks per slot.

    Smaller chunks balance better at the end of a campaign and lose less when a
    worker dies; larger ones spend less on the scheduler (see docs/cluster.md).
    """
    from .core.sim.batch_py import needs_python_engine
    per_run = PER_RUN_S['zoh' if needs_python_engine(s) else 'kernel']
    cap = max(1, int(TASK_SECONDS / per_run))
    return max(1, min(cap, math.ceil(runs / (4 * max(1, slots)))))


class DaskExecutor:
    """Run campaign tasks on a distributed Client; results as they complete."""

    def __init__(self, client, retries: int = 2, where: str = 'the scheduler'):
        self.client = client
        self.retries = retries
        self.where = where
        self.sources = sources_hash()

    def slots(self) -> int:
        """Return the number of worker threads the scheduler knows now."""
        return sum(self.client.nthreads().values())

    def __call__(self, tasks):
        """Submit every task; yield each run_task result as its task completes."""
        d = _distributed()
        token = uuid.uuid4().hex[:12]
        keys = [f'auv_docking-{token}-{t.campaign}-{t.first}' for t in tasks]
        futures = self.client.map(run_on_worker, tasks, key=keys, retries=self.retries,
                                  pure=False)
        try:
            for fut in d.as_completed(futures):
                yield self._result(fut)
                fut.release()
        finally:
            self.client.cancel([f for f in futures if not f.done()])

    def _result(self, fut) -> dict:
        """Return a finished future's result; any failure as one ClusterError."""
        try:
            r = fut.result()
        except Exception as e:  # the task's own error, KilledWorker, a lost scheduler
            msg = str(e).splitlines()[0] if str(e) else ''
            from distributed.comm.core import CommClosedError
            # a scheduler that died is seen either as the cancelled futures, or (when the
            # client was fetching a result through it) as the fetch's closed stream
            if 'scheduler-connection-lost' in msg or isinstance(e, CommClosedError):
                raise ClusterError(f'lost the connection to {self.where} mid-campaign') from e
            raise ClusterError(f'task {fut.key} failed: {type(e).__name__}'
                               f'{": " + msg if msg else ""}') from e
        if r['sources'] != self.sources:
            raise ClusterError(f'worker {r["worker"]} runs other auv_docking core sources '
                               f'({r["sources"]}, here {self.sources}): install the same '
                               f'version on every worker')
        return r


@dataclass(frozen=True)
class Tls:
    """TLS files of a scheduler connection (distributed's Security): CA, certificate, key."""

    ca_file: str
    cert: str
    key: str | None = None  # None: the key is in the certificate file


def security_of(scheduler: str | None, tls: Tls | None, warn=None):
    """
    Return the distributed Security of a connection (None: plain), or raise ClusterError.

    tls:// needs the TLS files (and they need tls://); a plain tcp:// to a host that is
    not loopback is said with warn(line): neither encrypted nor authenticated, and
    Dask's protocol carries pickles (docs/security.md).
    """
    proto = scheduler.partition('://')[0] if scheduler and '://' in scheduler else 'tcp'
    if proto == 'tls':
        if tls is None:
            raise ClusterError(f'scheduler {scheduler}: tls:// needs --tls-ca-file, '
                               f'--tls-cert (and --tls-key unless the certificate holds it)')
        for what, path in (('--tls-ca-file', tls.ca_file), ('--tls-cert', tls.cert),
                           ('--tls-key', tls.key)):
            if path is not None and not Path(path).is_file():
                raise ClusterError(f'{what} {path}: no such file')
        d = _distributed()
        return d.Security(tls_ca_file=tls.ca_file, tls_client_cert=tls.cert,
                          tls_client_key=tls.key, require_encryption=True)
    if tls is not None:
        raise ClusterError(f'--tls-* files given, but scheduler {scheduler} is not tls://')
    host = scheduler.partition('://')[2].rpartition(':')[0] if scheduler else ''
    if scheduler and not _loopback(host) and warn is not None:
        warn(f'scheduler {scheduler}: plain {proto}://, neither encrypted nor '
             f'authenticated, and Dask runs what it is sent: use tls:// on a network you '
             f'do not trust (docs/cluster.md)')
    return None


def _loopback(host: str) -> bool:
    """Tell whether host (an address or a name) is this machine's loopback."""
    import ipaddress
    import socket
    host = host.strip('[]')
    try:
        return all(ipaddress.ip_address(info[4][0]).is_loopback
                   for info in socket.getaddrinfo(host or 'localhost', None))
    except (OSError, ValueError):
        return False


@contextmanager
def dask_executor(scheduler: str | None = None, local: int = 0, timeout: float = 10.0,
                  retries: int = 2, tls: Tls | None = None, warn=None):
    """
    Yield a DaskExecutor on a scheduler address, or on a LocalCluster of `local` workers.

    The LocalCluster listens on 127.0.0.1 only, over TLS with credentials made for it
    (Security.temporary()), one thread per worker process, no dashboard, with QUIET:
    another local process cannot connect and run code in it. A scheduler address may
    be tls:// (tls: the files of its Security, security_of). Connection failures raise
    ClusterError after `timeout` seconds.
    """
    d = _distributed()
    security = security_of(scheduler, tls, warn) if scheduler else _temporary(d)
    import dask
    with dask.config.set(QUIET):
        with _connect(d, scheduler, local, timeout, security) as (client, where):
            yield DaskExecutor(client, retries, where)


def _temporary(d):
    """Return a Security with temporary credentials (needs cryptography), or ClusterError."""
    try:
        return d.Security.temporary()
    except ImportError:
        raise ClusterError('--cluster local:N runs over TLS with temporary credentials, '
                           'which need the package cryptography: pip install '
                           '"auv_docking[cluster]"') from None


@contextmanager
def _connect(d, scheduler, local, timeout, security=None):
    """Yield (Client, what it is connected to); close it (and the LocalCluster) after."""
    if (scheduler is None) == (local < 1):
        raise ValueError('give either a scheduler address or a number of local workers')
    where = f'scheduler {scheduler}' if scheduler else f'LocalCluster of {local}'
    restore = _silence_distributed()  # its tracebacks on a lost connection: ours is one line
    cluster = client = None
    try:
        if local:
            import dask
            with dask.config.set({'distributed.worker.preload': [__name__]}):  # dask_setup
                # no dashboard; the scheduler's HTTP server (health, metrics) on a free
                # port, not its default 8787 (another cluster's, maybe)
                cluster = d.LocalCluster(n_workers=local, threads_per_worker=1,
                                         processes=True, host='127.0.0.1',
                                         protocol='tls://' if security else 'tcp://',
                                         security=security,
                                         dashboard_address=None,
                                         scheduler_kwargs={'dashboard_address':
                                                           '127.0.0.1:0'},
                                         silence_logs=logging.CRITICAL)
            client = d.Client(cluster, timeout=timeout, security=security)
        else:
            client = d.Client(scheduler, timeout=timeout, security=security)
    except BaseException as e:  # a Ctrl-C too: no cluster left behind
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
        restore()
        if not isinstance(e, (OSError, TimeoutError)):
            raise
        raise ClusterError(f'{where}: {str(e).splitlines()[0] if str(e) else type(e).__name__}'
                           ) from None
    try:
        yield client, where
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
        restore()


def dask_setup(worker):
    """
    Preload of a LocalCluster's workers: ignore SIGINT (a terminal's Ctrl-C).

    A terminal's Ctrl-C goes to the whole process group, the LocalCluster's worker
    processes included: the tool alone takes it and stops them; a worker whose parent
    is gone exits by itself (distributed's parent pipe). Run by distributed in each
    worker process at its start, restarts included (`distributed.worker.preload`, set
    for the LocalCluster only).
    """
    import signal
    import threading
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def _silence_distributed():
    """
    Silence distributed's loggers (below CRITICAL); return a function that restores them.

    Every distributed.* logger, since some have a level of their own
    (distributed.client: warning) that the parent's level does not reach; so a lost
    scheduler is the tool's one line, without the client's reconnect messages.
    """
    names = ['distributed'] + [n for n in logging.root.manager.loggerDict
                               if n.startswith('distributed.')]
    levels = {n: logging.getLogger(n).level for n in names}
    for n in names:
        logging.getLogger(n).setLevel(logging.CRITICAL)

    def restore():
        for n, level in levels.items():
            logging.getLogger(n).setLevel(level)
    return restore
