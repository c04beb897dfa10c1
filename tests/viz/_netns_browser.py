"""Run a browser that reaches only the Jupyter server: inside ``unshare -n``, a forwarder, then it.

Started by tests/viz/test_jupyterlab.py as::

    unshare -n python _netns_browser.py --unix SOCK --port PORT --fds R W -- chromium ...

In the new network namespace there is nothing but a loopback interface, down: this brings it up,
listens on 127.0.0.1:PORT and forwards every connection to the Jupyter server's Unix socket SOCK
(a file, so it crosses namespaces), then runs the browser with its DevTools pipe on fds 3 and 4
(``--remote-debugging-pipe``; R and W are those ends as this process received them). Any other
address the page asks for (the kernel's meshcat server on 127.0.0.1:7000, the internet) is
refused: the namespace has no route to anything else. Exits with the browser's status.
"""

from __future__ import annotations

import argparse
import fcntl
import os
import socket
import struct
import subprocess
import sys
import threading

#: ioctl requests and flag of <linux/sockios.h> and <net/if.h>: read and set an interface's flags.
SIOCGIFFLAGS, SIOCSIFFLAGS, IFF_UP = 0x8913, 0x8914, 0x1
#: struct ifreq: a 16-byte name, then a union of 24 bytes whose first field is the short flags.
IFREQ = "16sh22x"
#: Bytes moved per read by the forwarder.
CHUNK = 65536


def loopback_up() -> None:
    """Bring up ``lo`` (a new network namespace starts with it down), without iproute2."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        got = fcntl.ioctl(s, SIOCGIFFLAGS, struct.pack(IFREQ, b"lo", 0))
        flags = struct.unpack(IFREQ, got)[1]
        fcntl.ioctl(s, SIOCSIFFLAGS, struct.pack(IFREQ, b"lo", flags | IFF_UP))


def _pump(src: socket.socket, dst: socket.socket) -> None:
    try:
        while data := src.recv(CHUNK):
            dst.sendall(data)
    except OSError:
        pass
    finally:
        for s in (src, dst):
            try:
                s.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass


def forward(port: int, unix_path: str) -> socket.socket:
    """Listen on 127.0.0.1:``port`` and join each connection to the Unix socket ``unix_path``."""
    server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    server.bind(("127.0.0.1", port))
    server.listen(64)

    def serve():
        while True:
            try:
                client, _ = server.accept()
            except OSError:
                return
            upstream = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
            try:
                upstream.connect(unix_path)
            except OSError:
                client.close()
                upstream.close()
                continue
            for a, b in ((client, upstream), (upstream, client)):
                threading.Thread(target=_pump, args=(a, b), daemon=True).start()

    threading.Thread(target=serve, daemon=True).start()
    return server


def main(argv=None) -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--unix", required=True)
    p.add_argument("--port", type=int, required=True)
    p.add_argument("--fds", type=int, nargs=2, required=True)
    p.add_argument("browser", nargs=argparse.REMAINDER)
    args = p.parse_args(argv)
    cmd = args.browser[1:] if args.browser[:1] == ["--"] else args.browser
    # the pipe's ends onto fds 3 and 4 first (by way of copies out of their way), before any
    # socket here can take those numbers
    r, w = (os.dup(fd) for fd in args.fds)
    os.dup2(r, 3)
    os.dup2(w, 4)
    for fd in {r, w, *args.fds} - {3, 4}:
        os.close(fd)
    loopback_up()
    forward(args.port, args.unix)
    proc = subprocess.Popen(cmd, pass_fds=(3, 4), stdin=subprocess.DEVNULL)
    try:
        return proc.wait()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


if __name__ == "__main__":
    sys.exit(main())
