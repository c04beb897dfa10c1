"""The paper's processes on a real message bus (section 1.2, Fig. 1), over eclipse-zenoh.

=====================  ==========================================================================
:mod:`.messages`       every key expression and message type, the lossless encoding, the schema
                       version (no zenoh, no PyBullet)
:mod:`.node`           :class:`~labkit.bus.node.Node`: one process's zenoh session (peer mode on
                       127.0.0.1): put, subscribe, an inbox, liveliness tokens, heartbeats
:mod:`.lockstep`       the lockstep clock: the simulator's :class:`~.lockstep.LockstepServer` and
                       the other processes' :class:`~.lockstep.BusIO`
:mod:`.pick`           ``labkit pick --processes``: the simulator, mobile platform, arm and
                       coordinator as separate OS processes, supervised (a death by its token,
                       ``--kill``; a hang by the watchdog, ``--hang``), launched by
                       :func:`~labkit.bus.pick.run_pick`
:mod:`.row`            ``labkit row --processes``: the row harvest as the same four processes (the
                       mobile platform drives: :class:`~labkit.sim.row.harvest.RowCoordinator`
                       over :class:`~.row.BusRowIO`), launched by
                       :func:`~labkit.bus.row.run_row_processes`
:mod:`.watchdog`       :class:`~labkit.bus.watchdog.Watchdog`: a process is hung when the clock
                       waits for it and it shows no progress (heartbeat, answer, CPU time)
:mod:`.trace`          traces of every message with its tick, and their timeline
:mod:`.echo`           ``labkit bus echo KEY``: print a key's messages, like ``ros2 topic echo``
=====================  ==========================================================================
"""
