"""The Dask cluster of a sweep: a local one or an existing one, every connect and wait bounded
(:data:`CONNECT_TIMEOUT`, :data:`WORKER_TIMEOUT`, :data:`WARM_UP_TIMEOUT`, :data:`HEARTBEAT_S`)."""

from __future__ import annotations

import logging
import os
import sys
import time
from contextlib import contextmanager
from importlib import metadata

from ..params import ConfigError


def default_workers() -> int:
    """The cores this process may use."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


#: Seconds to connect to a scheduler and get its first answer.
CONNECT_TIMEOUT = 10.0
#: Seconds to wait for the first worker of a cluster.
WORKER_TIMEOUT = 60.0
#: Seconds the workers may take to load (or, the first time, compile) the kernels.
WARM_UP_TIMEOUT = 300.0
#: Seconds between checks that the scheduler still answers while cases run, and for each check.
HEARTBEAT_S = 30.0


def probe_scheduler(address: str, timeout: float | None = None) -> None:
    """Check that a Dask scheduler answers at ``tcp://HOST:PORT`` within ``timeout`` seconds.

    A Dask scheduler greets every new connection with a handshake; a server that accepts
    the connection but stays silent (or says something else) would otherwise hang the
    client, whose own timeout covers only the TCP connect.
    """
    import socket

    from ..guards import excerpt

    timeout = CONNECT_TIMEOUT if timeout is None else timeout
    protocol, _, rest = address.rpartition("://")
    if protocol not in ("", "tcp"):
        return  # tls:// and others: left to Dask's own connect timeout
    host, _, port_text = rest.rpartition(":")
    host = host.strip("[]")
    try:
        port = int(port_text)
        if not host or not 0 < port < 65536:
            raise ValueError
    except ValueError:
        raise ConfigError("scheduler", f"{excerpt(address, 80)} is not an address like tcp://HOST:PORT") from None
    deadline = time.monotonic() + timeout
    data = b""
    try:
        with socket.create_connection((host, port), timeout=timeout) as sock:
            # Dask's first message starts with a small little-endian 64-bit frame count
            while b"compression" not in data and len(data) < 4096 and not (
                    len(data) >= 8 and data[4:8] != bytes(4)):
                left = deadline - time.monotonic()
                if left <= 0:
                    raise socket.timeout
                sock.settimeout(left)
                chunk = sock.recv(4096)
                if not chunk:
                    break
                data += chunk
    except socket.timeout:
        if not data:
            raise ConfigError("scheduler", f"{address} accepted the connection but did not answer within "
                                             f"{timeout:g} s; is a Dask scheduler listening there?") from None
    except OSError as error:
        raise ConfigError("scheduler", f"cannot connect to {address}: {error.strerror or error}") from None
    if b"compression" not in data:
        raise ConfigError("scheduler", f"{address} answered, but not as a Dask scheduler "
                                         f"(it sent {len(data)} bytes: {excerpt(data)})")


@contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None, timeout: float | None = None):
    """A Dask client: of an existing cluster at ``scheduler``, or of a new local one.

    The local cluster has ``workers`` processes (default: :func:`default_workers`) with one
    thread each (the kernels are single-threaded; processes sidestep the GIL of the Python
    parts) on the loopback interface, and is shut down on exit. Connecting to ``scheduler``
    takes at most about ``timeout`` seconds, or fails with :class:`ConfigError`.
    """
    try:
        from dask.distributed import Client
    except ImportError:
        raise ConfigError("dask", "sweeps run on Dask: pip install 'ridecontrol[dask]'") from None
    timeout = CONNECT_TIMEOUT if timeout is None else timeout
    if scheduler is not None:
        if workers is not None:
            raise ConfigError("workers", "the cluster at --scheduler has its own workers; drop --workers")
        probe_scheduler(scheduler, timeout)
        try:
            client = Client(scheduler, timeout=timeout)
        except (OSError, TimeoutError, ValueError) as error:
            raise ConfigError("scheduler", f"cannot connect to {scheduler}: {error}") from None
        except Exception as error:  # e.g. a server that speaks another protocol
            raise ConfigError("scheduler", f"cannot connect to {scheduler}: {type(error).__name__}: "
                                             f"{str(error)[:200]}") from None
        with _shut_down_after(client.close, timeout, f"the connection to {scheduler}"):
            yield client
        return
    n = default_workers() if workers is None else workers
    if n < 1:
        raise ConfigError("workers", f"must be >= 1, got {n}")
    with _quiet_scheduler():
        yield from _local_client(n, timeout)


@contextmanager
def _quiet_scheduler():
    """The local cluster's scheduler, in this process, logs only critical errors while it runs.
    After an interrupt it stays quiet: a shutdown cut short can log its workers' goodbyes as the
    process exits, after the command's last line."""
    logger = logging.getLogger("distributed")
    level = logger.level
    logger.setLevel(logging.CRITICAL)
    try:
        yield
    except (KeyboardInterrupt, SystemExit):
        raise
    except BaseException:
        logger.setLevel(level)
        raise
    logger.setLevel(level)


def _local_client(n: int, timeout: float):
    from dask.distributed import Client, LocalCluster

    # no dashboard; the scheduler's small HTTP server (health, metrics) on loopback only; the
    # workers log only critical errors (a case that fails is in its record; an interrupted
    # shutdown would print tracebacks of closed connections)
    try:
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None, scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                               worker_dashboard_address="127.0.0.1:0", silence_logs=logging.CRITICAL)
    except BaseException:  # e.g. Ctrl-C while the workers start: stop what started, quietly
        _close_unfinished_clusters()
        raise
    try:
        client = Client(cluster, timeout=timeout)
    except BaseException:
        cluster.close(timeout=timeout)
        raise

    def close(timeout):
        try:
            client.close(timeout=timeout)
        finally:
            cluster.close(timeout=timeout)

    with _shut_down_after(close, timeout, "the local cluster"):
        yield client


@contextmanager
def _shut_down_after(close, timeout: float, what: str):
    """Run the body, then ``close(timeout)``. A shutdown that fails (a timeout, a closed
    connection) after the body finished does not fail the run, whose results are written by
    then: it is one warning on stderr. After a failed body the body's error is the one raised."""
    try:
        yield
    except BaseException:
        try:
            close(timeout)
        except Exception:
            pass  # the body's error is the one to report
        raise
    try:
        close(timeout)
    except (OSError, TimeoutError, RuntimeError) as error:  # asyncio's and Dask's timeouts are TimeoutError
        print(f"sweep: warning: {what} did not shut down cleanly ({type(error).__name__}: "
              f"{str(error)[:200] or 'no message'}); the results are complete", file=sys.stderr)


def _close_unfinished_clusters() -> None:
    """Shut down local clusters whose start was interrupted, so that nothing is left running and
    Dask's exit handler finds nothing to close (it would print a traceback for them)."""
    from distributed.core import Status
    from distributed.deploy.spec import SpecCluster

    for cluster in list(SpecCluster._instances):
        if getattr(cluster, "status", Status.closed) == Status.closed:
            continue
        try:
            cluster.close(timeout=10)
        except BaseException:
            for worker in list(getattr(cluster, "workers", {}).values()):
                process = getattr(getattr(worker, "process", None), "process", None)
                try:
                    if process is not None and process.is_alive():
                        process.terminate()
                except BaseException:
                    pass
        cluster.status = Status.closed


def _ping(client, timeout: float | None = None) -> None:
    timeout = HEARTBEAT_S if timeout is None else timeout
    try:
        client.nthreads(callback_timeout=timeout)
    except Exception as error:
        raise ConfigError("scheduler", f"the scheduler did not answer within {timeout:g} s "
                                         f"({type(error).__name__}); the cluster is gone or stuck") from None


def _check_workers(client, log, timeout: float | None = None, warm_up_timeout: float | None = None) -> int:
    """Wait for a worker, warm the workers up; warn when they run another ridecontrol than this client.

    Every step has a time limit (:data:`WORKER_TIMEOUT`, :data:`WARM_UP_TIMEOUT` unless
    given); a cluster that does not get there is a :class:`ConfigError`.
    """
    from dask.distributed import wait

    timeout = WORKER_TIMEOUT if timeout is None else timeout
    warm_up_timeout = WARM_UP_TIMEOUT if warm_up_timeout is None else warm_up_timeout

    try:
        client.wait_for_workers(1, timeout=timeout)
    except (TimeoutError, OSError):
        raise ConfigError("scheduler", f"no worker joined the cluster within {timeout:g} s") from None
    try:
        addresses = list(client.nthreads(callback_timeout=timeout))
    except Exception as error:
        raise ConfigError("scheduler", f"the scheduler did not list its workers within {timeout:g} s "
                                         f"({type(error).__name__})") from None
    tasks = {client.submit(_warm_up, workers=[a], allow_other_workers=False, pure=False): a for a in addresses}
    try:
        wait(list(tasks), timeout=warm_up_timeout)
        versions = {a: t.result(timeout=1) for t, a in tasks.items()}
    except TimeoutError:
        client.cancel(list(tasks))
        raise ConfigError("scheduler", f"the workers did not load the kernels within {warm_up_timeout:g} s") \
            from None
    mine = _version()
    other = {addr: v for addr, v in versions.items() if v != mine}
    if other:
        log(f"warning: workers run other ridecontrol versions than {mine}: {other}")
    try:
        return sum(client.nthreads(callback_timeout=timeout).values())
    except Exception as error:
        raise ConfigError("scheduler", f"the scheduler stopped answering ({type(error).__name__})") from None


def _warm_up() -> str:
    """Load the compiled kernels (from numba's disk cache) and the optimisers in a worker before its first case."""
    from ..config import Config
    from ..params import Horizon

    problem = Config().replace(horizon=Horizon(T=0.002, dt=0.001)).problem()
    problem.solve("lbfgs", max_iter=1)  # also imports the optimisers (scipy.optimize)
    return _version()


def _version() -> str:
    try:
        return metadata.version("ridecontrol")
    except metadata.PackageNotFoundError:
        return "unknown"
