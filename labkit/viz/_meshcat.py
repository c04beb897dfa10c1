"""meshcat, imported once with its import-time warnings silenced (pyzmq deprecates the
``zmq.eventloop.ioloop`` module that meshcat 0.3.2 imports; tests turn warnings into errors).

Import meshcat in labkit through this module: ``from labkit.viz._meshcat import meshcat, g``.
"""

import warnings

with warnings.catch_warnings():
    warnings.filterwarnings("ignore", category=DeprecationWarning, message=r"zmq\.eventloop")
    import meshcat
    import meshcat.animation
    import meshcat.geometry as g
    import meshcat.servers.tree
    import meshcat.servers.zmqserver
    import meshcat.transformations

__all__ = ["meshcat", "g"]
