"""The live viewer's server: meshcat's own server, bound to loopback only, that dies with its parent.

meshcat's server (``meshcat.servers.zmqserver``) serves its page on every network interface
(tornado's ``listen`` without an address). :func:`start` runs the same server in a child
process whose web server and ZeroMQ socket are bound to ``127.0.0.1`` alone, so that the scene
is reachable from this machine only, and which stops by itself within a second when the
process that started it is gone (killed with ``kill -9`` included): the child watches its
parent. Run as ``python -m irb6_plan.viewer_server PARENT_PID``; it prints ``zmq_url=…`` and
``web_url=…`` as meshcat's server does.
"""

from __future__ import annotations

import functools
import os
import selectors
import subprocess
import sys
import time

__all__ = ["HOST", "START_TIMEOUT_S", "ViewerServer", "start"]

HOST = "127.0.0.1"
"""The only address the live viewer listens on."""
START_TIMEOUT_S = 30.0
"""How long [s] :func:`start` waits for the server to say where it listens."""


class ViewerServer:
    """A running loopback-only meshcat server: its ``zmq_url``, ``web_url`` and process."""

    def __init__(self, proc: subprocess.Popen, zmq_url: str, web_url: str) -> None:
        self.proc, self.zmq_url, self.web_url = proc, zmq_url, web_url

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.proc.stdout.close()


def start() -> ViewerServer:
    """Start the server in a child process and wait (at most :data:`START_TIMEOUT_S`) until it
    says where it listens; a :class:`RuntimeError` names what went wrong otherwise."""
    proc = subprocess.Popen([sys.executable, "-u", "-m", "irb6_plan.viewer_server", str(os.getpid())],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL,
                            start_new_session=True)
    urls: dict[str, str] = {}
    text = b""
    deadline = time.monotonic() + START_TIMEOUT_S
    fd = proc.stdout.fileno()
    with selectors.DefaultSelector() as sel:
        sel.register(fd, selectors.EVENT_READ)
        while len(urls) < 2:
            left = deadline - time.monotonic()
            if left <= 0 or not sel.select(timeout=left):
                proc.kill()
                proc.wait()
                proc.stdout.close()
                raise RuntimeError(f"the viewer's server did not start within {START_TIMEOUT_S:g} s")
            chunk = os.read(fd, 4096)  # unbuffered: a buffered readline would hide a second line from select
            if not chunk:
                proc.wait()
                proc.stdout.close()
                raise RuntimeError(f"the viewer's server exited at start (status {proc.returncode})")
            text += chunk
            for line in text.decode("utf-8", "replace").splitlines():
                key, _, value = line.strip().partition("=")
                if key in ("zmq_url", "web_url"):
                    urls[key] = value
    return ViewerServer(proc, urls["zmq_url"], urls["web_url"])


def _serve(parent_pid: int) -> None:
    """The child: meshcat's bridge with its web server bound to :data:`HOST`, stopping when
    the parent is gone."""
    import tornado.ioloop  # tornado (meshcat's server): only the live viewer needs it
    from meshcat.servers import zmqserver  # the live viewer's server: imported in the child only

    class LoopbackBridge(zmqserver.ZMQWebSocketBridge):
        def make_app(self):
            app = super().make_app()
            app.listen = functools.partial(app.listen, address=HOST)  # tornado: every interface without it
            return app

    bridge = LoopbackBridge(host=HOST)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)

    def watch() -> None:
        if os.getppid() != parent_pid:  # the parent is gone (re-parented): stop
            tornado.ioloop.IOLoop.current().stop()

    tornado.ioloop.PeriodicCallback(watch, 250).start()
    bridge.run()


if __name__ == "__main__":  # pragma: no cover - run as a child process by start()
    _serve(int(sys.argv[1]))
