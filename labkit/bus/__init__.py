"""The paper's processes on a real message bus (section 1.2, Fig. 1), over eclipse-zenoh.

=====================  ==========================================================================
:mod:`.messages`       every key expression and message type, the lossless encoding, the schema
                       version (no zenoh, no PyBullet)
:mod:`.node`           :class:`~labkit.bus.node.Node`: one process's zenoh session (peer mode on
                       127.0.0.1): put, subscribe, calls, liveliness
:mod:`.pick`           ``labkit pick --processes``: the simulator, arm, mobile platform and
                       coordinator as separate OS processes on a lockstep clock
=====================  ==========================================================================
"""
