"""The meshcat server process, bound to 127.0.0.1, that quits when the process that started it ends.

Run by :func:`labkit.viz.server.start_server` as ``python -m labkit.viz._meshcat_server
--parent-pid PID``. It is meshcat's own ZMQ/WebSocket bridge with two changes: meshcat 0.3.2
binds its ZMQ socket to 127.0.0.1 but its web server to every interface (tornado's default), so
the web server is bound to 127.0.0.1 here too; and the server checks twice a second that its
parent is alive, so a kernel killed without running ``atexit`` leaves no server behind.

Like ``meshcat-server`` it prints ``zmq_url=...`` and ``web_url=...`` on two lines, then serves.
"""

from __future__ import annotations

import argparse
import os

#: The only interface the servers listen on.
HOST = "127.0.0.1"
#: How often (ms) the server checks that its parent process is still alive.
PARENT_CHECK_MS = 500


def main(argv=None) -> None:
    import tornado.ioloop
    import tornado.web
    from meshcat.servers import zmqserver as zs

    parser = argparse.ArgumentParser(description="meshcat server bound to 127.0.0.1")
    parser.add_argument("--parent-pid", type=int, default=None, help="quit when this process ends")
    args = parser.parse_args(argv)

    class LocalApp(tornado.web.Application):
        def listen(self, port, address=HOST, **kwargs):  # meshcat passes no address: bind 127.0.0.1
            return super().listen(port, address=HOST, **kwargs)

    class LocalBridge(zs.ZMQWebSocketBridge):
        def make_app(self):
            return LocalApp(
                [
                    (
                        r"/static/(.*)",
                        zs.StaticFileHandlerNoCache,
                        {"path": zs.VIEWER_ROOT, "default_filename": zs.VIEWER_HTML},
                    ),
                    (r"/", zs.WebSocketHandler, {"bridge": self}),
                ]
            )

    bridge = LocalBridge(host=HOST)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)

    if args.parent_pid is not None:

        def check_parent():
            if os.getppid() != args.parent_pid:
                bridge.ioloop.stop()

        tornado.ioloop.PeriodicCallback(check_parent, PARENT_CHECK_MS).start()
    try:
        bridge.run()
    except KeyboardInterrupt:  # pragma: no cover
        pass


if __name__ == "__main__":  # pragma: no cover
    main()
