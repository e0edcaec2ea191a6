"""
A cluster you can secure: tls:// with its files, local:N over temporary TLS credentials.

tls:// takes the three files; plain tcp:// off this machine is a warning; --cluster
local:N runs over TLS with temporary credentials.

The certificates are made here (cryptography): a CA, and a certificate it signs for
the scheduler, its workers and the client; another CA's certificate stands for an
outsider. Dask's protocol carries pickles: a client that connects runs code.
"""

import datetime
import gc
import json
from pathlib import Path
import subprocess
import sys

from auv_docking import cluster
from auv_docking.cluster import ClusterError, security_of, Tls
from auv_docking.tools import montecarlo
import pytest

distributed = pytest.importorskip('distributed')
pytest.importorskip('cryptography')


def _pki(folder: Path, name: str):
    """Write a CA and a certificate + key it signs (for 127.0.0.1) into folder."""
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import NameOID
    import ipaddress
    now = datetime.datetime.now(datetime.timezone.utc)

    def cert(subject, key, issuer, issuer_key, ca):
        b = (x509.CertificateBuilder().subject_name(subject).issuer_name(issuer)
             .public_key(key.public_key()).serial_number(x509.random_serial_number())
             .not_valid_before(now - datetime.timedelta(minutes=5))
             .not_valid_after(now + datetime.timedelta(days=1))
             .add_extension(x509.BasicConstraints(ca=ca, path_length=None), critical=True))
        if not ca:
            b = b.add_extension(x509.SubjectAlternativeName(
                [x509.IPAddress(ipaddress.ip_address('127.0.0.1')),
                 x509.DNSName('localhost')]), critical=False)
        return b.sign(issuer_key, hashes.SHA256())
    ca_key, key = ec.generate_private_key(ec.SECP256R1()), ec.generate_private_key(
        ec.SECP256R1())
    ca_name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, f'{name} CA')])
    ca = cert(ca_name, ca_key, ca_name, ca_key, True)
    leaf = cert(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, name)]), key, ca_name,
                ca_key, False)
    pem = serialization.Encoding.PEM
    paths = {k: folder / f'{name}_{k}.pem' for k in ('ca', 'cert', 'key')}
    paths['ca'].write_bytes(ca.public_bytes(pem))
    paths['cert'].write_bytes(leaf.public_bytes(pem))
    paths['key'].write_bytes(key.private_bytes(pem, serialization.PrivateFormat.PKCS8,
                                               serialization.NoEncryption()))
    return Tls(str(paths['ca']), str(paths['cert']), str(paths['key']))


def test_security_of_each_address_and_file_set(tmp_path):
    """
    Check the connection's Security: tls:// needs the files, tcp:// to elsewhere warns.

    Before, --scheduler tls://... crashed ('TLS expects a ssl_context') with no way to
    give the files, and a plain tcp:// to another host was taken without a word.
    """
    tls = _pki(tmp_path, 'ours')
    with pytest.raises(ClusterError, match='tls:// needs --tls-ca-file'):
        security_of('tls://127.0.0.1:8786', None)
    with pytest.raises(ClusterError, match='no such file'):
        security_of('tls://127.0.0.1:8786', Tls(str(tmp_path / 'none.pem'), tls.cert))
    with pytest.raises(ClusterError, match='is not tls://'):
        security_of('tcp://127.0.0.1:8786', tls)
    sec = security_of('tls://127.0.0.1:8786', tls)
    assert sec.require_encryption and sec.tls_ca_file == tls.ca_file
    said = []
    assert security_of('tcp://192.0.2.1:8786', None, said.append) is None
    assert len(said) == 1 and 'neither encrypted nor authenticated' in said[0]
    said.clear()
    for local in ('tcp://127.0.0.1:8786', 'tcp://localhost:8786', '127.0.0.1:8786'):
        security_of(local, None, said.append)
    assert said == []


def test_the_cli_says_what_tls_needs_in_one_line(tmp_path, capsys):
    """Check the tools: tls:// without files, files with tcp://, half the files."""
    tls = _pki(tmp_path, 'ours')
    for argv, words in ((['--scheduler', 'tls://127.0.0.1:1'], 'tls:// needs'),
                        (['--scheduler', 'tcp://127.0.0.1:1', '--tls-ca-file', tls.ca_file,
                          '--tls-cert', tls.cert], 'is not tls://'),
                        (['--scheduler', 'tls://127.0.0.1:1', '--tls-cert', tls.cert],
                         'go together')):
        with pytest.raises(SystemExit) as e:
            montecarlo.main(['--config', 'realistic.yaml', '--runs', '2', *argv])
        err = capsys.readouterr().err.strip().splitlines()
        assert e.value.code == 2 and len(err) == 1 and words in err[0], err


def test_a_local_cluster_takes_no_outsider(tmp_path):
    """
    Check --cluster local:N: TLS with temporary credentials; no other client gets in.

    A client without credentials, one over plain tcp://, and one with a certificate of
    another CA are all refused; the cluster's own client runs a task. Broken on purpose
    once: the LocalCluster started without its Security: the test failed.
    """
    outsider = _pki(tmp_path, 'outsider')
    other = distributed.Security(tls_ca_file=outsider.ca_file, tls_client_cert=outsider.cert,
                                 tls_client_key=outsider.key, require_encryption=True)
    with cluster.dask_executor(local=2, timeout=60) as ex:
        addr = ex.client.scheduler.address
        assert addr.startswith('tls://127.0.0.1:')
        assert ex.client.submit(sum, [1, 2]).result(timeout=60) == 3
        for a, sec in ((addr, None), (addr.replace('tls://', 'tcp://'), None), (addr, other)):
            with pytest.raises(Exception):  # noqa: B017 - refused, whichever way
                c = distributed.Client(a, timeout=5, security=sec)
                c.close()
            # The refused Client is half made; finalised by a garbage collection inside
            # the next Client(), its __del__ waits for the loop lock that Client holds
            # (a deadlock, seen once in the fault campaign). Collect it here.
            gc.collect()


def test_a_campaign_on_a_tls_scheduler(tmp_path):
    """
    Check docking_montecarlo --scheduler tls:// with the three files runs the campaign.

    A scheduler and a worker started with the same CA and certificate (dask's own
    command-line options), the tool as a client of them; realistic.yaml (the ZOH engine:
    no kernel to compile) 2 runs.
    """
    tls = _pki(tmp_path, 'ours')
    files = ['--tls-ca-file', tls.ca_file, '--tls-cert', tls.cert, '--tls-key', tls.key]
    port = _free_port()
    dask = [sys.executable, '-m', 'distributed.cli.dask_scheduler']
    sched = subprocess.Popen(dask + ['--host', '127.0.0.1', '--port', str(port),
                                     '--protocol', 'tls', '--no-dashboard', *files],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    worker = subprocess.Popen([sys.executable, '-m', 'distributed.cli.dask_worker',
                               f'tls://127.0.0.1:{port}', '--nthreads', '1', '--no-dashboard',
                               *files], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        r = subprocess.run([sys.executable, '-m', 'auv_docking.tools.montecarlo', '--config',
                            'realistic.yaml', '--runs', '2', '--scheduler',
                            f'tls://127.0.0.1:{port}', '--timeout', '60', '--json', *files],
                           capture_output=True, text=True, timeout=600,
                           cwd=Path(__file__).resolve().parent.parent)
        assert r.returncode == 0, r.stderr
        summ = json.loads(r.stdout.strip().splitlines()[-1])
        assert summ['runs'] == 2 and summ['backend'] == f'tls://127.0.0.1:{port}'
    finally:
        for p in (worker, sched):
            p.terminate()
            try:
                p.wait(20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def _free_port() -> int:
    import socket
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]
