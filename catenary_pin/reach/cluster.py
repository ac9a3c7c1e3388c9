"""The Dask engine of a reachability map: connecting (or starting a local cluster), submitting
the chunks as tasks with retries, and watching the run so that it ends with a typed error, not a
traceback or a freeze.

* **Connecting.** Before Dask's client is made, the address is probed with a plain socket: the
  TCP connection must open, and a Dask server sends its handshake first (a little-endian 8-byte
  frame length, then that many bytes), so a listener that says nothing within ``timeout``
  seconds, or sends something else (an HTTP or SSH banner: an absurd frame length) is refused
  with :class:`SchedulerError`. Dask's own client would otherwise wait past its timeout, or
  read a banner as a frame length and try to allocate exbibytes.
* **Watching.** Results are polled, not awaited: a client that lost its scheduler (killed
  mid-run), cancelled futures, or a cluster with no worker for ``worker_timeout`` seconds end
  the run with :class:`ClusterLostError`.
* **Interrupting.** A terminal's Ctrl-C reaches the whole process group: the client's process
  handles it (cancels the tasks, closes the cluster); the embedded cluster's worker processes
  start with their standard error on /dev/null, so that one interrupted while it starts prints
  nothing over the client's one line.
"""

from __future__ import annotations

import contextlib
import signal
import socket
import struct
import time
from urllib.parse import urlsplit

from catenary_pin import CatenaryError, InvalidArgumentError
from catenary_pin._interrupt import pending

MAX_HANDSHAKE = 1 << 24  # bytes: a Dask handshake is a few hundred
RECONNECT_S = 10.0  # seconds a client may try to reach its lost scheduler again


class SchedulerError(InvalidArgumentError):
    """The address given as the scheduler is not a Dask scheduler that answers."""

    def __init__(self, message: str):
        super().__init__("scheduler", message)


class ClusterLostError(CatenaryError):
    """The scheduler went away, or no worker was left, before the map was complete."""


def probe(address: str, timeout: float) -> None:
    """Check that ``address`` (``tcp://HOST:PORT``) is a Dask server that answers within
    ``timeout`` seconds (module docstring); other schemes are left to Dask."""
    if not isinstance(address, str) or not address:
        raise SchedulerError(f"expected an address such as tcp://127.0.0.1:8786, got "
                             f"{address!r}")
    u = urlsplit(address if "://" in address else f"tcp://{address}")
    if u.scheme != "tcp":
        return
    try:
        host, port = u.hostname, u.port
    except ValueError as e:
        raise SchedulerError(f"cannot read {address!r}: {e}") from None
    if not host or port is None:
        raise SchedulerError(f"expected tcp://HOST:PORT, got {address!r}")
    deadline = time.monotonic() + timeout
    try:
        with socket.create_connection((host, port), timeout=timeout) as s:
            head = _read(s, 8, deadline)
            (n,) = struct.unpack("<Q", head)
            if n > MAX_HANDSHAKE:
                raise SchedulerError(f"{address} is not a Dask scheduler (it sent "
                                     f"{head!r}, not a Dask handshake)")
            _read(s, n, deadline)
    except TimeoutError:
        raise SchedulerError(f"{address} did not answer as a Dask scheduler within "
                             f"{timeout:g} s") from None
    except OSError as e:
        raise SchedulerError(f"cannot connect to {address}: {e}") from None


def _read(s: socket.socket, n: int, deadline: float) -> bytes:
    buf = b""
    while len(buf) < n:
        left = deadline - time.monotonic()
        if left <= 0:
            raise TimeoutError
        s.settimeout(left)
        part = s.recv(min(n - len(buf), 1 << 16))
        if not part:
            raise SchedulerError("the listener closed the connection without a Dask handshake")
        buf += part
    return buf


@contextlib.contextmanager
def sigint_blocked():
    """SIGINT blocked while the embedded cluster's processes start: they inherit the blocked
    mask (a terminal's Ctrl-C, sent to the whole process group, then reaches this process only,
    which stops them), and a Ctrl-C meanwhile is held until the block ends, not lost."""
    if not hasattr(signal, "pthread_sigmask"):  # pragma: no cover - not POSIX
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


@contextlib.contextmanager
def _children_quiet():
    """File descriptor 2 on /dev/null while the embedded cluster's processes start, so that
    they inherit it: a worker that a terminal's Ctrl-C reaches while it starts dies without
    printing a traceback over this process's one line (their errors reach the client as
    exceptions; their logs are silenced anyway)."""
    import os
    import sys

    sys.stderr.flush()
    saved = os.dup(2)
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(null)


def connect(scheduler, workers: int, processes: bool, timeout: float):
    """``(client, cluster, engine)``: a client of the scheduler at ``scheduler``, or of an
    embedded ``LocalCluster`` of ``workers`` on 127.0.0.1 (``cluster`` then, else None)."""
    try:
        from distributed import Client, LocalCluster
    except ImportError as e:  # pragma: no cover - a dependency of the package
        raise CatenaryError(f"the Dask engine needs dask[distributed]: {e}") from None
    if scheduler is not None:
        probe(scheduler, timeout)
        try:
            client = Client(scheduler, timeout=f"{timeout}s")
        except (OSError, TimeoutError, ValueError) as e:
            raise SchedulerError(f"cannot connect to {scheduler}: {e}") from None
        return client, None, scheduler
    # Loopback only: the embedded cluster serves no one else.
    where = {"host": "127.0.0.1"} if processes else {}  # threads: inproc://
    with sigint_blocked(), _children_quiet():
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=processes,
                               dashboard_address=None, silence_logs=50, **where)
    try:
        client = Client(cluster)
    except BaseException:
        cluster.close()
        raise
    return client, cluster, "local processes" if processes else "local threads"


def gather(client, futures, worker_timeout: float, poll: float = 0.05):
    """Yield each future's result as it completes, watching the run (module docstring)."""
    from distributed import as_completed

    ac = as_completed(futures)
    no_workers_since = reconnecting_since = None
    next_check = time.monotonic() + 1.0
    while not ac.is_empty():
        if pending():  # a command's Ctrl-C that Python dropped on its way (_interrupt)
            raise KeyboardInterrupt
        batch = ac.next_batch(block=False)
        for fut in batch:
            if fut.status == "cancelled" or fut.status == "lost":
                raise ClusterLostError("the Dask scheduler went away before the map was "
                                       "complete (its tasks were cancelled)")
            try:
                res = fut.result()
            except CatenaryError:
                raise
            except Exception as e:
                raise _lost(e) from None
            fut.release()
            yield res
        if batch:
            continue
        now = time.monotonic()
        if now >= next_check:
            next_check = now + 1.0
            if client.status != "running":
                if client.status != "connecting":
                    raise ClusterLostError(f"the Dask client lost its scheduler "
                                           f"({client.status})")
                reconnecting_since = reconnecting_since or now
                if now - reconnecting_since > RECONNECT_S:
                    raise ClusterLostError(f"the Dask scheduler went away: no answer for "
                                           f"{RECONNECT_S:g} s")
                time.sleep(poll)
                continue
            reconnecting_since = None
            try:
                n = len(client.scheduler_info().get("workers", {}))
            except Exception as e:
                raise _lost(e) from None
            if n:
                no_workers_since = None
            elif no_workers_since is None:
                no_workers_since = now
            elif now - no_workers_since > worker_timeout:
                raise ClusterLostError(f"no Dask worker for {worker_timeout:g} s: the map "
                                       f"cannot finish")
        time.sleep(poll)


def _lost(e: BaseException) -> ClusterLostError:
    name = type(e).__name__
    if "Cancelled" in name or "CommClosed" in name or isinstance(e, (OSError, TimeoutError)):
        return ClusterLostError(f"the Dask scheduler went away before the map was complete "
                                f"({name})")
    return ClusterLostError(f"a map task failed on its worker: {name}: {e}")
