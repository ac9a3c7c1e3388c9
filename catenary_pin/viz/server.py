"""A meshcat server bound to one interface (loopback by default), and a connection probe.

meshcat's own server (``meshcat.servers.zmqserver``, 0.3) prints ``http://127.0.0.1:7000`` but
its web server listens on every interface (``0.0.0.0`` and ``[::]``): anyone on the network could
watch and drive the scene. This module runs the same bridge with the web server bound to the
host it prints. ``python -m catenary_pin.viz.server [--host H]`` starts one by hand.

:func:`probe` asks a server for its URL with a timeout, so that a wrong ``--zmq-url`` is an error
in seconds instead of a process blocked forever on a ZMQ request.
"""

from __future__ import annotations

import argparse
import atexit
import ipaddress
import os
import re
import subprocess
import sys
import time
import warnings

from catenary_pin.errors import CatenaryError

LOOPBACK = "127.0.0.1"


class ViewerConnectionError(CatenaryError, ConnectionError):
    """No meshcat server answers at the given address, or the server could not start."""


def is_loopback(host: str) -> bool:
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return host == "localhost"


def probe(zmq_url: str, timeout: float = 3.0) -> str:
    """The web URL of the meshcat server at ``zmq_url``; :class:`ViewerConnectionError` when none
    answers within ``timeout`` seconds."""
    import zmq

    ctx = zmq.Context.instance()
    sock = ctx.socket(zmq.REQ)
    sock.setsockopt(zmq.LINGER, 0)
    sock.setsockopt(zmq.RCVTIMEO, int(timeout * 1000))
    sock.setsockopt(zmq.SNDTIMEO, int(timeout * 1000))
    try:
        sock.connect(zmq_url)
        sock.send(b"url")
        return sock.recv().decode("utf-8")
    except zmq.Again:
        raise ViewerConnectionError(f"no meshcat server answers at {zmq_url} within "
                                    f"{timeout:g} s") from None
    except zmq.ZMQError as e:
        raise ViewerConnectionError(f"cannot reach a meshcat server at {zmq_url}: {e}") from None
    finally:
        sock.close(linger=0)


def start(host: str = LOOPBACK, timeout: float = 20.0) -> tuple[subprocess.Popen, str, str]:
    """Start a server subprocess bound to ``host``; returns ``(process, zmq_url, web_url)``.

    A host that is not a loopback address opens the viewer to the network: it works, with a
    warning."""
    if not is_loopback(host):
        warnings.warn(f"the meshcat server listens on {host}: anyone who can reach this machine "
                      "can watch and drive the scene", stacklevel=2)
    env = dict(os.environ)
    proc = subprocess.Popen([sys.executable, "-u", "-m", "catenary_pin.viz.server", "--host",
                             host], stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
                            start_new_session=True)
    atexit.register(_stop, proc)
    urls: dict[str, str] = {}
    deadline = time.monotonic() + timeout
    while len(urls) < 2:
        line = proc.stdout.readline().decode("utf-8").strip()
        m = re.match(r"^(zmq_url|web_url)=(.*)$", line)
        if m:
            urls[m.group(1)] = m.group(2)
        elif proc.poll() is not None or time.monotonic() > deadline:
            _stop(proc)
            err = proc.stderr.read().decode("utf-8", "replace").strip().splitlines()
            raise ViewerConnectionError("the meshcat server did not start"
                                        + (f": {err[-1]}" if err else ""))
    return proc, urls["zmq_url"], urls["web_url"]


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.kill()
        proc.wait()


def serve(host: str) -> None:
    """Run meshcat's ZMQ/WebSocket bridge with every socket bound to ``host``."""
    import tornado.web
    from meshcat.servers import zmqserver

    listen = tornado.web.Application.listen

    def bound(self, port, address=None, **kw):  # meshcat passes no address: bind to ``host``
        return listen(self, port, address=host if address is None else address, **kw)

    tornado.web.Application.listen = bound
    bridge = zmqserver.ZMQWebSocketBridge(host=host)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m catenary_pin.viz.server",
                                     description="meshcat server bound to one interface")
    parser.add_argument("--host", default=LOOPBACK,
                        help="interface to listen on (default 127.0.0.1, this machine only)")
    args = parser.parse_args(argv)
    serve(args.host)
    return 0


if __name__ == "__main__":
    sys.exit(main())
