"""HIL over real SocketCAN: the rig environment, rig sessions and what they measure.

- :mod:`~rig_host.hil.environment` runs a command where vcan0/vcan1 and LCM multicast on lo
  exist: a private network namespace on a kernel with CAN, else the bundled QEMU VM;
- :mod:`~rig_host.hil.session` one rig session (CAN and LCM loggers, controller
  ``build/rig_ctrl``, plant node ``build/hil_plant``, bridge ``rig bridge``), the host's node
  on the bus, and :func:`~rig_host.hil.session.run_sessions`, the one way to run sessions;
- :mod:`~rig_host.hil.analysis` fast readers of the session's CAN and LCM logs and the
  controller's exit summary (numpy; Python runs ~10x slower inside the TCG VM);
- :mod:`~rig_host.hil.bench` ``rig hil bench`` (``make bench-hil``);
- :mod:`~rig_host.hil.cli` the ``rig hil`` command.
"""
